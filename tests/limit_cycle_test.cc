// Limit cycles in closed loop, with known truth: a PI position loop that
// settles on a plant without dry friction hunts in a stick-slip cycle when
// the same plant has it. Verification must flag the cycle with its
// amplitude and frequency, the requirement must catch it, and the tuner's
// hold term must be zero for the settling loop, positive for the cycling
// one, and move the optimum to a design that comes to rest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "hsd/controller/pid.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/verification.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kStep = "steps:times=0,levels=0.1,initial=0.05";

// kp 200 V/m, ki 2000 V/(m s): linearly stable on the nominal drive.
GainSet HuntingPi() {
  PidGains g;
  g.kp = 200;
  g.ki = 2000;
  return g.ToGainSet();
}

// The nominal drive with dry friction (Coulomb and breakaway) of f N each.
Parameters WithDryFriction(double f) {
  Parameters p;
  p.Set(Param::kCoulombFriction, f);
  p.Set(Param::kStictionFriction, f);
  return p;
}

VerificationRun RunPi(const Parameters& plant, double duration) {
  SignalContext context;
  context.duration = duration;
  const auto ref = ParseSignalSpec(kStep, context);
  VerificationOptions o;
  o.duration = duration;
  return RunVerification(plant, plant, HuntingPi(), *ref, o);
}

// The truth from the trace itself, late in a long run where the cycle is
// stationary: x_p's peak-to-peak over [t0, t1), and the frequency of its
// upward crossings of its mean there (the position, not u, so that it
// does not share the metric's reversal detection).
struct CycleTruth {
  double peak_to_peak = 0;
  double frequency = 0;
};

CycleTruth TruthOf(const ClosedLoopTrajectory& tr, double t0, double t1) {
  std::vector<double> t, x;
  for (std::size_t k = 0; k < tr.plant.t.size(); ++k) {
    if (tr.plant.t[k] >= t0 && tr.plant.t[k] < t1) {
      t.push_back(tr.plant.t[k]);
      x.push_back(tr.plant.x[k][kXp]);
    }
  }
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  const double mid = 0.5 * (*lo + *hi);
  std::vector<double> up;
  for (std::size_t k = 1; k < x.size(); ++k) {
    if (x[k - 1] < mid && x[k] >= mid) up.push_back(t[k]);
  }
  CycleTruth c;
  c.peak_to_peak = *hi - *lo;
  if (up.size() >= 2) {
    c.frequency = static_cast<double>(up.size() - 1) / (up.back() - up.front());
  }
  return c;
}

TEST(LimitCycle, PiLoopSettlesWithoutDryFriction) {
  const VerificationRun run = RunPi(WithDryFriction(0), 3.0);
  ASSERT_TRUE(run.simulation.ok()) << run.simulation.message;
  ASSERT_EQ(run.figures.steps.size(), 1u);
  const HoldMetrics& h = run.figures.steps[0].hold;
  EXPECT_FALSE(h.limit_cycle);
  EXPECT_TRUE(std::isnan(h.frequency));
  // Measured: 10 um over [1.5, 3) s, decaying by 40 times a second.
  EXPECT_LT(h.peak_to_peak, 5e-5);
  const DesignFigures f = SummarizeRuns(100, std::span(&run, 1));
  EXPECT_FALSE(f.limit_cycle);
  Requirements r;
  r.max_overshoot = r.settling_time = r.saturation_fraction = kInf;
  EXPECT_TRUE(Violations(r, f).empty());
}

TEST(LimitCycle, StickSlipIsFlaggedWithItsAmplitudeAndFrequency) {
  const Parameters plant = WithDryFriction(500);
  // The truth: 3 s to 8 s of a longer run of the same loop. The cycle is
  // stationary: its peak-to-peak over [2, 3) s and [7, 8) s agree to
  // 0.3 %, so the hold's tail [1.5, 3) s of a 3 s run must show it to 1 %.
  const VerificationRun long_run = RunPi(plant, 8.0);
  ASSERT_TRUE(long_run.simulation.ok()) << long_run.simulation.message;
  const CycleTruth truth = TruthOf(long_run.trajectory, 3.0, 8.0);
  ASSERT_GT(truth.peak_to_peak, 6e-4);
  ASSERT_GT(truth.frequency, 2.5);

  const VerificationRun run = RunPi(plant, 3.0);
  ASSERT_TRUE(run.simulation.ok()) << run.simulation.message;
  ASSERT_EQ(run.figures.steps.size(), 1u);
  const HoldMetrics& h = run.figures.steps[0].hold;
  EXPECT_DOUBLE_EQ(h.start, 1.5);
  EXPECT_TRUE(h.limit_cycle);
  EXPECT_NEAR(h.peak_to_peak, truth.peak_to_peak, 0.01 * truth.peak_to_peak);
  // The u reversals are timed to one 1 ms sample over about four periods
  // (0.1 %); the position's crossings over 15 periods likewise.
  EXPECT_NEAR(h.frequency, truth.frequency, 0.01 * truth.frequency);
  // Two reversals a period over the 1.5 s tail, give or take the one at
  // either end.
  EXPECT_NEAR(h.sign_changes, 2 * 1.5 * truth.frequency, 1.0);

  // The design figures carry it, and the default requirement catches it.
  const DesignFigures f = SummarizeRuns(100, std::span(&run, 1));
  EXPECT_TRUE(f.limit_cycle);
  EXPECT_EQ(f.hold_peak_to_peak, h.peak_to_peak);
  EXPECT_EQ(f.hold_sign_changes, h.sign_changes);
  EXPECT_EQ(f.cycle_frequency, h.frequency);
  Requirements r;
  r.max_overshoot = r.settling_time = r.saturation_fraction = kInf;
  r.steady_state_error = 1e-2;
  const auto v = Violations(r, f);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].rfind("hold peak-to-peak 0.000", 0), 0u) << v[0];
  EXPECT_NE(v[0].find(" m > 5e-4 m"), std::string::npos) << v[0];
  r.max_hold_sign_changes = 2;
  EXPECT_EQ(
      Violations(r, f).back(),
      "hold sign changes of u " + std::to_string(h.sign_changes) + " > 2");
}

// Requirements that leave only the hold terms in the cost: the tuner
// evaluates the loop on its model, here the plant itself.
Requirements HoldOnly(double max_peak_to_peak) {
  Requirements r;
  r.max_overshoot = r.settling_time = r.steady_state_error =
      r.saturation_fraction = kInf;
  r.max_hold_peak_to_peak = max_peak_to_peak;
  r.masses = {};
  r.references = {kStep};
  r.duration = 3.0;
  return r;
}

TEST(LimitCycle, TheTunerPenalisesTheCycleAndNotTheSettlingLoop) {
  TunerOptions o;
  o.num_threads = 1;
  const Requirements with = HoldOnly(Requirements().max_hold_peak_to_peak);
  const Requirements without = HoldOnly(kInf);
  // Settles: the hold term is zero, the cost is the normalised ITAE to
  // the bit.
  const Parameters smooth = WithDryFriction(0);
  const DesignEvaluation s = EvaluateDesign(smooth, with, HuntingPi(), o);
  const DesignEvaluation s0 = EvaluateDesign(smooth, without, HuntingPi(), o);
  ASSERT_EQ(s.figures.size(), 1u);
  EXPECT_FALSE(s.figures[0].limit_cycle);
  EXPECT_EQ(s.cost, s0.cost);
  EXPECT_EQ(s.cost, s.figures[0].normalized_itae);
  EXPECT_TRUE(s.meets_requirements);
  // Cycles: S (1 + W v) with v the relative excess of the peak-to-peak
  // over its limit, plus the hard penalties of the cycle and of the missed
  // limit; without the limit only the cycle's.
  const Parameters sticky = WithDryFriction(500);
  const DesignEvaluation c = EvaluateDesign(sticky, with, HuntingPi(), o);
  const DesignEvaluation c0 = EvaluateDesign(sticky, without, HuntingPi(), o);
  ASSERT_EQ(c.figures.size(), 1u);
  const DesignFigures& f = c.figures[0];
  EXPECT_TRUE(f.limit_cycle);
  EXPECT_EQ(c0.cost, f.normalized_itae + kHardPenalty);
  const double limit = with.max_hold_peak_to_peak;
  const double v = (f.hold_peak_to_peak - limit) / limit;
  EXPECT_GT(v, 0.1);
  EXPECT_NEAR(
      c.cost,
      f.normalized_itae * (1 + with.penalty_weight * v) + 2 * kHardPenalty,
      1e-12 * c.cost);
  EXPECT_FALSE(c.meets_requirements);
  // The count of reversals is a term of its own once it has a limit.
  Requirements counted = without;
  counted.max_hold_sign_changes = 4;
  const DesignEvaluation n = EvaluateDesign(sticky, counted, HuntingPi(), o);
  EXPECT_NEAR(n.cost,
              f.normalized_itae * (1 + counted.penalty_weight *
                                           (f.hold_sign_changes - 4.0) / 4.0) +
                  2 * kHardPenalty,
              1e-12 * n.cost);
}

TEST(LimitCycle, TheTunerSteersAwayFromAHuntingDesign) {
  // ki alone, kp at 200 V/m, on the sticky drive: the lowest ITAE has an
  // integral gain that keeps the piston hunting; a hold limit moves the
  // optimum to a gentler one that comes to rest.
  Requirements r = HoldOnly(kInf);
  r.tune_k_i = true;
  r.bounds["kp"] = {200, 200};
  r.bounds["kd"] = {0, 0};
  r.bounds["ki"] = {100, 5000};
  TunerOptions o;
  o.controller = "pid";
  o.global_max_evaluations = 30;
  o.local_max_evaluations = 15;
  o.num_threads = 1;
  const Parameters sticky = WithDryFriction(500);
  const TuneSummary free = Tune(sticky, r, o);
  ASSERT_TRUE(free.ok()) << free.BriefReport();
  ASSERT_EQ(free.best.figures.size(), 1u);
  const DesignFigures& hunting = free.best.figures[0];
  // Under the normalised cost the best is still moving at the end of the
  // hold, more than the 0.1 mm limit below allows (measured: 0.11 mm, no
  // reversal of u over [1.5, 3) s).
  EXPECT_GT(hunting.hold_peak_to_peak, 1e-4);

  r.max_hold_peak_to_peak = 1e-4;
  const TuneSummary held = Tune(sticky, r, o);
  ASSERT_TRUE(held.ok()) << held.BriefReport();
  ASSERT_EQ(held.best.figures.size(), 1u);
  const DesignFigures& still = held.best.figures[0];
  EXPECT_TRUE(held.best.meets_requirements) << held.BriefReport();
  EXPECT_LE(still.hold_peak_to_peak, 1e-4);
  EXPECT_EQ(still.hold_sign_changes, 0);
  EXPECT_FALSE(still.limit_cycle);
  // Rest costs tracking: a lower integral gain, a higher ITAE.
  EXPECT_LT(PidGains::FromGainSet(held.best.gains).ki,
            PidGains::FromGainSet(free.best.gains).ki);
  EXPECT_GT(still.itae, hunting.itae);
}

}  // namespace
}  // namespace hsd
