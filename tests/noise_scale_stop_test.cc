// NoiseScaleStop (identify/src/noise_scale_stop.h): the cost decrease the
// Levenberg-Marquardt model predicted for each step, recovered from Ceres'
// iteration summary, and the stop below one unit of chi-square per free
// parameter.
#include "noise_scale_stop.h"

#include <ceres/cost_function.h>
#include <ceres/iteration_callback.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace hsd {
namespace {

constexpr int kRows = 30;
constexpr int kCols = 3;

// r = A x - b, linear, so that the model of a step is exact for the
// Jacobian evaluation's cost; a residual-only evaluation adds kOffset to
// r_0, as a trial's residual-only integration differs from the Jacobian
// integration at the same point.
constexpr double kOffset = 0.7;

Eigen::MatrixXd A() {
  Eigen::MatrixXd a(kRows, kCols);
  for (int i = 0; i < kRows; ++i) {
    for (int j = 0; j < kCols; ++j) a(i, j) = std::sin(0.4 + 1.3 * i + 2.9 * j);
  }
  return a;
}

Eigen::VectorXd B() {
  Eigen::VectorXd b(kRows);
  for (int i = 0; i < kRows; ++i) b(i) = 5 * std::cos(0.7 * i);
  return b;
}

class Linear final : public ceres::CostFunction {
 public:
  Linear() : a_(A()), b_(B()) {
    set_num_residuals(kRows);
    mutable_parameter_block_sizes()->push_back(kCols);
  }
  bool Evaluate(double const* const* p, double* r,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::VectorXd> x(p[0], kCols);
    Eigen::Map<Eigen::VectorXd>(r, kRows) = a_ * x - b_;
    if (jacobians == nullptr) {
      r[0] += kOffset;
      return true;
    }
    if (jacobians[0] != nullptr) {
      using RowMajor = Eigen::Matrix<double, kRows, kCols, Eigen::RowMajor>;
      Eigen::Map<RowMajor> j(jacobians[0]);
      j = a_;
    }
    return true;
  }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_;
};

// After the stop rule: each successful step's model decrease, -(J d)^T (r
// + J d / 2) for the step d from the last accepted point, with r and J of
// the Jacobian evaluation there; beside it what the rule recovered and the
// plain cost_change / relative_decrease.
class Recorder final : public ceres::IterationCallback {
 public:
  Recorder(const internal::NoiseScaleStop* stop, const double* x)
      : stop_(stop),
        x_(x),
        last_(Eigen::Map<const Eigen::VectorXd>(x, kCols)) {}

  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& s) override {
    const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(x_, kCols);
    if (s.iteration > 0 && s.step_is_successful) {
      const Eigen::MatrixXd a = A();
      const Eigen::VectorXd r = a * last_ - B();
      const Eigen::VectorXd jd = a * (x - last_);
      model.push_back(-jd.dot(r + 0.5 * jd));
      recovered.push_back(stop_->predicted());
      plain.push_back(s.cost_change / s.relative_decrease);
    }
    if (s.step_is_successful) last_ = x;
    return ceres::SOLVER_CONTINUE;
  }

  std::vector<double> model, recovered, plain;

 private:
  const internal::NoiseScaleStop* stop_;
  const double* x_;
  Eigen::VectorXd last_;
};

TEST(NoiseScaleStop, RecoversTheModelDecreaseOfEveryStep) {
  std::vector<double> x = {8, -6, 4};
  ceres::Problem problem;
  problem.AddResidualBlock(new Linear, nullptr, x.data());
  // No parameter: a gain of 0, so that the rule stops only at a step the
  // model predicts to gain nothing.
  internal::NoiseScaleStop stop(0);
  Recorder recorder(&stop, x.data());
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.initial_trust_region_radius = 1e-2;  // several steps to the optimum
  o.max_num_iterations = 30;
  o.update_state_every_iteration = true;
  o.callbacks = {&stop, &recorder};
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  ASSERT_GE(recorder.model.size(), 3U) << summary.FullReport();
  bool plain_is_off = false;
  for (std::size_t k = 0; k < recorder.model.size(); ++k) {
    // Rounding of a 30 x 3 problem whose cost is about 400.
    EXPECT_NEAR(recorder.recovered[k], recorder.model[k],
                1e-9 * std::abs(recorder.model[k]) + 1e-9)
        << "step " << k;
    plain_is_off =
        plain_is_off || std::abs(recorder.plain[k] - recorder.model[k]) >
                            1e-3 * std::abs(recorder.model[k]);
  }
  // The case the recovery is for: the residual-only costs Ceres judges the
  // steps by are not the Jacobian evaluations' costs.
  EXPECT_TRUE(plain_is_off);
}

TEST(NoiseScaleStop, StopsAtTheFirstStepPredictingLessThanItsGain) {
  std::vector<double> x = {8, -6, 4};
  ceres::Problem problem;
  problem.AddResidualBlock(new Linear, nullptr, x.data());
  // A gain of 0.5 per parameter: 1.5 in cost.
  internal::NoiseScaleStop stop(kCols);
  Recorder recorder(&stop, x.data());
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.initial_trust_region_radius = 1e-2;
  o.max_num_iterations = 30;
  o.update_state_every_iteration = true;
  o.callbacks = {&stop, &recorder};
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  EXPECT_EQ(summary.termination_type, ceres::USER_SUCCESS)
      << summary.FullReport();
  // Ceres calls no callback after one that ends the solve: the recorder
  // saw the steps before the stop.
  ASSERT_FALSE(recorder.model.empty());
  EXPECT_LT(stop.predicted(), 1.5);
  for (std::size_t k = 0; k < recorder.model.size(); ++k) {
    EXPECT_GE(recorder.model[k], 1.5) << "step " << k;
  }
}

}  // namespace
}  // namespace hsd
