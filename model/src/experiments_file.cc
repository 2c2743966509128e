// The experiments-file reader (hsd/model/experiments_file.h).
#include "hsd/model/experiments_file.h"

#include <toml++/toml.h>

#include <array>
#include <filesystem>
#include <stdexcept>

#include "hsd/model/internal/text.h"
#include "hsd/model/internal/toml_util.h"
#include "hsd/model/param_file.h"

namespace hsd {
namespace {

std::string Quoted(std::string_view s) { return "'" + std::string(s) + "'"; }

constexpr std::array<std::string_view, 4> kLogKeys = {"data", "set", "columns",
                                                      "separator"};

class Reader {
 public:
  Reader(std::string file, std::string base_dir, const LogReadOptions& defaults)
      : file_(std::move(file)),
        base_dir_(std::move(base_dir)),
        defaults_(defaults) {}

  std::vector<ExperimentEntry> Run(std::string_view text) {
    const toml::table root = internal::ParseTomlFile(text, file_);
    for (const auto& [key, node] : root) {
      if (key.str() == "log") continue;
      Fail(node, std::string(key.str()),
           "unknown key " + Quoted(key.str()) +
               internal::DidYouMean(internal::ClosestName(key.str(), {"log"})) +
               "; an experiments file holds [[log]] tables");
    }
    const toml::node* logs = root.get("log");
    if (logs == nullptr) {
      throw ParamFileError(file_, 0, 0, "log",
                           "no [[log]] table: give one per log, each with "
                           "data = \"FILE\"");
    }
    const toml::array* array = logs->as_array();
    if (array == nullptr || !array->is_array_of_tables()) {
      Fail(*logs, "log",
           "'log' must be an array of tables ([[log]]), not " +
               internal::TypeName(logs->type()));
    }
    std::vector<ExperimentEntry> out;
    for (const toml::node& n : *array) out.push_back(Entry(*n.as_table()));
    return out;
  }

 private:
  [[noreturn]] void Fail(const toml::node& node, std::string key,
                         std::string detail) const {
    const auto& begin = node.source().begin;
    throw ParamFileError(file_, static_cast<int>(begin.line),
                         static_cast<int>(begin.column), std::move(key),
                         std::move(detail));
  }

  const std::string& String(const toml::node& node, const std::string& key) {
    const auto* s = node.as_string();
    if (s == nullptr) {
      Fail(node, key,
           Quoted(key) + " must be a string, not " +
               internal::TypeName(node.type()));
    }
    return s->get();
  }

  const toml::table& Table(const toml::node& node, const std::string& key) {
    const toml::table* t = node.as_table();
    if (t == nullptr) {
      Fail(node, key,
           Quoted(key) + " must be a table ({ KEY = VALUE, ... }), not " +
               internal::TypeName(node.type()));
    }
    return *t;
  }

  // One parameter value of set; a dotted key written bare (load.mass = 20)
  // arrives as a nested table and is read as "load.mass" too.
  void SetValue(const std::string& key, const toml::node& node,
                ExperimentEntry* e) {
    if (const toml::table* nested = node.as_table()) {
      for (const auto& [k, v] : *nested) {
        SetValue(key + "." + std::string(k.str()), v, e);
      }
      return;
    }
    const std::string where = "set." + key;
    const ParamSpec* spec = FindSpec(key);
    if (spec == nullptr) {
      Fail(node, where,
           "unknown parameter " + Quoted(key) +
               internal::DidYouMean(SuggestKey(key)));
    }
    double v = 0;
    if (!internal::AsNumber(node, &v)) {
      Fail(node, where,
           Quoted(key) + " must be a number, not " +
               internal::TypeName(node.type()));
    }
    if (!InRange(*spec, v)) {
      Fail(node, where,
           Quoted(key) + " = " + FormatNumber(v) +
               " is outside its allowed range " + RangeText(*spec) + " [" +
               std::string(spec->unit) + "]");
    }
    e->set.emplace_back(spec->id, v);
  }

  ExperimentEntry Entry(const toml::table& t) {
    ExperimentEntry e;
    e.read = defaults_;
    const toml::node* data = nullptr;
    for (const auto& [key, node] : t) {
      const std::string k(key.str());
      if (k == "data") {
        data = &node;
      } else if (k == "set") {
        for (const auto& [pk, pv] : Table(node, k)) {
          SetValue(std::string(pk.str()), pv, &e);
        }
      } else if (k == "columns") {
        std::vector<std::string> mappings;
        for (const auto& [ck, cv] : Table(node, k)) {
          const std::string where = "columns." + std::string(ck.str());
          mappings.push_back(std::string(ck.str()) + "=" + String(cv, where));
        }
        try {
          e.read.columns = ColumnMap::Parse(mappings);
        } catch (const std::invalid_argument& error) {
          Fail(node, k, std::string("columns: ") + error.what());
        }
      } else if (k == "separator") {
        try {
          e.read.separator = ParseLogSeparator(String(node, k), "'separator'");
        } catch (const ParamFileError&) {
          throw;
        } catch (const std::invalid_argument& error) {
          Fail(node, k, error.what());
        }
      } else {
        Fail(node, k,
             "unknown key " + Quoted(k) + " in [[log]]" +
                 internal::DidYouMean(internal::ClosestName(k, kLogKeys)) +
                 "; a [[log]] table holds data, set, columns and separator");
      }
    }
    if (data == nullptr) {
      const auto& begin = t.source().begin;
      throw ParamFileError(file_, static_cast<int>(begin.line), 0, "data",
                           "a [[log]] table has no data = \"FILE\"");
    }
    e.data = String(*data, "data");
    e.line = static_cast<int>(data->source().begin.line);
    const std::filesystem::path p(e.data);
    e.path = p.is_absolute() || base_dir_.empty()
                 ? e.data
                 : (std::filesystem::path(base_dir_) / p).string();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(e.path, ec)) {
      Fail(*data, "data",
           "data file " + Quoted(e.data) + " does not exist" +
               (e.path != e.data ? " (looked for " + Quoted(e.path) + ")"
                                 : std::string()));
    }
    return e;
  }

  std::string file_;
  std::string base_dir_;
  const LogReadOptions& defaults_;
};

}  // namespace

// "tab" because a tab is awkward to type in a shell, as hsd generate.
char ParseLogSeparator(const std::string& text, const std::string& what) {
  const std::string sep = text == "tab" || text == "\\t" ? "\t"
                          : text == "space"              ? " "
                                                         : text;
  if (sep.size() > 1) {
    throw InputError(what + " takes one character (or 'tab', 'space'), got '" +
                     text + "'");
  }
  return sep.empty() ? 0 : sep[0];
}

std::vector<ExperimentEntry> ParseExperimentsToml(
    std::string_view text, const std::string& source_name,
    const std::string& base_dir, const LogReadOptions& defaults) {
  return Reader(source_name, base_dir, defaults).Run(text);
}

std::vector<ExperimentEntry> ReadExperimentsFile(
    const std::string& path, const LogReadOptions& defaults) {
  return ParseExperimentsToml(
      internal::ReadFileText(path, "experiments"), path,
      std::filesystem::path(path).parent_path().string(), defaults);
}

}  // namespace hsd
