// The fit's warm-up on every k-th segment (IdentifyOptions::
// staged_segment_stride, identify/src/solve_start.h): its stride, its
// problem's blocks and cost, and a fit through it that ends where the
// warm-up on every segment ends.
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "identify_test_util.h"
#include "shooting_problem.h"
#include "solve_start.h"

namespace hsd {
namespace {

TEST(WarmUp, StrideKeepsTheMinimumNumberOfSegments) {
  IdentifyOptions o;  // at most every 4th, at least 50 segments
  EXPECT_EQ(internal::WarmUpStride(20, o), 1);
  EXPECT_EQ(internal::WarmUpStride(99, o), 1);
  EXPECT_EQ(internal::WarmUpStride(100, o), 2);
  EXPECT_EQ(internal::WarmUpStride(180, o), 3);
  EXPECT_EQ(internal::WarmUpStride(390, o), 4);
  EXPECT_EQ(internal::WarmUpStride(100000, o), 4);
  o.staged_segment_stride = 1;
  EXPECT_EQ(internal::WarmUpStride(390, o), 1);
  o.staged_segment_stride = 4;
  o.jacobian = JacobianMode::kNumeric;
  EXPECT_EQ(internal::WarmUpStride(390, o), 1);
}

TEST(WarmUp, ItsProblemHoldsEveryKthSegmentWithoutContinuity) {
  const Log log = testing::WornRigLog(1.0, 3);
  const IdentifyOptions o = testing::GivenNoiseOptions();
  const internal::ShootingProblem sp(
      Parameters(), log,
      MakeFreeParameters(Parameters(), DefaultFreeParameters(), {}, nullptr),
      o);
  ASSERT_EQ(sp.num_segments(), 10);
  std::vector<double> theta = sp.StartTheta();
  std::vector<double> states = sp.StartStates();
  for (const bool compress : {false, true}) {
    internal::ParallelPass pass(2);
    const std::unique_ptr<ceres::Problem> warm =
        internal::WarmUpProblem(sp, theta.data(), states.data(), o, nullptr, 3,
                                compress ? &pass : nullptr);
    // Segments 0, 3, 6 and 9.
    EXPECT_EQ(warm->NumResidualBlocks(), 4) << compress;
    EXPECT_EQ(warm->NumParameterBlocks(), 1 + 4) << compress;
    for (int j = 0; j < sp.num_segments(); ++j) {
      EXPECT_EQ(warm->HasParameterBlock(states.data() + 4 * j), j % 3 == 0)
          << j;
    }
    std::vector<ceres::ResidualBlockId> ids;
    warm->GetResidualBlocks(&ids);
    for (const ceres::ResidualBlockId id : ids) {
      std::vector<double*> blocks;
      warm->GetParameterBlocksForResidualBlock(id, &blocks);
      ASSERT_EQ(blocks.size(), 2U);
      EXPECT_EQ(blocks[0], theta.data());
    }
    // Its cost is those segments' measurement rows in the fit's layout.
    ceres::Problem full;
    sp.AddResidualBlocks(&full, theta.data(), states.data(),
                         JacobianMode::kSensitivity, nullptr,
                         /*separate_continuity=*/true);
    std::vector<ceres::ResidualBlockId> all;
    full.GetResidualBlocks(&all);
    double expected = 0;
    for (const ceres::ResidualBlockId id : all) {
      std::vector<double*> blocks;
      full.GetParameterBlocksForResidualBlock(id, &blocks);
      const auto j = (blocks[1] - states.data()) / 4;
      if (blocks.size() != 2 || j % 3 != 0) continue;
      double cost = 0;
      ASSERT_TRUE(
          full.EvaluateResidualBlock(id, true, &cost, nullptr, nullptr));
      expected += cost;
    }
    double cost = 0;
    ASSERT_TRUE(warm->Evaluate(ceres::Problem::EvaluateOptions(), &cost,
                               nullptr, nullptr, nullptr));
    // The same integrations, summed in another order.
    EXPECT_NEAR(cost, expected, 1e-12 * expected) << compress;
  }
}

// A 4 s log in 40 segments: with at least 10 segments kept the warm-up
// takes every 4th. The two warm-ups take different paths; the stopping
// rule leaves each within sqrt(2 decrease_tolerance) = 0.32 std of the
// optimum and its final Gauss-Newton step much closer (0.02 std), so the
// estimates agree within 0.1 std.
TEST(WarmUp, AFitThroughEveryFourthSegmentEndsWhereTheFullWarmUpEnds) {
  const Log log = testing::WornRigLog(4.0, 11);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.staged_segment_stride = 1;
  const IdentifySummary every = Identify(Parameters(), log, o);
  o.staged_segment_stride = 4;
  o.staged_min_segments = 10;
  const IdentifySummary fourth = Identify(Parameters(), log, o);
  ASSERT_EQ(every.termination, IdentifyTermination::kConverged)
      << every.BriefReport();
  ASSERT_EQ(fourth.termination, IdentifyTermination::kConverged)
      << fourth.BriefReport();
  // The cost at the start is the whole problem's, as with the full
  // warm-up (up to the integration's own noise; the warm-up's cost would
  // be about a quarter of it).
  EXPECT_NEAR(fourth.initial_cost, every.initial_cost,
              1e-4 * every.initial_cost);
  ASSERT_EQ(fourth.estimates.size(), every.estimates.size());
  for (std::size_t i = 0; i < every.estimates.size(); ++i) {
    const ParameterEstimate& a = every.estimates[i];
    const ParameterEstimate& b = fourth.estimates[i];
    EXPECT_LT(std::abs(b.estimate - a.estimate), 0.1 * a.std) << i;
    EXPECT_NEAR(b.std, a.std, 0.01 * a.std) << i;
  }
}

}  // namespace
}  // namespace hsd
