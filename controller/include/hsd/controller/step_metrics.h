// Figures of merit of a closed-loop run: per reference step the rise time
// (10-90 %), the settling time (2 % band), the percent overshoot, the
// steady-state error and, at the end of its hold, what is left moving (a
// limit cycle); over the whole run ITAE, RMS tracking error, peak |u| and
// the fraction of time the controller output was saturated.
#ifndef HSD_CONTROLLER_STEP_METRICS_H_
#define HSD_CONTROLLER_STEP_METRICS_H_

#include <limits>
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

// How the end of a hold is examined for a sustained oscillation: a loop
// that settles is still there, one that limit-cycles keeps moving and
// keeps reversing its output.
struct HoldOptions {
  // The examined tail: this fraction of each step's window, at its end
  // [-], in (0, 1]. Half of the default 0.5 s holds starts at the default
  // 0.25 s settling limit, so a design that meets it is judged settled.
  double tail_fraction = 0.5;
  // Dead band of the sign of u [V]: u is positive above +u_dead_band,
  // negative below -u_dead_band and keeps its last sign in between
  // (hysteresis), so that noise or rounding around a constant output does
  // not count as reversals. 1 mV is 1e-4 of the default u_max.
  double u_dead_band = 1e-3;
  // Fewest sign changes that can make a limit cycle [-]; 4 span two full
  // periods, the least that can show a regular period.
  int min_cycle_sign_changes = 4;
  // Largest (max - min) / mean of the full periods (the times between
  // every other sign change) for the reversals to count as regular [-].
  double max_period_spread = 0.25;

  bool IsValid(std::string* error) const;
};

struct HoldMetrics {
  // The tail examined: [start, end) of the step's window [s].
  double start = 0;
  double end = 0;
  // max - min of the sampled x_p in the tail [m]; NaN when it holds no
  // sample.
  double peak_to_peak = 0;
  // Reversals of the sign of u in the tail, through the dead band [-].
  int sign_changes = 0;
  // At least min_cycle_sign_changes reversals with regular full periods.
  bool limit_cycle = false;
  // 1 / mean full period when limit_cycle [Hz]; NaN otherwise.
  double frequency = std::numeric_limits<double>::quiet_NaN();
};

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

  // The end of the step's hold (MeasureClosedLoop; ComputeStepMetrics
  // leaves it at its defaults).
  HoldMetrics hold;
  // Integral of (t - step.time) |x_ref - x_p| dt over the step's window,
  // time from the jump, so that it does not depend on when the step
  // happens [m s^2]; and the same integral for a piston that stays at the
  // level the reference jumps from, the ITAE of not moving at all, |to -
  // from| (end - time)^2 / 2 for a constant reference [m s^2]
  // (MeasureClosedLoop; ComputeStepMetrics leaves both 0).
  double itae = 0;
  double still_itae = 0;

  // itae / still_itae: 1 is no better than standing still (0 when the
  // window is empty).
  double normalized_itae() const;

  bool settled() const;
};

// The figures of one step from the sampled output (t, y): the samples with
// step.time <= t <= step.end. Throws std::invalid_argument when t and y
// differ in length or the step has zero amplitude.
StepMetrics ComputeStepMetrics(std::span<const double> t,
                               std::span<const double> y,
                               const ReferenceStep& step);

// The hold figures of one step from the sampled output y and the held
// controller output u (u[k] applies from t[k] on): the samples with
// start <= t < end, start = end - tail_fraction (end - time) of the step's
// window (the sample at end already answers the next step). A reversal
// is timed at the first sample with the new sign. Throws
// std::invalid_argument when t, y and u differ in length or the options
// are invalid.
HoldMetrics ComputeHoldMetrics(std::span<const double> t,
                               std::span<const double> y,
                               std::span<const double> u,
                               const ReferenceStep& step,
                               const HoldOptions& options = {});

struct RunMetrics {
  // Integral of t |x_ref - x_p| dt over the run, t from 0 [m s^2].
  double itae = 0;
  // The same for a piston that stays at its first position [m s^2]: what
  // a run without reference steps is normalised by.
  double still_itae = 0;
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

// The step's ITAE and its standing-still counterpart (StepMetrics::itae
// and still_itae) from the trajectory, with the same quadrature as
// ComputeRunMetrics. Throws std::invalid_argument for fewer than two
// samples.
void ComputeStepItae(const ClosedLoopTrajectory& trajectory,
                     const Signal& x_ref, const ReferenceStep& step,
                     double* itae, double* still_itae);

// FindReferenceSteps (from the run's first position, over its span), then
// ComputeStepMetrics, ComputeHoldMetrics and ComputeStepItae for each step
// and ComputeRunMetrics.
ClosedLoopFigures MeasureClosedLoop(const ClosedLoopTrajectory& trajectory,
                                    const Signal& x_ref,
                                    const HoldOptions& hold = {});

}  // namespace hsd

#endif  // HSD_CONTROLLER_STEP_METRICS_H_
