// The fit's block layout with the continuity rows in residual blocks of
// their own (ShootingProblem::AddResidualBlocks with separate_continuity):
// the same residuals and Jacobian entries, bit for bit, as the joined
// segment blocks, with one integration per segment.
#include <ceres/cost_function.h>
#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "identify_test_util.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

// The residuals and the Jacobian over (theta, z_0, ..., z_{m-1}) of a
// layout, its rows in the joined order (each segment's measurement rows,
// then its continuity rows).
struct Evaluated {
  std::vector<double> residuals;
  std::vector<std::vector<double>> rows;  // dense Jacobian rows
  long integrations = 0;
};

class Layouts {
 public:
  Layouts()
      : log_(testing::WornRigLog(0.6, 71)),
        shooting_(Parameters(), log_,
                  MakeFreeParameters(Parameters(), DefaultFreeParameters(), {},
                                     nullptr),
                  testing::GivenNoiseOptions()) {}

  const internal::ShootingProblem& shooting() const { return shooting_; }

  // At (theta, states); residuals only when !jacobian.
  Evaluated Evaluate(bool separate, std::vector<double> theta,
                     std::vector<double> states, bool jacobian,
                     int threads) const {
    internal::ShootingCounters counters;
    ceres::Problem cp;
    shooting_.AddResidualBlocks(&cp, theta.data(), states.data(),
                                JacobianMode::kSensitivity, &counters,
                                separate);
    ceres::Problem::EvaluateOptions eo;
    eo.num_threads = threads;
    eo.parameter_blocks.push_back(theta.data());
    for (int j = 0; j < shooting_.num_segments(); ++j) {
      eo.parameter_blocks.push_back(states.data() + 4 * j);
    }
    double cost = 0;
    std::vector<double> r;
    ceres::CRSMatrix crs;
    EXPECT_TRUE(cp.Evaluate(eo, &cost, &r, nullptr, jacobian ? &crs : nullptr));
    Evaluated out;
    out.integrations = counters.integrations;
    std::vector<int> order;  // evaluated row of each joined-order row
    const int m = shooting_.num_segments();
    const int nc = static_cast<int>(shooting_.channels().size());
    int at = 0, measured_rows = 0;
    for (int j = 0; j < m; ++j) {
      const auto [k0, k1] = shooting_.segment(j);
      measured_rows += ((shooting_.joined(j) ? k1 : k1 + 1) - k0) * nc;
    }
    int continuity_at = measured_rows;
    for (int j = 0; j < m; ++j) {
      const auto [k0, k1] = shooting_.segment(j);
      const int n = ((shooting_.joined(j) ? k1 : k1 + 1) - k0) * nc;
      for (int i = 0; i < n; ++i) order.push_back(at++);
      if (!shooting_.joined(j)) continue;
      for (int s = 0; s < 4; ++s) {
        order.push_back(separate ? continuity_at++ : at++);
      }
    }
    EXPECT_EQ(order.size(), r.size());
    for (int row : order) {
      out.residuals.push_back(r[static_cast<std::size_t>(row)]);
      if (!jacobian) continue;
      std::vector<double> dense(static_cast<std::size_t>(crs.num_cols), 0.0);
      for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) {
        dense[static_cast<std::size_t>(crs.cols[i])] = crs.values[i];
      }
      out.rows.push_back(std::move(dense));
    }
    return out;
  }

 private:
  Log log_;
  internal::ShootingProblem shooting_;
};

// Off the optimum, with continuity defects: the start point and states
// moved by a fraction of their scale.
void Perturb(std::vector<double>* states) {
  for (std::size_t i = 0; i < states->size(); ++i) {
    (*states)[i] += 0.01 * static_cast<double>(i % 5);
  }
}

TEST(SeparateContinuity, GivesTheJoinedResidualsAndJacobianBitForBit) {
  const Layouts l;
  ASSERT_GT(l.shooting().num_segments(), 3);
  std::vector<double> theta = l.shooting().StartTheta();
  std::vector<double> states = l.shooting().StartStates();
  Perturb(&states);
  const int m = l.shooting().num_segments();
  for (bool jacobian : {false, true}) {
    for (int threads : {1, 2}) {
      const Evaluated joined = l.Evaluate(false, theta, states, jacobian, 1);
      const Evaluated separate =
          l.Evaluate(true, theta, states, jacobian, threads);
      EXPECT_EQ(separate.residuals, joined.residuals)
          << "jacobian " << jacobian << ", " << threads << " threads";
      EXPECT_EQ(separate.rows, joined.rows)
          << "jacobian " << jacobian << ", " << threads << " threads";
      // Each continuity block takes its segment's integration.
      EXPECT_EQ(separate.integrations, m);
      EXPECT_EQ(joined.integrations, m);
    }
  }
}

// A continuity block evaluated at a point its segment's block has not
// integrated (or in the other mode) integrates the segment itself.
TEST(SeparateContinuity, AContinuityBlockAloneIntegratesItsSegment) {
  const Layouts l;
  const internal::ShootingProblem& sp = l.shooting();
  std::vector<double> theta = sp.StartTheta();
  std::vector<double> states = sp.StartStates();
  Perturb(&states);
  ASSERT_TRUE(sp.joined(1));
  auto [segment, continuity] =
      sp.SeparateSegmentCostFunctions(1, /*counters=*/nullptr);
  ASSERT_NE(continuity, nullptr);
  auto joined = sp.SegmentCostFunction(1, JacobianMode::kSensitivity, nullptr);
  const int nt = sp.num_theta();
  const int rows = joined->num_residuals();
  const double* p[] = {theta.data(), states.data() + 4, states.data() + 8};
  std::vector<double> r(static_cast<std::size_t>(rows));
  std::vector<double> jt(static_cast<std::size_t>(rows * nt)),
      jz(static_cast<std::size_t>(rows * 4)),
      jn(static_cast<std::size_t>(rows * 4));
  double* jj[] = {jt.data(), jz.data(), jn.data()};
  ASSERT_TRUE(joined->Evaluate(p, r.data(), jj));
  double rc[4], ct[4 * 32], cz[16], cn[16];
  ASSERT_LE(nt, 32);
  double* jc[] = {ct, cz, cn};
  // Jacobian mode first (nothing integrated yet), then residuals only after
  // a Jacobian evaluation of the segment's block at the same point.
  ASSERT_TRUE(continuity->Evaluate(p, rc, jc));
  const int first = rows - 4;
  for (int s = 0; s < 4; ++s) {
    EXPECT_EQ(rc[s], r[static_cast<std::size_t>(first + s)]) << s;
    for (int c = 0; c < nt; ++c) {
      EXPECT_EQ(ct[s * nt + c],
                jt[static_cast<std::size_t>((first + s) * nt + c)]);
    }
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(cz[s * 4 + c],
                jz[static_cast<std::size_t>((first + s) * 4 + c)]);
      EXPECT_EQ(cn[s * 4 + c],
                jn[static_cast<std::size_t>((first + s) * 4 + c)]);
    }
  }
  std::vector<double> ro(static_cast<std::size_t>(rows));
  ASSERT_TRUE(joined->Evaluate(p, ro.data(), nullptr));
  std::vector<double> rs(static_cast<std::size_t>(segment->num_residuals()));
  std::vector<double> st(rs.size() * static_cast<std::size_t>(nt)),
      sz(rs.size() * 4);
  double* sj[] = {st.data(), sz.data()};
  ASSERT_TRUE(segment->Evaluate(p, rs.data(), sj));
  ASSERT_TRUE(continuity->Evaluate(p, rc, nullptr));
  for (int s = 0; s < 4; ++s) {
    EXPECT_EQ(rc[s], ro[static_cast<std::size_t>(first + s)]) << s;
  }
  // The residual-only integration ends elsewhere than the Jacobian one (it
  // steps without the sensitivities in the error test): the block did not
  // take the segment's Jacobian-mode end state.
  EXPECT_NE(ro[static_cast<std::size_t>(first)],
            r[static_cast<std::size_t>(first)]);
}

}  // namespace
}  // namespace hsd
