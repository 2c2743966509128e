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

#include "hsd/model/internal/text.h"
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

namespace hsd {
namespace {

using K = QuantityKind;

constexpr std::array<ChannelSpec, kNumChannels> kChannels = {{
    {Channel::kT, "t", K::kTime, "time"},
    {Channel::kU, "u", K::kVoltage, "coil voltage"},
    {Channel::kXp, "x_p", K::kLength, "piston position"},
    {Channel::kP1, "p1", K::kPressure, "cap-side pressure"},
    {Channel::kP2, "p2", K::kPressure, "rod-side pressure"},
    {Channel::kXs, "x_s", K::kLength, "spool displacement"},
    {Channel::kVp, "v_p", K::kVelocity, "piston velocity"},
    {Channel::kXref, "x_ref", K::kLength, "position reference"},
    {Channel::kForce, "force", K::kForce, "external load force"},
}};

constexpr std::string_view kMappingSyntax =
    "expected CHANNEL=COLUMN[:UNIT] or CHANNEL=:UNIT, e.g. x_p=pos:mm";

// Longest piece of file text quoted in a message: a 1 MB field must give a
// readable message, not a 1 MB one.
constexpr std::size_t kMaxQuoted = 40;
// Most header columns listed in a message.
constexpr std::size_t kMaxListed = 20;

std::string Quoted(std::string_view text) {
  if (text.size() <= kMaxQuoted) return "'" + std::string(text) + "'";
  return "'" + std::string(text.substr(0, kMaxQuoted - 8)) + "...' (" +
         std::to_string(text.size()) + " characters)";
}

std::string KnownChannels() {
  std::string out;
  for (const ChannelSpec& s : kChannels) {
    if (!out.empty()) out += ", ";
    out += s.name;
  }
  return out;
}

std::string_view Trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

// The candidate closest to name, or "" when none is close enough to be a
// plausible typo. A candidate that starts with the name followed by a
// non-name character ("x_p [mm]" for "x_p") counts as close too.
std::string Closest(std::string_view name,
                    std::span<const std::string_view> candidates) {
  // One-letter names ("t", "u") are a typo away from any one-letter column.
  const std::size_t limit =
      name.size() < 2 ? 0 : std::max<std::size_t>(1, name.size() / 3);
  const auto distance = [limit](std::string_view n, std::string_view c) {
    if (c.size() > n.size() &&
        internal::EditDistance(c.substr(0, n.size()), n) == 0 &&
        !std::isalnum(static_cast<unsigned char>(c[n.size()])) &&
        c[n.size()] != '_') {
      return std::size_t{0};
    }
    if (c.size() > n.size() + limit || n.size() > c.size() + limit) {
      // Out of reach; also keeps the distance cheap for huge header fields.
      return std::numeric_limits<std::size_t>::max();
    }
    return internal::EditDistance(n, c);
  };
  return internal::ClosestName(name, candidates, limit, distance);
}

// What a field holds.
enum class Field { kNumber, kEmpty, kNonFinite, kNotNumber, kOutOfRange };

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

// Bytes that never occur in a text log. A NUL would also silently cut a line
// short in the CSV parser, which works on NUL-terminated lines.
bool IsBinaryByte(unsigned char c) {
  return (c < 0x20 && c != '\t' && c != '\n' && c != '\r' && c != '\f' &&
          c != '\v') ||
         c == 0x7f;
}

std::string Hex(unsigned char c) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "0x%02x", c);
  return buf;
}

// Fails for a path that cannot be read, an empty file and a file that is not
// text, before the CSV parser sees it.
void CheckTextFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw LogError(path, 0, "", "is a directory, not a log file");
  }
  std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"),
                                             &std::fclose);
  if (file == nullptr) {
    throw LogError(path, 0, "",
                   std::string("cannot open: ") + std::strerror(errno));
  }
  std::vector<unsigned char> buffer(1 << 16);
  int line = 1;
  long long offset = 0;
  for (;;) {
    const std::size_t n =
        std::fread(buffer.data(), 1, buffer.size(), file.get());
    if (n == 0) {
      if (std::ferror(file.get())) {
        throw LogError(path, 0, "",
                       std::string("cannot read: ") + std::strerror(errno));
      }
      break;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned char c = buffer[i];
      if (c == '\n') {
        ++line;
      } else if (IsBinaryByte(c)) {
        throw LogError(path, line, "",
                       "not a text file (byte " + Hex(c) + " at offset " +
                           std::to_string(offset + static_cast<long long>(i)) +
                           "); a log must be CSV text");
      }
    }
    offset += static_cast<long long>(n);
  }
  if (offset == 0) {
    throw LogError(path, 0, "",
                   "empty file (expected a header line with the column "
                   "names, then one row per sample)");
  }
}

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

std::string SeparatorName(char sep) {
  switch (sep) {
    case ',':
      return "','";
    case ';':
      return "';'";
    case '\t':
      return "tab";
    case ' ':
      return "space";
  }
  if (static_cast<unsigned char>(sep) < 0x20) {
    return Hex(static_cast<unsigned char>(sep));
  }
  return std::string("'") + sep + "'";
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

std::string ListColumns(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < kMaxListed; ++i) {
    if (i > 0) out += ", ";
    out += Quoted(names[i]);
  }
  if (names.size() > kMaxListed) {
    out += ", ... (" + std::to_string(names.size()) + " in all)";
  }
  return out;
}

std::string ChannelLabel(Channel c) {
  return "'" + std::string(Spec(c).name) + "'";
}

// The message for a required channel whose column is not in the header.
[[noreturn]] void ThrowMissingColumn(
    const std::string& path, int header_line, char sep, bool sep_detected,
    const ColumnMap& columns, const std::vector<std::string>& found,
    const std::array<bool, kNumChannels>& present,
    const std::vector<Channel>& missing) {
  const Channel c = missing.front();
  const std::string& column = columns.column(c);
  std::string reason = "required for channel " + ChannelLabel(c) + " (" +
                       std::string(Spec(c).description) +
                       ") but not in the header";
  if (const std::optional<Channel> by = columns.ShadowedBy(c)) {
    reason += " (column " + Quoted(column) + " is mapped to channel " +
              ChannelLabel(*by) + ")";
  }
  reason += ".";
  const bool looks_like_data =
      std::all_of(found.begin(), found.end(), [sep](const std::string& s) {
        double v;
        return ParseNumber(s, sep != ',', &v) == Field::kNumber;
      });
  const bool single_column = found.size() == 1 && sep_detected;
  if (!looks_like_data && !single_column) {
    // Suggest only columns no other channel reads: "p2" is no fix for "p1".
    std::vector<std::string_view> free;
    for (const std::string& name : found) {
      bool used = false;
      for (int i = 0; i < kNumChannels; ++i) {
        used = used || (present[i] && columns.column(Channel(i)) == name);
      }
      if (!used) free.push_back(name);
    }
    const std::string hint = Closest(column, free);
    if (!hint.empty()) reason += " Did you mean " + Quoted(hint) + "?";
  }
  reason += " Found columns: " + ListColumns(found) + ".";
  if (looks_like_data) {
    reason += " Line " + std::to_string(header_line) +
              " looks like data: the file needs a header line with the "
              "column names.";
  } else if (single_column) {
    reason +=
        " The header has a single column: columns must be separated by ',', "
        "';' or tab.";
  }
  reason += " Map another column with --column " + std::string(Spec(c).name) +
            "=NAME[:UNIT].";
  if (missing.size() > 1) {
    reason += " Also missing:";
    for (std::size_t i = 1; i < missing.size(); ++i) {
      reason += (i > 1 ? ", " : " ") + Quoted(columns.column(missing[i])) +
                " (channel " + std::string(Spec(missing[i]).name) + ")";
    }
    reason += ".";
  }
  throw LogError(path, header_line, column, reason);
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
    ThrowMissingColumn(path, header.line, kSep, options.separator == 0, columns,
                       found, present, missing);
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

std::span<const ChannelSpec> ChannelTable() { return kChannels; }

const ChannelSpec& Spec(Channel c) { return kChannels[Index(c)]; }

std::optional<Channel> FindChannel(std::string_view name) {
  for (const ChannelSpec& s : kChannels) {
    if (s.name == name) return s.id;
  }
  return std::nullopt;
}

ColumnMap::ColumnMap() {
  for (const ChannelSpec& s : kChannels) {
    Entry& e = entries_[Index(s.id)];
    e.column = std::string(s.name);
    e.unit = &SiUnit(s.kind);
  }
}

void ColumnMap::Add(std::string_view mapping) {
  const std::string where = "column mapping " + Quoted(mapping) + ": ";
  const std::size_t eq = mapping.find('=');
  if (eq == std::string_view::npos) {
    throw std::invalid_argument(where + "no '=' (" +
                                std::string(kMappingSyntax) + ")");
  }
  const std::string_view name = Trim(mapping.substr(0, eq));
  if (name.empty()) {
    throw std::invalid_argument(where + "no channel before '=' (" +
                                std::string(kMappingSyntax) + ")");
  }
  const std::optional<Channel> channel = FindChannel(name);
  if (!channel) {
    std::vector<std::string_view> known;
    for (const ChannelSpec& s : kChannels) known.push_back(s.name);
    const std::string hint = Closest(name, known);
    throw std::invalid_argument(where + "unknown channel " + Quoted(name) +
                                internal::DidYouMean(hint) +
                                "; known channels: " + KnownChannels());
  }
  const ChannelSpec& spec = Spec(*channel);
  Entry& entry = entries_[Index(*channel)];
  if (!entry.mapping.empty()) {
    throw std::invalid_argument(where + "channel '" + std::string(spec.name) +
                                "' is already mapped by " +
                                Quoted(entry.mapping));
  }

  const std::string_view rest = mapping.substr(eq + 1);
  const std::size_t colon = rest.rfind(':');
  const std::string_view column = Trim(rest.substr(0, colon));
  const bool has_unit = colon != std::string_view::npos;
  if (column.empty() && !has_unit) {
    throw std::invalid_argument(where + "empty column name (" +
                                std::string(kMappingSyntax) + ")");
  }
  const Unit* unit = entry.unit;
  if (has_unit) {
    const std::string_view unit_name = Trim(rest.substr(colon + 1));
    if (unit_name.empty()) {
      throw std::invalid_argument(where + "empty unit after ':' (" +
                                  std::string(kMappingSyntax) + ")");
    }
    const std::string quantity(QuantityName(spec.kind));
    unit = FindUnit(unit_name);
    if (unit == nullptr) {
      throw std::invalid_argument(where + "unknown " + quantity + " unit " +
                                  Quoted(unit_name) +
                                  " (known: " + KnownUnits(spec.kind) + ")");
    }
    if (unit->kind != spec.kind) {
      throw std::invalid_argument(
          where + "unit " + Quoted(unit_name) + " is a " +
          std::string(QuantityName(unit->kind)) + " unit, but channel '" +
          std::string(spec.name) + "' is a " + quantity + " (known " +
          quantity + " units: " + KnownUnits(spec.kind) + ")");
    }
  }
  if (!column.empty()) {
    for (int i = 0; i < kNumChannels; ++i) {
      const Entry& other = entries_[i];
      if (other.column_given && other.column == column) {
        throw std::invalid_argument(where + "column " + Quoted(column) +
                                    " is already mapped to channel '" +
                                    std::string(kChannels[i].name) + "' by " +
                                    Quoted(other.mapping));
      }
    }
    entry.column = std::string(column);
    entry.column_given = true;
  }
  entry.unit = unit;
  entry.mapping = std::string(mapping);
}

ColumnMap ColumnMap::Parse(std::span<const std::string> mappings) {
  ColumnMap map;
  for (const std::string& m : mappings) map.Add(m);
  return map;
}

std::optional<Channel> ColumnMap::ShadowedBy(Channel c) const {
  const Entry& entry = entries_[Index(c)];
  if (entry.column_given) return std::nullopt;
  for (int i = 0; i < kNumChannels; ++i) {
    if (entries_[i].column_given && entries_[i].column == entry.column) {
      return Channel(i);
    }
  }
  return std::nullopt;
}

bool LogReadOptions::IsValid(std::string* error) const {
  if (separator != 0 && separator != ',' && separator != ';' &&
      separator != '\t') {
    *error = "separator must be ',', ';', tab or 0 (detect), not " +
             SeparatorName(separator);
    if (separator == ' ') {
      *error +=
          "; columns separated by spaces are not supported, as runs of "
          "spaces would read as empty fields";
    }
    return false;
  }
  for (Channel c : required_channels) {
    if (Index(c) < 0 || Index(c) >= kNumChannels) {
      *error = "required_channels holds an invalid channel (" +
               std::to_string(Index(c)) + ")";
      return false;
    }
  }
  if (max_rows < 1) {
    *error = "max_rows must be at least 1, not " + std::to_string(max_rows);
    return false;
  }
  return true;
}

const std::vector<double>& Log::get(Channel c) const {
  const LogChannel& channel = channels[Index(c)];
  if (!channel.present) {
    throw std::out_of_range("channel '" + std::string(Spec(c).name) +
                            "' is not in log '" + path + "'");
  }
  return channel.values;
}

LogError::LogError(std::string path, int line, std::string column,
                   std::string reason)
    : InputError(
          path + (line > 0 ? ":" + std::to_string(line) : std::string()) +
          ": " +
          (column.empty() ? std::string() : "column " + Quoted(column) + ": ") +
          reason),
      path_(std::move(path)),
      line_(line),
      column_(std::move(column)),
      reason_(std::move(reason)) {}

Log ReadLog(const std::string& path, const LogReadOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("log reader options: " + error);
  }
  CheckTextFile(path);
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
