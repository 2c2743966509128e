#include "hsd/controller/gains_file.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hsd/model/atomic_file.h"
#include "hsd/model/internal/toml_util.h"
#include "hsd/model/param_file.h"

namespace hsd {
namespace {

std::string Quoted(std::string_view s) { return "'" + std::string(s) + "'"; }

// "a0, a1" or, quoted with a prefix, "'controller.a0', 'controller.a1'".
std::string Join(const std::vector<std::string_view>& names,
                 std::string_view separator, std::string_view prefix,
                 bool quoted = false) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += separator;
    const std::string item = std::string(prefix) + std::string(names[i]);
    out += quoted ? Quoted(item) : item;
  }
  return out;
}

// A float literal that reads back to exactly v.
std::string TomlNumber(double v) {
  std::string s = FormatNumber(v);
  if (std::isfinite(v) && s.find_first_of(".e") == std::string::npos) {
    s += ".0";
  }
  return s;
}

std::string TomlString(std::string_view s) {
  std::ostringstream os;
  os << toml::value<std::string>(std::string(s));
  return os.str();
}

std::string TomlStringArray(const std::vector<std::string>& items) {
  std::string out = "[";
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += ", ";
    out += TomlString(items[i]);
  }
  return out + "]";
}

std::string TomlNumberArray(const std::vector<double>& items) {
  std::string out = "[";
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += ", ";
    out += TomlNumber(items[i]);
  }
  return out + "]";
}

class Reader {
 public:
  Reader(const std::string& file, const ControllerFamily& family)
      : file_(file), family_(family) {}

  GainSet Run(std::string_view text, GainsFileInfo* info) {
    const toml::table root = internal::ParseTomlFile(text, file_);
    GainsFileInfo found;
    const toml::table* controller = nullptr;
    std::vector<std::pair<std::string, const toml::node*>> tops;
    for (auto&& [k, node] : root)
      tops.emplace_back(std::string(k.str()), &node);
    std::stable_sort(tops.begin(), tops.end(), [](auto& a, auto& b) {
      return internal::LineOf(*a.second) < internal::LineOf(*b.second);
    });
    for (const auto& [name, node] : tops) {
      if (name == "controller") {
        controller = node->as_table();
        if (controller == nullptr) {
          Fail(*node, name,
               "'controller' must be a table, not " +
                   internal::TypeName(node->type()));
        }
      } else if (name == "tuning") {
        const toml::table* t = node->as_table();
        if (t == nullptr) {
          Fail(*node, name,
               "'tuning' must be a table, not " +
                   internal::TypeName(node->type()));
        }
        found.has_tuning = true;
        if (const auto* s = (*t)["model_sha256"].as_string()) {
          found.model_sha256 = s->get();
        }
        if (const auto* s = (*t)["model_file"].as_string()) {
          found.model_file = s->get();
        }
      } else {
        std::string msg = "unknown table " + Quoted(name);
        const std::string hint =
            internal::ClosestName(name, {"controller", "tuning"});
        if (!hint.empty()) msg += " (did you mean " + Quoted(hint) + "?)";
        msg += "; a gains file holds [controller] and [tuning]";
        Fail(*node, name, msg);
      }
    }
    const std::span<const GainSpec> specs = family_.gains;
    std::vector<std::string_view> names, required;
    for (const GainSpec& g : specs) {
      names.push_back(g.name);
      if (g.required) required.push_back(g.name);
    }
    if (controller == nullptr) {
      throw ParamFileError(
          file_, 0, 0, "",
          "no [controller] table with the gains " + Join(required, ", ", ""));
    }
    GainSet gains(family_);
    std::vector<bool> given(specs.size(), false);
    std::vector<std::pair<std::string, const toml::node*>> items;
    for (auto&& [k, node] : *controller) {
      items.emplace_back(std::string(k.str()), &node);
    }
    std::stable_sort(items.begin(), items.end(), [](auto& a, auto& b) {
      return internal::LineOf(*a.second) < internal::LineOf(*b.second);
    });
    for (const auto& [name, node] : items) {
      const std::string key = std::string(kControllerSection) + "." + name;
      const std::size_t i = gains.IndexOf(name);
      if (i == specs.size()) Fail(*node, key, UnknownGainText(name, names));
      double v = 0;
      if (!internal::AsNumber(*node, &v)) {
        Fail(*node, key,
             Quoted(key) + " must be a number, not " +
                 internal::TypeName(node->type()));
      }
      const GainSpec& spec = specs[i];
      if (!InRange(spec, v)) {
        Fail(*node, key,
             Quoted(key) + " = " + FormatNumber(v) +
                 " is outside its allowed range " + RangeText(spec) + " [" +
                 std::string(spec.unit) + "]");
      }
      gains.Set(i, v);
      given[i] = true;
    }
    std::vector<std::string_view> missing;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      if (specs[i].required && !given[i]) missing.push_back(specs[i].name);
    }
    if (!missing.empty()) {
      const std::string prefix = std::string(kControllerSection) + ".";
      throw ParamFileError(
          file_, 0, 0,
          missing.size() == 1 ? prefix + std::string(missing[0]) : "",
          std::string("missing required gain") +
              (missing.size() == 1 ? " " : "s ") +
              Join(missing, ", ", prefix, true));
    }
    if (info != nullptr) *info = found;
    return gains;
  }

 private:
  [[noreturn]] void Fail(const toml::node& node, const std::string& key,
                         const std::string& detail) const {
    throw ParamFileError(file_, internal::LineOf(node), 0, key, detail);
  }

  // A key of another family says which family the file is for.
  std::string UnknownGainText(const std::string& name,
                              const std::vector<std::string_view>& names) {
    const std::string key = std::string(kControllerSection) + "." + name;
    for (const ControllerFamily* other : ControllerFamilies()) {
      if (other == &family_) continue;
      for (const GainSpec& g : other->gains) {
        if (g.name == name) {
          return Quoted(key) + " is a gain of the " + std::string(other->name) +
                 " controller, not of the " + std::string(family_.name) +
                 " one";
        }
      }
    }
    std::string msg = "unknown gain " + Quoted(key);
    const std::string hint = internal::ClosestName(name, names);
    if (!hint.empty()) {
      msg += " (did you mean " +
             Quoted(std::string(kControllerSection) + "." + hint) + "?)";
    } else {
      msg += " ([controller] holds " + Join(names, ", ", "") + ")";
    }
    return msg;
  }

  const std::string& file_;
  const ControllerFamily& family_;
};

void AppendFigures(std::string* out, const DesignFigures& f,
                   const Requirements& r) {
  *out += "\n[[tuning.achieved]]\n";
  *out += "mass = " + TomlNumber(f.mass) + "\n";
  *out += "simulated = " + std::string(f.simulated ? "true" : "false") + "\n";
  if (!f.simulated) *out += "failure = " + TomlString(f.failure) + "\n";
  *out += "itae = " + TomlNumber(f.itae) + "\n";
  *out += "rms_error = " + TomlNumber(f.rms_error) + "\n";
  *out += "rise_time = " + TomlNumber(f.rise_time) + "\n";
  *out += "settling_time = " + TomlNumber(f.settling_time) + "\n";
  *out += "overshoot = " + TomlNumber(f.overshoot) + "\n";
  *out += "steady_state_error = " + TomlNumber(f.steady_state_error) + "\n";
  *out += "saturated_fraction = " + TomlNumber(f.saturated_fraction) + "\n";
  *out += "peak_u = " + TomlNumber(f.peak_u) + "\n";
  *out += "hold_peak_to_peak = " + TomlNumber(f.hold_peak_to_peak) + "\n";
  *out += "hold_sign_changes = " + std::to_string(f.hold_sign_changes) + "\n";
  *out +=
      "limit_cycle = " + std::string(f.limit_cycle ? "true" : "false") + "\n";
  *out += "meets_requirements = " +
          std::string(Violations(r, f).empty() ? "true" : "false") + "\n";
}

void AppendStage(std::string* out, const std::string& prefix,
                 const TuneStage& s, int max_evaluations, double max_time) {
  *out += prefix + "_algorithm = " + TomlString(s.algorithm) + "\n";
  *out += prefix + "_result = " + TomlString(s.result) + "\n";
  *out += prefix + "_result_code = " + std::to_string(s.result_code) + "\n";
  *out += prefix + "_evaluations = " + std::to_string(s.evaluations) + "\n";
  *out +=
      prefix + "_max_evaluations = " + std::to_string(max_evaluations) + "\n";
  *out += prefix + "_max_time = " + TomlNumber(max_time) + "\n";
  *out += prefix + "_best_cost = " + TomlNumber(s.best_cost) + "\n";
  *out += prefix + "_wall_time = " + TomlNumber(s.wall_time) + "\n";
}

}  // namespace

GainSet LoadGainsFile(const std::string& path, const ControllerFamily& family,
                      GainsFileInfo* info) {
  return ParseGainsToml(internal::ReadFileText(path, "gains"), path, family,
                        info);
}
GainSet ParseGainsToml(std::string_view text, const std::string& source_name,
                       const ControllerFamily& family, GainsFileInfo* info) {
  return Reader(source_name, family).Run(text, info);
}

LinearizingGains LoadGainsFile(const std::string& path, GainsFileInfo* info) {
  return LinearizingGains::FromGainSet(
      LoadGainsFile(path, LinearizingFamily(), info));
}

LinearizingGains ParseGainsToml(std::string_view text,
                                const std::string& source_name,
                                GainsFileInfo* info) {
  return LinearizingGains::FromGainSet(
      ParseGainsToml(text, source_name, LinearizingFamily(), info));
}

std::string FormatGainsToml(const GainSet& g, const GainsRecord* record) {
  std::string out(g.family().file_header);
  if (record != nullptr) {
    out += "# Tuned by hsd tune on " + record->model_file + "; see [tuning].\n";
  }
  out += "\n[" + std::string(kControllerSection) + "]\n";
  for (std::size_t i = 0; i < g.specs().size(); ++i) {
    const GainSpec& spec = g.specs()[i];
    out += "# " + std::string(spec.description) + " [" +
           std::string(spec.unit) + "]\n";
    out += std::string(spec.name) + " = " + TomlNumber(g[i]) + "\n";
  }
  if (record == nullptr) return out;

  const TuneSummary& s = record->summary;
  out += "\n[tuning]\n";
  out += "model_file = " + TomlString(record->model_file) + "\n";
  out += "model_sha256 = " + TomlString(record->model_sha256) + "\n";
  out += "objective = \"" +
         std::string(record->options.cvar_level < 1 ? "CVaR" : "worst case") +
         " over plants of the worst case over masses of the per-step ITAE "
         "normalised by standing still, summed over the steps, times (1 + "
         "penalty_weight * sum of requirement violations), plus hard "
         "penalties\"\n";
  if (!record->options.plants.empty()) {
    out += "plants = " + std::to_string(s.best.plants) + "\n";
    out += "plants_meeting = " + std::to_string(s.best.plants_meeting) + "\n";
    out += "cvar_level = " + TomlNumber(record->options.cvar_level) + "\n";
  }
  out += "cost = " + TomlNumber(s.best.cost) + "\n";
  out += "initial_cost = " + TomlNumber(s.initial.cost) + "\n";
  out += "meets_requirements = " +
         std::string(s.best.meets_requirements ? "true" : "false") + "\n";
  out += "termination = " + TomlString(ToString(s.termination)) + "\n";
  if (!s.message.empty()) out += "message = " + TomlString(s.message) + "\n";
  out += "evaluations = " + std::to_string(s.evaluations) + "\n";
  out += "rejected_unstable = " + std::to_string(s.rejected_unstable) + "\n";
  out += "failed_simulations = " + std::to_string(s.failed_simulations) + "\n";
  out += "wall_time = " + TomlNumber(s.wall_time) + "\n";
  AppendStage(&out, "global", s.global, record->options.global_max_evaluations,
              record->options.global_max_time);
  AppendStage(&out, "local", s.local, record->options.local_max_evaluations,
              record->options.local_max_time);
  out += "references = " + TomlStringArray(record->references) + "\n";
  out += "masses = " + TomlNumberArray([&] {
           std::vector<double> m;
           for (const DesignFigures& f : s.best.figures) m.push_back(f.mass);
           return m;
         }()) +
         "\n";

  const Requirements& r = record->requirements;
  out += "\n[tuning.requirements]\n";
  out += "max_overshoot = " + TomlNumber(r.max_overshoot) + "\n";
  out += "settling_time = " + TomlNumber(r.settling_time) + "\n";
  out += "steady_state_error = " + TomlNumber(r.steady_state_error) + "\n";
  out += "saturation_fraction = " + TomlNumber(r.saturation_fraction) + "\n";
  out +=
      "max_hold_peak_to_peak = " + TomlNumber(r.max_hold_peak_to_peak) + "\n";
  out +=
      "max_hold_sign_changes = " + TomlNumber(r.max_hold_sign_changes) + "\n";
  out += "masses = " + TomlNumberArray(r.masses) + "\n";
  // The set actually used, so that this table works as a req.toml again.
  out += "references = " +
         TomlStringArray(r.references.empty() ? record->references
                                              : r.references) +
         "\n";
  out += "duration = " + TomlNumber(r.duration) + "\n";
  out += "tune_k_i = " + std::string(r.tune_k_i ? "true" : "false") + "\n";
  out += "penalty_weight = " + TomlNumber(r.penalty_weight) + "\n";
  out += "\n[tuning.requirements.bounds]\n";
  for (const GainSpec& spec : g.specs()) {
    if (spec.tuning == GainSpec::Tuning::kFixed) continue;
    const GainRange b = SearchBounds(r, spec);
    out += std::string(spec.name) + " = " +
           TomlNumberArray({b.lower, b.upper}) + "\n";
  }
  for (const DesignFigures& f : s.best.figures) AppendFigures(&out, f, r);
  return out;
}

std::string FormatGainsToml(const LinearizingGains& gains,
                            const GainsRecord* record) {
  return FormatGainsToml(gains.ToGainSet(), record);
}

void SaveGainsFile(const std::string& path, const GainSet& gains,
                   const GainsRecord* record) {
  WriteFileAtomically(path, FormatGainsToml(gains, record));
}

void SaveGainsFile(const std::string& path, const LinearizingGains& gains,
                   const GainsRecord* record) {
  SaveGainsFile(path, gains.ToGainSet(), record);
}

}  // namespace hsd
