// The flat exports of hsd/controller/export.h.
#include "hsd/controller/export.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "hsd/controller/controller.h"
#include "hsd/controller/gains_file.h"
#include "hsd/model/internal/toml_util.h"
#include "hsd/model/param_file.h"
#include "hsd/model/parameters.h"

namespace hsd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The shortest text that reads back to the same double (as the parameter
// files write it); NaN as the format spells it.
std::string Num(double v, const char* nan) {
  if (std::isnan(v)) return nan;
  if (std::isinf(v)) return v > 0 ? "Inf" : "-Inf";
  return FormatNumber(v);
}

nlohmann::ordered_json JsonNum(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v)
                          : nlohmann::ordered_json(nullptr);
}

// The std of each fitted key of the [identification.parameters."KEY"]
// tables, in file order.
std::vector<std::pair<std::string, double>> FittedStd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  const toml::table root = internal::ParseTomlFile(text.str(), path);
  std::vector<std::pair<std::string, double>> out;
  const toml::table* params = root["identification"]["parameters"].as_table();
  if (params == nullptr) return out;
  // toml++ keeps a table's keys sorted; the file's order is the fit's.
  std::vector<std::pair<int, std::pair<std::string, double>>> lines;
  for (const auto& [key, node] : *params) {
    double std = kNaN;
    if (const toml::table* t = node.as_table()) {
      if (const toml::node* s = t->get("std")) internal::AsNumber(*s, &std);
    }
    lines.push_back({internal::LineOf(node), {std::string(key.str()), std}});
  }
  std::stable_sort(
      lines.begin(), lines.end(),
      [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& l : lines) out.push_back(l.second);
  return out;
}

}  // namespace

std::string MatlabName(const std::string& key) {
  std::string n = key;
  for (char& c : n) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return n;
}

ExportTable ReadExportTable(const std::string& params_path,
                            const std::string& gains_path,
                            const std::string& controller,
                            const std::string& report_path) {
  ExportTable t;
  const Parameters p = LoadParameterFile(params_path);
  const auto fitted = FittedStd(params_path);
  for (const ParamSpec& s : ParameterTable()) {
    ExportValue v{std::string(s.key), std::string(s.unit), p.Get(s.id), kNaN};
    for (const auto& [key, std] : fitted) {
      if (key == v.key) v.std = std;
    }
    t.params.push_back(v);
  }
  for (const auto& f : fitted) t.fitted.push_back(f.first);
  if (!gains_path.empty()) {
    const GainSet g =
        LoadGainsFile(gains_path, FindControllerFamily(controller));
    for (std::size_t i = 0; i < g.specs().size(); ++i) {
      t.gains.push_back({std::string(kControllerSection) + "." +
                             std::string(g.specs()[i].name),
                         std::string(g.specs()[i].unit), g[i], kNaN});
    }
  }
  if (!report_path.empty()) {
    std::ifstream in(report_path, std::ios::binary);
    if (!in) {
      throw std::invalid_argument(report_path + ": cannot be opened");
    }
    nlohmann::json r;
    try {
      r = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(report_path + ": not JSON: " + e.what());
    }
    const nlohmann::json& c = r["correlation"];
    std::vector<std::string> keys;
    if (c.is_object() && c["keys"].is_array()) {
      keys = c["keys"].get<std::vector<std::string>>();
    }
    if (keys != t.fitted) {
      throw std::invalid_argument(report_path +
                                  ": its fitted parameters are not those of " +
                                  params_path + "'s [identification] table");
    }
    const std::size_t n = keys.size();
    t.correlation.assign(n, std::vector<double>(n, kNaN));
    t.covariance.assign(n, std::vector<double>(n, kNaN));
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < n; ++j) {
        const nlohmann::json& v = c["matrix"][i][j];
        if (v.is_number()) t.correlation[i][j] = v.get<double>();
        t.covariance[i][j] =
            fitted[i].second * fitted[j].second * t.correlation[i][j];
      }
    }
  }
  return t;
}

std::string FormatExport(const ExportTable& t, const std::string& format) {
  if (format == "json") {
    nlohmann::ordered_json j;
    nlohmann::ordered_json params = nlohmann::ordered_json::object();
    nlohmann::ordered_json units = nlohmann::ordered_json::object();
    nlohmann::ordered_json std = nlohmann::ordered_json::object();
    for (const ExportValue& v : t.params) {
      params[v.key] = JsonNum(v.value);
      units[v.key] = v.unit;
      if (!std::isnan(v.std)) std[v.key] = JsonNum(v.std);
    }
    j["params"] = params;
    j["units"] = units;
    j["std"] = std;
    if (!t.gains.empty()) {
      nlohmann::ordered_json gains = nlohmann::ordered_json::object();
      for (const ExportValue& v : t.gains) gains[v.key] = v.value;
      j["gains"] = gains;
    }
    j["fitted"] = t.fitted;
    if (!t.correlation.empty()) {
      nlohmann::ordered_json c = nlohmann::ordered_json::array();
      nlohmann::ordered_json v = nlohmann::ordered_json::array();
      for (std::size_t i = 0; i < t.correlation.size(); ++i) {
        nlohmann::ordered_json rc = nlohmann::ordered_json::array();
        nlohmann::ordered_json rv = nlohmann::ordered_json::array();
        for (std::size_t k = 0; k < t.correlation[i].size(); ++k) {
          rc.push_back(JsonNum(t.correlation[i][k]));
          rv.push_back(JsonNum(t.covariance[i][k]));
        }
        c.push_back(rc);
        v.push_back(rv);
      }
      j["correlation"] = c;
      j["covariance"] = v;
    }
    return j.dump(1) + "\n";
  }
  if (format == "csv") {
    // One row per value; per fitted key a corr_KEY and a cov_KEY column,
    // empty for the rows that were not fitted.
    std::string out = "key,value,unit,std";
    for (const std::string& f : t.fitted) {
      if (!t.correlation.empty()) out += ",corr_" + f + ",cov_" + f;
    }
    out += "\n";
    auto row = [&](const ExportValue& v) {
      out +=
          v.key + "," + Num(v.value, "") + "," + v.unit + "," + Num(v.std, "");
      std::size_t i = t.fitted.size();
      for (std::size_t k = 0; k < t.fitted.size(); ++k) {
        if (t.fitted[k] == v.key) i = k;
      }
      if (!t.correlation.empty()) {
        for (std::size_t k = 0; k < t.fitted.size(); ++k) {
          out += i < t.fitted.size() ? "," + Num(t.correlation[i][k], "") +
                                           "," + Num(t.covariance[i][k], "")
                                     : std::string(",,");
        }
      }
      out += "\n";
    };
    for (const ExportValue& v : t.params) row(v);
    for (const ExportValue& v : t.gains) row(v);
    return out;
  }
  if (format == "m") {
    std::string out =
        "% Written by hsd export: run this script (or load it with run) for "
        "the struct hsd.\n";
    for (const ExportValue& v : t.params) {
      out += "hsd.params." + MatlabName(v.key) + " = " + Num(v.value, "NaN") +
             ";  % [" + v.unit + "]\n";
    }
    for (const ExportValue& v : t.params) {
      if (!std::isnan(v.std)) {
        out +=
            "hsd.std." + MatlabName(v.key) + " = " + Num(v.std, "NaN") + ";\n";
      }
    }
    for (const ExportValue& v : t.gains) {
      out += "hsd.gains." + MatlabName(v.key) + " = " + Num(v.value, "NaN") +
             ";  % [" + v.unit + "]\n";
    }
    out += "hsd.fitted = {";
    for (std::size_t i = 0; i < t.fitted.size(); ++i) {
      out += (i ? ", '" : "'") + t.fitted[i] + "'";
    }
    out += "};\n";
    auto matrix = [&](const char* name,
                      const std::vector<std::vector<double>>& m) {
      out += std::string("hsd.") + name + " = [";
      for (std::size_t i = 0; i < m.size(); ++i) {
        for (std::size_t k = 0; k < m[i].size(); ++k) {
          out += (k ? " " : "") + Num(m[i][k], "NaN");
        }
        out += i + 1 < m.size() ? "; " : "";
      }
      out += "];\n";
    };
    if (!t.correlation.empty()) {
      matrix("correlation", t.correlation);
      matrix("covariance", t.covariance);
    }
    return out;
  }
  if (format == "mat") return FormatMatExport(t);
  throw std::invalid_argument("unknown export format '" + format +
                              "' (known: json, csv, m, mat)");
}

}  // namespace hsd
