// The sampled closed loop: the exact-spool held-input path against the
// six-state path that restarts at every sample, and the baseline PID.
#include "hsd/controller/closed_loop.h"

#include <gtest/gtest.h>

#include <cmath>

#include "hsd/controller/pid.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

ClosedLoopTrajectory RunPLoop(bool exact_spool, double rtol, double atol_scale,
                              SimulationSummary* summary) {
  const Parameters p;
  PidController c(PidGains{});
  ClosedLoopOptions o;
  o.duration = 1.0;
  o.simulator.rtol = rtol;
  o.simulator.exact_spool_hold = exact_spool;
  for (double& a : o.simulator.atol) a *= atol_scale;
  SignalContext ctx;
  ctx.duration = o.duration;
  const auto ref = ParseSignalSpec(
      "square:amplitude=0.02,frequency=1,offset=0.08,start=0.1", ctx);
  ClosedLoopTrajectory tr;
  *summary = RunClosedLoop(p, c, *ref, nullptr, o, &tr);
  return tr;
}

TEST(ClosedLoop, HeldInputPathEqualsRestartingSixStatePath) {
  SimulationSummary s1, s2;
  // Both at tight tolerances: they solve the same ZOH problem, so they
  // must agree to the integration error (~1e-9 m measured; the bound is
  // 100x below the 1 um position resolution of a rig).
  const auto a = RunPLoop(true, 1e-11, 1e-4, &s1);
  const auto b = RunPLoop(false, 1e-11, 1e-4, &s2);
  ASSERT_TRUE(s1.ok()) << s1.message;
  ASSERT_TRUE(s2.ok()) << s2.message;
  ASSERT_EQ(a.plant.t.size(), 1001u);
  ASSERT_EQ(a.plant.t.size(), b.plant.t.size());
  double ex = 0, ep = 0;
  for (std::size_t k = 0; k < a.plant.t.size(); ++k) {
    ex = std::max(ex, std::abs(a.plant.x[k][kXp] - b.plant.x[k][kXp]));
    ep = std::max(ep, std::abs(a.plant.x[k][kP1] - b.plant.x[k][kP1]));
  }
  EXPECT_LT(ex, 1e-8);
  EXPECT_LT(ep, 20.0);  // Pa, of a 1e6 Pa swing
  // The held path restarts once (at the start), the other at every sample.
  EXPECT_EQ(s1.restarts, 1);
  EXPECT_EQ(s2.restarts, 1000);
}

TEST(ClosedLoop, DefaultTolerancesTrackTheReferenceSolution) {
  SimulationSummary s_ref, s;
  const auto ref = RunPLoop(false, 1e-11, 1e-4, &s_ref);
  const auto a = RunPLoop(true, SimulatorOptions().rtol, 1.0, &s);
  double ex = 0;
  for (std::size_t k = 0; k < a.plant.t.size(); ++k) {
    ex = std::max(ex, std::abs(a.plant.x[k][kXp] - ref.plant.x[k][kXp]));
  }
  // Measured 0.7 um over 2 s; the sensor quantisation is 1 um.
  EXPECT_LT(ex, 2e-6);
}

TEST(ClosedLoop, PLoopSettlesAtTheReference) {
  SimulationSummary s;
  const auto a = RunPLoop(true, 1e-8, 0.1, &s);
  ASSERT_TRUE(s.ok());
  // At t = 0.55 s the reference has been 0.1 m for 0.45 s; the P loop has
  // no integrator, so what is left is the error that balances leakage and
  // friction with a small opening: well below 0.5 mm.
  const std::size_t k = 550;
  EXPECT_NEAR(a.plant.x[k][kXp], 0.1, 5e-4);
  EXPECT_DOUBLE_EQ(a.x_ref[k], 0.1);
}

TEST(Pid, SaturatesAndStopsIntegrating) {
  PidGains g;
  g.kp = 100;
  g.ki = 1000;
  g.u_max = 10;
  PidController c(g);
  c.Reset();
  State x{};
  x[kXp] = 0.0;
  // Error 0.5 m: kp e = 50 V, clamped to 10 V; the integrator must not
  // grow while saturated.
  EXPECT_DOUBLE_EQ(c.Update(0, x, 0.5), 10.0);
  EXPECT_TRUE(c.Saturated());
  x[kXp] = 0.5;
  EXPECT_DOUBLE_EQ(c.Update(0.001, x, 0.5), 0.0);
  EXPECT_FALSE(c.Saturated());
  // Small error: kp e + ki * integral, integral accumulating e T_s.
  x[kXp] = 0.49;
  EXPECT_NEAR(c.Update(0.002, x, 0.5), 100 * 0.01, 1e-12);
  EXPECT_NEAR(c.Update(0.003, x, 0.5), 100 * 0.01 + 1000 * 0.01 * 1e-3, 1e-12);
  EXPECT_THROW(PidController(PidGains{-1}), std::invalid_argument);
}

}  // namespace
}  // namespace hsd
