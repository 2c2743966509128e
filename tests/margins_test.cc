// Stability margins of the linearised closed loop (margins.h) against the
// loops whose margins are known by hand and against the nonlinear loop,
// and the margins as requirements (requirements.h): read, checked by
// verify's Violations, penalised by the tuning cost.
#include "hsd/controller/margins.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <span>

#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/pid.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/tuning_cost.h"
#include "hsd/controller/verification.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"
#include "test_util.h"

namespace hsd {
namespace {

// The nominal drive with its spool's natural frequency times factor and
// the same static gain and damping ratio (c_s and K_e times factor^2, f_s
// times factor).
Parameters FasterSpool(double factor) {
  Parameters p;
  p.Set(Param::kSpringStiffness, p[Param::kSpringStiffness] * factor * factor);
  p.Set(Param::kForceGain, p[Param::kForceGain] * factor * factor);
  p.Set(Param::kSpoolDamping, p[Param::kSpoolDamping] * factor);
  return p;
}

TEST(Margins, TheOuterLoopOfAnIdealLoopHasTheCubicsGainMargin) {
  // With the spool and the hold ideal the law makes y''' = w exactly, so
  // broken at the position error the loop is k_s / (s^3 + a2 s^2 + a1 s)
  // (a0 = 0). Its phase is -180 deg where s^2 = -a1, and there |L_o| =
  // k_s / (a2 a1): the gain margin is a2 a1 / k_s, 9 for a triple pole.
  // A spool 1000 times faster than the nominal one (a lag 2 zeta / w_s of
  // 19 us) and a 10 us hold leave it within about 1 %, and a three times
  // faster spool closer still: the remainder goes with the lag.
  LinearizingGains g = TriplePoleGains(25.0);
  g.sample_time = 1e-5;
  const Parameters fast = FasterSpool(1000), faster = FasterSpool(3000);
  const LoopMargins m = ComputeMargins(fast, fast, g.ToGainSet());
  const LoopMargins m3 = ComputeMargins(faster, faster, g.ToGainSet());
  ASSERT_TRUE(m.ok) << m.message;
  ASSERT_TRUE(m3.ok) << m3.message;
  const double cubic = g.a2 * g.a1 / g.k_s;
  EXPECT_DOUBLE_EQ(cubic, 9.0);
  EXPECT_NEAR(m.gain_margin, cubic, 0.1);
  EXPECT_LT(std::abs(m3.gain_margin - cubic),
            0.5 * std::abs(m.gain_margin - cubic));
}

// The largest |x_p - x_ref| over [from, to) of a run.
double PeakError(const VerificationRun& run, double x_ref, double from,
                 double to) {
  double peak = 0;
  const auto& t = run.trajectory.plant.t;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] >= from && t[i] < to) {
      peak = std::max(peak, std::abs(run.trajectory.plant.x[i][kXp] - x_ref));
    }
  }
  return peak;
}

TEST(Margins, TheNonlinearLoopLosesStabilityAtTheGainMargin) {
  // On the nominal drive the spool (73 rad/s) is slower than the ideal
  // loop assumes and the law does not model it: its lag acts on the law's
  // cancellation of the hydraulic terms as well as on the feedback, so the
  // margin is not the cubic's 9. What it must be is the factor on k_s at
  // which the loop starts to oscillate: 5 % below it the oscillation after
  // a 1 mm step decays from one half second to the next, 5 % above it
  // grows. The dry friction, which the linearisation leaves out, is left
  // out of the plant, so that it does not stop a small oscillation.
  Parameters plant;
  plant.Set(Param::kCoulombFriction, 0.0);
  plant.Set(Param::kStictionFriction, 0.0);
  plant.Set(Param::kSealCoefficient, 0.0);
  const LinearizingGains g = TriplePoleGains(25.0);
  const LoopMargins m = ComputeMargins(plant, plant, g.ToGainSet());
  ASSERT_TRUE(m.ok) << m.message;
  EXPECT_GT(m.gain_margin, 9.0);
  EXPECT_TRUE(std::isfinite(m.delay_margin));
  EXPECT_GT(m.delay_margin, 0.0);
  // Broken at the valve input the law's inner (pressure and acceleration)
  // feedback sets the crossover, far above the outer loop's.
  EXPECT_GT(m.crossover, 25.0);

  SignalContext context;
  context.duration = 1.5;
  const auto step =
      ParseSignalSpec("steps:times=0.05,levels=0.051,initial=0.05", context);
  VerificationOptions vo;
  vo.duration = 1.5;
  auto growth = [&](double factor) {
    LinearizingGains k = g;
    k.k_s *= factor;
    const VerificationRun run = RunVerification(plant, plant, k, *step, vo);
    EXPECT_TRUE(run.simulation.ok()) << run.simulation.message;
    return PeakError(run, 0.051, 1.0, 1.5) / PeakError(run, 0.051, 0.5, 1.0);
  };
  EXPECT_LT(growth(0.95 * m.gain_margin), 1.0);
  EXPECT_GT(growth(1.05 * m.gain_margin), 1.0);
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

std::string ParseError(const std::string& text) {
  return testing::ThrownMessage(
      [&] { ParseRequirementsToml(text, "req.toml"); });
}

TEST(MarginRequirements, AreReadWithPinnedErrors) {
  const Requirements r = ParseRequirementsToml(
      "min_delay_margin = 2e-3\nmin_gain_margin = 2.5\n", "req.toml");
  EXPECT_EQ(r.min_delay_margin, 2e-3);
  EXPECT_EQ(r.min_gain_margin, 2.5);
  EXPECT_TRUE(r.BoundsMargins());
  EXPECT_FALSE(Requirements().BoundsMargins());
  EXPECT_EQ(ParseError("min_delay_margin = -1e-3\n"),
            "req.toml:1: 'min_delay_margin' = -1e-3 must be a finite number "
            "of s >= 0 (0: no bound)");
  EXPECT_EQ(ParseError("min_delay_margin = inf\n"),
            "req.toml:1: 'min_delay_margin' = inf must be a finite number of "
            "s >= 0 (0: no bound)");
  EXPECT_EQ(ParseError("max_overshoot = 5\nmin_gain_margin = 0.5\n"),
            "req.toml:2: 'min_gain_margin' = 0.5 must be 0 (no bound) or a "
            "finite factor >= 1");
  EXPECT_EQ(ParseError("min_gain_margin = nan\n"),
            "req.toml:1: 'min_gain_margin' = nan must be 0 (no bound) or a "
            "finite factor >= 1");
  EXPECT_EQ(ParseError("min_gain_margin = 'large'\n"),
            "req.toml:1: 'min_gain_margin' must be a number, not a string");
  EXPECT_EQ(ParseError("min_gain_margn = 2\n"),
            "req.toml:1: unknown requirement 'min_gain_margn' (did you mean "
            "'min_gain_margin'?)");
  Requirements bad;
  bad.min_gain_margin = 0.9;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_EQ(error,
            "'min_gain_margin' = 0.9 must be 0 (no bound) or a finite factor "
            ">= 1");
}

// Requirements on the margins alone: the default triple pole limit-cycles
// against the nominal drive's dry friction, so it misses the step and
// hold limits, which are switched off here.
Requirements MarginsOnly() {
  Requirements r;
  r.max_overshoot = r.settling_time = r.steady_state_error =
      r.saturation_fraction = r.max_hold_peak_to_peak =
          std::numeric_limits<double>::infinity();
  r.masses = {};
  return r;
}

// The default triple-pole design at 100 kg on the nominal drive, its
// figures over the default reference with its margins.
DesignFigures DefaultDesignFigures(const Requirements& r) {
  const Parameters model;
  const LinearizingGains g = TriplePoleGains(25.0);
  SignalContext context;
  context.duration = r.duration;
  const auto ref =
      ParseSignalSpec(DefaultReferences(model, r.duration).front(), context);
  VerificationOptions vo;
  vo.duration = r.duration;
  const VerificationRun run = RunVerification(model, model, g, *ref, vo);
  DesignFigures f = SummarizeRuns(100, std::span(&run, 1));
  AddMargins(model, model, g.ToGainSet(), &f);
  return f;
}

TEST(MarginRequirements, VerifyNamesTheMissedMarginAndTuneCostsIt) {
  const Parameters model;
  const LoopMargins m =
      ComputeMargins(model, model, TriplePoleGains(25.0).ToGainSet());
  ASSERT_TRUE(m.ok) << m.message;
  Requirements loose = MarginsOnly();
  const DesignFigures f = DefaultDesignFigures(loose);
  EXPECT_EQ(f.gain_margin, m.gain_margin);
  EXPECT_EQ(f.delay_margin, m.delay_margin);
  ASSERT_TRUE(Violations(loose, f).empty());

  // Bounds just below the design's margins are met at no cost; just above
  // they are missed, named, and cost the hard penalty plus W times the
  // relative shortfalls, as the other requirements.
  loose.min_gain_margin = 0.99 * m.gain_margin;
  loose.min_delay_margin = 0.99 * m.delay_margin;
  EXPECT_TRUE(Violations(loose, f).empty());
  const double base = DesignCost(MarginsOnly(), f);
  EXPECT_DOUBLE_EQ(DesignCost(loose, f), base);

  Requirements tight = MarginsOnly();
  tight.min_gain_margin = 1.1 * m.gain_margin;
  tight.min_delay_margin = 1.2 * m.delay_margin;
  const std::vector<std::string> v = Violations(tight, f);
  ASSERT_EQ(v.size(), 2u);
  char gm[64], dm[64];
  std::snprintf(dm, sizeof dm, "%.4g", m.delay_margin);
  std::snprintf(gm, sizeof gm, "%.4g", m.gain_margin);
  EXPECT_EQ(v[0], std::string("delay margin ") + dm + " s < " +
                      FormatNumber(tight.min_delay_margin) + " s");
  EXPECT_EQ(v[1], std::string("gain margin ") + gm + " < " +
                      FormatNumber(tight.min_gain_margin));
  const double s = f.normalized_itae;
  // base holds the hard penalty of the design's limit cycle.
  EXPECT_NEAR(
      DesignCost(tight, f),
      base + s * tight.penalty_weight * (0.2 / 1.2 + 0.1 / 1.1) + kHardPenalty,
      1e-9 * DesignCost(tight, f));
  // Not computable: missed, at the largest relative shortfall.
  DesignFigures unknown = f;
  unknown.gain_margin = std::numeric_limits<double>::quiet_NaN();
  Requirements only_gain = MarginsOnly();
  only_gain.min_gain_margin = 2;
  EXPECT_EQ(Violations(only_gain, unknown),
            (std::vector<std::string>{"gain margin n/a (limit 2)"}));
  EXPECT_DOUBLE_EQ(
      DesignCost(only_gain, unknown),
      base + s * only_gain.penalty_weight * kMaxViolation + kHardPenalty);
}

TEST(MarginRequirements, TheTunerComputesTheMarginsItIsAskedToBound) {
  const Parameters model;
  const GainSet g = TriplePoleGains(25.0).ToGainSet();
  const LoopMargins m = ComputeMargins(model, model, g);
  ASSERT_TRUE(m.ok) << m.message;
  Requirements r = MarginsOnly();
  TunerOptions o;
  o.num_threads = 2;
  const DesignEvaluation free = EvaluateDesign(model, r, g, o);
  ASSERT_EQ(free.figures.size(), 1u);
  ASSERT_TRUE(free.meets_requirements);
  EXPECT_TRUE(std::isnan(free.figures[0].gain_margin));  // not asked for
  r.min_gain_margin = 1.1 * m.gain_margin;
  const DesignEvaluation bounded = EvaluateDesign(model, r, g, o);
  ASSERT_EQ(bounded.figures.size(), 1u);
  EXPECT_EQ(bounded.figures[0].gain_margin, m.gain_margin);
  EXPECT_EQ(bounded.figures[0].delay_margin, m.delay_margin);
  EXPECT_FALSE(bounded.meets_requirements);
  EXPECT_GT(bounded.cost, free.cost + kHardPenalty);
}

TEST(MarginRequirements, VerifyReportsTheMissedMargin) {
  // The nominal drive and its own triple-pole gains at the requirement
  // masses, the margin the only requirement.
  Parameters at100;
  at100.Set(Param::kLoadMass, 100);
  const LoopMargins m =
      ComputeMargins(at100, Parameters(), TriplePoleGains(25.0).ToGainSet());
  ASSERT_TRUE(m.ok) << m.message;
  ASSERT_LT(m.gain_margin, 12.0);
  testing::TempDir dir;
  const std::string req = dir.Write(
      "req.toml",
      "max_overshoot = inf\nsettling_time = inf\nsteady_state_error = inf\n"
      "max_hold_peak_to_peak = inf\nmin_gain_margin = 12\n");
  const testing::CommandResult r = testing::RunHsd(
      "verify --quiet --plant " +
      testing::Quote(testing::SourcePath("datasets/nominal.toml")) +
      " --requirements " + testing::Quote(req));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  char gm[64];
  std::snprintf(gm, sizeof gm, "%.4g", m.gain_margin);
  EXPECT_NE(r.out.find("mass 100 kg: requirements of " + req +
                       "\n  [1] MISSED: gain margin " + gm + " < 12\n"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace hsd
