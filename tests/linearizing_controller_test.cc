// The linearising controller of docs/model.md section 4: f, g and a against the
// closed-form formulas, the law's composition (guard, saturation,
// anti-windup), the Routh-Hurwitz test, the ideal-spool closed loop against
// the third-order linear response, and the friction and load offsets.
#include "hsd/controller/linearizing_controller.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hsd/controller/verification.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

// docs/model.md section 4 written out by hand, independent of DriveModel, so
// that the controller (which differentiates DriveModel::Derivatives) and
// the document cannot drift apart.
struct ClosedForm {
  double f, g_pos, g_neg, a;
};

ClosedForm Section4(const Parameters& p, const State& x) {
  const double ps = p[Param::kSupplyPressure], pt = p[Param::kTankPressure];
  const double a1 = p[Param::kPistonArea];
  const double a2 = p[Param::kAreaRatio] * a1;
  const double v1 = p[Param::kDeadVolume1] + a1 * x[kXp];
  const double v2 = p[Param::kDeadVolume2] + a2 * (p[Param::kStroke] - x[kXp]);
  const double e = p[Param::kBulkModulus], m = p[Param::kLoadMass];
  const double kq = p[Param::kDischargeCoefficient] * std::numbers::pi *
                    p[Param::kSpoolDiameter] *
                    std::sqrt(2.0 / p[Param::kDensity]);
  const double peps = p[Param::kTransitionPressure];
  auto s = [&](double dp) {
    return dp / std::pow(dp * dp + peps * peps, 0.25);
  };
  const double fl = p[Param::kViscousFriction];
  const double qw1 = p[Param::kInternalLeakage] * (x[kP1] - x[kP2]);
  const double qw2 = p[Param::kExternalLeakage] * x[kP2];
  ClosedForm c;
  c.a = (a1 * x[kP1] - a2 * x[kP2] - fl * x[kVp] - p[Param::kLoadForce]) / m;
  c.f = e / m *
            (-x[kVp] * (a1 * a1 / v1 + a2 * a2 / v2) -
             qw1 * (a1 / v1 + a2 / v2) + a2 * qw2 / v2) -
        fl * c.a / m;
  c.g_pos = e * kq / m * (a1 * s(ps - x[kP1]) / v1 + a2 * s(x[kP2] - pt) / v2);
  c.g_neg = e * kq / m * (a1 * s(x[kP1] - pt) / v1 + a2 * s(ps - x[kP2]) / v2);
  return c;
}

TEST(LinearizingController, FAndGEqualTheClosedFormOfModelMd) {
  Parameters p;
  // Leakage two decades up and a load force make every term of f count.
  p.Set(Param::kInternalLeakage, 1e-10);
  p.Set(Param::kExternalLeakage, 1e-11);
  p.Set(Param::kLoadForce, 300.0);
  p.Set(Param::kLoadMass, 60.0);
  p.Set(Param::kTankPressure, 2e5);
  const LinearizingController c(p, LinearizingGains{});
  const State states[] = {
      {0.07, 0.12, 2.5e6, 3.1e6, 3e-4, 0.01},
      {0.15, -0.3, 5.0e6, 1.2e6, -2e-4, 0.0},
      {0.01, 0.0, 7.9e6, 3e5, 0.0, 0.0},  // near p_s and p_t
      {0.19, 0.02, 1e6, 6e6, 1e-5, -0.02},
  };
  for (const State& x : states) {
    const Linearization lin = c.Linearize(x);
    const ClosedForm cf = Section4(p, x);
    // Both sides are a few floating-point operations on the same values;
    // 1e-10 relative leaves room for the difference quotient of g only.
    EXPECT_NEAR(lin.f, cf.f, 1e-10 * std::abs(cf.f)) << x[kXp];
    EXPECT_NEAR(lin.g_pos, cf.g_pos, 1e-10 * std::abs(cf.g_pos)) << x[kXp];
    EXPECT_NEAR(lin.g_neg, cf.g_neg, 1e-10 * std::abs(cf.g_neg)) << x[kXp];
    EXPECT_NEAR(lin.accel, cf.a, 1e-10 * std::abs(cf.a)) << x[kXp];
  }
}

TEST(LinearizingController, ComposesTheLawWithGuardSaturationAndAntiWindup) {
  const Parameters p;
  // g is about 3e7 1/s^3 at mid-stroke, so k_s = 1e6 saturates the valve
  // at a 0.1 m error and asks for a small opening at 0.1 mm.
  LinearizingGains g;
  g.a0 = 2.0;
  g.k_s = 1e6;
  g.k_i = 5000.0;
  LinearizingController c(p, g);
  c.Reset();
  const double u_per_xs =
      p[Param::kSpringStiffness] / (0.3 * p[Param::kForceGain]);
  // At rest with the chamber forces balanced.
  const State x = {0.08, 0.0, 2.8e6, 2.8e6 / p[Param::kAreaRatio], 0, 0};
  const Linearization lin = c.Linearize(x);
  // A 0.1 mm error: far from saturation.
  const double r = 0.0801;
  const double w =
      -g.a0 * x[kXp] - g.a1 * x[kVp] - g.a2 * lin.accel + g.k_s * (r - x[kXp]);
  const double num = w - lin.f;
  const double expected = num / (num >= 0 ? lin.g_pos : lin.g_neg) * u_per_xs;
  ASSERT_LT(std::abs(expected), p[Param::kMaxVoltage]);
  EXPECT_NEAR(c.Update(0, x, r), expected, 1e-12 * std::abs(expected));
  EXPECT_FALSE(c.Saturated());
  EXPECT_NEAR(c.integral(), 1e-4 * g.sample_time, 1e-18);
  // The next update adds k_i times the integral to w.
  const double w2 = w + g.k_i * c.integral();
  const double expected2 =
      (w2 - lin.f) / (w2 - lin.f >= 0 ? lin.g_pos : lin.g_neg) * u_per_xs;
  EXPECT_NEAR(c.Update(1e-3, x, r), expected2, 1e-12 * std::abs(expected2));

  // A 0.1 m error saturates: u is clamped and the integral holds still.
  const double before = c.integral();
  EXPECT_DOUBLE_EQ(c.Update(2e-3, x, 0.18), p[Param::kMaxVoltage]);
  EXPECT_TRUE(c.Saturated());
  EXPECT_EQ(c.integral(), before);
  EXPECT_DOUBLE_EQ(c.Update(3e-3, x, -0.02), -p[Param::kMaxVoltage]);
  c.Reset();
  EXPECT_EQ(c.integral(), 0.0);

  // At p1 = p_s and p2 = p_t both metering edges of an opening see no
  // pressure drop: g+ = 0 and the guard g_min sets the opening.
  // a2 almost 0 keeps the held chamber force out of w, so that w - f > 0
  // and the opening branch (g+) is the one taken.
  LinearizingGains guarded = g;
  guarded.a1 = 1;
  guarded.a2 = 1e-6;
  guarded.k_s = 1e4;
  guarded.k_i = 0;
  guarded.g_min = 1e9;
  LinearizingController cg(p, guarded);
  const State edge = {
      0.1, 0.0, p[Param::kSupplyPressure], p[Param::kTankPressure], 0, 0};
  const Linearization le = cg.Linearize(edge);
  EXPECT_EQ(le.g_pos, 0.0);
  const double we =
      -guarded.a0 * 0.1 - guarded.a2 * le.accel + guarded.k_s * (0.1001 - 0.1);
  ASSERT_GT(we - le.f, 0.0);
  const double ue = (we - le.f) / guarded.g_min * u_per_xs;
  EXPECT_NEAR(cg.Update(0, edge, 0.1001), ue, 1e-12 * std::abs(ue));
}

TEST(LinearizingController, RouthHurwitzConditions) {
  std::string why;
  EXPECT_TRUE(IsHurwitz(TriplePoleGains(25), &why));
  EXPECT_TRUE(IsHurwitz(LinearizingGains{}, &why));  // the table defaults
  LinearizingGains g;
  g.a1 = 100;
  g.a2 = 20;
  g.k_s = 2000;  // a2 a1 = 2000 = a0 + k_s: on the stability boundary
  EXPECT_FALSE(IsHurwitz(g, &why));
  EXPECT_EQ(why, "a2 a1 = 2000 is not > a0 + k_s = 2000");
  g.k_s = 1999;
  EXPECT_TRUE(IsHurwitz(g, &why));
  g.a0 = -1999;
  EXPECT_FALSE(IsHurwitz(g, &why));
  EXPECT_EQ(why, "a0 + k_s = 0 is not > 0");
  // With k_i the quartic s^4 + 75 s^3 + 1875 s^2 + 15625 s + k_i: stable
  // for k_i < (75 * 1875 * 15625 - 15625^2) / 75^2 = 347222.2.
  LinearizingGains q;
  q.k_i = 347000;
  EXPECT_TRUE(IsHurwitz(q, &why));
  q.k_i = 347300;
  EXPECT_FALSE(IsHurwitz(q, &why));
  EXPECT_EQ(why,
            "with k_i > 0, a2 a1 (a0 + k_s) = 2197265625 is not > (a0 + "
            "k_s)^2 + a2^2 k_i = 2197703125");
}

TEST(LinearizingController, RejectsGainsOutsideTheirRange) {
  LinearizingGains g;
  g.a1 = -1;
  std::string error;
  EXPECT_FALSE(g.IsValid(&error));
  EXPECT_EQ(error,
            "'controller.a1' = -1 is outside its allowed range (0, inf) "
            "[1/s^2]");
  try {
    LinearizingController c(Parameters(), g);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "invalid controller gains: " + error);
  }
}

// Plant and model without dry friction, with a saturation limit that is
// never reached: the linearisation is then exact up to sampling.
Parameters ExactLinearisablePlant() {
  Parameters p;
  p.Set(Param::kCoulombFriction, 0.0);
  p.Set(Param::kStictionFriction, 0.0);
  p.Set(Param::kSealCoefficient, 0.0);
  p.Set(Param::kMaxVoltage, 1e6);
  return p;
}

TEST(LinearizingController, IdealSpoolStepIsTheThirdOrderLinearResponse) {
  const Parameters p = ExactLinearisablePlant();
  const double lambda = 20;
  LinearizingGains g = TriplePoleGains(lambda);
  // Between samples the held opening meets a changing f(x): the hydraulic
  // stiffness (omega_h^2 = 2.5e4 1/s^2) acts for T_s / 2 on average, a
  // relative error of about omega_h^2 T_s / (2 a2) = 2 % at 1 ms but
  // 0.02 % at 10 us. So the check runs at 10 us, where sampling cannot
  // reach the 1 % bound.
  g.sample_time = 1e-5;
  VerificationOptions o;
  o.duration = 0.5;
  o.simulator.ideal_spool = true;
  const double x0 = p[Param::kInitialPosition];
  const double amplitude = 0.05;
  SignalContext ctx;
  ctx.duration = o.duration;
  const auto ref = ParseSignalSpec("step:amplitude=0.05,offset=0.05", ctx);
  const VerificationRun run = RunVerification(p, p, g, *ref, o);
  ASSERT_TRUE(run.simulation.ok()) << run.simulation.message;
  const auto& tr = run.trajectory;
  ASSERT_EQ(tr.plant.t.size(), 50001u);
  double worst = 0;
  for (std::size_t k = 0; k < tr.plant.t.size(); ++k) {
    // y''' + 3 l y'' + 3 l^2 y' + l^3 y = l^3 x_ref from rest: the step
    // response of a triple pole.
    const double lt = lambda * tr.plant.t[k];
    const double linear =
        x0 + amplitude * (1 - std::exp(-lt) * (1 + lt + 0.5 * lt * lt));
    worst = std::max(worst, std::abs(tr.plant.x[k][kXp] - linear));
  }
  // Measured 0.1 % of the step.
  EXPECT_LT(worst, 0.01 * amplitude);
}

TEST(LinearizingController, FrictionLeavesTheOffsetOfModelMdWithoutIntegral) {
  // The nominal plant with its dry friction; the law treats it as a
  // disturbance. A triple pole at -25 rad/s stops the 50 mm step short by
  // millimetres.
  const Parameters p;
  const LinearizingGains g = TriplePoleGains(25);
  VerificationOptions o;
  o.duration = 1.5;
  SignalContext ctx;
  ctx.duration = o.duration;
  const auto ref = ParseSignalSpec("step:amplitude=0.05,offset=0.05", ctx);
  const VerificationRun run = RunVerification(p, p, g, *ref, o);
  ASSERT_TRUE(run.simulation.ok()) << run.simulation.message;
  const State& x = run.trajectory.plant.x.back();
  const double e = 0.1 - x[kXp];
  const double m = p[Param::kLoadMass];
  const double held = p[Param::kPistonArea] * x[kP1] - p.RodArea() * x[kP2];
  // docs/model.md: a2 (A1 p1 - A2 p2) / (m_p k_s). The smoothed friction sign
  // lets the piston creep (here about 1 mm/s), so the balance of the law
  // at y''' = y'' = 0 is k_s e = (a2 - f_l / m_p) a + a1 v_p, of which
  // docs/model.md's formula is the leading term.
  const double model_md = g.a2 * held / (m * g.k_s);
  const double balance =
      ((g.a2 - p[Param::kViscousFriction] / m) * held / m + g.a1 * x[kVp]) /
      g.k_s;
  EXPECT_GT(std::abs(e), 0.02 * 0.05);  // outside the 2 % band: real
  EXPECT_NEAR(e, balance, 0.02 * std::abs(balance));   // measured 0.4 %
  EXPECT_NEAR(e, model_md, 0.1 * std::abs(model_md));  // measured 6 %
  EXPECT_FALSE(run.figures.steps.at(0).settled());
}

TEST(LinearizingController, IntegralTermRemovesTheHeldForceOffset) {
  // A load force the controller's model does not know is held at rest by
  // A1 p1 - A2 p2 = F, the same way static friction is held in docs/model.md's
  // offset formula; unlike the smoothed friction it does not creep away,
  // so the offset is a true steady state. Ideal spool and no dry friction
  // keep the loop linear: poles at -20 rad/s (fourfold with k_i).
  Parameters plant = ExactLinearisablePlant();
  plant.Set(Param::kLoadForce, 500.0);
  const Parameters model = ExactLinearisablePlant();
  const double l = 20;
  LinearizingGains g;
  g.a0 = 0;
  g.a1 = 6 * l * l;
  g.a2 = 4 * l;
  g.k_s = 4 * l * l * l;
  g.k_i = 0;
  VerificationOptions o;
  o.duration = 1.0;
  o.simulator.ideal_spool = true;
  SignalContext ctx;
  ctx.duration = o.duration;
  const auto ref = ParseSignalSpec("step:amplitude=0.05,offset=0.05", ctx);

  const VerificationRun p_only = RunVerification(plant, model, g, *ref, o);
  ASSERT_TRUE(p_only.simulation.ok()) << p_only.simulation.message;
  const double m = plant[Param::kLoadMass];
  // k_s e = (a2 - f_l / m_p) F / m_p at rest (the viscous term of f sees
  // the acceleration the model wrongly infers).
  const double offset =
      (g.a2 - plant[Param::kViscousFriction] / m) * 500.0 / (m * g.k_s);
  const StepMetrics& s0 = p_only.figures.steps.at(0);
  EXPECT_NEAR(s0.steady_state_error, offset, 0.005 * offset);
  EXPECT_FALSE(s0.settled());

  g.k_i = l * l * l * l;
  ASSERT_TRUE(IsHurwitz(g, nullptr));
  const VerificationRun pi = RunVerification(plant, model, g, *ref, o);
  ASSERT_TRUE(pi.simulation.ok()) << pi.simulation.message;
  const StepMetrics& s1 = pi.figures.steps.at(0);
  // Four poles at -20 rad/s settle in well under the window (measured
  // 0.43 s); the error left is 5 um of the 11.7 mm offset.
  EXPECT_TRUE(s1.settled());
  EXPECT_LT(s1.settling_time, 0.6);
  EXPECT_LT(std::abs(s1.steady_state_error), 0.01 * offset);
}

}  // namespace
}  // namespace hsd
