// PredictedDecrease and CheckGaussNewton (identify/src/optimality.h), which
// sum the normal equations one segment at a time, against the same step
// computed from the whole Jacobian as Ceres' Problem::Evaluate returns it.
#include "optimality.h"

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "identify_test_util.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

// 0.5 g^T H^-1 g from the dense Jacobian of all residuals, with the rule
// of optimality.cc: a parameter on its bound whose step leaves the box is
// held, zero columns and held ones get no step, a 1e-12 relative ridge.
// *free_step: the first round's step; *num_held: the parameters held.
double DenseDecrease(const internal::ShootingProblem& shooting,
                     ceres::Problem* problem, double* theta, double* states,
                     Eigen::VectorXd* free_step = nullptr,
                     int* num_held = nullptr) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(theta);
  for (int j = 0; j < shooting.num_segments(); ++j) {
    eo.parameter_blocks.push_back(states + 4 * j);
  }
  double cost = 0;
  std::vector<double> gradient;
  ceres::CRSMatrix crs;
  EXPECT_TRUE(problem->Evaluate(eo, &cost, nullptr, &gradient, &crs));
  const int n = crs.num_cols;
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, n);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) {
      j(r, crs.cols[i]) = crs.values[i];
    }
  }
  const Eigen::MatrixXd h0 = j.transpose() * j;
  const Eigen::VectorXd g =
      Eigen::Map<const Eigen::VectorXd>(gradient.data(), n);
  std::vector<bool> held(static_cast<std::size_t>(n), false);
  const int nt = shooting.num_theta();
  for (int round = 0; round <= nt; ++round) {
    Eigen::MatrixXd h = h0;
    Eigen::VectorXd gr = g;
    for (int i = 0; i < n; ++i) {
      const double d = h0(i, i);
      if (held[static_cast<std::size_t>(i)] || !(d > 0)) {
        h.row(i).setZero();
        h.col(i).setZero();
        h(i, i) = 1;
        gr[i] = 0;
      } else {
        h(i, i) += 1e-12 * d;
      }
    }
    const Eigen::VectorXd step = h.ldlt().solve(-gr);
    if (round == 0 && free_step != nullptr) *free_step = step;
    const bool changed = internal::HoldParametersLeavingTheBox(
        shooting.free(), theta, step.data(), &held);
    if (!changed) {
      if (num_held != nullptr) {
        *num_held =
            static_cast<int>(std::count(held.begin(), held.end(), true));
      }
      return std::max(-0.5 * gr.dot(step), 0.0);
    }
  }
  return -1;
}

// 0.6 s of the worn rig (6 segments) with the default free set, fitted
// from the nominal drive: far from the optimum, so the step is large and
// every column matters. bounds: overrides of the default ones.
struct Fit {
  explicit Fit(const std::vector<ParameterBound>& bounds = {})
      : log(testing::WornRigLog(0.6, 71)),
        shooting(Parameters(), log,
                 MakeFreeParameters(Parameters(), DefaultFreeParameters(),
                                    bounds, nullptr),
                 testing::GivenNoiseOptions()),
        theta(shooting.StartTheta()),
        states(shooting.StartStates()) {
    shooting.AddResidualBlocks(&problem, theta.data(), states.data(),
                               JacobianMode::kSensitivity, nullptr);
  }
  double Dense(Eigen::VectorXd* step = nullptr, int* held = nullptr) {
    return DenseDecrease(shooting, &problem, theta.data(), states.data(), step,
                         held);
  }
  double Blockwise(int threads) {
    return internal::PredictedDecrease(shooting, &problem, theta.data(),
                                       states.data(), threads);
  }

  Log log;
  internal::ShootingProblem shooting;
  std::vector<double> theta, states;
  ceres::Problem problem;
};

// The sums run in another order than the whole Jacobian's (they agree to
// about 1e-15 here): 1e-10 is round-off with room to spare, while a lost
// or doubled segment block shifts the decrease by percents.
constexpr double kRelative = 1e-10;

TEST(PredictedDecrease, EqualsTheStepOfTheWholeJacobian) {
  Fit fit;
  ASSERT_GT(fit.shooting.num_segments(), 3);
  ASSERT_GT(fit.shooting.num_theta(), 4);
  int held = -1;
  const double dense = fit.Dense(nullptr, &held);
  ASSERT_GT(dense, 1);
  EXPECT_EQ(held, 0);
  for (int threads : {1, 2}) {
    EXPECT_NEAR(fit.Blockwise(threads), dense, kRelative * dense)
        << threads << " threads";
  }
}

TEST(PredictedDecrease, HoldsAParameterOnTheBoundItsStepWouldLeave) {
  Fit free;
  Eigen::VectorXd step;
  const double free_decrease = free.Dense(&step);
  // The parameter whose free step is largest, with its bound moved to its
  // start value on the side the step points to.
  Eigen::Index i = 0;
  step.head(free.shooting.num_theta()).cwiseAbs().maxCoeff(&i);
  const FreeParameter f = free.shooting.free()[static_cast<std::size_t>(i)];
  double lower = 0, upper = 0;
  DefaultBounds(f.param, f.start, &lower, &upper);
  if (step[i] < 0) {
    lower = f.start;
  } else {
    upper = f.start;
  }
  Fit bounded({{f.param, lower, upper}});
  int held = 0;
  const double dense = bounded.Dense(nullptr, &held);
  EXPECT_GE(held, 1);
  EXPECT_LT(dense, free_decrease);
  EXPECT_NEAR(bounded.Blockwise(2), dense, kRelative * dense);
}

// The step and the cost the final Gauss-Newton step of a fit uses
// (solve_start.cc): the same round-off bound as the decrease, relative to
// the step's largest entry, and the cost of Ceres' own evaluation with the
// Jacobian (a residual-only one integrates without the sensitivities in
// the error test, and differs by far more than round-off).
TEST(CheckGaussNewton, GivesTheStepAndTheCostOfTheWholeJacobian) {
  Fit fit;
  Eigen::VectorXd dense_step;
  const double dense = fit.Dense(&dense_step);
  ceres::Problem::EvaluateOptions eo;
  double cost = 0;
  ceres::CRSMatrix crs;
  ASSERT_TRUE(fit.problem.Evaluate(eo, &cost, nullptr, nullptr, &crs));
  for (int threads : {1, 2}) {
    const internal::GaussNewtonCheck check =
        internal::CheckGaussNewton(fit.shooting, &fit.problem, fit.theta.data(),
                                   fit.states.data(), threads);
    EXPECT_NEAR(check.total, dense, kRelative * dense) << threads;
    EXPECT_NEAR(check.cost, cost, kRelative * cost) << threads;
    ASSERT_EQ(static_cast<Eigen::Index>(check.step.size()), dense_step.size());
    const double scale = dense_step.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 0);
    for (Eigen::Index i = 0; i < dense_step.size(); ++i) {
      EXPECT_NEAR(check.step[static_cast<std::size_t>(i)], dense_step[i],
                  1e-8 * scale)
          << "entry " << i << ", " << threads << " threads";
    }
    // The free parameters' share is part of the total.
    EXPECT_GT(check.theta_part, 0);
    EXPECT_LE(check.theta_part, check.total);
  }
}

}  // namespace
}  // namespace hsd
