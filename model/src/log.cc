// Reading a rig log: the header is found and split, the CSV parser reads
// the mapped columns, and every field is parsed exactly and converted to SI.
#include "hsd/model/log.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <system_error>
#include <thread>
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

#include "hsd/model/internal/huge_pages.h"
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

using internal::logs::ApplyUnitsRow;
using internal::logs::ChannelLabel;
using internal::logs::CollapseWhitespace;
using internal::logs::CountFields;
using internal::logs::DetectSeparator;
using internal::logs::Field;
using internal::logs::IsUnitsRow;
using internal::logs::LooksLikeHeader;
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
  int preamble = 0;    // lines before it
  int units_line = 0;  // the units row after it, 0 when none
  std::string units_text;
};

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

// Feeds the file's text to the CSV reader: from its header line on, so
// that the reader never sees a preamble, with runs of whitespace collapsed
// into tabs for a whitespace-separated file.
class HeadlessSource : public io::ByteSourceBase {
 public:
  HeadlessSource(std::string_view text, int skip, bool collapse)
      : text_(text), skip_(skip), collapse_(collapse) {}

  int read(char* buffer, int size) override {
    // The parser's buffer (tens of MB, untouched so far) is first written
    // here: in huge pages its first touch is a few faults, not one a page.
    // Only what the text fills (no more than what is left of it, whitespace
    // collapsed or not) is mapped.
    if (first_read_) {
      internal::PreferHugePages(buffer, std::min(static_cast<std::size_t>(size),
                                                 text_.size() - next_));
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

 private:
  std::string_view text_;
  std::size_t next_ = 0;
  int skip_;
  bool collapse_;
  bool pending_ = false;
  bool line_start_ = true;
  bool first_read_ = true;
};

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

// How the time column is written, decided on the first row.
enum class TimeForm { kNumber, kEpoch, kStamp };

// Epoch values (seconds since 1970, or ms) are this large in their unit.
constexpr double kEpochThreshold = 1e8;

// What the row loop carries from one row to the next.
struct RowState {
  TimeForm time_form = TimeForm::kNumber;
  internal::logs::TimeParts origin;
  bool first = true;
  bool started = false;  // the after-first-row hook has run
  double last_time = 0;
  int last_line = 0;
  std::string last_time_text;
  // The time of the first row the increasing-time check saw.
  bool checked_time = false;
  double first_checked_time = 0;
};

// Where a second reader takes over: the byte offset of a line start and its
// 1-based line; offset 0 when the file is read in one part.
struct Split {
  std::size_t offset = 0;
  int line = 0;
};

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

// The second part of a file for a second reader: the header line, then the
// text from a line start on, so that it maps the same columns.
class ResumedSource : public io::ByteSourceBase {
 public:
  ResumedSource(const std::string& header, std::string_view text)
      : head_(header + "\n"), text_(text) {}

  int read(char* buffer, int size) override {
    const std::size_t total = head_.size() + text_.size();
    const std::size_t want =
        std::min(static_cast<std::size_t>(size), total - next_);
    if (first_read_) internal::PreferHugePages(buffer, want);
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

 private:
  std::string head_;
  std::string_view text_;
  std::size_t next_ = 0;
  bool first_read_ = true;
};

// A CSV reader of source that has read the header line (the source's first
// line, numbered first_line + 1) and maps the columns names.
template <char kSep>
std::unique_ptr<Reader<kSep>> OpenReader(
    const std::string& path, const std::array<std::string, kNumChannels>& names,
    int header_line, int num_columns,
    std::unique_ptr<io::ByteSourceBase> source, unsigned first_line) {
  // Not movable, hence on the heap: its constructor may throw like
  // read_header.
  std::unique_ptr<Reader<kSep>> reader;
  try {
    reader = std::make_unique<Reader<kSep>>(path, std::move(source));
    reader->set_file_line(first_line);
    std::apply(
        [&reader](const auto&... n) {
          reader->read_header(
              io::ignore_extra_column | io::ignore_missing_column, n...);
        },
        names);
  } catch (const io::error::base&) {
    RethrowParserError(path, header_line, num_columns);
  }
  return reader;
}

template <char kSep>
Log ReadWithSeparator(const std::string& path, std::string_view text,
                      int num_lines, const Header& header,
                      const LogReadOptions& options, bool whitespace,
                      bool allow_split = true) {
  ColumnMap columns = options.columns;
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

  const Split split =
      allow_split ? FindSplit(text, header, whitespace) : Split{};
  const std::unique_ptr<Reader<kSep>> first_reader = OpenReader<kSep>(
      path, names, header.line, num_columns,
      std::make_unique<HeadlessSource>(
          split.offset > 0 ? text.substr(0, split.offset) : text,
          header.preamble, whitespace),
      static_cast<unsigned>(header.preamble));
  Reader<kSep>& reader = *first_reader;
  std::array<bool, kNumChannels> present{};
  for (int i = 0; i < kNumChannels; ++i) {
    present[i] = reader.has_column(names[i]);
  }

  // A channel mapped explicitly must be found, required or not: a typo in
  // an optional mapping must not silently drop the channel.
  std::array<bool, kNumChannels> required{};
  required[Index(Channel::kT)] = true;
  for (Channel c : options.required_channels) required[Index(c)] = true;
  std::vector<Channel> missing;
  for (int i = 0; i < kNumChannels; ++i) {
    if ((required[i] || columns.column_given(Channel(i))) && !present[i]) {
      missing.push_back(Channel(i));
    }
  }
  if (!missing.empty()) {
    internal::logs::ThrowMissingColumn(path, header.line, kSep,
                                       options.separator == 0, columns, found,
                                       present, missing, required);
  }

  Log log;
  log.path = path;
  log.separator = whitespace ? ' ' : kSep;
  log.header_line = header.line;
  log.preamble_lines = header.preamble;
  if (header.units_line > 0) {
    Header units_header;
    units_header.line = header.units_line;
    units_header.text =
        whitespace ? CollapseWhitespace(header.units_text) : header.units_text;
    std::vector<std::string> units;
    try {
      units = SplitHeader<kSep>(path, units_header);
    } catch (const LogError&) {
      units.clear();  // a data row with an unclosed quote: the reader says so
    }
    if (!units.empty() && IsUnitsRow(units, kSep)) {
      ApplyUnitsRow(path, header.units_line, found, units, names, present,
                    &columns);
      log.units_line = header.units_line;
    }
  }
  for (int i = 0; i < kNumChannels; ++i) {
    LogChannel& channel = log.channels[i];
    channel.present = present[i];
    if (!present[i]) continue;
    channel.column = names[i];
    channel.unit = columns.unit(Channel(i));
  }

  constexpr int kT = Index(Channel::kT);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::array<double, kNumChannels> scale{}, offset{};
  for (int i = 0; i < kNumChannels; ++i) {
    scale[i] = columns.scale(Channel(i));
    offset[i] = columns.offset(Channel(i));
  }
  const auto to_si = [&](int i, double v) {
    const Unit& unit = log.channels[i].unit;
    if (scale[i] != 1 || offset[i] != 0) v = v * scale[i] + offset[i];
    v *= unit.to_si;
    if (unit.si_offset != 0) v += unit.si_offset;
    return v;
  };
  // At most one row a line (and max_rows rows): the columns never grow by
  // copying.
  const auto reserve = [&](Log* out, long lines) {
    const auto rows =
        static_cast<std::size_t>(std::min<long>(lines, options.max_rows + 1));
    for (int i = 0; i < kNumChannels; ++i) {
      if (present[i])
        internal::ReserveInHugePages(&out->channels[i].values, rows);
    }
    internal::ReserveInHugePages(&out->lines, rows);
  };
  reserve(&log, num_lines);
  // Reads the rows reader yields into out, in file order, until the end of
  // its text or until *stop is set; after_first runs once after the first
  // row.
  const auto read_rows = [&](Reader<kSep>& reader, RowState& st, Log& out,
                             const std::atomic<bool>* stop,
                             const std::function<void()>& after_first) {
    std::array<char*, kNumChannels> fields{};
    std::array<double, kNumChannels> row{};
    for (;;) {
      if (stop != nullptr && stop->load(std::memory_order_relaxed)) return;
      bool more;
      try {
        more = std::apply(
            [&reader](auto&... f) { return reader.read_row(f...); }, fields);
      } catch (const io::error::base&) {
        RethrowParserError(path, header.line, num_columns);
      }
      if (!more) return;
      const int line = static_cast<int>(reader.get_file_line());
      if (line == out.units_line) continue;
      bool drop = false;
      for (int i = 0; i < kNumChannels; ++i) {
        if (!present[i]) continue;
        const std::string_view text = fields[i];
        Field kind = ParseNumber(text, kSep != ',', &row[i]);
        if (i == kT && st.first && st.time_form == TimeForm::kNumber) {
          internal::logs::TimeParts parts;
          if (kind == Field::kNotNumber &&
              internal::logs::ParseTimestamp(text, kSep != ',', &parts)) {
            st.time_form = TimeForm::kStamp;
          } else if (kind == Field::kNumber &&
                     std::abs(row[i]) >= kEpochThreshold &&
                     internal::logs::SplitDecimal(text, kSep != ',', &parts)) {
            st.time_form = TimeForm::kEpoch;
          }
          if (st.time_form != TimeForm::kNumber) {
            st.origin = parts;
            out.time_rebased = true;
            out.time_origin = std::string(text);
          }
        }
        if (i == kT && st.time_form != TimeForm::kNumber && !text.empty()) {
          internal::logs::TimeParts parts;
          const bool ok =
              st.time_form == TimeForm::kStamp
                  ? internal::logs::ParseTimestamp(text, kSep != ',', &parts)
                  : internal::logs::SplitDecimal(text, kSep != ',', &parts);
          if (!ok) {
            throw LogError(
                path, line, names[i],
                "time " + Quoted(text) + " is not " +
                    (st.time_form == TimeForm::kStamp
                         ? "a timestamp like the st.first row's "
                         : "a decimal number like the st.first row's ") +
                    Quoted(out.time_origin));
          }
          // Exact whole units, then the fractions: nothing of the epoch's
          // magnitude is left to round the intervals. A timestamp is in s.
          double t = static_cast<double>(parts.whole - st.origin.whole) +
                     (parts.fraction - st.origin.fraction);
          if (scale[i] != 1 || offset[i] != 0) t = t * scale[i] + offset[i];
          row[i] = st.time_form == TimeForm::kStamp
                       ? t
                       : t * out.channels[i].unit.to_si;
          continue;
        }
        switch (kind) {
          case Field::kNumber:
            row[i] = to_si(i, row[i]);
            break;
          case Field::kEmpty:
          case Field::kNonFinite:
            if (!options.drop_missing) {
              throw LogError(
                  path, line, names[i],
                  (kind == Field::kEmpty
                       ? std::string("empty value")
                       : "value " + Quoted(text) + " is not a finite number") +
                      " (--drop-missing would skip the row)");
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
      st.first = false;
      if (after_first && !st.started) {
        st.started = true;
        after_first();
      }
      if (drop) {
        ++out.num_dropped;
        continue;
      }
      if (!st.last_time_text.empty() && !(row[kT] > st.last_time)) {
        throw LogError(path, line, names[kT],
                       "time " + Quoted(fields[kT]) + " is not after time " +
                           Quoted(st.last_time_text) + " on line " +
                           std::to_string(st.last_line) +
                           "; the time must increase strictly");
      }
      if (!st.checked_time) {
        st.checked_time = true;
        st.first_checked_time = row[kT];
      }
      st.last_time = row[kT];
      st.last_line = line;
      st.last_time_text = fields[kT];
      if (!(row[kT] >= options.window_start && row[kT] <= options.window_end) ||
          std::any_of(options.exclude.begin(), options.exclude.end(),
                      [t = row[kT]](const std::pair<double, double>& e) {
                        return t >= e.first && t <= e.second;
                      })) {
        ++out.num_outside;
        continue;
      }
      if (out.num_rows >= options.max_rows) {
        throw LogError(path, line, "",
                       "the log has more than " +
                           std::to_string(options.max_rows) +
                           " data rows (max_rows); split it into shorter logs");
      }
      for (int i = 0; i < kNumChannels; ++i) {
        if (present[i]) out.channels[i].values.push_back(row[i]);
      }
      out.lines.push_back(line);
      ++out.num_rows;
    }
  };

  // A large file is read in two parts at once: this thread reads the rows
  // up to a line start near the middle, a second reader the rest, started
  // once the first row has fixed how the time is written. Whatever the
  // second part cannot decide alone (an error there, a time not after the
  // first part's last, more than max_rows rows) is left to one sequential
  // pass, so that every message and line number is the sequential reader's.
  RowState st;
  Log part;
  RowState part_st;
  std::exception_ptr part_error;
  std::atomic<bool> stop{false};
  std::thread worker;
  struct Joiner {
    std::atomic<bool>* stop;
    std::thread* worker;
    ~Joiner() {
      stop->store(true);
      if (worker->joinable()) worker->join();
    }
  } joiner{&stop, &worker};
  const auto start_second_part = [&] {
    part.units_line = log.units_line;
    part.time_origin = log.time_origin;
    for (int i = 0; i < kNumChannels; ++i) {
      part.channels[i].present = log.channels[i].present;
      part.channels[i].unit = log.channels[i].unit;
    }
    part_st = st;
    part_st.last_time_text.clear();
    part_st.checked_time = false;
    reserve(&part, num_lines - split.line + 1);
    worker = std::thread([&] {
      try {
        std::unique_ptr<Reader<kSep>> second =
            OpenReader<kSep>(path, names, header.line, num_columns,
                             std::make_unique<ResumedSource>(
                                 header.text, text.substr(split.offset)),
                             static_cast<unsigned>(split.line - 2));
        read_rows(*second, part_st, part, &stop, nullptr);
      } catch (...) {
        part_error = std::current_exception();
      }
    });
  };
  read_rows(reader, st, log, nullptr,
            split.offset > 0 ? std::function<void()>(start_second_part)
                             : std::function<void()>());
  if (split.offset > 0) {
    if (!worker.joinable()) {
      return ReadWithSeparator<kSep>(path, text, num_lines, header, options,
                                     whitespace, false);
    }
    worker.join();
    if (part_error ||
        (part_st.checked_time && !st.last_time_text.empty() &&
         !(part_st.first_checked_time > st.last_time)) ||
        static_cast<long>(log.num_rows) + part.num_rows > options.max_rows) {
      return ReadWithSeparator<kSep>(path, text, num_lines, header, options,
                                     whitespace, false);
    }
    for (int i = 0; i < kNumChannels; ++i) {
      if (!present[i]) continue;
      std::vector<double>& v = log.channels[i].values;
      const std::vector<double>& w = part.channels[i].values;
      v.insert(v.end(), w.begin(), w.end());
    }
    log.lines.insert(log.lines.end(), part.lines.begin(), part.lines.end());
    log.num_rows += part.num_rows;
    log.num_dropped += part.num_dropped;
    log.num_outside += part.num_outside;
  }

  if (log.num_rows == 0) {
    if (log.num_outside > 0) {
      throw LogError(path, 0, "",
                     "all " + std::to_string(log.num_outside) +
                         " data rows lie outside --window or in an "
                         "--exclude interval");
    }
    if (log.num_dropped == 0) {
      throw LogError(path, header.line, "",
                     "the header is not followed by any data rows");
    }
    throw LogError(path, 0, "",
                   "all " + std::to_string(log.num_dropped) +
                       " data rows lack a value in a required channel and "
                       "were dropped (--drop-missing)");
  }
  return log;
}

}  // namespace

Log ReadLog(const std::string& path, const LogReadOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("log reader options: " + error);
  }
  int num_lines = 0;
  const std::string text = internal::logs::ReadTextFile(path, &num_lines);
  Header header = FindHeader(path, text, options);
  const char sep =
      options.separator != 0 ? options.separator : DetectSeparator(header.text);
  switch (sep) {
    case ';':
      return ReadWithSeparator<';'>(path, text, num_lines, header, options,
                                    false);
    case '\t':
      return ReadWithSeparator<'\t'>(path, text, num_lines, header, options,
                                     false);
    case ' ':
      header.text = CollapseWhitespace(header.text);
      return ReadWithSeparator<'\t'>(path, text, num_lines, header, options,
                                     true);
    default:
      return ReadWithSeparator<','>(path, text, num_lines, header, options,
                                    false);
  }
}

}  // namespace hsd
