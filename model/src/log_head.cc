// The text rules of a log's head: which separator a header line uses, how
// a whitespace-separated line reads, how many fields a line has, the units
// row under the header, and which column names mean a differential
// pressure.
#include <algorithm>
#include <array>
#include <cctype>
#include <string>
#include <string_view>
#include <vector>

#include "log_internal.h"

namespace hsd::internal::logs {

// The most frequent of ',', ';' and tab outside quotes; ',' on a tie or
// when there is none (a single column), unless the line holds spaces and
// none of the three: then runs of spaces separate the columns (' ').
char DetectSeparator(std::string_view header) {
  int comma = 0, semicolon = 0, tab = 0, space = 0;
  bool quoted = false;
  bool text = false;
  for (char c : header) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    comma += c == ',';
    semicolon += c == ';';
    tab += c == '\t';
    // A space between two fields, not a trailing one.
    space += c == ' ' && text;
    text = c != ' ';
  }
  if (semicolon > comma && semicolon >= tab) return ';';
  if (tab > comma && tab > semicolon) return '\t';
  if (comma == 0 && semicolon == 0 && tab == 0 && space > 0) {
    const std::size_t end = header.find_last_not_of(" \r");
    if (end != std::string_view::npos &&
        header.substr(0, end).find(' ') != std::string_view::npos) {
      return ' ';
    }
  }
  return ',';
}

// A line of a whitespace-separated file as the tab-separated reader sees
// it: runs of spaces and tabs between fields become one tab, leading and
// trailing ones go.
std::string CollapseWhitespace(std::string_view line) {
  std::string out;
  bool pending = false;
  for (const char c : line) {
    if (c == ' ' || c == '\t') {
      pending = !out.empty();
      continue;
    }
    if (c == '\r') {
      pending = false;
    } else if (pending) {
      out += '\t';
      pending = false;
    }
    out += c;
  }
  return out;
}

// The number of fields of a line with separator sep, quotes respected.
int CountFields(std::string_view line, char sep) {
  if (sep == ' ') {
    const std::string collapsed = CollapseWhitespace(line);
    return collapsed.empty() ? 0 : CountFields(collapsed, '\t');
  }
  int n = 1;
  bool quoted = false;
  for (const char c : line) {
    if (c == '"') quoted = !quoted;
    n += !quoted && c == sep;
  }
  return n;
}

bool LooksLikeHeader(std::string_view line, char sep) {
  std::string collapsed;
  if (sep == ' ') {
    collapsed = CollapseWhitespace(line);
    line = collapsed;
    sep = '\t';
  }
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  bool all_numbers = true;
  bool quoted = false;
  std::size_t begin = 0;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    if (i < line.size() && line[i] == '"') quoted = !quoted;
    if (i < line.size() && (quoted || line[i] != sep)) continue;
    std::string_view field = line.substr(begin, i - begin);
    while (!field.empty() && (field.front() == ' ' || field.front() == '\t')) {
      field.remove_prefix(1);
    }
    while (!field.empty() && (field.back() == ' ' || field.back() == '\t')) {
      field.remove_suffix(1);
    }
    if (field.empty()) return false;
    double v;
    all_numbers =
        all_numbers && ParseNumber(field, sep != ',', &v) == Field::kNumber;
    begin = i + 1;
  }
  return !all_numbers;
}

// A units row: no field is a number and at least one names a known unit,
// alone or in brackets ("mm", "[bar]", "(s)").
std::string_view UnitText(std::string_view field) {
  if (field.size() >= 2 && ((field.front() == '[' && field.back() == ']') ||
                            (field.front() == '(' && field.back() == ')'))) {
    field = field.substr(1, field.size() - 2);
  }
  return field;
}

bool IsUnitsRow(const std::vector<std::string>& fields, char sep) {
  bool any_unit = false;
  for (const std::string& f : fields) {
    double v;
    if (ParseNumber(f, sep != ',', &v) == Field::kNumber) return false;
    any_unit = any_unit || FindUnit(UnitText(f)) != nullptr;
  }
  return any_unit;
}

// Takes each channel's unit from the units row: a channel whose mapping
// gives no unit reads the row's; one that does must agree with it.
void ApplyUnitsRow(const std::string& path, int units_line,
                   const std::vector<std::string>& found,
                   const std::vector<std::string>& units,
                   const std::array<std::string, kNumChannels>& names,
                   const std::array<bool, kNumChannels>& present,
                   ColumnMap* columns) {
  for (int i = 0; i < kNumChannels; ++i) {
    if (!present[i]) continue;
    const Channel c = Channel(i);
    const auto at = std::find(found.begin(), found.end(), names[i]);
    const std::size_t col = static_cast<std::size_t>(at - found.begin());
    if (col >= units.size()) continue;
    const std::string_view text = UnitText(units[col]);
    if (text.empty()) continue;
    const Unit* unit = FindUnit(text);
    // A timestamp column's unit ("date", "UTC") is no unit of time.
    if (unit == nullptr && c == Channel::kT) continue;
    const std::string quantity(QuantityName(Spec(c).kind));
    if (unit == nullptr || unit->kind != Spec(c).kind) {
      if (columns->unit_given(c)) continue;  // the mapping decides
      throw LogError(path, units_line, names[i],
                     "the units row gives " + Quoted(text) + ", which is " +
                         (unit == nullptr ? "no known unit"
                                          : "not a " + quantity + " unit") +
                         " (known " + quantity +
                         " units: " + KnownUnits(Spec(c).kind) +
                         "); give one with --column " +
                         std::string(Spec(c).name) + "=" + names[i] + ":UNIT");
    }
    if (!columns->unit_given(c)) {
      columns->SetUnit(c, *unit);
    } else if (unit->name != columns->unit(c).name) {
      throw LogError(path, units_line, names[i],
                     "the units row gives " + Quoted(text) + " but " +
                         Quoted(columns->mapping(c)) + " says " +
                         Quoted(columns->unit(c).name) +
                         "; correct the mapping or drop its unit");
    }
  }
}

bool LooksLikeDifferentialPressure(std::string_view name) {
  // The name's words, a Greek delta as "delta", without a pressure unit at
  // the end ("dp_bar", "dP [kPa]"), joined in lower case.
  std::vector<std::string> words(1);
  for (std::size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (c == 0xCE && i + 1 < name.size() &&
        (name[i + 1] == '\x94' || name[i + 1] == '\xB4')) {
      words.back() += "delta";
      ++i;
    } else if (std::isalnum(c)) {
      words.back() += static_cast<char>(c);
    } else if (!words.back().empty()) {
      words.emplace_back();
    }
  }
  if (words.back().empty()) words.pop_back();
  if (words.size() > 1) {
    const Unit* unit = FindUnit(words.back());
    if (unit != nullptr && unit->kind == QuantityKind::kPressure) {
      words.pop_back();
    }
  }
  std::string joined;
  for (const std::string& w : words) {
    for (const char c : w) {
      joined += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  static constexpr std::array<std::string_view, 14> kNames = {
      "dp",
      "deltap",
      "pdelta",
      "pdiff",
      "diffp",
      "dpressure",
      "p12",
      "p1p2",
      "pload",
      "loadpressure",
      "deltapressure",
      "diffpressure",
      "differentialpressure",
      "pressuredifference"};
  return std::find(kNames.begin(), kNames.end(), joined) != kNames.end();
}

}  // namespace hsd::internal::logs
