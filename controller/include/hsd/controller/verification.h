// Re-verification in closed loop: a controller (any family of
// controller.h), built on its own parameter set (the model), drives a
// plant that may differ from it,
// and the run is measured (step_metrics.h). The tuner scores candidates
// with the same functions, so what verify reports is what tune optimised.
#ifndef HSD_CONTROLLER_VERIFICATION_H_
#define HSD_CONTROLLER_VERIFICATION_H_

#include <limits>
#include <span>
#include <string>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/controller.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/step_metrics.h"
#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"
#include "hsd/model/simulator.h"

namespace hsd {

struct VerificationOptions {
  // Run length [s] from t = 0.
  double duration = 2.0;
  // Options of the plant integration.
  SimulatorOptions simulator;
  // How the end of each hold is examined for a limit cycle.
  HoldOptions hold;

  bool IsValid(std::string* error) const;
};

struct VerificationRun {
  // The plant integration; a failure ends the run early and the figures
  // then cover the rows up to it.
  SimulationSummary simulation;
  ClosedLoopTrajectory trajectory;
  ClosedLoopFigures figures;
};

// One closed-loop run of MakeController(model, gains) on plant (sampled at
// its SampleTime) from the plant's initial state, and its figures. Throws
// std::invalid_argument for invalid options, gains or parameter sets;
// gains that are not Hurwitz are simulated all the same.
VerificationRun RunVerification(const Parameters& plant,
                                const Parameters& model, const GainSet& gains,
                                const Signal& x_ref,
                                const VerificationOptions& options);
// The same for the linearising controller.
VerificationRun RunVerification(const Parameters& plant,
                                const Parameters& model,
                                const LinearizingGains& gains,
                                const Signal& x_ref,
                                const VerificationOptions& options);

// The figures of a design at one plant mass, over a set of reference runs:
// what the requirements are checked against.
struct DesignFigures {
  double mass = 0;  // plant load.mass [kg]
  // Every run simulated to its end; otherwise failure says why.
  bool simulated = true;
  std::string failure;
  double itae = 0;  // sum over the runs [m s^2]
  // Sum over the steps of StepMetrics::normalized_itae [-]: each step's
  // ITAE with time from that step over that of standing still.
  double normalized_itae = 0;
  int unreached_steps = 0;  // steps that never reach 90 % [-]
  // Over those steps, how far short of 90 % each ends, (0.9 - z) / 0.9
  // with z the fraction of the step covered at the window's end, clamped
  // to [0, 1], summed [-]: 1 for a step the piston never moves on.
  double unreached_shortfall = 0;
  double rms_error = 0;      // largest over the runs [m]
  double rise_time = 0;      // largest over the steps [s] (NaN: 90 % missed)
  double settling_time = 0;  // largest over the steps [s] (inf: unsettled)
  double overshoot = 0;      // largest over the steps [%]
  double steady_state_error = 0;  // largest |.| over the steps [m]
  double saturated_fraction = 0;  // largest over the runs [-]
  double peak_u = 0;              // largest over the runs [V]
  int steps = 0;                  // reference steps measured
  // The ends of the holds (HoldMetrics), over the steps whose tail holds
  // samples: the largest peak-to-peak x_p [m] and count of reversals of u
  // [-], whether any step limit-cycles, and the frequency of the flagged
  // step with the largest peak-to-peak [Hz] (NaN when none is flagged).
  double hold_peak_to_peak = 0;
  int hold_sign_changes = 0;
  bool limit_cycle = false;
  double cycle_frequency = std::numeric_limits<double>::quiet_NaN();
  // The margins of the loop linearised at rest at this mass (margins.h),
  // set by AddMargins when the requirements bound them: the delay margin
  // [s] and the outer loop's gain margin [-], inf when the loop has no
  // crossover of that kind, NaN when not computed or not computable.
  double delay_margin = std::numeric_limits<double>::quiet_NaN();
  double gain_margin = std::numeric_limits<double>::quiet_NaN();
};

DesignFigures SummarizeRuns(double mass, std::span<const VerificationRun> runs);

// The margins of MakeController(model, gains) on plant (ComputeMargins at
// the plant's initial.position) into figures->delay_margin and
// gain_margin; both stay NaN when the linearisation fails. Throws
// std::invalid_argument for invalid inputs.
void AddMargins(const Parameters& plant, const Parameters& model,
                const GainSet& gains, DesignFigures* figures);

// One line per requirement the figures miss, empty when all are met:
// "overshoot 12.3 % > 5 %", "settling time: not settled (limit 0.25 s)",
// "saturated fraction 0.969 > 0.2", "hold peak-to-peak 0.001021 m >
// 5e-4 m", "hold sign changes of u 6 > 2", and for the margins the
// requirements bound "delay margin 0.001234 s < 0.002 s", "gain margin
// 1.8 < 2", "gain margin n/a (limit 2)" (not computed). Values are printed
// to 4 significant digits (more when that would not show them beyond the
// limit), limits as given. A run that did not simulate misses everything.
std::vector<std::string> Violations(const Requirements& requirements,
                                    const DesignFigures& figures);

}  // namespace hsd

#endif  // HSD_CONTROLLER_VERIFICATION_H_
