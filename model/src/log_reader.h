// The CSV parser as the log reader drives it (private to hsd_model): its
// policies, the header search and the byte sources that feed it a file's
// text (log_sources.cc), shared by log.cc's reading of the rows.
#ifndef HSD_MODEL_LOG_READER_H_
#define HSD_MODEL_LOG_READER_H_

#include <cstddef>
#include <string>
#include <string_view>

// The parser's own error classes copy file names with strncpy into fixed
// buffers, which GCC flags although the copy is terminated by hand.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstringop-truncation"
#endif
#include <libfccp/csv.h>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#include "hsd/model/log.h"

namespace hsd::internal::logs {

using CommentPolicy = io::single_and_empty_line_comment<'#'>;
using TrimPolicy = io::trim_chars<' ', '\t'>;
template <char kSep>
using QuotePolicy = io::double_quote_escape<kSep, '"'>;
template <char kSep>
using Reader = io::CSVReader<kNumChannels, TrimPolicy, QuotePolicy<kSep>,
                             io::throw_on_overflow, CommentPolicy>;

constexpr int kMaxLineLength = (1 << 24) - 1;  // LineReader's limit

// Turns the parser's exceptions, which carry the file line but a truncated
// file name and messages in their own format, into ours.
[[noreturn]] void RethrowParserError(const std::string& path, int header_line,
                                     int num_columns);

// The header line a file's head holds, and what lies around it.
struct Header {
  int line = 0;
  std::string text;
  int preamble = 0;    // lines before it
  int units_line = 0;  // the units row after it, 0 when none
  std::string units_text;
};

// The header: the first line after skip_lines lines, or, when skip_lines is
// -1, the first line whose field count the next (up to 3) lines repeat and
// every line before it falls short of (a preamble of a title, a date and
// settings); the first line when no line qualifies.
Header FindHeader(const std::string& path, std::string_view text,
                  const LogReadOptions& options);

// Feeds the file's text to the CSV reader: from its header line on, so
// that the reader never sees a preamble, with runs of whitespace collapsed
// into tabs for a whitespace-separated file.
class HeadlessSource : public io::ByteSourceBase {
 public:
  HeadlessSource(std::string_view text, int skip, bool collapse)
      : text_(text), skip_(skip), collapse_(collapse) {}

  int read(char* buffer, int size) override;

 private:
  std::string_view text_;
  std::size_t next_ = 0;
  int skip_;
  bool collapse_;
  bool pending_ = false;
  bool line_start_ = true;
  bool first_read_ = true;
};

// The second part of a file for a second reader: the header line, then the
// text from a line start on, so that it maps the same columns.
class ResumedSource : public io::ByteSourceBase {
 public:
  ResumedSource(const std::string& header, std::string_view text)
      : head_(header + "\n"), text_(text) {}

  int read(char* buffer, int size) override;

 private:
  std::string head_;
  std::string_view text_;
  std::size_t next_ = 0;
  bool first_read_ = true;
};

// Where a second reader takes over: the byte offset of a line start and its
// 1-based line; offset 0 when the file is read in one part.
struct Split {
  std::size_t offset = 0;
  int line = 0;
};

// The first line start at or after the middle of text, when the file is
// large enough and the line lies past the header and a units row (the second
// reader sees neither); a whitespace-separated file is read in one part.
Split FindSplit(std::string_view text, const Header& header, bool whitespace);

}  // namespace hsd::internal::logs

#endif  // HSD_MODEL_LOG_READER_H_
