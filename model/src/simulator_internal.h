// What the simulator's two CVODES paths share, private to hsd_model: the
// six-state path (simulator.cc) and the held-input path
// (held_input_integrator.cc) refuse the same states and turn a CVODES
// return into a SimulationSummary alike.
#ifndef HSD_MODEL_SRC_SIMULATOR_INTERNAL_H_
#define HSD_MODEL_SRC_SIMULATOR_INTERNAL_H_

#include <string>

#include "hsd/model/internal/cvodes_driver.h"
#include "hsd/model/parameters.h"
#include "hsd/model/simulator.h"

namespace hsd::internal {

// A number as the simulator's messages print it (%.9g).
std::string Num(double v);

// The piston positions at which a chamber volume, V1 = V01 + A1 x_p or
// V2 = V02 + A2 (L - x_p), reaches zero. Beyond them the model means
// nothing (a negative volume flips the sign of dp/dt, and the pressure runs
// away or, worse, settles at a finite wrong value), so the right-hand side
// refuses such states and a run that is driven there fails with a reason
// instead of returning numbers.
class ChamberLimits {
 public:
  // params must outlive this object.
  explicit ChamberLimits(const Parameters& params);

  // Do both chambers keep a positive volume at x_p?
  bool Inside(double xp) const { return xp > lo_ && xp < hi_; }
  // Why a state outside is refused.
  std::string Why(double xp) const;
  // What the last good state [x_p, v_p, p1, p2, ...] says about a failure
  // that the right-hand side did not refuse: a chamber squeezed to a
  // sliver of its dead volume, or a pressure far outside the supply range,
  // is the model leaving its validity; empty when neither, else ": why".
  std::string Diagnose(const double* x) const;

 private:
  const Parameters* params_;
  double lo_, hi_;  // [m]
};

// The CVODES settings of SimulatorOptions for the first n states, and the
// supply pressure after them when the supply sags (docs/model.md section
// 8), with the end-stop roots at x_p = 0 and x_p = L.
CvodesSettings DriveSettings(const Parameters& params,
                             const SimulatorOptions& options, int n);

// Records one CVODES return at time t in *s: a failure, or the first
// end-stop contact and, under EndStopPolicy::kError, the end of the run.
// false when the run ends here.
bool RecordReturn(const CvodesDriver& driver, CvodesStatus status, double t,
                  EndStopPolicy policy, SimulationSummary* s);

// Integrates exactly to t_target (the stop time or before it) from
// *t_current, which follows; driver.y() holds the state there afterwards.
// false when the run ends (see RecordReturn).
bool IntegrateTo(CvodesDriver& driver, EndStopPolicy policy, double t_target,
                 double* t_current, SimulationSummary* s);

// Takes internal steps until the integrator has passed t_out (before the
// stop time) and interpolates the n values of the state there into y:
// cheaper than a CV_NORMAL call per output when outputs are denser than the
// steps. CV_ONE_STEP calls never hit CVODES' own per-call step limit, so
// the budget of max_steps between two outputs is enforced here.
bool InterpolateAt(CvodesDriver& driver, const SimulatorOptions& options,
                   double t_out, double* y, SimulationSummary* s);

}  // namespace hsd::internal

#endif  // HSD_MODEL_SRC_SIMULATOR_INTERNAL_H_
