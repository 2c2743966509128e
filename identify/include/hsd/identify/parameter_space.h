// Which drive parameters identification may fit, and how the optimiser sees
// them: a scaled unknown theta per free parameter with bounds. Keys, units,
// defaults and ranges all come from the parameter table (parameters.h).
#ifndef HSD_IDENTIFY_PARAMETER_SPACE_H_
#define HSD_IDENTIFY_PARAMETER_SPACE_H_

#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/parameters.h"

namespace hsd {

// The default free set of docs/model.md section 5: bulk modulus, both leakages,
// the five friction parameters and the two pressure-sensor offsets.
std::vector<Param> DefaultFreeParameters();

// True when p is one of the real-rig extensions of docs/model.md section 8
// (valve overlap and direction gains, air fraction, supply sag, sensor
// offsets), whose table default switches the effect off; *off (may be
// nullptr) receives that default.
bool IsExtension(Param p, double* off);

// True when identification can fit p. The spool parameters are fixed (the
// spool trajectory is computed from u alone, docs/model.md section 5), and the
// initial.*, controller.* keys, the load force and the voltage limit are not
// parameters of the hydraulic dynamics. false fills *why.
bool IsFittable(Param p, std::string* why);

// "KEY,KEY,..." (spaces allowed, empty items skipped) to parameters, in the
// order given, duplicates dropped. Throws std::invalid_argument
// "unknown parameter 'KEY'" (with "(did you mean 'K'?)" when one is close).
std::vector<Param> ParseParameterList(std::string_view list);

// A bound override; NaN keeps that side's default.
struct ParameterBound {
  Param param;
  double lower;  // [unit of the parameter]
  double upper;  // [unit of the parameter]
};

// Parses "KEY=LOWER:UPPER" (either side may be empty: "friction.coulomb=:500"
// changes the upper bound only). Throws std::invalid_argument for a text that
// is not of that form, an unknown key or a side that is not a number. Order
// and range checks are MakeFreeParameters'.
ParameterBound ParseBound(std::string_view text);

// One free parameter as the optimiser sees it. theta = ln(p) (p in SI) when
// log_scale, theta = p / ref otherwise. Never ln(p / ref): a theta of exactly
// 0 at the start would give Ceres' numeric differentiation, whose step is
// relative to |theta|, a step of sqrt(machine epsilon), far below the
// integration noise.
struct FreeParameter {
  Param param;
  bool log_scale = false;
  double ref = 1;    // reference value [unit of p], > 0
  double lower = 0;  // lower bound [unit of p]
  double upper = 0;  // upper bound [unit of p]
  double start = 0;  // start value inside [lower, upper] [unit of p]

  double ToTheta(double p) const;
  double FromTheta(double theta) const;
  // dp/dtheta at theta [unit of p].
  double Derivative(double theta) const;
  double theta_lower() const { return ToTheta(lower); }
  double theta_upper() const { return ToTheta(upper); }
};

// The default bounds of p, finite and inside the table range: for a
// log-scale entry [nominal / 100, nominal * 100] (two decades either way of
// the table nominal); otherwise the table range with an infinite side
// replaced by 10 |nominal| (nominal: the start value, or the table nominal
// when the start is 0) and an exclusive zero bound by nominal / 1000.
void DefaultBounds(Param p, double start_value, double* lower, double* upper);

// The free parameters with their references, bounds and start values.
// ref is |start| (or the table nominal when start is 0, or a tenth of the
// larger bound magnitude when both are 0; unused for log-scale entries). A
// start value outside the bounds, including a 0 leakage of a start file (no
// logarithm), is moved to the nearest bound, and a note says so in *notes (may
// be nullptr). Throws std::invalid_argument for an empty set, a parameter that
// cannot be fitted, a bound for a parameter that is not free, a bound outside
// the table range, a non-positive bound of a log-scale entry and a lower bound
// not below the upper one.
std::vector<FreeParameter> MakeFreeParameters(
    const Parameters& start, const std::vector<Param>& free,
    const std::vector<ParameterBound>& bounds, std::vector<std::string>* notes);

}  // namespace hsd

#endif  // HSD_IDENTIFY_PARAMETER_SPACE_H_
