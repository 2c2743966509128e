// Plant and sampled controller in one run: the controller is evaluated at
// every sample t_k = t0 + k T_s and its output held (zero-order hold) until
// the next sample, while CVODES integrates the nonlinear plant in between.
#ifndef HSD_CONTROLLER_CLOSED_LOOP_H_
#define HSD_CONTROLLER_CLOSED_LOOP_H_

#include <string>
#include <vector>

#include "hsd/controller/controller.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"
#include "hsd/model/simulator.h"

namespace hsd {

// The smallest controller sample time [s] and the most controller steps
// (duration / sample_time) of one run [-]: the trajectory keeps about
// 100 bytes per step, so the budget holds a run to about 1 GB
// (docs/model.md section 7).
inline constexpr double kMinControllerSampleTime = 1e-6;
inline constexpr double kMaxControllerSteps = 1e7;

struct ClosedLoopOptions {
  // Controller sample time [s], at least kMinControllerSampleTime; the
  // plant input is held in between.
  double sample_time = 1e-3;
  // Run length [s] from t0 = 0, at most kMaxControllerSteps samples.
  double duration = 1.0;
  // Options of the plant integration.
  SimulatorOptions simulator;

  bool IsValid(std::string* error) const;
};

// The run, one row per sample.
struct ClosedLoopTrajectory {
  Trajectory plant;             // states, applied voltage, acceleration
  std::vector<double> x_ref;    // reference [m]
  std::vector<double> force;    // load force [N]
  std::vector<bool> saturated;  // controller output clamped at this sample
  void Clear();
};

// t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,v_s,force in SI units.
std::string FormatClosedLoopCsv(const ClosedLoopTrajectory& trajectory);

// Runs plant and controller from the plant's initial state (initial.* keys)
// over options.duration. force == nullptr: the constant load.force. Returns
// the plant integration's summary (counts summed over the samples); a solver
// failure ends the run early with the rows up to the failure in *out.
SimulationSummary RunClosedLoop(const Parameters& plant, Controller& controller,
                                const Signal& x_ref, const Signal* force,
                                const ClosedLoopOptions& options,
                                ClosedLoopTrajectory* out);

}  // namespace hsd

#endif  // HSD_CONTROLLER_CLOSED_LOOP_H_
