// Stability margins of the linearised closed loop (margins.h) against the
// loops whose margins are known by hand.
#include "hsd/controller/margins.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/pid.h"

namespace hsd {
namespace {

TEST(Margins, ALinearisedTriplePoleHasTheCubicsGainMargin) {
  // On its own model the linearising law leaves the outer loop k_s / (s^3
  // + a2 s^2 + a1 s); the cubic loses stability when k_s grows past a2 a1,
  // a margin of 9 for a triple pole; the spool's lag and the hold, which
  // the law does not know, move it (measured: 11.6).
  const Parameters model;
  const LinearizingGains g = TriplePoleGains(25.0);
  const LoopMargins m = ComputeMargins(model, model, g.ToGainSet());
  ASSERT_TRUE(m.ok) << m.message;
  EXPECT_GT(m.gain_margin, 6.0);
  EXPECT_LT(m.gain_margin, 14.0);
  EXPECT_GT(m.delay_margin, 0.0);
  EXPECT_TRUE(std::isfinite(m.delay_margin));
  // Broken at the valve input the law's inner (pressure and acceleration)
  // feedback sets the crossover, far above the outer loop's.
  EXPECT_GT(m.crossover, 25.0);
}

TEST(Margins, APLoopOnTheIntegratingDriveHasNinetyDegrees) {
  // kp 10 V/m on a drive of about 0.08 m/s per V: an integrator loop
  // crossing near 0.8 rad/s with nearly 90 deg, a delay margin near
  // (pi / 2) / 0.8 = 2 s.
  PidGains g;
  g.kp = 10;
  const Parameters model;
  const LoopMargins m = ComputeMargins(model, model, g.ToGainSet());
  ASSERT_TRUE(m.ok) << m.message;
  EXPECT_GT(m.crossover, 0.4);
  EXPECT_LT(m.crossover, 1.6);
  EXPECT_GT(m.phase_margin, 80.0);
  EXPECT_NEAR(m.delay_margin,
              m.phase_margin * std::numbers::pi / 180 / m.crossover, 1e-9);
}

}  // namespace
}  // namespace hsd
