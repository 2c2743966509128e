// Step-response and whole-run figures against responses whose figures are
// known in closed form, sampled at 1 kHz like a closed-loop run.
#include "hsd/controller/step_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <string>

#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"
#include "options_test_util.h"
#include "test_util.h"

namespace hsd {
namespace {

constexpr double kDt = 1e-3;

// The unit step response of w^2 / (s^2 + 2 zeta w s + w^2).
double SecondOrder(double tau, double zeta, double w) {
  if (tau <= 0) return 0;
  const double wd = w * std::sqrt(1 - zeta * zeta);
  return 1 - std::exp(-zeta * w * tau) *
                 (std::cos(wd * tau) +
                  zeta / std::sqrt(1 - zeta * zeta) * std::sin(wd * tau));
}

// The root of f in [a, b] (f(a), f(b) of opposite signs) to 1e-13.
double Bisect(const std::function<double(double)>& f, double a, double b) {
  double fa = f(a);
  for (int i = 0; i < 200 && b - a > 1e-13; ++i) {
    const double m = 0.5 * (a + b);
    const double fm = f(m);
    if ((fm > 0) == (fa > 0)) {
      a = m;
      fa = fm;
    } else {
      b = m;
    }
  }
  return 0.5 * (a + b);
}

struct Sampled {
  std::vector<double> t, y;
};

Sampled SampleStep(double t0, double from, double to, double zeta, double w,
                   double t_end) {
  Sampled s;
  const auto n = static_cast<int>(std::lround(t_end / kDt));
  for (int k = 0; k <= n; ++k) {
    const double t = k * kDt;
    s.t.push_back(t);
    s.y.push_back(from + (to - from) * SecondOrder(t - t0, zeta, w));
  }
  return s;
}

void CheckSecondOrder(double from, double to) {
  const double zeta = 0.5, w = 20, t0 = 0.1, t_end = 1.0;
  const Sampled s = SampleStep(t0, from, to, zeta, w, t_end);
  const ReferenceStep step{t0, from, to, t_end};
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, step);

  // By hand: z rises monotonically up to its first peak at pi / w_d, where
  // it overshoots by exp(-pi zeta / sqrt(1 - zeta^2)).
  const double wd = w * std::sqrt(1 - zeta * zeta);
  const double t_peak = std::numbers::pi / wd;
  auto z = [&](double tau) { return SecondOrder(tau, zeta, w); };
  const double t10 = Bisect([&](double x) { return z(x) - 0.1; }, 0, t_peak);
  const double t90 = Bisect([&](double x) { return z(x) - 0.9; }, 0, t_peak);
  const double overshoot =
      100 * std::exp(-std::numbers::pi * zeta / std::sqrt(1 - zeta * zeta));
  // The last exit from the 2 % band: scan back on a 1 us grid, bisect.
  double hi = t_end - t0;
  while (std::abs(z(hi) - 1) <= 0.02) hi -= 1e-6;
  const double t_settle = Bisect(
      [&](double x) { return std::abs(z(x) - 1) - 0.02; }, hi, hi + 1e-6);

  // Linear interpolation between 1 ms samples misplaces a crossing by
  // about z'' dt^2 / (8 z'): below 1e-5 s for w = 20 rad/s.
  EXPECT_NEAR(m.rise_time, t90 - t10, 2e-5);
  EXPECT_NEAR(m.settling_time, t_settle, 2e-5);
  // The sampled peak lies within dt / 2 of the true one: z'' (dt/2)^2 / 2
  // = 5e-5, i.e. 0.005 percentage points.
  EXPECT_NEAR(m.overshoot, overshoot, 0.01);
  EXPECT_NEAR(m.steady_state_error, (to - from) * (1 - z(t_end - t0)),
              1e-12 * std::abs(to - from));
  EXPECT_TRUE(m.settled());
}

TEST(StepMetrics, SecondOrderStepUp) { CheckSecondOrder(0.02, 0.07); }

TEST(StepMetrics, SecondOrderStepDown) { CheckSecondOrder(0.12, 0.07); }

TEST(StepMetrics, SlowResponseIsNotSettledAndHasNoRiseTime) {
  // First order with a 1 s time constant judged over 0.5 s: 39 % of the
  // step at most.
  Sampled s;
  for (int k = 0; k <= 500; ++k) {
    s.t.push_back(k * kDt);
    s.y.push_back(0.05 + 0.01 * (1 - std::exp(-k * kDt / 1.0)));
  }
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, {0.0, 0.05, 0.06, 0.5});
  EXPECT_TRUE(std::isnan(m.rise_time));
  EXPECT_TRUE(std::isinf(m.settling_time));
  EXPECT_FALSE(m.settled());
  EXPECT_EQ(m.overshoot, 0.0);
  EXPECT_NEAR(m.steady_state_error, 0.01 * std::exp(-0.5), 1e-15);
}

// The reference of spec over a run of duration [s].
std::unique_ptr<SpecSignal> Reference(const std::string& spec,
                                      double duration) {
  SignalContext ctx;
  ctx.duration = duration;
  return ParseSignalSpec(spec, ctx);
}

ClosedLoopTrajectory MakeTrajectory(const std::function<double(double)>& y,
                                    double t_end) {
  ClosedLoopTrajectory tr;
  const auto n = static_cast<int>(std::lround(t_end / kDt));
  for (int k = 0; k <= n; ++k) {
    const double t = k * kDt;
    State x{};
    x[kXp] = y(t);
    tr.plant.t.push_back(t);
    tr.plant.x.push_back(x);
    tr.plant.u.push_back(0.0);
    tr.plant.accel.push_back(0.0);
    tr.x_ref.push_back(0.0);
    tr.force.push_back(0.0);
    tr.saturated.push_back(false);
  }
  return tr;
}

TEST(RunMetrics, FirstOrderErrorIntegrals) {
  // e(t) = A exp(-t / tau) after a step at t = 0: by hand
  //   ITAE = A [tau^2 - exp(-T/tau) (tau T + tau^2)],
  //   ISE  = A^2 tau / 2 (1 - exp(-2 T / tau)).
  const double a = 0.05, tau = 0.05, t_end = 1.0;
  const auto ref = Reference("step:amplitude=0.05,offset=0.05", t_end);
  ClosedLoopTrajectory tr = MakeTrajectory(
      [&](double t) { return 0.1 - a * std::exp(-t / tau); }, t_end);
  for (int k = 0; k < 100; ++k) tr.saturated[k] = true;
  tr.saturated.back() = true;  // the last row holds no interval
  tr.plant.u[10] = 2.5;
  tr.plant.u[500] = -7.5;
  const RunMetrics m = ComputeRunMetrics(tr, *ref);
  const double itae =
      a * (tau * tau - std::exp(-t_end / tau) * (tau * t_end + tau * tau));
  const double ise = a * a * tau / 2 * (1 - std::exp(-2 * t_end / tau));
  // Trapezoidal rule at dt / tau = 0.02: relative error near
  // (dt / tau)^2 / 12 = 3e-5.
  EXPECT_NEAR(m.itae, itae, 2e-4 * itae);
  EXPECT_NEAR(m.rms_error, std::sqrt(ise / t_end),
              2e-4 * std::sqrt(ise / t_end));
  EXPECT_DOUBLE_EQ(m.peak_u, 7.5);
  EXPECT_DOUBLE_EQ(m.saturated_fraction, 0.1);  // 100 of 1000 intervals
  EXPECT_DOUBLE_EQ(m.duration, 1.0);
}

TEST(RunMetrics, JumpBetweenSamplesIsIntegratedExactly) {
  // A constant output and a 20 mm jump at 0.1005 s, half-way between two
  // samples: |e| is 0 before and 0.02 after, so ITAE = 0.02 (T^2 - t_s^2)
  // / 2 and ISE = 0.02^2 (T - t_s) exactly; a trapezoid across the jump
  // would be off by 0.01 * 0.1 * dt.
  const auto ref =
      Reference("step:amplitude=0.02,offset=0.05,start=0.1005", 1.0);
  const ClosedLoopTrajectory tr =
      MakeTrajectory([](double) { return 0.05; }, 1.0);
  const RunMetrics m = ComputeRunMetrics(tr, *ref);
  const double ts = 0.1005;
  EXPECT_NEAR(m.itae, 0.02 * (1 - ts * ts) / 2, 1e-12);
  EXPECT_NEAR(m.rms_error, std::sqrt(0.02 * 0.02 * (1 - ts)), 1e-12);
}

TEST(StepItae, IsTheSameWhenTheStepHappensLaterAndOneForStandingStill) {
  // The same first-order response to a 50 mm step at 0.2 s and at 0.6 s
  // (and back down 0.4 s later):
  // with time from the step its ITAE is A [tau^2 - exp(-W/tau) (tau W +
  // tau^2)] (W the window) for either, while the whole-run ITAE, time from
  // 0, grows with the step's time.
  const double a = 0.05, tau = 0.05, t_end = 1.4, window = 0.4;
  auto at = [&](double ts) {
    SignalContext ctx;
    ctx.duration = t_end;
    const std::string spec = "steps:times=" + FormatNumber(ts) + ";" +
                             FormatNumber(ts + window) +
                             ",levels=0.1;0.05,initial=0.05";
    const auto ref = ParseSignalSpec(spec, ctx);
    const ClosedLoopTrajectory tr = MakeTrajectory(
        [&](double t) {
          if (t < ts) return 0.05;
          if (t < ts + window) return 0.1 - a * std::exp(-(t - ts) / tau);
          // Back down as a first-order response too, from where it is.
          const double top = 0.1 - a * std::exp(-window / tau);
          return 0.05 + (top - 0.05) * std::exp(-(t - ts - window) / tau);
        },
        t_end);
    return std::make_pair(MeasureClosedLoop(tr, *ref),
                          ComputeRunMetrics(tr, *ref));
  };
  const auto [early, early_run] = at(0.2);
  const auto [late, late_run] = at(0.6);
  ASSERT_EQ(early.steps.size(), 2u);
  ASSERT_EQ(late.steps.size(), 2u);
  const double expected =
      a * (tau * tau - std::exp(-window / tau) * (tau * window + tau * tau));
  // The trapezoidal rule at dt / tau = 0.02 (see FirstOrderErrorIntegrals);
  // the two agree to rounding, the grids being the same relative to the
  // step.
  EXPECT_NEAR(early.steps[0].itae, expected, 2e-4 * expected);
  EXPECT_NEAR(late.steps[0].itae, early.steps[0].itae,
              1e-9 * early.steps[0].itae);
  EXPECT_GT(late_run.itae, 1.5 * early_run.itae);
  // Standing still at 50 mm costs A W^2 / 2 in the window, and the ratio
  // is the same too.
  EXPECT_NEAR(early.steps[0].still_itae, a * window * window / 2, 1e-12);
  EXPECT_NEAR(late.steps[0].still_itae, a * window * window / 2, 1e-12);
  EXPECT_NEAR(late.steps[0].normalized_itae(), early.steps[0].normalized_itae(),
              1e-9);

  // A piston that never moves scores exactly 1 on the first step.
  SignalContext ctx;
  ctx.duration = t_end;
  const auto ref =
      ParseSignalSpec("steps:times=0.2,levels=0.1,initial=0.05", ctx);
  const ClosedLoopFigures still = MeasureClosedLoop(
      MakeTrajectory([](double) { return 0.05; }, t_end), *ref);
  ASSERT_EQ(still.steps.size(), 1u);
  EXPECT_NEAR(still.steps[0].normalized_itae(), 1.0, 1e-12);
}

TEST(ReferenceSteps, FromBreakpointsAndTheInitialPosition) {
  const auto ref = Reference(
      "steps:times=0;0.3;0.5;0.6,levels=0.1;0.08;0.08;0.12,initial=0.05", 1.0);
  const auto steps = FindReferenceSteps(*ref, 0.05, 1.0);
  ASSERT_EQ(steps.size(), 3u);  // 0.5 s repeats 0.08: no step
  EXPECT_EQ(steps[0].time, 0.0);
  EXPECT_EQ(steps[0].from, 0.05);
  EXPECT_EQ(steps[0].to, 0.1);
  EXPECT_EQ(steps[0].end, 0.3);
  EXPECT_EQ(steps[1].time, 0.3);
  EXPECT_EQ(steps[1].from, 0.1);
  EXPECT_EQ(steps[1].to, 0.08);
  EXPECT_EQ(steps[1].end, 0.6);
  EXPECT_EQ(steps[2].time, 0.6);
  EXPECT_EQ(steps[2].to, 0.12);
  EXPECT_EQ(steps[2].end, 1.0);
  // Starting at the reference: no step at t = 0.
  EXPECT_EQ(FindReferenceSteps(*ref, 0.1, 1.0).size(), 2u);
  // A sine has no jumps (its start is continuous at offset).
  const auto sine = Reference("sine:amplitude=0.01,offset=0.1", 1.0);
  EXPECT_TRUE(FindReferenceSteps(*sine, 0.1, 1.0).empty());
}

TEST(StepMetrics, RejectsAStepWithoutAmplitude) {
  const std::vector<double> t = {0, 1}, y = {0, 0};
  try {
    ComputeStepMetrics(t, y, {0, 0.1, 0.1, 1});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "step metrics: the step has no amplitude");
  }
  const std::vector<double> y3 = {0, 0, 0};
  EXPECT_THROW(ComputeStepMetrics(t, y3, {0, 0, 1, 1}), std::invalid_argument);
}

// The hold of a step {0, 0.05 -> 0.1, end 2 s}: its tail is [1, 2) s, the
// 1000 samples k = 1000 ... 1999.
constexpr ReferenceStep kHoldStep{0.0, 0.05, 0.1, 2.0};

struct HoldSamples {
  std::vector<double> t, y, u;
};

HoldSamples SampleHold(const std::function<double(double)>& y,
                       const std::function<double(double)>& u) {
  HoldSamples s;
  for (int k = 0; k <= 2000; ++k) {
    const double t = k * kDt;
    s.t.push_back(t);
    s.y.push_back(y(t));
    s.u.push_back(u(t));
  }
  return s;
}

TEST(HoldMetrics, SustainedSineIsALimitCycleWithItsAmplitudeAndFrequency) {
  // x = 0.1 + A sin(2 pi f t) and u = U sin(2 pi f (t - 0.01)): u crosses
  // zero at t = 0.01 + k / (2 f), ten times in [1, 2) (k = 10 ... 19).
  const double a = 2e-4, f = 4.8, u0 = 0.5;
  const double w = 2 * std::numbers::pi * f;
  const HoldSamples s =
      SampleHold([&](double t) { return 0.1 + a * std::sin(w * t); },
                 [&](double t) { return u0 * std::sin(w * (t - 0.01)); });
  const HoldMetrics h = ComputeHoldMetrics(s.t, s.y, s.u, kHoldStep);
  EXPECT_DOUBLE_EQ(h.start, 1.0);
  EXPECT_DOUBLE_EQ(h.end, 2.0);
  // The samples nearest each crest lie within dt / 2 of it, so each
  // extreme falls short by at most A (1 - cos(pi f dt)) = 1.14e-4 A.
  EXPECT_LE(h.peak_to_peak, 2 * a);
  EXPECT_NEAR(h.peak_to_peak, 2 * a, 2 * 1.2e-4 * a);
  EXPECT_EQ(h.sign_changes, 10);
  EXPECT_TRUE(h.limit_cycle);
  // Each reversal is timed at the first sample past its crossing (the
  // dead band delays all alike), so the 9 half periods between the first
  // and the last, 0.9375 s, are known to one sample: 1.1e-3 relative.
  EXPECT_NEAR(h.frequency, f, 1.1e-3 * f);
}

TEST(HoldMetrics, TheDeadBandIgnoresNoiseAndNyquistChatterIsACycle) {
  // u alternating +-0.5 mV around zero, inside the 1 mV dead band: no
  // reversal at all.
  int k = 0;
  const HoldSamples quiet =
      SampleHold([](double) { return 0.1; },
                 [&](double) { return (k++ % 2 == 0 ? 1 : -1) * 0.5e-3; });
  HoldMetrics h = ComputeHoldMetrics(quiet.t, quiet.y, quiet.u, kHoldStep);
  EXPECT_EQ(h.sign_changes, 0);
  EXPECT_FALSE(h.limit_cycle);
  EXPECT_TRUE(std::isnan(h.frequency));
  EXPECT_EQ(h.peak_to_peak, 0.0);
  // +-2 mV, outside it: each of the 999 sample-to-sample steps in the
  // tail reverses, a perfectly regular cycle at half the sample rate.
  k = 0;
  const HoldSamples chatter =
      SampleHold([](double) { return 0.1; },
                 [&](double) { return (k++ % 2 == 0 ? 1 : -1) * 2e-3; });
  h = ComputeHoldMetrics(chatter.t, chatter.y, chatter.u, kHoldStep);
  EXPECT_EQ(h.sign_changes, 999);
  EXPECT_TRUE(h.limit_cycle);
  EXPECT_NEAR(h.frequency, 500.0, 1e-9);
  // A wider dead band silences it again.
  HoldOptions wide;
  wide.u_dead_band = 5e-3;
  EXPECT_EQ(ComputeHoldMetrics(chatter.t, chatter.y, chatter.u, kHoldStep, wide)
                .sign_changes,
            0);
}

TEST(HoldMetrics, IrregularReversalsAndACreepAreNoLimitCycle) {
  // A chirp from 2 to 12 Hz over the tail: its full periods shrink from
  // 0.5 s to 0.08 s, far from regular.
  const auto chirp = [](double t) {
    const double tau = t - 1.0;
    return std::sin(2 * std::numbers::pi * (2 * tau + 5 * tau * tau));
  };
  const HoldSamples c = SampleHold([](double) { return 0.1; }, chirp);
  HoldMetrics h = ComputeHoldMetrics(c.t, c.y, c.u, kHoldStep);
  EXPECT_GE(h.sign_changes, 12);
  EXPECT_FALSE(h.limit_cycle);
  EXPECT_TRUE(std::isnan(h.frequency));
  // A creep towards the target with a positive, decaying output: the
  // whole motion is peak-to-peak, no reversal.
  const auto creep = [](double t) {
    return 0.1 - 1e-4 * std::exp(-(t - 1.0) / 0.3);
  };
  const HoldSamples m =
      SampleHold(creep, [](double t) { return 0.5 * std::exp(-t / 0.3); });
  h = ComputeHoldMetrics(m.t, m.y, m.u, kHoldStep);
  EXPECT_DOUBLE_EQ(h.peak_to_peak, creep(1.999) - creep(1.0));
  EXPECT_EQ(h.sign_changes, 0);
  EXPECT_FALSE(h.limit_cycle);
}

TEST(HoldMetrics, TheTailStartsAtItsFractionAndStopsBeforeTheNextStep) {
  HoldSamples s =
      SampleHold([](double) { return 0.1; }, [](double) { return 0.0; });
  s.y[999] = 1.0;   // t = 0.999 s, before the tail
  s.y[2000] = 1.0;  // t = 2 s, the next step's first sample
  EXPECT_EQ(ComputeHoldMetrics(s.t, s.y, s.u, kHoldStep).peak_to_peak, 0.0);
  s.y[1000] = 1.0;  // t = 1 s, the tail's first sample
  EXPECT_EQ(ComputeHoldMetrics(s.t, s.y, s.u, kHoldStep).peak_to_peak, 0.9);
  HoldOptions last_tenth;
  last_tenth.tail_fraction = 0.1;
  const HoldMetrics h =
      ComputeHoldMetrics(s.t, s.y, s.u, kHoldStep, last_tenth);
  EXPECT_DOUBLE_EQ(h.start, 1.8);
  EXPECT_EQ(h.peak_to_peak, 0.0);
}

TEST(HoldMetrics, MeasureClosedLoopFillsEveryStep) {
  const auto ref = Reference("steps:times=0,levels=0.1,initial=0.05", 2.0);
  const double a = 1e-4, w = 2 * std::numbers::pi * 4.8;
  ClosedLoopTrajectory tr = MakeTrajectory(
      [&](double t) { return t < 0.5 ? 0.05 : 0.1 + a * std::sin(w * t); },
      2.0);
  for (std::size_t k = 0; k < tr.plant.t.size(); ++k) {
    tr.plant.u[k] = std::sin(w * (tr.plant.t[k] - 0.01));
  }
  const ClosedLoopFigures f = MeasureClosedLoop(tr, *ref);
  ASSERT_EQ(f.steps.size(), 1u);
  EXPECT_TRUE(f.steps[0].hold.limit_cycle);
  EXPECT_EQ(f.steps[0].hold.sign_changes, 10);
  EXPECT_NEAR(f.steps[0].hold.peak_to_peak, 2 * a, 2 * 1.2e-4 * a);
}

TEST(HoldMetrics, RejectsMismatchedSamplesAndBadOptions) {
  const std::vector<double> t = {0, 1}, y = {0, 0}, u = {0};
  EXPECT_EQ(testing::ThrownMessage<std::invalid_argument>(
                [&] { ComputeHoldMetrics(t, y, u, kHoldStep); }, "none"),
            "hold metrics: t, y and u differ in length");
  EXPECT_EQ(testing::InvalidBecause(&HoldOptions::tail_fraction, 0),
            "hold tail_fraction must be in (0, 1]");
  EXPECT_EQ(testing::InvalidBecause(&HoldOptions::u_dead_band, -1),
            "hold u_dead_band must be a non-negative number of V");
  EXPECT_EQ(testing::InvalidBecause(&HoldOptions::min_cycle_sign_changes, 2),
            "hold min_cycle_sign_changes must be >= 3");
  std::string error;
  EXPECT_TRUE(HoldOptions().IsValid(&error));
}

}  // namespace
}  // namespace hsd
