// What a tuned controller must achieve (req.toml), over which masses and
// references, and within which bounds the tuner may move the gains.
//
// req.toml is flat TOML plus an optional [bounds] table; every key is
// optional and keeps its default below when left out. A limit of inf
// switches a requirement off.
//
//   max_overshoot = 5.0            # [%]  largest overshoot of any step
//   settling_time = 0.25           # [s]  largest 2 % settling time
//   steady_state_error = 5e-4      # [m]  largest |error| at a step's end
//   saturation_fraction = 0.2      # [-]  largest saturated fraction
//   masses = [20.0, 125.0]         # [kg] the model's load.mass is added
//   references = ["steps:..."]     # signal specs (hsd simulate --help)
//   duration = 1.0                 # [s]  length of each reference run
//   tune_k_i = false               # also tune the integral gain
//   penalty_weight = 100.0         # [-]  see Tune() in tuner.h
//   [bounds]                       # [lower, upper] per gain
//   a0 = [0.0, 0.0]                # [1/s^3] linear scale (fixed)
//   a1 = [50.0, 1e5]               # [1/s^2] log scale
//   a2 = [5.0, 500.0]              # [1/s]   log scale
//   k_s = [100.0, 1e6]             # [1/s^3] log scale
//   k_i = [10.0, 1e7]              # [1/s^4] log scale
#ifndef HSD_CONTROLLER_REQUIREMENTS_H_
#define HSD_CONTROLLER_REQUIREMENTS_H_

#include <array>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/parameters.h"

namespace hsd {

// The gains the tuner can move, in this order everywhere.
enum class TunedGain : int { kA0, kA1, kA2, kKs, kKi, kCount };
inline constexpr int kNumTunedGains = static_cast<int>(TunedGain::kCount);

// "a0", "a1", "a2", "k_s", "k_i".
std::string_view GainName(TunedGain g);
// The parameter-table entry of a gain (controller.a0, ...).
Param GainParam(TunedGain g);
// a0 is signed (and 0 by default), so it is searched on a linear scale;
// the others are positive and span decades, so on a log scale.
bool TunedOnLogScale(TunedGain g);

struct GainRange {
  double lower = 0;
  double upper = 0;
};

struct Requirements {
  // Largest percent overshoot of any reference step, any mass [%].
  double max_overshoot = 5.0;
  // Largest 2 % settling time of any reference step, any mass [s].
  double settling_time = 0.25;
  // Largest |steady-state error| of any reference step, any mass [m].
  double steady_state_error = 5e-4;
  // Largest fraction of a run spent saturated, any mass [-].
  double saturation_fraction = 0.2;
  // Load masses the design must hold for, besides the model's load.mass
  // [kg].
  std::vector<double> masses = {20.0, 125.0};
  // Reference signal specs (ParseSignalSpec); empty: DefaultReferences.
  std::vector<std::string> references;
  // Length of each reference run [s].
  double duration = 1.0;
  // Tune k_i as well (otherwise it stays at the model's controller.k_i).
  bool tune_k_i = false;
  // Weight W of the requirement penalties in the tuning cost [-].
  double penalty_weight = 100.0;
  // Search bounds per gain, in TunedGain order; lower == upper fixes it.
  // a0 is fixed at 0 by default: it multiplies the absolute position, so
  // any a0 != 0 only biases the steady state by a0 x_ref / (a0 + k_s), and
  // searching it costs the global stage most of its budget (measured: a
  // 4-gain DIRECT search needed 2000 evaluations for the cost a 3-gain one
  // reached in 150).
  std::array<GainRange, kNumTunedGains> bounds = {{
      {0.0, 0.0},
      {50.0, 1e5},
      {5.0, 500.0},
      {100.0, 1e6},
      {10.0, 1e7},
  }};

  // False with the first problem in *error ("bounds.a1: lower bound 1e5 is
  // above upper bound 50" and the like).
  bool IsValid(std::string* error) const;
};

// The default reference set for a model: one run of a 50 mm step up from
// initial.position at t = 0 and back down at half the run,
// "steps:times=0;D/2,levels=X0+0.05;X0,initial=X0" (the step goes down
// instead when the top would lie above 80 % of the stroke, and is a
// quarter of the stroke when that is less than 50 mm).
std::vector<std::string> DefaultReferences(const Parameters& model,
                                           double duration);

// The references to use: requirements.references, or DefaultReferences.
std::vector<std::string> ReferenceSet(const Requirements& requirements,
                                      const Parameters& model);

// requirements.masses plus the model's load.mass, sorted, duplicates
// removed.
std::vector<double> DesignMasses(const Requirements& requirements,
                                 const Parameters& model);

// Reads req.toml. Throws ParamFileError (std::invalid_argument) naming the
// file, line and key: "FILE:LINE: unknown requirement 'max_overshot' (did
// you mean 'max_overshoot'?)", "FILE:LINE: 'bounds.a1': lower bound 1e5 is
// above upper bound 50", a wrong type, a value out of range, a reference
// spec that does not parse.
Requirements LoadRequirementsFile(const std::string& path);
Requirements ParseRequirementsToml(std::string_view text,
                                   const std::string& source_name);

}  // namespace hsd

#endif  // HSD_CONTROLLER_REQUIREMENTS_H_
