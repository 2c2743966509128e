#include "hsd/controller/requirements.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "hsd/model/internal/toml_util.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

// The top-level keys of req.toml, in the order of the documentation.
const std::vector<std::string_view>& TopKeys() {
  static const std::vector<std::string_view> keys = {"max_overshoot",
                                                     "settling_time",
                                                     "steady_state_error",
                                                     "saturation_fraction",
                                                     "max_hold_peak_to_peak",
                                                     "max_hold_sign_changes",
                                                     "min_delay_margin",
                                                     "min_gain_margin",
                                                     "masses",
                                                     "references",
                                                     "duration",
                                                     "tune_k_i",
                                                     "penalty_weight",
                                                     "bounds"};
  return keys;
}

std::string Quoted(std::string_view s) { return "'" + std::string(s) + "'"; }

// Problems with the values of a Requirements struct, shared by IsValid and
// the file reader (which adds the file and line).
std::string CheckLimit(std::string_view key, double v, bool allow_zero) {
  if (std::isnan(v) || v < 0 || (!allow_zero && v == 0)) {
    return Quoted(key) + " = " + FormatNumber(v) + " must be " +
           (allow_zero ? ">= 0" : "> 0") + " (inf: no limit)";
  }
  return "";
}

// A lower bound on a margin: 0 switches it off, inf would reject every
// design; a gain margin below 1 bounds nothing a stable loop lacks.
std::string CheckMargin(std::string_view key, double v, bool factor) {
  if (!std::isfinite(v) || v < 0) {
    return Quoted(key) + " = " + FormatNumber(v) + " must be " +
           (factor ? "0 (no bound) or a finite factor >= 1"
                   : "a finite number of s >= 0 (0: no bound)");
  }
  if (factor && v > 0 && v < 1) {
    return Quoted(key) + " = " + FormatNumber(v) +
           " must be 0 (no bound) or a finite factor >= 1";
  }
  return "";
}

// The gains the tuner may move ("a0, a1, a2, k_s, k_i").
std::vector<std::string_view> SearchableNames(const ControllerFamily& family) {
  std::vector<std::string_view> names;
  for (const GainSpec& g : family.gains) {
    if (g.tuning != GainSpec::Tuning::kFixed) names.push_back(g.name);
  }
  return names;
}

std::string Join(const std::vector<std::string_view>& names) {
  std::string out;
  for (const std::string_view n : names) {
    out += (out.empty() ? "" : ", ") + std::string(n);
  }
  return out;
}

std::string CheckBounds(const GainSpec& g, const GainRange& b) {
  const std::string key = "bounds." + std::string(g.name);
  if (!std::isfinite(b.lower) || !std::isfinite(b.upper)) {
    return Quoted(key) + ": bounds must be finite";
  }
  if (b.lower > b.upper) {
    return Quoted(key) + ": lower bound " + FormatNumber(b.lower) +
           " is above upper bound " + FormatNumber(b.upper);
  }
  if (g.log_scale && !(b.lower > 0)) {
    return Quoted(key) + ": bounds must be > 0 (" + std::string(g.name) +
           " is tuned on a log scale)";
  }
  for (const double v : {b.lower, b.upper}) {
    if (!InRange(g, v)) {
      return Quoted(key) + ": " + FormatNumber(v) +
             " is outside the allowed range " + RangeText(g) + " of " +
             Quoted(std::string(kControllerSection) + "." +
                    std::string(g.name));
    }
  }
  return "";
}

std::string ValueProblem(const Requirements& r,
                         const ControllerFamily& family) {
  // Each limit with whether 0 is allowed.
  const struct {
    const char* name;
    double value;
    bool zero_allowed;
  } kLimits[] = {
      {"max_overshoot", r.max_overshoot, true},
      {"settling_time", r.settling_time, false},
      {"steady_state_error", r.steady_state_error, false},
      {"saturation_fraction", r.saturation_fraction, true},
      {"max_hold_peak_to_peak", r.max_hold_peak_to_peak, true},
      {"max_hold_sign_changes", r.max_hold_sign_changes, true},
  };
  for (const auto& limit : kLimits) {
    const std::string e =
        CheckLimit(limit.name, limit.value, limit.zero_allowed);
    if (!e.empty()) return e;
  }
  for (const std::string& e :
       {CheckMargin("min_delay_margin", r.min_delay_margin, false),
        CheckMargin("min_gain_margin", r.min_gain_margin, true)}) {
    if (!e.empty()) return e;
  }
  for (const double m : r.masses) {
    if (!(m > 0) || !std::isfinite(m)) {
      return "'masses': " + FormatNumber(m) + " is not a positive mass [kg]";
    }
  }
  if (!(r.duration > 0) || !std::isfinite(r.duration)) {
    return "'duration' = " + FormatNumber(r.duration) +
           " must be a positive number of s";
  }
  if (!(r.penalty_weight >= 0) || !std::isfinite(r.penalty_weight)) {
    return "'penalty_weight' = " + FormatNumber(r.penalty_weight) +
           " must be >= 0";
  }
  const std::vector<std::string_view> names = SearchableNames(family);
  for (const auto& [name, range] : r.bounds) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      return Quoted("bounds." + name) + ": " + std::string(family.title) +
             " has no tunable gain " + Quoted(name) +
             " (tunable gains: " + Join(names) + ")";
    }
  }
  for (const GainSpec& g : family.gains) {
    if (g.tuning == GainSpec::Tuning::kFixed) continue;
    const std::string e = CheckBounds(g, SearchBounds(r, g));
    if (!e.empty()) return e;
  }
  return "";
}

class Reader {
 public:
  Reader(const std::string& file, const ControllerFamily& family)
      : file_(file), family_(family) {}

  Requirements Run(std::string_view text) {
    const toml::table root = internal::ParseTomlFile(text, file_);
    // toml++ iterates sorted by key; the first problem reported should be
    // the first in the file.
    std::vector<std::pair<std::string, const toml::node*>> items;
    for (auto&& [k, node] : root)
      items.emplace_back(std::string(k.str()), &node);
    std::stable_sort(items.begin(), items.end(), [](auto& a, auto& b) {
      return internal::LineOf(*a.second) < internal::LineOf(*b.second);
    });
    for (const auto& [key, node] : items) Read(key, *node);
    // The references need the final duration, whatever the key order.
    for (const auto& [spec, line] : reference_lines_) {
      SignalContext context;
      context.duration = r_.duration;
      try {
        ParseSignalSpec(spec, context);
      } catch (const std::invalid_argument& e) {
        throw ParamFileError(file_, line, 0, "references", e.what());
      }
    }
    const std::string problem = ValueProblem(r_, family_);
    if (!problem.empty()) throw ParamFileError(file_, 0, 0, "", problem);
    return r_;
  }

 private:
  [[noreturn]] void Fail(const toml::node& node, const std::string& key,
                         const std::string& detail) const {
    throw ParamFileError(file_, internal::LineOf(node), 0, key, detail);
  }

  double Number(const std::string& key, const toml::node& node) const {
    double v = 0;
    if (!internal::AsNumber(node, &v)) {
      Fail(node, key,
           Quoted(key) + " must be a number, not " +
               internal::TypeName(node.type()));
    }
    return v;
  }

  void Limit(const std::string& key, const toml::node& node, double* out,
             bool allow_zero) {
    *out = Number(key, node);
    const std::string e = CheckLimit(key, *out, allow_zero);
    if (!e.empty()) Fail(node, key, e);
  }

  void Read(const std::string& key, const toml::node& node) {
    if (key == "max_overshoot")
      return Limit(key, node, &r_.max_overshoot, true);
    if (key == "settling_time") {
      return Limit(key, node, &r_.settling_time, false);
    }
    if (key == "steady_state_error") {
      return Limit(key, node, &r_.steady_state_error, false);
    }
    if (key == "saturation_fraction") {
      Limit(key, node, &r_.saturation_fraction, true);
      return;
    }
    if (key == "max_hold_peak_to_peak") {
      return Limit(key, node, &r_.max_hold_peak_to_peak, true);
    }
    if (key == "max_hold_sign_changes") {
      return Limit(key, node, &r_.max_hold_sign_changes, true);
    }
    if (key == "min_delay_margin" || key == "min_gain_margin") {
      const bool factor = key == "min_gain_margin";
      double& out = factor ? r_.min_gain_margin : r_.min_delay_margin;
      out = Number(key, node);
      const std::string e = CheckMargin(key, out, factor);
      if (!e.empty()) Fail(node, key, e);
      return;
    }
    if (key == "duration") {
      r_.duration = Number(key, node);
      if (!(r_.duration > 0) || !std::isfinite(r_.duration)) {
        Fail(node, key,
             "'duration' = " + FormatNumber(r_.duration) +
                 " must be a positive number of s");
      }
      return;
    }
    if (key == "penalty_weight") {
      r_.penalty_weight = Number(key, node);
      if (!(r_.penalty_weight >= 0) || !std::isfinite(r_.penalty_weight)) {
        Fail(node, key,
             "'penalty_weight' = " + FormatNumber(r_.penalty_weight) +
                 " must be >= 0");
      }
      return;
    }
    if (key == "tune_k_i") {
      const auto* b = node.as_boolean();
      if (b == nullptr) {
        Fail(node, key,
             "'tune_k_i' must be a boolean, not " +
                 internal::TypeName(node.type()));
      }
      r_.tune_k_i = b->get();
      return;
    }
    if (key == "masses") return ReadMasses(node);
    if (key == "references") return ReadReferences(node);
    if (key == "bounds") return ReadBounds(node);
    std::string msg = "unknown requirement " + Quoted(key);
    const std::string hint = internal::ClosestName(key, TopKeys());
    if (!hint.empty()) msg += " (did you mean " + Quoted(hint) + "?)";
    Fail(node, key, msg);
  }

  // node as an array; fails with "'key' must be an array of what, not ..."
  // otherwise.
  const toml::array& ArrayOf(const toml::node& node, const std::string& key,
                             const std::string& what) {
    const toml::array* a = node.as_array();
    if (a == nullptr) {
      Fail(node, key,
           Quoted(key) + " must be an array of " + what + ", not " +
               internal::TypeName(node.type()));
    }
    return *a;
  }

  void ReadMasses(const toml::node& node) {
    const toml::array& a = ArrayOf(node, "masses", "masses [kg]");
    r_.masses.clear();
    for (const toml::node& m : a) {
      double v = 0;
      if (!internal::AsNumber(m, &v) || !(v > 0) || !std::isfinite(v)) {
        Fail(node, "masses", "'masses' must hold positive numbers [kg]");
      }
      r_.masses.push_back(v);
    }
  }

  void ReadReferences(const toml::node& node) {
    const toml::array& a = ArrayOf(node, "references", "signal specs");
    r_.references.clear();
    for (const toml::node& s : a) {
      const auto* str = s.as_string();
      if (str == nullptr) {
        Fail(node, "references",
             "'references' must hold strings (signal specs), not " +
                 internal::TypeName(s.type()));
      }
      r_.references.push_back(str->get());
      const int line = internal::LineOf(s);
      reference_lines_.emplace_back(str->get(),
                                    line > 0 ? line : internal::LineOf(node));
    }
    if (r_.references.empty()) {
      Fail(node, "references", "'references' must not be empty");
    }
  }

  void ReadBounds(const toml::node& node) {
    const toml::table* t = node.as_table();
    if (t == nullptr) {
      Fail(node, "bounds",
           "'bounds' must be a table, not " + internal::TypeName(node.type()));
    }
    const std::vector<std::string_view> names = SearchableNames(family_);
    for (auto&& [k, v] : *t) {
      const std::string name(k.str());
      const std::string key = "bounds." + name;
      const auto it = std::find(names.begin(), names.end(), name);
      if (it == names.end()) {
        std::string msg = "unknown gain " + Quoted(key) + " in [bounds]";
        const std::string hint = internal::ClosestName(name, names);
        if (!hint.empty()) msg += " (did you mean 'bounds." + hint + "'?)";
        msg += "; tunable gains: " + Join(names);
        Fail(v, key, msg);
      }
      const toml::array* a = v.as_array();
      double lo = 0, hi = 0;
      if (a == nullptr || a->size() != 2 || !internal::AsNumber((*a)[0], &lo) ||
          !internal::AsNumber((*a)[1], &hi)) {
        Fail(v, key, Quoted(key) + " must be [lower, upper], two numbers");
      }
      r_.bounds[name] = {lo, hi};
      const GainSpec& gain = family_.gains[static_cast<std::size_t>(
          std::find_if(family_.gains.begin(), family_.gains.end(),
                       [&](const GainSpec& g) { return g.name == name; }) -
          family_.gains.begin())];
      const std::string e = CheckBounds(gain, r_.bounds[name]);
      if (!e.empty()) Fail(v, key, e);
    }
  }

  const std::string& file_;
  const ControllerFamily& family_;
  Requirements r_;
  std::vector<std::pair<std::string, int>> reference_lines_;
};

}  // namespace

GainRange SearchBounds(const Requirements& requirements, const GainSpec& gain) {
  const auto it = requirements.bounds.find(gain.name);
  if (it != requirements.bounds.end()) return it->second;
  return {gain.search_lower, gain.search_upper};
}

bool Requirements::IsValid(std::string* error,
                           const ControllerFamily& family) const {
  std::string problem = ValueProblem(*this, family);
  if (problem.empty()) {
    for (const std::string& spec : references) {
      SignalContext context;
      context.duration = duration;
      try {
        ParseSignalSpec(spec, context);
      } catch (const std::invalid_argument& e) {
        problem = std::string("'references': ") + e.what();
        break;
      }
    }
  }
  if (problem.empty()) return true;
  if (error != nullptr) *error = problem;
  return false;
}

std::vector<std::string> DefaultReferences(const Parameters& model,
                                           double duration) {
  const double x0 = model[Param::kInitialPosition];
  const double stroke = model[Param::kStroke];
  double jump = std::min(0.05, 0.25 * stroke);
  // Step towards the side with room, so that overshoot stays in the stroke.
  if (x0 + jump > 0.8 * stroke) jump = -jump;
  // Rounded to a nanometre so that the spec reads as people write it.
  const double level = std::round((x0 + jump) * 1e9) / 1e9;
  return {"steps:times=0;" + FormatNumber(0.5 * duration) +
          ",levels=" + FormatNumber(level) + ";" + FormatNumber(x0) +
          ",initial=" + FormatNumber(x0)};
}

std::vector<std::string> ReferenceSet(const Requirements& requirements,
                                      const Parameters& model) {
  if (!requirements.references.empty()) return requirements.references;
  return DefaultReferences(model, requirements.duration);
}

std::vector<double> DesignMasses(const Requirements& requirements,
                                 const Parameters& model) {
  std::vector<double> m = requirements.masses;
  m.push_back(model[Param::kLoadMass]);
  std::sort(m.begin(), m.end());
  m.erase(std::unique(m.begin(), m.end()), m.end());
  return m;
}

Requirements LoadRequirementsFile(const std::string& path,
                                  const ControllerFamily& family) {
  return ParseRequirementsToml(internal::ReadFileText(path, "requirements"),
                               path, family);
}

Requirements ParseRequirementsToml(std::string_view text,
                                   const std::string& source_name,
                                   const ControllerFamily& family) {
  return Reader(source_name, family).Run(text);
}

}  // namespace hsd
