// CompressedCost (identify/src/compressed_cost.h): a residual block reduced
// to n + 1 rows keeps the block's cost, gradient and normal equations, so
// the fit takes the same steps to the same end point.
#include "compressed_cost.h"

#include <ceres/cost_function.h>
#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "identify_test_util.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

using RowMajor =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// r = A [x; y] - b + c |x|^2 (rows 0..2 only): a block with two parameter
// blocks (3 and 2 entries), slightly nonlinear so that its Jacobian
// changes from point to point. A's last column is zero (a parameter the
// block does not see): J is rank deficient.
class Quadratic final : public ceres::CostFunction {
 public:
  explicit Quadratic(int rows) : a_(rows, 5), b_(rows) {
    set_num_residuals(rows);
    mutable_parameter_block_sizes()->push_back(3);
    mutable_parameter_block_sizes()->push_back(2);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < 4; ++j) a_(i, j) = std::sin(1.0 + i + 3.7 * j);
      a_(i, 4) = 0;
      b_(i) = std::cos(0.3 * i);
    }
  }
  bool Evaluate(double const* const* p, double* r,
                double** jacobians) const override {
    const double x2 = p[0][0] * p[0][0] + p[0][1] * p[0][1] + p[0][2] * p[0][2];
    for (int i = 0; i < num_residuals(); ++i) {
      const double c = i < 3 ? 0.5 : 0.0;
      r[i] = -b_(i) + c * x2;
      for (int j = 0; j < 3; ++j) r[i] += a_(i, j) * p[0][j];
      for (int j = 0; j < 2; ++j) r[i] += a_(i, 3 + j) * p[1][j];
      if (jacobians == nullptr) continue;
      if (jacobians[0] != nullptr) {
        for (int j = 0; j < 3; ++j) {
          jacobians[0][i * 3 + j] = a_(i, j) + 2 * c * p[0][j];
        }
      }
      if (jacobians[1] != nullptr) {
        for (int j = 0; j < 2; ++j) jacobians[1][i * 2 + j] = a_(i, 3 + j);
      }
    }
    return true;
  }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_;
};

struct Block {
  Eigen::VectorXd r;
  Eigen::MatrixXd j;  // both parameter blocks side by side
};

Block EvaluateBlock(const ceres::CostFunction& cost, const double* x,
                    const double* y, bool jacobian) {
  const int rows = cost.num_residuals();
  Block out;
  out.r.resize(rows);
  std::vector<double> j0(static_cast<std::size_t>(rows) * 3),
      j1(static_cast<std::size_t>(rows) * 2);
  double* jp[] = {j0.data(), j1.data()};
  const double* p[] = {x, y};
  EXPECT_TRUE(cost.Evaluate(p, out.r.data(), jacobian ? jp : nullptr));
  if (jacobian) {
    out.j.resize(rows, 5);
    out.j.leftCols(3) = Eigen::Map<const RowMajor>(j0.data(), rows, 3);
    out.j.rightCols(2) = Eigen::Map<const RowMajor>(j1.data(), rows, 2);
  }
  return out;
}

TEST(CompressedCost, KeepsTheCostTheGradientAndTheNormalEquations) {
  const Quadratic full(40);
  std::unique_ptr<ceres::CostFunction> compressed =
      internal::Compress(std::make_unique<Quadratic>(40));
  ASSERT_EQ(compressed->num_residuals(), 6);
  ASSERT_EQ(compressed->parameter_block_sizes(), full.parameter_block_sizes());
  const double x[] = {0.2, -0.4, 0.7}, y[] = {1.1, 0.3};
  // The factors of an earlier point must not be reused.
  const double x0[] = {-1.5, 0.9, 0.1}, y0[] = {0.0, -2.0};
  EvaluateBlock(*compressed, x0, y0, true);
  const Block f = EvaluateBlock(full, x, y, true);
  const Block c = EvaluateBlock(*compressed, x, y, true);
  // Rounding of a 40 x 5 Householder QR: a few units of 1e-16 of the
  // entries' scale (|A| ~ 1, |r| ~ 5).
  constexpr double kTol = 1e-13;
  EXPECT_NEAR(c.r.norm(), f.r.norm(), kTol * f.r.norm());
  EXPECT_LT((c.j.transpose() * c.j - f.j.transpose() * f.j).norm(),
            kTol * (f.j.transpose() * f.j).norm());
  EXPECT_LT((c.j.transpose() * c.r - f.j.transpose() * f.r).norm(),
            kTol * f.j.norm() * f.r.norm());
  // The last row carries the residual outside the Jacobian's range.
  EXPECT_EQ(c.j.row(5).norm(), 0.0);
  // The model of a step: |r + J d| for any d.
  const Eigen::VectorXd d =
      (Eigen::VectorXd(5) << 0.3, -1, 2, 0.5, 7).finished();
  EXPECT_NEAR((c.r + c.j * d).norm(), (f.r + f.j * d).norm(),
              kTol * (f.r + f.j * d).norm());
}

TEST(CompressedCost, AResidualOnlyEvaluationElsewhereHasTheExactCost) {
  const Quadratic full(40);
  std::unique_ptr<ceres::CostFunction> compressed =
      internal::Compress(std::make_unique<Quadratic>(40));
  const double x[] = {0.2, -0.4, 0.7}, y[] = {1.1, 0.3};
  const double x2[] = {-1.5, 0.9, 0.1}, y2[] = {0.0, -2.0};
  // Before any Jacobian evaluation, then after one at another point.
  for (int round = 0; round < 2; ++round) {
    const Block f = EvaluateBlock(full, x2, y2, false);
    const Block c = EvaluateBlock(*compressed, x2, y2, false);
    EXPECT_NEAR(c.r.norm(), f.r.norm(), 1e-13 * f.r.norm()) << round;
    EvaluateBlock(*compressed, x, y, true);
  }
}

// inner, counting the evaluations that ask for a Jacobian.
class CountingJacobians final : public ceres::CostFunction {
 public:
  CountingJacobians(std::unique_ptr<ceres::CostFunction> inner, int* count)
      : inner_(std::move(inner)), count_(count) {
    set_num_residuals(inner_->num_residuals());
    *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
  }
  bool Evaluate(double const* const* p, double* r,
                double** jacobians) const override {
    if (jacobians != nullptr) ++*count_;
    return inner_->Evaluate(p, r, jacobians);
  }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  int* count_;
};

// The cost at a fit's start, before any Jacobian evaluation, takes a
// residual-only evaluation of the block (the norm alone needs no Q).
TEST(CompressedCost, AFirstResidualOnlyEvaluationAsksForNoJacobian) {
  int jacobians = 0;
  std::unique_ptr<ceres::CostFunction> compressed =
      internal::Compress(std::make_unique<CountingJacobians>(
          std::make_unique<Quadratic>(40), &jacobians));
  ASSERT_EQ(compressed->num_residuals(), 6);
  const double x[] = {0.2, -0.4, 0.7}, y[] = {1.1, 0.3};
  const Block c = EvaluateBlock(*compressed, x, y, false);
  EXPECT_EQ(jacobians, 0);
  const Block f = EvaluateBlock(Quadratic(40), x, y, false);
  EXPECT_NEAR(c.r.norm(), f.r.norm(), 1e-13 * f.r.norm());
  // A Jacobian at that point is computed, not taken from the norm alone.
  const Block cj = EvaluateBlock(*compressed, x, y, true);
  EXPECT_EQ(jacobians, 1);
  EXPECT_GT(cj.j.norm(), 0.0);
}

TEST(CompressedCost, ConstantBlocksAndShortBlocks) {
  std::unique_ptr<ceres::CostFunction> compressed =
      internal::Compress(std::make_unique<Quadratic>(40));
  const Quadratic full(40);
  const double x[] = {0.2, -0.4, 0.7}, y[] = {1.1, 0.3};
  // A constant y (Ceres passes no Jacobian for it): J_x' = R's first
  // three columns, still J_x'^T J_x' = J_x^T J_x.
  std::vector<double> jx(6 * 3, -1.0);
  double* jp[] = {jx.data(), nullptr};
  const double* p[] = {x, y};
  double r[6];
  ASSERT_TRUE(compressed->Evaluate(p, r, jp));
  const Eigen::Map<const RowMajor> cx(jx.data(), 6, 3);
  const Block f = EvaluateBlock(full, x, y, true);
  const Eigen::MatrixXd fx = f.j.leftCols(3);
  EXPECT_LT((cx.transpose() * cx - fx.transpose() * fx).norm(),
            1e-13 * (fx.transpose() * fx).norm());
  // Nothing to gain on a block with no more rows than its unknowns + 1.
  std::unique_ptr<ceres::CostFunction> small =
      internal::Compress(std::make_unique<Quadratic>(6));
  EXPECT_EQ(small->num_residuals(), 6);
  EXPECT_EQ(dynamic_cast<internal::CompressedCost*>(small.get()), nullptr);
}

// A shooting problem's fit blocks: the compressed layout (as the fit's
// solves build it) has the full layout's cost, gradient and J^T J over
// (theta, z_0 .. z_m-1).
TEST(CompressedCost, AShootingProblemKeepsItsNormalEquations) {
  const Log log = testing::WornRigLog(0.6, 71);
  const internal::ShootingProblem sp(
      Parameters(), log,
      MakeFreeParameters(Parameters(), DefaultFreeParameters(), {}, nullptr),
      testing::GivenNoiseOptions());
  std::vector<double> theta = sp.StartTheta();
  std::vector<double> states = sp.StartStates();
  for (std::size_t i = 0; i < states.size(); ++i) {
    states[i] += 0.01 * static_cast<double>(i % 5);
  }
  struct Normal {
    double cost = 0, trial_cost = 0;
    int rows = 0;
    Eigen::VectorXd g;
    Eigen::MatrixXd h;
  };
  auto normal = [&](bool compress) {
    ceres::Problem cp;
    sp.AddResidualBlocks(&cp, theta.data(), states.data(),
                         JacobianMode::kSensitivity, nullptr,
                         /*separate_continuity=*/true, compress);
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks.push_back(theta.data());
    for (int j = 0; j < sp.num_segments(); ++j) {
      eo.parameter_blocks.push_back(states.data() + 4 * j);
    }
    Normal out;
    std::vector<double> r, g;
    ceres::CRSMatrix crs;
    EXPECT_TRUE(cp.Evaluate(eo, &out.cost, &r, &g, &crs));
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int row = 0; row < crs.num_rows; ++row) {
      for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) {
        j(row, crs.cols[i]) = crs.values[i];
      }
    }
    out.rows = crs.num_rows;
    out.g = Eigen::Map<const Eigen::VectorXd>(
        g.data(), static_cast<Eigen::Index>(g.size()));
    out.h = j.transpose() * j;
    // A trial point's cost (residuals only, after the Jacobian above).
    const std::vector<double> at = states;
    for (double& v : states) v += 1e-3;
    EXPECT_TRUE(cp.Evaluate(eo, &out.trial_cost, nullptr, nullptr, nullptr));
    states = at;
    return out;
  };
  const Normal full = normal(false);
  const Normal compressed = normal(true);
  const int m = sp.num_segments();
  const int nt = sp.num_theta();
  // Every segment's measurement block has more rows than nt + 4 + 1.
  EXPECT_EQ(compressed.rows, m * (nt + 4 + 1) + 4 * (m - 1));
  EXPECT_LT(compressed.rows, full.rows / 4);
  // Rounding of the QR of blocks of a few hundred rows, against entries
  // that span 10 orders of magnitude (the states' sensitivities): 1e-11 of
  // each norm.
  EXPECT_NEAR(compressed.cost, full.cost, 1e-12 * full.cost);
  EXPECT_NEAR(compressed.trial_cost, full.trial_cost, 1e-12 * full.trial_cost);
  EXPECT_LT((compressed.g - full.g).norm(), 1e-11 * full.g.norm());
  EXPECT_LT((compressed.h - full.h).norm(), 1e-11 * full.h.norm());
}

// The fit with and without compression ends at the same point: estimates
// within a small part of their std. The steps differ by rounding only, but
// rounding can change the path's last iterations (which steps Ceres
// rejects), not where the stopping rule leaves the fit: within the 0.03 std
// that the fit's variants (threads, linear solvers) already differ by.
TEST(CompressedCost, TheFitEndsWhereTheUncompressedFitEnds) {
  const Log log = testing::WornRigLog(1.0, 5);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.compress_segments = false;
  const IdentifySummary full = Identify(Parameters(), log, o);
  o.compress_segments = true;
  const IdentifySummary compressed = Identify(Parameters(), log, o);
  ASSERT_EQ(full.termination, IdentifyTermination::kConverged);
  ASSERT_EQ(compressed.termination, IdentifyTermination::kConverged);
  EXPECT_NEAR(compressed.final_cost, full.final_cost, 0.05);
  ASSERT_EQ(compressed.estimates.size(), full.estimates.size());
  for (std::size_t i = 0; i < full.estimates.size(); ++i) {
    const ParameterEstimate& a = full.estimates[i];
    const ParameterEstimate& b = compressed.estimates[i];
    EXPECT_LT(std::abs(b.estimate - a.estimate), 0.03 * a.std) << i;
    EXPECT_NEAR(b.std, a.std, 1e-3 * a.std) << i;
  }
}

}  // namespace
}  // namespace hsd
