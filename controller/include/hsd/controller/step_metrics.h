// Figures of merit of a closed-loop run: per reference step the rise time
// (10-90 %), the settling time (2 % band), the percent overshoot and the
// steady-state error; over the whole run ITAE, RMS tracking error, peak |u|
// and the fraction of time the controller output was saturated.
#ifndef HSD_CONTROLLER_STEP_METRICS_H_
#define HSD_CONTROLLER_STEP_METRICS_H_

#include <span>
#include <string>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/model/signal.h"

namespace hsd {

// One jump of the reference, and the window its response is judged in.
struct ReferenceStep {
  double time = 0;  // when the reference jumps [s]
  double from = 0;  // level before the jump [m]
  double to = 0;    // level after the jump [m]
  double end = 0;   // end of the window: the next jump or the run's end [s]

  double amplitude() const { return to - from; }
};

// The jumps of x_ref over [0, duration): its breakpoints where the value
// changes by more than min_jump, plus a jump at t = 0 from the initial
// position y0 when x_ref(0) differs from it by more than min_jump (a run
// that starts away from its reference starts with a step). Smooth
// references (sine, point-to-point profiles) have none.
std::vector<ReferenceStep> FindReferenceSteps(const Signal& x_ref, double y0,
                                              double duration,
                                              double min_jump = 1e-9);

struct StepMetrics {
  ReferenceStep step;
  // From the first time the output has covered 10 % of the jump to the
  // first time after it that it has covered 90 % [s]; NaN when 90 % is
  // never reached in the window. Crossings are interpolated linearly
  // between samples.
  double rise_time = 0;
  // From the jump to the last time the output enters, and then stays in,
  // the band |y - to| <= 2 % |to - from| [s]; +inf when the output is
  // outside the band at the window's last sample.
  double settling_time = 0;
  // max(0, largest (y - from) / (to - from) - 1) in the window, in % [%].
  double overshoot = 0;
  // to - y at the window's last sample [m] (signed).
  double steady_state_error = 0;

  bool settled() const;
};

// The figures of one step from the sampled output (t, y): the samples with
// step.time <= t <= step.end. Throws std::invalid_argument when t and y
// differ in length or the step has zero amplitude.
StepMetrics ComputeStepMetrics(std::span<const double> t,
                               std::span<const double> y,
                               const ReferenceStep& step);

struct RunMetrics {
  // Integral of t |x_ref - x_p| dt over the run, t from 0 [m s^2].
  double itae = 0;
  // sqrt(integral of (x_ref - x_p)^2 dt / duration) [m].
  double rms_error = 0;
  // Largest |u| applied [V].
  double peak_u = 0;
  // Fraction of the sample intervals whose held output was clamped [-].
  double saturated_fraction = 0;
  // Run length [s].
  double duration = 0;
};

// Whole-run figures. The integrals use the trapezoidal rule on the sample
// grid with x_p interpolated linearly; at a jump of x_ref inside or at the
// end of an interval the interval is split there and the reference's left
// and right values are used on either side, so a step costs no spurious
// trapezoid. Throws std::invalid_argument for fewer than two samples.
RunMetrics ComputeRunMetrics(const ClosedLoopTrajectory& trajectory,
                             const Signal& x_ref);

struct ClosedLoopFigures {
  RunMetrics run;
  std::vector<StepMetrics> steps;
};

// FindReferenceSteps (from the run's first position, over its span), then
// ComputeStepMetrics for each step and ComputeRunMetrics.
ClosedLoopFigures MeasureClosedLoop(const ClosedLoopTrajectory& trajectory,
                                    const Signal& x_ref);

}  // namespace hsd

#endif  // HSD_CONTROLLER_STEP_METRICS_H_
