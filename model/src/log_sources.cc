// The log reader's side of the CSV parser: its errors in our words, the
// header search, and the byte sources that feed it a file's text whole or
// in two parts.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "hsd/model/internal/huge_pages.h"
#include "log_internal.h"
#include "log_reader.h"

namespace hsd::internal::logs {

// Turns the parser's exceptions, which carry the file line but a truncated
// file name and messages in their own format, into ours.
[[noreturn]] void RethrowParserError(const std::string& path, int header_line,
                                     int num_columns) {
  const std::string header =
      "the header on line " + std::to_string(header_line) + " has " +
      std::to_string(num_columns) + (num_columns == 1 ? " column" : " columns");
  try {
    throw;
  } catch (const io::error::too_few_columns& e) {
    throw LogError(path, e.file_line, "", "too few fields: " + header);
  } catch (const io::error::too_many_columns& e) {
    throw LogError(path, e.file_line, "", "too many fields: " + header);
  } catch (const io::error::escaped_string_not_closed& e) {
    throw LogError(path, e.file_line, "",
                   "a quoted field is not closed (missing '\"')");
  } catch (const io::error::line_length_limit_exceeded& e) {
    throw LogError(
        path, e.file_line, "",
        "line longer than " + std::to_string(kMaxLineLength) + " bytes");
  } catch (const io::error::can_not_open_file& e) {
    throw LogError(path, 0, "",
                   std::string("cannot open: ") + std::strerror(e.errno_value));
  } catch (const io::error::base& e) {
    throw LogError(path, 0, "", e.what());
  }
}

namespace {

// A line of the file's head that is neither a comment nor blank.
struct HeadLine {
  int line;
  std::string text;
};

// Lines of the head looked at for a preamble and a units row.
constexpr int kHeadLines = 64;

// The first kHeadLines lines that are neither comments nor blank, found
// with the same comment policy the CSV reader applies, from physical line
// first_line on. The line reader sees a prefix of text that ends at a line
// end, so that it copies only the head; the whole text when the prefix
// holds too few lines.
std::vector<HeadLine> ReadHead(const std::string& path, std::string_view text,
                               int first_line) {
  constexpr std::size_t kPrefixBytes = 1 << 16;
  std::size_t prefix = text.size();
  if (text.size() > kPrefixBytes) {
    const std::size_t end = text.rfind('\n', kPrefixBytes);
    if (end != std::string_view::npos) prefix = end + 1;
  }
  for (;;) {
    std::vector<HeadLine> head;
    try {
      io::LineReader reader(path, text.data(), text.data() + prefix);
      while (const char* line = reader.next_line()) {
        if (static_cast<int>(reader.get_file_line()) < first_line) continue;
        if (!CommentPolicy::is_comment(line)) {
          head.push_back({static_cast<int>(reader.get_file_line()), line});
          if (head.size() >= kHeadLines) break;
        }
      }
    } catch (const io::error::base&) {
      RethrowParserError(path, 0, 0);
    }
    if (head.size() >= kHeadLines || prefix == text.size()) return head;
    prefix = text.size();
  }
}

}  // namespace

// The header: the first line after skip_lines lines, or, when skip_lines is
// -1, the first line whose field count the next (up to 3) lines repeat and
// every line before it falls short of (a preamble of a title, a date and
// settings); the first line when no line qualifies.
Header FindHeader(const std::string& path, std::string_view text,
                  const LogReadOptions& options) {
  const std::vector<HeadLine> head =
      ReadHead(path, text, std::max(options.skip_lines, 0) + 1);
  if (head.empty()) {
    throw LogError(path, 0, "",
                   options.skip_lines > 0
                       ? "no header line after the " +
                             std::to_string(options.skip_lines) +
                             " lines --skip-lines skips"
                       : std::string("no header line: the file holds only "
                                     "comments and blank lines"));
  }
  std::size_t pick = 0;
  if (options.skip_lines < 0) {
    for (std::size_t i = 0; i + 1 < head.size(); ++i) {
      const char sep = options.separator != 0 ? options.separator
                                              : DetectSeparator(head[i].text);
      const int n = CountFields(head[i].text, sep);
      if (n < 2 || !LooksLikeHeader(head[i].text, sep)) continue;
      bool repeated = true;
      for (std::size_t j = i + 1; j < head.size() && j <= i + 3; ++j) {
        repeated = repeated && CountFields(head[j].text, sep) == n;
      }
      bool preamble = true;
      for (std::size_t j = 0; j < i; ++j) {
        preamble = preamble && CountFields(head[j].text, sep) < n;
      }
      if (repeated && preamble) {
        pick = i;
        break;
      }
    }
  }
  Header h;
  h.line = head[pick].line;
  h.text = head[pick].text;
  h.preamble = h.line - 1;
  if (pick + 1 < head.size()) {
    h.units_line = head[pick + 1].line;
    h.units_text = head[pick + 1].text;
  }
  return h;
}

int HeadlessSource::read(char* buffer, int size) {
  // The parser's buffer (tens of MB, untouched so far) is first written
  // here: in huge pages its first touch is a few faults, not one a page.
  // Only what the text fills (no more than what is left of it, whitespace
  // collapsed or not) is mapped.
  if (first_read_) {
    PreferHugePages(
        buffer, std::min(static_cast<std::size_t>(size), text_.size() - next_));
  }
  first_read_ = false;
  if (skip_ == 0 && !collapse_) {
    const std::size_t n =
        std::min(static_cast<std::size_t>(size), text_.size() - next_);
    std::memcpy(buffer, text_.data() + next_, n);
    next_ += n;
    return static_cast<int>(n);
  }
  int n = 0;
  while (n < size && next_ < text_.size()) {
    const char c = text_[next_++];
    if (skip_ > 0) {
      skip_ -= c == '\n';
      continue;
    }
    if (!collapse_) {
      buffer[n++] = c;
      continue;
    }
    if (c == ' ' || c == '\t') {
      pending_ = !line_start_;
      continue;
    }
    if (c == '\r' || c == '\n') {
      pending_ = false;
    } else if (pending_) {
      buffer[n++] = '\t';
      pending_ = false;
      if (n == size) {
        --next_;  // c goes into the next block
        break;
      }
    }
    buffer[n++] = c;
    line_start_ = c == '\n';
  }
  return n;
}

int ResumedSource::read(char* buffer, int size) {
  const std::size_t total = head_.size() + text_.size();
  const std::size_t want =
      std::min(static_cast<std::size_t>(size), total - next_);
  if (first_read_) PreferHugePages(buffer, want);
  first_read_ = false;
  std::size_t n = 0;
  if (next_ < head_.size()) {
    n = std::min(want, head_.size() - next_);
    std::memcpy(buffer, head_.data() + next_, n);
  }
  if (want > n) {
    std::memcpy(buffer + n, text_.data() + (next_ + n - head_.size()),
                want - n);
  }
  next_ += want;
  return static_cast<int>(want);
}

// Below this many bytes one reader is faster than starting a second.
constexpr std::size_t kSplitBytes = 1 << 16;

// The first line start at or after the middle of text, when the file is
// large enough and the line lies past the header and a units row (the second
// reader sees neither); a whitespace-separated file is read in one part.
Split FindSplit(std::string_view text, const Header& header, bool whitespace) {
  if (whitespace || text.size() < kSplitBytes) return {};
  const std::size_t end = text.find('\n', text.size() / 2);
  if (end == std::string_view::npos || end + 1 >= text.size()) return {};
  Split split;
  split.offset = end + 1;
  split.line = 1 + static_cast<int>(
                       std::count(text.begin(), text.begin() + end + 1, '\n'));
  if (split.line <= std::max(header.line, header.units_line) + 1) return {};
  return split;
}

}  // namespace hsd::internal::logs
