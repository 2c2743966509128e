// Reading a rig log: the header is found and split, the CSV parser reads
// the mapped columns, and every field is parsed exactly and converted to SI.
#include "hsd/model/log.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <system_error>
#include <tuple>
#include <utility>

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

#include "log_internal.h"

namespace hsd {
namespace internal::logs {

// Parses a trimmed field. std::from_chars is exact (correctly rounded) and
// knows "nan" and "inf", unlike the CSV library's own float parser, which
// accumulates rounding errors digit by digit.
Field ParseNumber(std::string_view text, bool decimal_comma, double* value) {
  if (text.empty()) return Field::kEmpty;
  std::string comma_fixed;
  if (decimal_comma && std::count(text.begin(), text.end(), ',') == 1 &&
      text.find('.') == std::string_view::npos) {
    comma_fixed = std::string(text);
    comma_fixed[comma_fixed.find(',')] = '.';
    text = comma_fixed;
  }
  // from_chars takes no '+'; a sign after it ("+-1") stays invalid.
  if (text.size() > 1 && text[0] == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  if (ec == std::errc::invalid_argument || ptr != end) {
    return Field::kNotNumber;
  }
  if (ec == std::errc::result_out_of_range) return Field::kOutOfRange;
  if (!std::isfinite(*value)) return Field::kNonFinite;
  return Field::kNumber;
}

}  // namespace internal::logs

namespace {

using internal::logs::ChannelLabel;
using internal::logs::Field;
using internal::logs::ParseNumber;
using internal::logs::Quoted;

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

struct Header {
  int line = 0;
  std::string text;
};

// The first line that is neither a comment nor blank, found with the same
// comment policy the CSV reader applies.
Header FindHeader(const std::string& path) {
  try {
    io::LineReader reader(path);
    while (const char* line = reader.next_line()) {
      if (!CommentPolicy::is_comment(line)) {
        return {static_cast<int>(reader.get_file_line()), line};
      }
    }
  } catch (const io::error::base&) {
    RethrowParserError(path, 0, 0);
  }
  throw LogError(path, 0, "",
                 "no header line: the file holds only comments and blank "
                 "lines");
}

// The most frequent of ',', ';' and tab outside quotes; ',' on a tie or
// when there is none (a single column).
char DetectSeparator(std::string_view header) {
  int comma = 0, semicolon = 0, tab = 0;
  bool quoted = false;
  for (char c : header) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    comma += c == ',';
    semicolon += c == ';';
    tab += c == '\t';
  }
  if (semicolon > comma && semicolon >= tab) return ';';
  if (tab > comma && tab > semicolon) return '\t';
  return ',';
}

// The header's column names, split by the CSV library's own column chopping,
// trimming and unquoting, so they are the names the reader matches.
template <char kSep>
std::vector<std::string> SplitHeader(const std::string& path,
                                     const Header& header) {
  std::vector<char> buffer(header.text.begin(), header.text.end());
  buffer.push_back('\0');
  std::vector<std::string> names;
  char* line = buffer.data();
  try {
    while (line != nullptr) {
      char* begin;
      char* end;
      io::detail::chop_next_column<QuotePolicy<kSep>>(line, begin, end);
      TrimPolicy::trim(begin, end);
      QuotePolicy<kSep>::unescape(begin, end);
      names.emplace_back(begin, end);
    }
  } catch (const io::error::escaped_string_not_closed&) {
    throw LogError(path, header.line, "",
                   "a quoted column name is not closed (missing '\"')");
  }
  return names;
}

template <char kSep>
Log ReadWithSeparator(const std::string& path, const Header& header,
                      const LogReadOptions& options) {
  const ColumnMap& columns = options.columns;
  const std::vector<std::string> found = SplitHeader<kSep>(path, header);
  const int num_columns = static_cast<int>(found.size());

  // The names the reader looks for. A shadowed channel gets a name no header
  // can hold (lines never contain '\n'), so it is simply not found.
  std::array<std::string, kNumChannels> names;
  for (int i = 0; i < kNumChannels; ++i) {
    const Channel c = Channel(i);
    names[i] = columns.ShadowedBy(c) ? "\n" + std::string(Spec(c).name)
                                     : columns.column(c);
    if (std::count(found.begin(), found.end(), names[i]) > 1) {
      throw LogError(path, header.line, names[i],
                     "appears more than once in the header, so channel " +
                         ChannelLabel(c) + " cannot tell which one to read");
    }
  }

  // Not movable, hence on the heap: its constructor opens the file and may
  // throw like read_header.
  std::unique_ptr<Reader<kSep>> owned_reader;
  try {
    owned_reader = std::make_unique<Reader<kSep>>(path);
    std::apply(
        [&owned_reader](const auto&... n) {
          owned_reader->read_header(
              io::ignore_extra_column | io::ignore_missing_column, n...);
        },
        names);
  } catch (const io::error::base&) {
    RethrowParserError(path, header.line, num_columns);
  }
  Reader<kSep>& reader = *owned_reader;
  std::array<bool, kNumChannels> present{};
  for (int i = 0; i < kNumChannels; ++i) {
    present[i] = reader.has_column(names[i]);
  }

  std::array<bool, kNumChannels> required{};
  required[Index(Channel::kT)] = true;
  for (Channel c : options.required_channels) required[Index(c)] = true;
  std::vector<Channel> missing;
  for (int i = 0; i < kNumChannels; ++i) {
    if (required[i] && !present[i]) missing.push_back(Channel(i));
  }
  if (!missing.empty()) {
    internal::logs::ThrowMissingColumn(path, header.line, kSep,
                                       options.separator == 0, columns, found,
                                       present, missing);
  }

  Log log;
  log.path = path;
  log.separator = kSep;
  log.header_line = header.line;
  for (int i = 0; i < kNumChannels; ++i) {
    LogChannel& channel = log.channels[i];
    channel.present = present[i];
    if (!present[i]) continue;
    channel.column = names[i];
    channel.unit = columns.unit(Channel(i));
  }

  constexpr int kT = Index(Channel::kT);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::array<char*, kNumChannels> fields{};
  std::array<double, kNumChannels> row{};
  double last_time = 0;
  int last_line = 0;
  std::string last_time_text;
  for (;;) {
    bool more;
    try {
      more = std::apply([&reader](auto&... f) { return reader.read_row(f...); },
                        fields);
    } catch (const io::error::base&) {
      RethrowParserError(path, header.line, num_columns);
    }
    if (!more) break;
    const int line = static_cast<int>(reader.get_file_line());
    bool drop = false;
    for (int i = 0; i < kNumChannels; ++i) {
      if (!present[i]) continue;
      const std::string_view text = fields[i];
      const Field kind = ParseNumber(text, kSep != ',', &row[i]);
      switch (kind) {
        case Field::kNumber:
          row[i] *= log.channels[i].unit.to_si;
          break;
        case Field::kEmpty:
        case Field::kNonFinite:
          if (!options.drop_missing) {
            throw LogError(
                path, line, names[i],
                (kind == Field::kEmpty
                     ? std::string("empty value")
                     : "value " + Quoted(text) + " is not a finite number") +
                    " (drop_missing would skip the row)");
          }
          drop = drop || required[i];
          row[i] = kNaN;
          break;
        case Field::kNotNumber:
          throw LogError(path, line, names[i],
                         "value " + Quoted(text) + " is not a number");
        case Field::kOutOfRange:
          throw LogError(
              path, line, names[i],
              "value " + Quoted(text) + " is out of the range of a double");
      }
    }
    if (drop) {
      ++log.num_dropped;
      continue;
    }
    if (log.num_rows > 0 && !(row[kT] > last_time)) {
      throw LogError(path, line, names[kT],
                     "time " + Quoted(fields[kT]) + " is not after time " +
                         Quoted(last_time_text) + " on line " +
                         std::to_string(last_line) +
                         "; the time must increase strictly");
    }
    if (log.num_rows >= options.max_rows) {
      throw LogError(path, line, "",
                     "the log has more than " +
                         std::to_string(options.max_rows) +
                         " data rows (max_rows); split it into shorter logs");
    }
    last_time = row[kT];
    last_line = line;
    last_time_text = fields[kT];
    for (int i = 0; i < kNumChannels; ++i) {
      if (present[i]) log.channels[i].values.push_back(row[i]);
    }
    log.lines.push_back(line);
    ++log.num_rows;
  }

  if (log.num_rows == 0) {
    if (log.num_dropped == 0) {
      throw LogError(path, header.line, "",
                     "the header is not followed by any data rows");
    }
    throw LogError(path, 0, "",
                   "all " + std::to_string(log.num_dropped) +
                       " data rows lack a value in a required channel and "
                       "were dropped (drop_missing)");
  }
  return log;
}

}  // namespace

Log ReadLog(const std::string& path, const LogReadOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("log reader options: " + error);
  }
  internal::logs::CheckTextFile(path);
  const Header header = FindHeader(path);
  const char sep =
      options.separator != 0 ? options.separator : DetectSeparator(header.text);
  switch (sep) {
    case ';':
      return ReadWithSeparator<';'>(path, header, options);
    case '\t':
      return ReadWithSeparator<'\t'>(path, header, options);
    default:
      return ReadWithSeparator<','>(path, header, options);
  }
}

}  // namespace hsd
