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

struct GainKey {
  std::string_view name;  // key inside [controller]
  Param param;
  bool required;
};

constexpr GainKey kGainKeys[] = {
    {"a0", Param::kGainA0, true},   {"a1", Param::kGainA1, true},
    {"a2", Param::kGainA2, true},   {"k_s", Param::kGainKs, true},
    {"k_i", Param::kGainKi, false}, {"sample_time", Param::kSampleTime, false},
    {"g_min", Param::kGMin, false},
};

std::string Quoted(std::string_view s) { return "'" + std::string(s) + "'"; }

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
  explicit Reader(const std::string& file) : file_(file) {}

  LinearizingGains Run(std::string_view text, GainsFileInfo* info) {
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
    if (controller == nullptr) {
      throw ParamFileError(
          file_, 0, 0, "",
          "no [controller] table with the gains a0, a1, a2, k_s");
    }
    LinearizingGains g;
    Parameters p;
    g.ToParameters(&p);
    bool given[std::size(kGainKeys)] = {};
    std::vector<std::pair<std::string, const toml::node*>> items;
    for (auto&& [k, node] : *controller) {
      items.emplace_back(std::string(k.str()), &node);
    }
    std::stable_sort(items.begin(), items.end(), [](auto& a, auto& b) {
      return internal::LineOf(*a.second) < internal::LineOf(*b.second);
    });
    for (const auto& [name, node] : items) {
      const std::string key = "controller." + name;
      std::size_t i = 0;
      while (i < std::size(kGainKeys) && kGainKeys[i].name != name) ++i;
      if (i == std::size(kGainKeys)) {
        std::string msg = "unknown gain " + Quoted(key);
        const std::string hint = SuggestKey(key);
        if (hint.rfind("controller.", 0) == 0) {
          msg += " (did you mean " + Quoted(hint) + "?)";
        } else {
          msg +=
              " ([controller] holds a0, a1, a2, k_s, k_i, sample_time, g_min)";
        }
        Fail(*node, key, msg);
      }
      double v = 0;
      if (!internal::AsNumber(*node, &v)) {
        Fail(*node, key,
             Quoted(key) + " must be a number, not " +
                 internal::TypeName(node->type()));
      }
      const ParamSpec& spec = Spec(kGainKeys[i].param);
      if (!InRange(spec, v)) {
        Fail(*node, key,
             Quoted(key) + " = " + FormatNumber(v) +
                 " is outside its allowed range " + RangeText(spec) + " [" +
                 std::string(spec.unit) + "]");
      }
      p.Set(kGainKeys[i].param, v);
      given[i] = true;
    }
    std::vector<std::string> missing;
    for (std::size_t i = 0; i < std::size(kGainKeys); ++i) {
      if (kGainKeys[i].required && !given[i]) {
        missing.push_back(
            Quoted("controller." + std::string(kGainKeys[i].name)));
      }
    }
    if (!missing.empty()) {
      std::string list;
      for (std::size_t i = 0; i < missing.size(); ++i) {
        list += (i > 0 ? ", " : "") + missing[i];
      }
      throw ParamFileError(file_, 0, 0, missing.size() == 1 ? missing[0] : "",
                           std::string("missing required gain") +
                               (missing.size() == 1 ? " " : "s ") + list);
    }
    if (info != nullptr) *info = found;
    return LinearizingGains::FromParameters(p);
  }

 private:
  [[noreturn]] void Fail(const toml::node& node, const std::string& key,
                         const std::string& detail) const {
    throw ParamFileError(file_, internal::LineOf(node), 0, key, detail);
  }

  const std::string& file_;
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

LinearizingGains LoadGainsFile(const std::string& path, GainsFileInfo* info) {
  return ParseGainsToml(internal::ReadFileText(path, "gains"), path, info);
}

LinearizingGains ParseGainsToml(std::string_view text,
                                const std::string& source_name,
                                GainsFileInfo* info) {
  return Reader(source_name).Run(text, info);
}

std::string FormatGainsToml(const LinearizingGains& g,
                            const GainsRecord* record) {
  std::string out =
      "# Gains of the linearising controller (MODEL.md section 4).\n"
      "# [controller] holds the controller.* keys of the parameter table.\n";
  if (record != nullptr) {
    out += "# Tuned by hsd tune on " + record->model_file + "; see [tuning].\n";
  }
  out += "\n[controller]\n";
  Parameters p;
  g.ToParameters(&p);
  for (const GainKey& k : kGainKeys) {
    const ParamSpec& spec = Spec(k.param);
    out += "# " + std::string(spec.description) + " [" +
           std::string(spec.unit) + "]\n";
    out += std::string(k.name) + " = " + TomlNumber(p[k.param]) + "\n";
  }
  if (record == nullptr) return out;

  const TuneSummary& s = record->summary;
  out += "\n[tuning]\n";
  out += "model_file = " + TomlString(record->model_file) + "\n";
  out += "model_sha256 = " + TomlString(record->model_sha256) + "\n";
  out +=
      "objective = \"worst case over masses of ITAE summed over the "
      "references, times (1 + penalty_weight * sum of requirement "
      "violations)\"\n";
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
  for (int i = 0; i < kNumTunedGains; ++i) {
    out += std::string(GainName(static_cast<TunedGain>(i))) + " = " +
           TomlNumberArray({r.bounds[i].lower, r.bounds[i].upper}) + "\n";
  }
  for (const DesignFigures& f : s.best.figures) AppendFigures(&out, f, r);
  return out;
}

void SaveGainsFile(const std::string& path, const LinearizingGains& gains,
                   const GainsRecord* record) {
  WriteFileAtomically(path, FormatGainsToml(gains, record));
}

}  // namespace hsd
