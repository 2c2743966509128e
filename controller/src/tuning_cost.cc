#include "hsd/controller/tuning_cost.h"

#include <algorithm>
#include <cmath>

namespace hsd {
namespace {

// Floors of the relative violations, in the units of each requirement.
constexpr double kOvershootFloor = 1.0;    // %
constexpr double kSettlingFloor = 0.01;    // s
constexpr double kErrorFloor = 1e-5;       // m
constexpr double kSaturationFloor = 0.01;  // -
constexpr double kHoldFloor = 1e-5;        // m
constexpr double kReversalFloor = 1.0;     // -
// The violation terms of DesignCost that are always there; each bounded
// margin adds one.
constexpr int kViolationTerms = 6;

int Terms(const Requirements& r) {
  return kViolationTerms + (r.min_delay_margin > 0 ? 1 : 0) +
         (r.min_gain_margin > 0 ? 1 : 0);
}

double Violation(double value, double limit, double floor) {
  if (std::isinf(limit)) return 0.0;
  if (!std::isfinite(value)) return kMaxViolation;
  const double v = std::max(0.0, value - limit) / std::max(limit, floor);
  return std::min(v, kMaxViolation);
}

// A lower bound's relative shortfall; a limit of 0 is none. NaN (not
// computable) is the largest.
double Shortfall(double value, double limit) {
  if (!(limit > 0)) return 0.0;
  if (std::isnan(value)) return kMaxViolation;
  return std::min(std::max(0.0, limit - value) / limit, kMaxViolation);
}

}  // namespace

double ReachedCostBound(const Requirements& r, int steps) {
  return std::max(1, steps) * kMaxViolation *
             (1.0 + r.penalty_weight * Terms(r) * kMaxViolation) +
         2.0 * kHardPenalty;
}

double DesignCost(const Requirements& r, const DesignFigures& f) {
  if (!f.simulated) return kFailedCost;
  const double sum =
      Violation(f.overshoot, r.max_overshoot, kOvershootFloor) +
      Violation(f.settling_time, r.settling_time, kSettlingFloor) +
      Violation(f.steady_state_error, r.steady_state_error, kErrorFloor) +
      Violation(f.saturated_fraction, r.saturation_fraction, kSaturationFloor) +
      // A design that settles stands still at the end of its holds, so
      // these are zero for it and positive for one that limit-cycles.
      Violation(f.hold_peak_to_peak, r.max_hold_peak_to_peak, kHoldFloor) +
      Violation(f.hold_sign_changes, r.max_hold_sign_changes, kReversalFloor) +
      Shortfall(f.delay_margin, r.min_delay_margin) +
      Shortfall(f.gain_margin, r.min_gain_margin);
  // Per step capped, as the violations are: the bound holds then.
  const double s =
      std::min(f.normalized_itae, kMaxViolation * std::max(1, f.steps));
  double hard = 0;
  if (f.limit_cycle) hard += kHardPenalty;
  if (!Violations(r, f).empty()) hard += kHardPenalty;
  // A step never reached outweighs everything else; among such designs
  // only how far short they end counts, so that one that stands still (a
  // shortfall of 1 on its step, none on a step back to where it stands)
  // ranks below every one that moves towards its targets.
  if (f.unreached_steps > 0) {
    return (ReachedCostBound(r, f.steps) + 1.0) *
               (1.0 + f.unreached_shortfall) +
           s + hard;
  }
  return s * (1.0 + r.penalty_weight * sum) + hard;
}

}  // namespace hsd
