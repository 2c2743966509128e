#include "hsd/model/param_file.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "hsd/model/atomic_file.h"
#include "hsd/model/internal/toml_util.h"

namespace hsd {
namespace {

std::string_view SectionOf(std::string_view key) {
  return key.substr(0, key.find('.'));
}

std::string_view NameOf(std::string_view key) {
  return key.substr(key.find('.') + 1);
}

// The parameter sections in table order, so files list them in that order.
const std::vector<std::string_view>& Sections() {
  static const std::vector<std::string_view> sections = [] {
    std::vector<std::string_view> s;
    for (const ParamSpec& spec : ParameterTable()) {
      const std::string_view section = SectionOf(spec.key);
      if (std::find(s.begin(), s.end(), section) == s.end()) {
        s.push_back(section);
      }
    }
    s.push_back(kControllerSection);
    return s;
  }();
  return sections;
}

bool IsSection(std::string_view name) {
  const auto& s = Sections();
  return std::find(s.begin(), s.end(), name) != s.end();
}

// Closest parameter section or reserved table (a misspelt [identification]
// is as likely as a misspelt [fluid]); "" when nothing is close.
std::string SuggestSection(std::string_view name) {
  std::vector<std::string_view> candidates = Sections();
  candidates.insert(candidates.end(), kReservedTables.begin(),
                    kReservedTables.end());
  return internal::ClosestName(name, candidates);
}

std::string Join(const std::vector<std::string_view>& items,
                 std::string_view separator) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += separator;
    out += items[i];
  }
  return out;
}

std::vector<std::string_view> ReservedTables() {
  return {kReservedTables.begin(), kReservedTables.end()};
}

std::string Quoted(std::string_view s) { return "'" + std::string(s) + "'"; }

std::string UnknownKeyText(std::string_view key) {
  std::string msg = "unknown parameter " + Quoted(key);
  const std::string hint = SuggestKey(key);
  if (!hint.empty()) msg += " (did you mean " + Quoted(hint) + "?)";
  return msg;
}

// A key a parameter file may give: a plant parameter, or a gain of the
// [controller] table (which is not a plant parameter, see parameters.h).
struct FileKey {
  std::string key;  // "section.name"
  const ParamSpec* param = nullptr;
  const GainSpec* gain = nullptr;

  bool InRange(double v) const {
    return param != nullptr ? hsd::InRange(*param, v) : hsd::InRange(*gain, v);
  }
  std::string Range() const {
    return param != nullptr ? RangeText(*param) : RangeText(*gain);
  }
  std::string_view Unit() const {
    return param != nullptr ? param->unit : gain->unit;
  }
  void Apply(Parameters* p, double v) const {
    if (param != nullptr) {
      p->Set(param->id, v);
    } else {
      p->SetControllerGain(
          static_cast<std::size_t>(gain - ControllerSectionTable().data()), v);
    }
  }
};

// The key's entry; false when the file format has no such key.
bool FindFileKey(std::string_view key, FileKey* out) {
  out->key = std::string(key);
  out->param = FindSpec(key);
  out->gain = nullptr;
  if (out->param != nullptr) return true;
  if (SectionOf(key) == kControllerSection &&
      key.find('.') != std::string_view::npos) {
    out->gain = FindControllerKey(NameOf(key));
  }
  return out->gain != nullptr;
}

std::string OutOfRangeText(const FileKey& k, double v) {
  return Quoted(k.key) + " = " + FormatNumber(v) +
         " is outside its allowed range " + k.Range() + " [" +
         std::string(k.Unit()) + "]";
}

std::string NonFiniteText(const FileKey& k, std::string_view value) {
  return Quoted(k.key) + " = " + std::string(value) + " is not a finite number";
}

// One thing the file defines at a place: a parameter value, or a top-level
// name that is wrong as a whole. Collected first and checked in file order,
// because toml++ tables iterate sorted by key and the first error reported
// should be the first one in the file.
struct Entry {
  enum class Kind {
    kValue,            // "section.name" inside a parameter section
    kRootValue,        // a value outside every table
    kUnknownSection,   // a table that is neither a section nor reserved
    kSectionNotTable,  // "fluid = 5"
  };
  Kind kind;
  std::string key;
  const toml::node* node;
  toml::source_position where;
};

toml::source_position PositionOf(const toml::node& node) {
  toml::source_position pos = node.source().begin;
  // A table made implicitly by a dotted key has no position of its own; its
  // first value stands for it.
  if (!pos && node.is_table()) {
    for (auto&& [k, v] : *node.as_table()) {
      const toml::source_position child = PositionOf(v);
      if (child && (!pos || child < pos)) pos = child;
    }
  }
  return pos;
}

class Loader {
 public:
  explicit Loader(const std::string& file) : file_(file) {}

  Parameters Run(std::string_view text) {
    const toml::table root = internal::ParseTomlFile(text, file_);
    std::vector<Entry> entries = Collect(root);
    std::stable_sort(entries.begin(), entries.end(),
                     [](const Entry& a, const Entry& b) {
                       return Order(a.where) < Order(b.where);
                     });
    for (const Entry& e : entries) Check(e);

    std::vector<std::string_view> missing;
    for (const ParamSpec& spec : ParameterTable()) {
      if (spec.required && !given_[Index(spec.id)]) {
        missing.push_back(spec.key);
      }
    }
    if (!missing.empty()) {
      std::string list;
      for (std::size_t i = 0; i < missing.size(); ++i) {
        if (i > 0) list += ", ";
        list += Quoted(missing[i]);
      }
      throw ParamFileError(file_, 0, 0,
                           missing.size() == 1 ? std::string(missing[0]) : "",
                           std::string("missing required parameter") +
                               (missing.size() == 1 ? " " : "s ") + list);
    }
    std::string error;
    if (!params_.IsValid(&error)) {
      throw ParamFileError(file_, 0, 0, "", error);
    }
    return params_;
  }

 private:
  // Unknown positions sort last.
  static std::pair<std::uint64_t, std::uint64_t> Order(
      const toml::source_position& p) {
    if (!p) return {std::numeric_limits<std::uint64_t>::max(), 0};
    return {p.line, p.column};
  }

  static std::vector<Entry> Collect(const toml::table& root) {
    std::vector<Entry> entries;
    for (auto&& [k, node] : root) {
      const std::string name(k.str());
      if (IsReservedTable(name)) continue;
      if (IsSection(name)) {
        if (!node.is_table()) {
          entries.push_back(
              {Entry::Kind::kSectionNotTable, name, &node, PositionOf(node)});
          continue;
        }
        for (auto&& [sub, value] : *node.as_table()) {
          entries.push_back({Entry::Kind::kValue,
                             name + "." + std::string(sub.str()), &value,
                             PositionOf(value)});
        }
      } else if (node.is_table()) {
        entries.push_back(
            {Entry::Kind::kUnknownSection, name, &node, PositionOf(node)});
      } else {
        entries.push_back(
            {Entry::Kind::kRootValue, name, &node, PositionOf(node)});
      }
    }
    return entries;
  }

  [[noreturn]] void Fail(const Entry& e, const std::string& detail) const {
    throw ParamFileError(file_, static_cast<int>(e.where.line), 0, e.key,
                         detail);
  }

  void Check(const Entry& e) {
    switch (e.kind) {
      case Entry::Kind::kRootValue:
        if (FindSpec(e.key) != nullptr) {
          // "\"fluid.density\" = 900" is one key with a dot in it.
          Fail(e, "quoted key \"" + e.key + "\" is not section " +
                      Quoted(SectionOf(e.key)) + " and name " +
                      Quoted(NameOf(e.key)) + "; remove the quotes");
        }
        Fail(e, UnknownKeyText(e.key));
      case Entry::Kind::kUnknownSection: {
        std::string msg = "unknown section " + Quoted(e.key);
        const std::string hint = SuggestSection(e.key);
        if (!hint.empty()) {
          msg += " (did you mean " + Quoted(hint) + "?)";
        } else {
          msg += " (parameter sections: " + Join(Sections(), ", ") +
                 "; reserved: " + Join(ReservedTables(), ", ") + ")";
        }
        Fail(e, msg);
      }
      case Entry::Kind::kSectionNotTable:
        Fail(e, Quoted(e.key) + " is a section and must be a table, not " +
                    internal::TypeName(e.node->type()));
      case Entry::Kind::kValue:
        CheckValue(e);
        return;
    }
  }

  void CheckValue(const Entry& e) {
    FileKey k;
    if (!FindFileKey(e.key, &k)) Fail(e, UnknownKeyText(e.key));
    double v = 0;
    if (const auto* i = e.node->as_integer()) {
      v = static_cast<double>(i->get());
    } else if (const auto* f = e.node->as_floating_point()) {
      v = f->get();
    } else {
      Fail(e, Quoted(k.key) + " must be a number, not " +
                  internal::TypeName(e.node->type()));
    }
    if (!std::isfinite(v)) Fail(e, NonFiniteText(k, FormatNumber(v)));
    if (!k.InRange(v)) Fail(e, OutOfRangeText(k, v));
    k.Apply(&params_, v);
    if (k.param != nullptr) given_[Index(k.param->id)] = true;
  }

  const std::string& file_;
  Parameters params_;
  std::array<bool, kNumParams> given_{};
};

// Number text for TOML: FormatNumber, made a float literal where it would
// read as an integer ("100" -> "100.0"), so -0 keeps its sign and large
// integral values are not held to the 64-bit integer range.
std::string TomlNumber(double v) {
  std::string s = FormatNumber(v);
  if (std::isfinite(v) && s.find_first_of(".e") == std::string::npos) {
    s += ".0";
  }
  return s;
}

void AppendComment(std::string* out, std::string_view text) {
  // A final newline ends the last line; it does not open an empty one.
  if (!text.empty() && text.back() == '\n') text.remove_suffix(1);
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(start, end - start);
    *out += line.empty() ? "#" : "# " + std::string(line);
    *out += '\n';
    if (end == text.size()) break;
    start = end + 1;
  }
}

// The extra text must not change what the parameter part means: only the
// reserved tables, and no bare keys that would land in the last section.
void CheckExtraToml(std::string_view extra, std::string_view combined) {
  const std::string name = "FormatOptions::extra_toml";
  toml::table alone;
  try {
    alone = toml::parse(extra, name);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(name + ":" +
                                std::to_string(e.source().begin.line) + ":" +
                                std::to_string(e.source().begin.column) + ": " +
                                std::string(e.description()));
  }
  for (auto&& [k, node] : alone) {
    if (!IsReservedTable(k.str())) {
      throw std::invalid_argument(name + ": " + Quoted(k.str()) +
                                  " is not a reserved table (" +
                                  Join(ReservedTables(), ", ") + ")");
    }
  }
  toml::table all;
  try {
    all = toml::parse(combined, name);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(name + ": does not combine with the " +
                                "parameters: " + std::string(e.description()));
  }
  for (std::string_view section : Sections()) {
    const toml::table* t = all[section].as_table();
    if (t == nullptr) continue;
    for (auto&& [k, node] : *t) {
      const std::string key = std::string(section) + "." + std::string(k.str());
      FileKey found;
      if (!FindFileKey(key, &found)) {
        throw std::invalid_argument(
            name + ": its keys before the first table header would land in " +
            "[" + std::string(section) + "] (" + Quoted(key) +
            "); start it with a table header such as [identification]");
      }
    }
  }
}

}  // namespace

bool IsReservedTable(std::string_view name) {
  return std::find(kReservedTables.begin(), kReservedTables.end(), name) !=
         kReservedTables.end();
}

ParamFileError::ParamFileError(std::string file, int line, int column,
                               std::string key, std::string detail)
    : InputError(file + (line > 0 ? ":" + std::to_string(line) : "") +
                 (line > 0 && column > 0 ? ":" + std::to_string(column) : "") +
                 ": " + detail),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)),
      detail_(std::move(detail)) {}

std::string FormatNumber(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  // Both shortest round-trip forms; the scientific one with its exponent
  // compacted ("1e+04" -> "1e4") before the shorter is taken (fixed on ties),
  // so 10000 reads "1e4" but 1500 stays "1500".
  char buf[400];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  const std::string fixed(buf, r.ptr);
  r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  std::string sci(buf, r.ptr);
  const std::size_t e = sci.find('e');
  if (e != std::string::npos) {
    std::string exponent = sci.substr(e + 1);
    const bool negative = !exponent.empty() && exponent[0] == '-';
    std::size_t i =
        (!exponent.empty() && (exponent[0] == '-' || exponent[0] == '+')) ? 1
                                                                          : 0;
    while (i + 1 < exponent.size() && exponent[i] == '0') ++i;
    sci = sci.substr(0, e) + "e" + (negative ? "-" : "") + exponent.substr(i);
  }
  return sci.size() < fixed.size() ? sci : fixed;
}

Parameters LoadParameterFile(const std::string& path) {
  return ParseParameterToml(internal::ReadFileText(path, "parameter"), path);
}

Parameters ParseParameterToml(std::string_view text,
                              const std::string& source_name) {
  return Loader(source_name).Run(text);
}

namespace {

std::string SourceOf(const ParamSpec& spec, const FormatOptions& options) {
  const auto it = options.sources.find(spec.id);
  return it == options.sources.end() ? std::string(spec.source) : it->second;
}

}  // namespace

std::string FormatParameterToml(const Parameters& p,
                                const FormatOptions& options) {
  std::string out;
  if (!options.header.empty()) {
    AppendComment(&out, options.header);
  }
  std::string_view section;
  for (const ParamSpec& spec : ParameterTable()) {
    if (SectionOf(spec.key) != section) {
      section = SectionOf(spec.key);
      if (!out.empty()) out += '\n';
      out += "[" + std::string(section) + "]\n";
    } else if (options.comments) {
      out += '\n';
    }
    if (options.comments) {
      out += "# " + std::string(spec.symbol) + ": " +
             std::string(spec.description) + " [" + std::string(spec.unit) +
             "]\n";
      out += std::string("# ") + (spec.required ? "required" : "optional") +
             "; range " + RangeText(spec) +
             "; source: " + SourceOf(spec, options) + "\n";
    }
    const double v = p[spec.id];
    if (std::isnan(v) && std::isnan(spec.nominal)) {
      // NaN is the table's "derived" marker; TOML nan would not load.
      out += "# " + std::string(NameOf(spec.key)) +
             " is omitted: it is derived from the other values\n";
      continue;
    }
    out += std::string(NameOf(spec.key)) + " = " + TomlNumber(v) + "\n";
  }
  // The [controller] table: optional in a parameter file, every key.
  out += "\n[" + std::string(kControllerSection) + "]\n";
  for (std::size_t i = 0; i < ControllerSectionTable().size(); ++i) {
    const GainSpec& gain = ControllerSectionTable()[i];
    if (options.comments) {
      if (i > 0) out += '\n';
      out += "# " + std::string(gain.symbol) + ": " +
             std::string(gain.description) + " [" + std::string(gain.unit) +
             "]\n";
      out += "# optional; range " + RangeText(gain) +
             "; source: " + std::string(gain.source) + "\n";
    }
    out += std::string(gain.name) + " = " +
           TomlNumber(p.controller_gains()[i]) + "\n";
  }
  if (!options.extra_toml.empty()) {
    std::string extra = options.extra_toml;
    if (extra.back() != '\n') extra += '\n';
    const std::string combined = out + "\n" + extra;
    CheckExtraToml(extra, combined);
    out = combined;
  }
  return out;
}

void SaveParameterFile(const std::string& path, const Parameters& p,
                       const FormatOptions& options) {
  WriteFileAtomically(path, FormatParameterToml(p, options));
}

void ApplyOverride(Parameters* p, std::string_view assignment) {
  auto trim = [](std::string_view s) {
    const std::size_t b = s.find_first_not_of(" \t");
    if (b == std::string_view::npos) return std::string_view();
    return s.substr(b, s.find_last_not_of(" \t") - b + 1);
  };
  const std::string where = "override " + Quoted(assignment) + ": ";
  const std::size_t eq = assignment.find('=');
  if (eq == std::string_view::npos) {
    throw std::invalid_argument(where + "expected KEY=VALUE");
  }
  const std::string_view key = trim(assignment.substr(0, eq));
  const std::string_view text = trim(assignment.substr(eq + 1));
  FileKey spec;
  if (!FindFileKey(key, &spec)) {
    throw std::invalid_argument(where + UnknownKeyText(key));
  }

  // from_chars takes no leading '+'; "+5" is still a plain number.
  std::string_view digits = text;
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') {
    digits.remove_prefix(1);
  }
  double v = 0;
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(),
                                 v, std::chars_format::general);
  const bool whole = r.ptr == digits.data() + digits.size();
  if (r.ec == std::errc::result_out_of_range && whole) {
    throw std::invalid_argument(where + NonFiniteText(spec, text));
  }
  if (r.ec != std::errc() || !whole || digits.empty()) {
    throw std::invalid_argument(where + Quoted(text) + " is not a number");
  }
  if (!std::isfinite(v)) {
    throw std::invalid_argument(where + NonFiniteText(spec, FormatNumber(v)));
  }
  if (!spec.InRange(v)) {
    throw std::invalid_argument(where + OutOfRangeText(spec, v));
  }
  spec.Apply(p, v);
}

std::string ParameterReferenceMarkdown() {
  auto cell = [](std::string_view s) {
    std::string out;
    for (char c : s) {
      if (c == '|') out += '\\';
      out += c;
    }
    return out;
  };
  std::string out =
      "| key | symbol | description | unit | default | range | required | "
      "source |\n|---|---|---|---|---|---|---|---|\n";
  for (const ParamSpec& spec : ParameterTable()) {
    out += "| `" + std::string(spec.key) + "` | " + cell(spec.symbol) + " | " +
           cell(spec.description) + " | " + cell(spec.unit) + " | " +
           (std::isnan(spec.nominal) ? "derived" : FormatNumber(spec.nominal)) +
           " | " + RangeText(spec) + " | " + (spec.required ? "yes" : "no") +
           " | " + cell(spec.source) + " |\n";
  }
  return out;
}

std::string ParameterHelpText() {
  struct Row {
    std::string key, value, unit, range, description;
  };
  std::vector<Row> rows;
  std::size_t w_key = 0, w_value = 0, w_unit = 0, w_range = 0;
  for (const ParamSpec& spec : ParameterTable()) {
    Row row{
        std::string(spec.key),
        std::isnan(spec.nominal) ? "derived" : FormatNumber(spec.nominal),
        std::string(spec.unit), RangeText(spec),
        std::string(spec.description) + (spec.required ? " (required)" : "")};
    w_key = std::max(w_key, row.key.size());
    w_value = std::max(w_value, row.value.size());
    w_unit = std::max(w_unit, row.unit.size());
    w_range = std::max(w_range, row.range.size());
    rows.push_back(std::move(row));
  }
  auto pad = [](const std::string& s, std::size_t width) {
    return s + std::string(width - s.size(), ' ');
  };
  std::string out;
  for (const Row& r : rows) {
    out += "  " + pad(r.key, w_key) + "  " + pad(r.value, w_value) + "  " +
           pad(r.unit, w_unit) + "  " + pad(r.range, w_range) + "  " +
           r.description + "\n";
  }
  return out;
}

}  // namespace hsd
