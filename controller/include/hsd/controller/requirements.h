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
//   max_hold_peak_to_peak = 5e-4   # [m]  largest peak-to-peak x_p at the
//                                  #      end of a hold (HoldMetrics)
//   max_hold_sign_changes = inf    # [-]  most reversals of u there
//   min_delay_margin = 0           # [s]  least delay margin (margins.h);
//                                  #      0: no bound
//   min_gain_margin = 0            # [-]  least gain margin of the outer
//                                  #      loop; 0: no bound, else >= 1
//   masses = [20.0, 125.0]         # [kg] the model's load.mass is added
//   references = ["steps:..."]     # signal specs (hsd simulate --help)
//   duration = 1.0                 # [s]  length of each reference run
//   tune_k_i = false               # also tune the integral gain
//   penalty_weight = 100.0         # [-]  see Tune() in tuner.h
//   [bounds]                       # [lower, upper] per gain
//   a1 = [50.0, 1e5]               # the names, scales and default
//                                  # bounds are the controller family's
//                                  # GainSpec rows (controller.h)
#ifndef HSD_CONTROLLER_REQUIREMENTS_H_
#define HSD_CONTROLLER_REQUIREMENTS_H_

#include <functional>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/controller/controller.h"
#include "hsd/model/parameters.h"

namespace hsd {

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
  // Largest peak-to-peak piston position in the tail of any hold, any mass
  // [m] (HoldMetrics, step_metrics.h): a loop that settles is still there
  // or creeps the last micrometres, one that limit-cycles keeps moving.
  // The default is the default steady-state error: a cycle within it
  // spans no more than the tolerance on where a step ends.
  double max_hold_peak_to_peak = 5e-4;
  // Most reversals of the sign of u in the tail of any hold, any mass [-];
  // inf by default, since a chattering valve that does not move the piston
  // is a matter of taste.
  double max_hold_sign_changes = std::numeric_limits<double>::infinity();
  // Least delay margin of the loop linearised at rest, at every mass [s]
  // (LoopMargins::delay_margin, margins.h): the extra input delay the
  // loop takes before it loses stability. 0: no bound.
  double min_delay_margin = 0;
  // Least gain margin of the outer loop, at every mass [-]
  // (LoopMargins::gain_margin): the factor on the position-error gain
  // before instability. 0: no bound; otherwise >= 1.
  double min_gain_margin = 0;
  // Load masses the design must hold for, besides the model's load.mass
  // [kg].
  std::vector<double> masses = {20.0, 125.0};
  // Reference signal specs (ParseSignalSpec); empty: DefaultReferences.
  std::vector<std::string> references;
  // Length of each reference run [s].
  double duration = 1.0;
  // Tune the integral gain as well (the family's kIntegral row; otherwise
  // it stays at its start value).
  bool tune_k_i = false;
  // Weight W of the requirement penalties in the tuning cost [-].
  double penalty_weight = 100.0;
  // Search bounds by gain name, in place of the family's default bounds
  // (GainSpec::search_lower/upper); lower == upper fixes a gain.
  std::map<std::string, GainRange, std::less<>> bounds;

  // False with the first problem in *error ("bounds.a1: lower bound 1e5 is
  // above upper bound 50" and the like); bounds are checked against the
  // gains of family.
  bool IsValid(std::string* error,
               const ControllerFamily& family = LinearizingFamily()) const;
  // Whether a margin is bounded, so that the margins must be computed.
  bool BoundsMargins() const {
    return min_delay_margin > 0 || min_gain_margin > 0;
  }
};

// The bounds hsd tune searches a gain within: requirements.bounds, else
// the row's defaults.
GainRange SearchBounds(const Requirements& requirements, const GainSpec& gain);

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
// spec that does not parse. [bounds] names the gains of family.
Requirements LoadRequirementsFile(
    const std::string& path,
    const ControllerFamily& family = LinearizingFamily());
Requirements ParseRequirementsToml(
    std::string_view text, const std::string& source_name,
    const ControllerFamily& family = LinearizingFamily());

}  // namespace hsd

#endif  // HSD_CONTROLLER_REQUIREMENTS_H_
