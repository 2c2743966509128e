// The re-seeding of open segment joints after a fit (joint_repair.h), on a
// noiseless log of the worn rig at its true parameters: re-seeding the
// data-started segments (whose velocities, from local fits of x_p, open
// some joints) chains them into closed joints; a segment state then moved
// into a wrong place opens the joint before it, and re-seeding puts it back
// at the end of the segment before, which closes its own joint too.
#include "joint_repair.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "identify_test_util.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

using internal::ReseedOpenJoints;
using internal::ShootingProblem;

TEST(ReseedOpenJoints, MovesOnlyTheSegmentBehindAnOpenJointBack) {
  const Parameters truth = testing::WornRigTruth();
  const Log log = testing::WornRigLog(0.6);  // no noise: six segments
  const IdentifyOptions o = testing::GivenNoiseOptions();
  const ShootingProblem sp(
      truth, log,
      MakeFreeParameters(truth, DefaultFreeParameters(), {}, nullptr), o);
  ASSERT_EQ(sp.num_segments(), 6);
  const std::vector<double> theta = sp.StartTheta();
  const std::vector<double> data = sp.StartStates();

  std::vector<double> chained = data;
  EXPECT_GT(
      ReseedOpenJoints(sp, theta.data(), o.continuity_weight, 2, &chained), 0);
  std::vector<double> states = chained;
  EXPECT_EQ(ReseedOpenJoints(sp, theta.data(), o.continuity_weight, 2, &states),
            0);
  EXPECT_EQ(states, chained);

  // Segment 3 (0.3 s) moved by 100 state scales in x_p and p2 and with its
  // velocity reversed: a start the segment's own residuals could settle in.
  states[4 * 3 + 0] += 100;
  states[4 * 3 + 1] = -states[4 * 3 + 1];
  states[4 * 3 + 3] -= 100;
  EXPECT_EQ(ReseedOpenJoints(sp, theta.data(), o.continuity_weight, 2, &states),
            1);
  for (int j = 0; j < sp.num_segments(); ++j) {
    for (int s = 0; s < 4; ++s) {
      const std::size_t i = static_cast<std::size_t>(4 * j + s);
      if (j != 3) {
        EXPECT_EQ(states[i], chained[i]) << "segment " << j << " state " << s;
      } else {
        // The end of segment 2: where the chained start was, up to the
        // defect of a closed joint.
        EXPECT_NEAR(states[i], chained[i], internal::kOpenJointDefect)
            << "state " << s;
      }
    }
  }
}

}  // namespace
}  // namespace hsd
