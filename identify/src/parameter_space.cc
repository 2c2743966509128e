#include "hsd/identify/parameter_space.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hsd/model/param_file.h"
#include "hsd/model/state_checks.h"

namespace hsd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) {
    s.remove_suffix(1);
  }
  return s;
}

Param LookUp(std::string_view key) {
  const ParamSpec* spec = FindSpec(key);
  const std::string_view section = key.substr(0, key.find('.'));
  if (spec == nullptr && section == kControllerSection &&
      FindControllerKey(key.substr(key.find('.') + 1)) != nullptr) {
    throw std::invalid_argument(
        "parameter '" + std::string(key) +
        "' cannot be fitted: controller gains are not part of the drive "
        "dynamics");
  }
  if (spec == nullptr) {
    std::string message = "unknown parameter '" + std::string(key) + "'";
    const std::string hint = SuggestKey(key);
    if (!hint.empty()) message += " (did you mean '" + hint + "'?)";
    throw std::invalid_argument(message);
  }
  return spec->id;
}

std::string WithUnit(double v, const ParamSpec& spec) {
  return FormatNumber(v) +
         (spec.unit == "-" ? "" : " " + std::string(spec.unit));
}

}  // namespace

std::vector<Param> DefaultFreeParameters() {
  return {Param::kBulkModulus,      Param::kInternalLeakage,
          Param::kExternalLeakage,  Param::kViscousFriction,
          Param::kCoulombFriction,  Param::kStictionFriction,
          Param::kStribeckVelocity, Param::kSealCoefficient,
          Param::kSensorP1Offset,   Param::kSensorP2Offset};
}

bool IsExtension(Param p, double* off) {
  // By key: the extensions are table rows like any other parameter.
  static constexpr std::string_view kKeys[] = {
      "valve.overlap",      "valve.gain_extend",     "valve.gain_retract",
      "fluid.air_fraction", "supply.sag_resistance", "sensor.p1_offset",
      "sensor.p2_offset"};
  const ParamSpec& spec = Spec(p);
  if (std::find(std::begin(kKeys), std::end(kKeys), spec.key) ==
      std::end(kKeys)) {
    return false;
  }
  if (off != nullptr) *off = spec.nominal;
  return true;
}

bool IsFittable(Param p, std::string* why) {
  const std::string key(Spec(p).key);
  auto fail = [&](const std::string& reason) {
    if (why != nullptr)
      *why = "parameter '" + key + "' cannot be fitted: " + reason;
    return false;
  };
  switch (p) {
    case Param::kSpoolMass:
    case Param::kSpringStiffness:
    case Param::kSpoolDamping:
    case Param::kForceGain:
    case Param::kMaxVoltage:
      return fail(
          "the spool trajectory is computed from u with the spool parameters "
          "fixed (docs/model.md section 5)");
    case Param::kLoadForce:
      return fail(
          "the load force is an input (the log's force column or the "
          "parameter file's constant), not a parameter of the dynamics");
    default:
      break;
  }
  if (key.rfind("initial.", 0) == 0) {
    return fail(
        "the initial state of each shooting segment is estimated from the "
        "log, not taken from the parameter file");
  }
  return true;
}

std::vector<Param> ParseParameterList(std::string_view list) {
  std::vector<Param> out;
  while (true) {
    const std::size_t comma = list.find(',');
    const std::string_view item = Trim(list.substr(0, comma));
    if (!item.empty()) {
      const Param p = LookUp(item);
      if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
    }
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
  return out;
}

ParameterBound ParseBound(std::string_view text) {
  const std::string quoted = "bound '" + std::string(text) + "'";
  const std::size_t eq = text.find('=');
  const std::size_t colon =
      eq == std::string_view::npos ? eq : text.find(':', eq + 1);
  if (eq == std::string_view::npos || colon == std::string_view::npos) {
    throw std::invalid_argument(quoted + " is not KEY=LOWER:UPPER");
  }
  ParameterBound b{LookUp(Trim(text.substr(0, eq))), kNaN, kNaN};
  auto number = [&](std::string_view s, const char* side) {
    s = Trim(s);
    if (s.empty()) return kNaN;
    const std::string str(s);
    std::size_t used = 0;
    double v = kNaN;
    try {
      v = std::stod(str, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != str.size() || !std::isfinite(v)) {
      throw std::invalid_argument(quoted + ": the " + side + " bound '" + str +
                                  "' is not a finite number");
    }
    return v;
  };
  b.lower = number(text.substr(eq + 1, colon - eq - 1), "lower");
  b.upper = number(text.substr(colon + 1), "upper");
  return b;
}

double FreeParameter::ToTheta(double p) const {
  return log_scale ? std::log(p) : p / ref;
}

double FreeParameter::FromTheta(double theta) const {
  return log_scale ? std::exp(theta) : ref * theta;
}

double FreeParameter::Derivative(double theta) const {
  return log_scale ? std::exp(theta) : ref;
}

void DefaultBounds(Param p, double start_value, double* lower, double* upper) {
  const ParamSpec& spec = Spec(p);
  if (spec.log_scale) {
    *lower = spec.nominal / 100.0;
    *upper = spec.nominal * 100.0;
    return;
  }
  const double nominal =
      std::abs(start_value != 0 ? start_value : spec.nominal);
  const double span = 10.0 * (nominal > 0 ? nominal : 1.0);
  *lower = std::isfinite(spec.min) ? spec.min : -span;
  *upper = std::isfinite(spec.max) ? spec.max : span;
  if (spec.min_kind == Bound::kExclusive && *lower == 0) {
    *lower = (nominal > 0 ? nominal : 1.0) / 1000.0;
  }
  if (spec.max_kind == Bound::kExclusive && *upper == 0) {
    *upper = -(nominal > 0 ? nominal : 1.0) / 1000.0;
  }
}

std::vector<FreeParameter> MakeFreeParameters(
    const Parameters& start, const std::vector<Param>& free,
    const std::vector<ParameterBound>& bounds,
    std::vector<std::string>* notes) {
  if (free.empty()) throw std::invalid_argument("no parameter left to fit");
  for (const ParameterBound& b : bounds) {
    if (std::find(free.begin(), free.end(), b.param) == free.end()) {
      throw std::invalid_argument("a bound is given for " +
                                  std::string(Spec(b.param).key) +
                                  ", which is not free");
    }
  }
  std::vector<FreeParameter> out;
  for (const Param p : free) {
    std::string why;
    if (!IsFittable(p, &why)) throw std::invalid_argument(why);
    const ParamSpec& spec = Spec(p);
    FreeParameter f;
    f.param = p;
    f.log_scale = spec.log_scale;
    const double s = start[p];
    DefaultBounds(p, s, &f.lower, &f.upper);
    if (p == Param::kSagResistance && s == 0) {
      // Off at 0, it has no magnitude of its own: at most the whole supply
      // pressure lost at the full flow of the valve (docs/model.md section 8).
      const double q_full = NoLoadSpeed(start) * start[Param::kPistonArea] *
                            start[Param::kAreaRatio];
      if (q_full > 0) f.upper = start[Param::kSupplyPressure] / q_full;
    }
    for (const ParameterBound& b : bounds) {
      if (b.param != p) continue;
      if (!std::isnan(b.lower)) f.lower = b.lower;
      if (!std::isnan(b.upper)) f.upper = b.upper;
    }
    const std::string where = "bounds of " + std::string(spec.key) + ": ";
    for (const double v : {f.lower, f.upper}) {
      if (!InRange(spec, v)) {
        throw std::invalid_argument(where + (v == f.lower ? "lower" : "upper") +
                                    " bound " + WithUnit(v, spec) +
                                    " is outside the allowed range " +
                                    RangeText(spec));
      }
    }
    if (f.log_scale && !(f.lower > 0)) {
      throw std::invalid_argument(where + "lower bound " +
                                  WithUnit(f.lower, spec) +
                                  " must be positive (fitted on a log scale)");
    }
    if (!(f.lower < f.upper)) {
      throw std::invalid_argument(
          where + "lower bound " + WithUnit(f.lower, spec) +
          " is not below upper bound " + WithUnit(f.upper, spec));
    }
    f.ref = f.log_scale ? spec.nominal : std::abs(s != 0 ? s : spec.nominal);
    // An entry that is off at 0 (a sensor offset) has no magnitude of its
    // own: a tenth of its widest bound, as the default bounds of an entry
    // with a nominal are 10 nominal.
    if (!(f.ref > 0))
      f.ref = std::max(std::abs(f.lower), std::abs(f.upper)) / 10;
    if (!(f.ref > 0) || !std::isfinite(f.ref)) f.ref = 1.0;
    f.start = std::clamp(s, f.lower, f.upper);
    if (f.start != s && notes != nullptr) {
      notes->push_back(
          "the start value " + WithUnit(s, spec) + " of " +
          std::string(spec.key) + " lies outside its bounds [" +
          FormatNumber(f.lower) + ", " + FormatNumber(f.upper) + "]" +
          (f.log_scale && s <= 0 ? " (fitted on a log scale, so it needs a "
                                   "positive floor)"
                                 : "") +
          "; the fit starts from " + WithUnit(f.start, spec));
    }
    out.push_back(f);
  }
  return out;
}

}  // namespace hsd
