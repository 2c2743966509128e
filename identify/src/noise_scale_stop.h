// NoiseScaleStop: the fit's stopping rule on the cost's statistical scale,
// as a Ceres iteration callback. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_NOISE_SCALE_STOP_H_
#define HSD_IDENTIFY_SRC_NOISE_SCALE_STOP_H_

#include <ceres/iteration_callback.h>

#include <cmath>
#include <limits>

namespace hsd::internal {

// Ends a solve at a step whose model predicted a gain below one unit of
// chi-square per free parameter (a cost of 0.5 each): the fit is on the
// cost's statistical scale and the integration's accuracy, not the model,
// limits the steps, so the Gauss-Newton check after the solve says whether
// it is done. Ceres' own tolerances, relative to the size of all unknowns,
// would go on through a tail of such steps, rejected ones and accepted
// ones: a trial's residual-only integration differs from the Jacobian
// integration's cost at the same point by about one unit, so that steps
// the model says gain a few tenths pass Ceres' ratio test by that noise.
//
// The model's change is not in the iteration summary; it is recovered
// from the ratio Ceres judged the step by, relative_decrease = (reference
// - candidate) / model change, where the reference is the residual-only
// cost of the last accepted trial (the Jacobian evaluation's at the
// solve's start) and candidate = cost before the step - cost_change
// (Ceres 2.1's TrustRegionStepEvaluator without non-monotonic steps).
class NoiseScaleStop final : public ceres::IterationCallback {
 public:
  explicit NoiseScaleStop(int num_theta) : gain_(0.5 * num_theta) {}

  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& s) override {
    if (s.iteration == 0) {
      reference_ = cost_ = s.cost;
      return ceres::SOLVER_CONTINUE;
    }
    const double candidate = cost_ - s.cost_change;
    cost_ = s.cost;
    if (!s.step_is_valid || !(s.relative_decrease != 0) ||
        !std::isfinite(s.relative_decrease) || !std::isfinite(candidate)) {
      return ceres::SOLVER_CONTINUE;
    }
    predicted_ = (reference_ - candidate) / s.relative_decrease;
    if (s.step_is_successful) reference_ = candidate;
    return predicted_ < gain_ ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
                              : ceres::SOLVER_CONTINUE;
  }

  // The cost decrease the model predicted for the last valid step [-]
  // (NaN before one).
  double predicted() const { return predicted_; }

 private:
  double gain_;
  double reference_ = 0, cost_ = 0;
  double predicted_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_NOISE_SCALE_STOP_H_
