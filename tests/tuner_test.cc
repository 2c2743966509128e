// The tuner (NLopt over the nonlinear closed loop), its cost, and the files
// around it: req.toml and gains.toml.
#include "hsd/controller/tuner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "hsd/controller/gains_file.h"
#include "hsd/controller/pid.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/verification.h"
#include "hsd/model/signal_spec.h"
#include "test_util.h"
#include "tuner_test_util.h"

namespace hsd {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  return testing::ThrownMessage<std::exception>(f, "no exception");
}

double WorstItae(const DesignEvaluation& e) {
  double w = 0;
  for (const DesignFigures& f : e.figures) w = std::max(w, f.itae);
  return w;
}

TEST(Tuner, NonHurwitzCandidateIsRejectedWithoutSimulating) {
  LinearizingGains g;
  g.a1 = 100;
  g.a2 = 20;
  g.k_s = 5000;  // a2 a1 = 2000 < k_s
  const DesignEvaluation e = EvaluateDesign(Parameters(), Requirements(),
                                            g.ToGainSet(), TunerOptions());
  EXPECT_FALSE(e.hurwitz);
  EXPECT_EQ(e.unstable_reason, "a2 a1 = 2000 is not > a0 + k_s = 5000");
  EXPECT_EQ(e.cost, kUnstableCost);
  EXPECT_TRUE(e.figures.empty());  // nothing was simulated
  EXPECT_FALSE(e.meets_requirements);
}

TEST(Tuner, FailedSimulationScoresAsInfeasibleAndNeverAborts) {
  TunerOptions o;
  // Two internal steps per sample interval are too few for CVODES, so
  // every closed loop fails.
  o.simulator.max_steps = 2;
  o.global_max_evaluations = 20;
  o.local_max_evaluations = 10;
  Requirements r;
  r.duration = 0.2;
  const DesignEvaluation e =
      EvaluateDesign(Parameters(), r, LinearizingGains().ToGainSet(), o);
  EXPECT_TRUE(e.hurwitz);
  EXPECT_EQ(e.cost, kFailedCost);
  ASSERT_EQ(e.figures.size(), 3u);
  for (const DesignFigures& f : e.figures) {
    EXPECT_FALSE(f.simulated);
    EXPECT_FALSE(f.failure.empty());
  }
  const TuneSummary s = Tune(Parameters(), r, o);
  EXPECT_EQ(s.termination, TuneTermination::kNoStableDesign);
  EXPECT_FALSE(s.ok());
  ASSERT_FALSE(s.best.figures.empty());
  EXPECT_EQ(s.message,
            "no candidate simulated without failure; the best "
            "candidate's: " +
                s.best.figures[0].failure);
  EXPECT_EQ(s.failed_simulations + s.rejected_unstable, s.evaluations);
}

TEST(TuningCost, StandingStillRanksBelowEveryMovingDesign) {
  // PID designs on the nominal drive, 0.6 s of the default reference (up
  // 50 mm, back at 0.3 s): kp 0 never moves; the others span sluggish
  // (kp 10 V/m, which does not reach 90 % in 0.3 s), good and ringing
  // ones.
  Requirements r;
  r.masses = {};
  r.duration = 0.6;
  TunerOptions o;
  o.controller = "pid";
  o.num_threads = 2;
  auto evaluate = [&](double kp, double kd, double ki) {
    PidGains g;
    g.kp = kp;
    g.kd = kd;
    g.ki = ki;
    return EvaluateDesign(Parameters(), r, g.ToGainSet(), o);
  };
  const DesignEvaluation still = evaluate(0, 0, 0);
  ASSERT_EQ(still.figures.size(), 1u);
  const DesignFigures& f = still.figures[0];
  EXPECT_EQ(f.unreached_steps, 1);
  // No better than standing still on the first step (but for the creep of
  // a closed valve against the leakage); on the second, back to where it
  // stands, it is perfect.
  EXPECT_NEAR(f.normalized_itae, 1.0, 0.01);
  EXPECT_NEAR(f.unreached_shortfall, 1.0, 0.01);
  EXPECT_GT(still.cost, ReachedCostBound(r, f.steps));
  int reached = 0;
  for (const auto& [kp, kd, ki] :
       std::vector<std::array<double, 3>>{{10, 0, 0},
                                          {50, 0, 0},
                                          {200, 0, 0},
                                          {1000, 0, 0},
                                          {3000, 0, 0},
                                          {200, 5, 0},
                                          {500, 0, 5000}}) {
    const DesignEvaluation e = evaluate(kp, kd, ki);
    ASSERT_EQ(e.figures.size(), 1u);
    EXPECT_LT(e.cost, still.cost) << "kp " << kp << " kd " << kd;
    EXPECT_LT(e.figures[0].unreached_shortfall, f.unreached_shortfall);
    if (e.figures[0].unreached_steps == 0) {
      ++reached;
      EXPECT_LE(e.cost, ReachedCostBound(r, e.figures[0].steps));
    }
  }
  EXPECT_GE(reached, 5);
}

TEST(TuningCost, CvarIsTheMeanOfTheWorstFraction) {
  EXPECT_EQ(RiskOf({1, 5, 3, 2}, 1.0), 5.0);
  EXPECT_EQ(RiskOf({1, 5, 3, 2}, 0.5), 4.0);    // 5 and 3
  EXPECT_EQ(RiskOf({1, 5, 3, 2}, 0.01), 2.75);  // all four
  // 0.9 of 10 plants: the worst one, not two, whatever the rounding.
  EXPECT_EQ(RiskOf({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 0.9), 10.0);
  EXPECT_EQ(RiskOf({}, 1.0), 0.0);
}

TEST(Tuner, TunedGainsMeetTheirRequirementsOnEveryMassAndBeatTriplePoles) {
  const Parameters model;
  Requirements r;  // the defaults: 5 %, 0.25 s, 0.5 mm, 0.2; 20, 100, 125 kg
  const TunerOptions o = testing::SmallTuneBudget(2);
  const TuneSummary s = Tune(model, r, o);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  EXPECT_EQ(s.global.algorithm, "GN_DIRECT_L");
  EXPECT_EQ(s.local.algorithm, "LN_BOBYQA");
  EXPECT_GE(s.global.result_code, 1) << s.global.result;
  EXPECT_GE(s.local.result_code, 1) << s.local.result;
  EXPECT_EQ(s.evaluations, 1 + s.global.evaluations + s.local.evaluations);
  EXPECT_LE(s.global.evaluations, o.global_max_evaluations + 10);
  EXPECT_LT(s.best.cost, s.initial.cost);
  EXPECT_TRUE(s.best.meets_requirements) << s.BriefReport();
  const LinearizingGains g = LinearizingGains::FromGainSet(s.best.gains);
  EXPECT_EQ(g.a0, 0.0);  // fixed by the default bounds
  EXPECT_EQ(g.k_i, 0.0);
  EXPECT_TRUE(IsHurwitz(g, nullptr));

  // Verified independently of the tuner's bookkeeping: one closed loop per
  // mass, the plant at that mass, the controller on the model as it is.
  const auto refs = ReferenceSet(r, model);
  ASSERT_EQ(refs.size(), 1u);
  SignalContext ctx;
  ctx.duration = r.duration;
  const auto ref = ParseSignalSpec(refs[0], ctx);
  VerificationOptions vo;
  vo.duration = r.duration;
  double worst_itae = 0;
  for (const double m : DesignMasses(r, model)) {
    Parameters plant = model;
    plant.Set(Param::kLoadMass, m);
    const VerificationRun run = RunVerification(plant, model, g, *ref, vo);
    ASSERT_TRUE(run.simulation.ok()) << run.simulation.message;
    ASSERT_EQ(run.figures.steps.size(), 2u);
    const DesignFigures f = SummarizeRuns(m, std::span(&run, 1));
    const auto v = Violations(r, f);
    EXPECT_TRUE(v.empty()) << m << " kg: " << v.front();
    worst_itae = std::max(worst_itae, f.itae);
  }
  EXPECT_DOUBLE_EQ(worst_itae, WorstItae(s.best));

  // The pole-placement baseline: a triple pole at -lambda, the best lambda
  // of a scan over the bounds (k_s = lambda^3 <= 1e6), on the same
  // worst-case ITAE. Measured: lambda = 95, 2.28e-3 m s^2 (and 24 %
  // overshoot) against 1.63e-3 for the tuned gains.
  double best_triple = std::numeric_limits<double>::infinity();
  for (double lambda = 10; lambda <= 100; lambda += 5) {
    const DesignEvaluation e =
        EvaluateDesign(model, r, TriplePoleGains(lambda).ToGainSet(), o);
    ASSERT_TRUE(e.hurwitz);
    best_triple = std::min(best_triple, WorstItae(e));
  }
  EXPECT_LT(worst_itae, 0.9 * best_triple);
}

TEST(Tuner, TunesA0AndKiWithinTheirBounds) {
  Requirements r;
  r.tune_k_i = true;
  r.bounds["a0"] = {-10.0, 10.0};
  r.bounds["k_i"] = {100.0, 1e5};
  r.masses = {};  // the model's mass only
  r.duration = 0.6;
  TunerOptions o;
  o.global_max_evaluations = 80;
  o.local_max_evaluations = 40;
  const TuneSummary s = Tune(Parameters(), r, o);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  const LinearizingGains g = LinearizingGains::FromGainSet(s.best.gains);
  EXPECT_GE(g.a0, -10.0);
  EXPECT_LE(g.a0, 10.0);
  EXPECT_GE(g.k_i, 100.0);
  EXPECT_LE(g.k_i, 1e5);
  EXPECT_LT(s.best.cost, s.initial.cost);
  ASSERT_EQ(s.best.figures.size(), 1u);
  EXPECT_EQ(s.best.figures[0].mass, 100.0);
}

TEST(Tuner, RejectsInvalidOptions) {
  TunerOptions o;
  o.global_max_time = 0;
  EXPECT_EQ(ErrorOf([&] { Tune(Parameters(), Requirements(), o); }),
            "invalid tuner options: global_max_time must be a positive "
            "number of s");
  Requirements r;
  r.bounds["a1"] = {1e5, 50};
  EXPECT_EQ(ErrorOf([&] { Tune(Parameters(), r, TunerOptions()); }),
            "invalid requirements: 'bounds.a1': lower bound 1e5 is above "
            "upper bound 50");
}

TEST(Requirements, ReadsEveryKey) {
  const Requirements r = ParseRequirementsToml(
      "max_overshoot = 2\n"
      "settling_time = 0.4\n"
      "steady_state_error = 1e-4\n"
      "saturation_fraction = inf\n"
      "max_hold_peak_to_peak = 2e-4\n"
      "max_hold_sign_changes = 6\n"
      "masses = [30, 90.5]\n"
      "references = ['steps:times=0;0.5,levels=0.08;0.06,initial=0.05']\n"
      "duration = 1.2\n"
      "tune_k_i = true\n"
      "penalty_weight = 10\n"
      "[bounds]\n"
      "a0 = [-1.0, 1.0]\n"
      "k_s = [1e3, 1e5]\n",
      "req.toml");
  EXPECT_EQ(r.max_overshoot, 2.0);
  EXPECT_EQ(r.settling_time, 0.4);
  EXPECT_EQ(r.steady_state_error, 1e-4);
  EXPECT_TRUE(std::isinf(r.saturation_fraction));
  EXPECT_EQ(r.max_hold_peak_to_peak, 2e-4);
  EXPECT_EQ(r.max_hold_sign_changes, 6.0);
  EXPECT_EQ(r.masses, (std::vector<double>{30.0, 90.5}));
  ASSERT_EQ(r.references.size(), 1u);
  EXPECT_EQ(r.duration, 1.2);
  EXPECT_TRUE(r.tune_k_i);
  EXPECT_EQ(r.penalty_weight, 10.0);
  const auto row = [](std::size_t i) { return ControllerSectionTable()[i]; };
  EXPECT_EQ(SearchBounds(r, row(kRowA0)).lower, -1.0);
  EXPECT_EQ(SearchBounds(r, row(kRowKs)).upper, 1e5);
  EXPECT_EQ(r.bounds.count("a1"), 0u);
  EXPECT_EQ(SearchBounds(r, row(kRowA1)).lower, 50.0);  // the row's default
  EXPECT_EQ(DesignMasses(r, Parameters()),
            (std::vector<double>{30.0, 90.5, 100.0}));
}

TEST(Requirements, ErrorsNameFileLineAndKey) {
  auto parse = [](const std::string& text) {
    return ErrorOf([&] { ParseRequirementsToml(text, "req.toml"); });
  };
  EXPECT_EQ(parse("max_overshoot = 5\nmax_overshot = 3\n"),
            "req.toml:2: unknown requirement 'max_overshot' (did you mean "
            "'max_overshoot'?)");
  EXPECT_EQ(parse("[bounds]\na1 = [1e5, 50.0]\n"),
            "req.toml:2: 'bounds.a1': lower bound 1e5 is above upper bound "
            "50");
  EXPECT_EQ(parse("[bounds]\nks = [1.0, 2.0]\n"),
            "req.toml:2: unknown gain 'bounds.ks' in [bounds] (did you mean "
            "'bounds.k_s'?); tunable gains: a0, a1, a2, k_s, k_i");
  EXPECT_EQ(parse("settling_time = \"fast\"\n"),
            "req.toml:1: 'settling_time' must be a number, not a string");
  EXPECT_EQ(parse("[bounds]\na2 = [0.0, 10.0]\n"),
            "req.toml:2: 'bounds.a2': bounds must be > 0 (a2 is tuned on a "
            "log scale)");
  EXPECT_EQ(parse("settling_time = -1\n"),
            "req.toml:1: 'settling_time' = -1 must be > 0 (inf: no limit)");
  EXPECT_EQ(parse("max_hold_peak_to_peak = -1e-4\n"),
            "req.toml:1: 'max_hold_peak_to_peak' = -1e-4 must be >= 0 (inf: "
            "no limit)");
  EXPECT_EQ(parse("max_hold_sign_change = 3\n"),
            "req.toml:1: unknown requirement 'max_hold_sign_change' (did you "
            "mean 'max_hold_sign_changes'?)");
  EXPECT_EQ(parse("masses = [20, -3]\n"),
            "req.toml:1: 'masses' must hold positive numbers [kg]");
  EXPECT_EQ(parse("references = ['stepp']\n")
                .rfind("req.toml:1: signal spec 'stepp': ", 0),
            0u);
}

TEST(GainsFile, RoundTripsExactlyAndRecordsTheTuning) {
  LinearizingGains g;
  g.a0 = 0.1 + 0.2;  // not a short decimal
  g.a1 = 26243.123456789012;
  g.a2 = 1.0 / 3.0;
  g.k_s = 4.4619e5;
  g.k_i = 12.5;
  g.sample_time = 5e-4;
  g.g_min = 2e4;
  GainsRecord record;
  record.model_file = "datasets/nominal.toml";
  record.model_sha256 = std::string(64, 'a');
  record.references = DefaultReferences(Parameters(), 1.0);
  record.summary.best.gains = g.ToGainSet();
  DesignFigures f;
  f.mass = 20;
  f.settling_time = std::numeric_limits<double>::infinity();
  record.summary.best.figures.push_back(f);
  const std::string text = FormatGainsToml(g, &record);
  GainsFileInfo info;
  const LinearizingGains back = ParseGainsToml(text, "gains.toml", &info);
  EXPECT_EQ(back.a0, g.a0);
  EXPECT_EQ(back.a1, g.a1);
  EXPECT_EQ(back.a2, g.a2);
  EXPECT_EQ(back.k_s, g.k_s);
  EXPECT_EQ(back.k_i, g.k_i);
  EXPECT_EQ(back.sample_time, g.sample_time);
  EXPECT_EQ(back.g_min, g.g_min);
  EXPECT_TRUE(info.has_tuning);
  EXPECT_EQ(info.model_sha256, record.model_sha256);
  EXPECT_EQ(info.model_file, record.model_file);
  EXPECT_NE(text.find("global_algorithm = "), std::string::npos);
  EXPECT_NE(text.find("settling_time = inf"), std::string::npos);
}

TEST(GainsFile, ErrorsNameFileLineAndKey) {
  auto parse = [](const std::string& text) {
    return ErrorOf([&] { ParseGainsToml(text, "gains.toml"); });
  };
  const std::string head = "[controller]\na0 = 0.0\n";
  EXPECT_EQ(parse(head + "a1 = 100.0\na2 = 20.0\n"),
            "gains.toml: missing required gain 'controller.k_s'");
  EXPECT_EQ(parse(head),
            "gains.toml: missing required gains 'controller.a1', "
            "'controller.a2', 'controller.k_s'");
  EXPECT_EQ(parse(head + "a1 = 1.0\na2 = 1.0\nks = 5.0\n"),
            "gains.toml:5: unknown gain 'controller.ks' (did you mean "
            "'controller.k_s'?)");
  EXPECT_EQ(parse(head + "a1 = \"x\"\n"),
            "gains.toml:3: 'controller.a1' must be a number, not a string");
  EXPECT_EQ(parse(head + "a1 = -5.0\n"),
            "gains.toml:3: 'controller.a1' = -5 is outside its allowed range "
            "(0, inf) [1/s^2]");
  EXPECT_EQ(parse("[controler]\na0 = 0.0\n"),
            "gains.toml:1: unknown table 'controler' (did you mean "
            "'controller'?); a gains file holds [controller] and [tuning]");
  EXPECT_EQ(parse("[tuning]\ncost = 1.0\n"),
            "gains.toml: no [controller] table with the gains a0, a1, a2, k_s");
  // Optional gains keep their rows' defaults.
  const LinearizingGains g = ParseGainsToml(
      head + "a1 = 100.0\na2 = 20.0\nk_s = 1000.0\n", "gains.toml");
  EXPECT_EQ(g.k_i, 0.0);
  EXPECT_EQ(g.sample_time, 1e-3);
  EXPECT_EQ(g.g_min, 1e4);
}

TEST(GainsFile, AGainOfAnotherFamilyNamesIt) {
  EXPECT_EQ(ErrorOf([] {
              ParseGainsToml("[controller]\na1 = 1.0\nkp = 300.0\n",
                             "gains.toml");
            }),
            "gains.toml:3: 'controller.kp' is a gain of the pid controller, "
            "not of the linearizing one");
  EXPECT_EQ(ErrorOf([] {
              ParseGainsToml("[controller]\nkp = 300.0\na0 = 0.0\n",
                             "gains.toml", PidFamily());
            }),
            "gains.toml:3: 'controller.a0' is a gain of the linearizing "
            "controller, not of the pid one");
  EXPECT_EQ(ErrorOf([] {
              ParseGainsToml("[controller]\nkd = 1.0\n", "gains.toml",
                             PidFamily());
            }),
            "gains.toml: missing required gain 'controller.kp'");
  EXPECT_EQ(ErrorOf([] {
              ParseGainsToml("[controller]\nkp = 1.0\nk_p = 1.0\n",
                             "gains.toml", PidFamily());
            }),
            "gains.toml:3: unknown gain 'controller.k_p' (did you mean "
            "'controller.kp'?)");
}

// The README's table of gains is generated from the families; paste
// GainReferenceMarkdown() between the markers when a row changes.
TEST(GainsFile, ReadmeReferenceMatchesTheFamilies) {
  const std::string readme =
      testing::ReadFile(testing::SourcePath("README.md"));
  const std::string begin =
      "<!-- BEGIN GAINS REFERENCE (generated: GainReferenceMarkdown) -->\n";
  const auto b = readme.find(begin);
  const auto e = readme.find("<!-- END GAINS REFERENCE -->");
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(readme.substr(b + begin.size(), e - b - begin.size()),
            GainReferenceMarkdown());
}

TEST(GainsFile, PidGainsRoundTripExactly) {
  PidGains g;
  g.kp = 1.0 / 3.0;
  g.ki = 0.1 + 0.2;
  g.kd = 2.5;
  g.u_max = 9.5;
  g.sample_time = 5e-4;
  const std::string text = FormatGainsToml(g.ToGainSet(), nullptr);
  EXPECT_EQ(text.rfind("# Gains of the PID position controller", 0), 0u);
  const PidGains back =
      PidGains::FromGainSet(ParseGainsToml(text, "pid.toml", PidFamily()));
  EXPECT_EQ(back.kp, g.kp);
  EXPECT_EQ(back.ki, g.ki);
  EXPECT_EQ(back.kd, g.kd);
  EXPECT_EQ(back.u_max, g.u_max);
  EXPECT_EQ(back.sample_time, g.sample_time);
}

TEST(Requirements, BoundsNameTheGainsOfTheFamily) {
  auto parse = [](const std::string& text) {
    return ErrorOf(
        [&] { ParseRequirementsToml(text, "req.toml", PidFamily()); });
  };
  EXPECT_EQ(parse("[bounds]\nlambda = [1.0, 2.0]\n"),
            "req.toml:2: unknown gain 'bounds.lambda' in [bounds]; tunable "
            "gains: kp, ki, kd");
  EXPECT_EQ(parse("[bounds]\nkp = [0.0, 10.0]\n"),
            "req.toml:2: 'bounds.kp': bounds must be > 0 (kp is tuned on a "
            "log scale)");
  const Requirements r = ParseRequirementsToml("[bounds]\nkd = [0.0, 5.0]\n",
                                               "req.toml", PidFamily());
  EXPECT_EQ(SearchBounds(r, PidGainTable()[kRowKd]).upper, 5.0);
  // The same requirements are not valid for the linearising family.
  std::string why;
  EXPECT_FALSE(r.IsValid(&why));
  EXPECT_EQ(why,
            "'bounds.kd': the linearising controller has no tunable gain "
            "'kd' (tunable gains: a0, a1, a2, k_s, k_i)");
}

TEST(Tuner, TunesThePidBaselineOnTheNominalModel) {
  // Loose requirements: a P(D) loop leaves a friction-sized error that the
  // linearising controller's 5e-4 m would not forgive.
  Requirements r;
  r.max_overshoot = 20.0;
  r.settling_time = 0.5;
  r.steady_state_error = 2e-3;
  r.saturation_fraction = 0.5;
  r.masses = {};  // the model's mass only
  r.duration = 0.6;
  TunerOptions o;
  o.controller = "pid";
  o.global_max_evaluations = 60;
  o.local_max_evaluations = 30;
  const TuneSummary s = Tune(Parameters(), r, o);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  ASSERT_EQ(&s.best.gains.family(), &PidFamily());
  const PidGains g = PidGains::FromGainSet(s.best.gains);
  // The start point is the family's default kp, kd = 0 (its lower bound).
  const PidGains start = PidGains::FromGainSet(s.initial.gains);
  // (kp passes through exp(log(kp)): equal to a few ulp.)
  EXPECT_DOUBLE_EQ(start.kp, PidGains().kp);
  EXPECT_EQ(start.kd, 0.0);
  EXPECT_LT(s.best.cost, s.initial.cost) << s.BriefReport();
  EXPECT_GE(g.kp, 10.0);
  EXPECT_LE(g.kp, 1e4);
  EXPECT_GE(g.kd, 0.0);
  EXPECT_LE(g.kd, 20.0);
  EXPECT_EQ(g.ki, 0.0);  // not tuned without tune_k_i
  EXPECT_EQ(g.u_max, PidGains().u_max);
  EXPECT_EQ(g.sample_time, PidGains().sample_time);
  ASSERT_EQ(s.best.figures.size(), 1u);
  // The verdict is what the figures say, and the summary line says it.
  const bool meets = Violations(r, s.best.figures[0]).empty();
  EXPECT_EQ(s.best.meets_requirements, meets);
  EXPECT_NE(s.BriefReport().find(meets ? "meets requirements"
                                       : "MISSES requirements"),
            std::string::npos);
  EXPECT_TRUE(meets) << s.BriefReport();

  // Verified independently: the same closed loop from the gains alone.
  SignalContext context;
  context.duration = r.duration;
  const auto ref = ParseSignalSpec(ReferenceSet(r, Parameters())[0], context);
  VerificationOptions vo;
  vo.duration = r.duration;
  const VerificationRun run =
      RunVerification(Parameters(), Parameters(), g.ToGainSet(), *ref, vo);
  ASSERT_TRUE(run.simulation.ok());
  EXPECT_EQ(run.figures.run.itae, s.best.figures[0].itae);
}

}  // namespace
}  // namespace hsd
