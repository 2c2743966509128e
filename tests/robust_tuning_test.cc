// Robust tuning (TunerOptions::plants from uncertainty.h): a design tuned
// over the uncertain plants holds on fresh draws where a design tuned on
// the model alone does not, and the search is deterministic for a seed.
#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "hsd/controller/pid.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/uncertainty.h"
#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

// A P-D loop on the nominal drive, 2 % overshoot allowed, 0.4 s of the
// default reference at the model's mass: the ITAE pushes the loop gain up
// until the overshoot limit binds. The valve's flow gain (its discharge
// coefficient) is up to 40 % higher on the plant than on the model: a
// higher loop gain, more overshoot.
Requirements Tight() {
  Requirements r;
  r.max_overshoot = 2.0;
  r.settling_time = r.steady_state_error = r.max_hold_peak_to_peak =
      std::numeric_limits<double>::infinity();
  r.masses = {};
  r.duration = 0.4;
  return r;
}

PlantUncertainty FlowGainUp() {
  PlantUncertainty u;
  u.perturbations.push_back(
      ParsePerturbation("valve.discharge_coefficient=0%:+40%"));
  return u;
}

TunerOptions Small() {
  TunerOptions o;
  o.controller = "pid";
  o.global_max_evaluations = 40;
  o.local_max_evaluations = 20;
  o.num_threads = 2;
  return o;
}

TEST(RobustTuning, HoldsOnFreshDrawsWhereTheNominalDesignDoesNot) {
  const Parameters model;
  const Requirements r = Tight();
  const TunerOptions nominal_options = Small();
  const TuneSummary nominal = Tune(model, r, nominal_options);
  ASSERT_TRUE(nominal.ok()) << nominal.BriefReport();
  EXPECT_TRUE(nominal.best.meets_requirements) << nominal.BriefReport();

  // Tuned over the model, the box's two corners and 4 draws.
  DrawOptions tuning;
  tuning.draws = 4;
  tuning.seed = 1;
  tuning.corners = true;
  TunerOptions robust_options = Small();
  robust_options.plants = DrawPlants(model, FlowGainUp(), tuning);
  ASSERT_EQ(robust_options.plants.size(), 6u);
  const TuneSummary robust = Tune(model, r, robust_options);
  ASSERT_TRUE(robust.ok()) << robust.BriefReport();
  EXPECT_EQ(robust.best.plants, 7);
  EXPECT_TRUE(robust.best.meets_requirements) << robust.BriefReport();

  // Both on 40 fresh draws (another seed, no corners).
  DrawOptions fresh;
  fresh.draws = 40;
  fresh.seed = 2;
  TunerOptions check = Small();
  check.plants = DrawPlants(model, FlowGainUp(), fresh);
  check.include_model = false;
  const DesignEvaluation n =
      EvaluateDesign(model, r, nominal.best.gains, check);
  const DesignEvaluation b = EvaluateDesign(model, r, robust.best.gains, check);
  ASSERT_EQ(n.plants, 40);
  ASSERT_EQ(b.plants, 40);
  EXPECT_GE(b.plants_meeting, 38) << "robust: " << b.plants_meeting;
  EXPECT_LT(n.plants_meeting, 38) << "nominal: " << n.plants_meeting;
  // The robust loop is the gentler one.
  EXPECT_LT(PidGains::FromGainSet(robust.best.gains).kp,
            PidGains::FromGainSet(nominal.best.gains).kp);
}

TEST(RobustTuning, IsDeterministicForAFixedSeed) {
  const Parameters model;
  const Requirements r = Tight();
  DrawOptions d;
  d.draws = 3;
  d.seed = 5;
  TunerOptions o = Small();
  o.global_max_evaluations = 12;
  o.local_max_evaluations = 6;
  o.plants = DrawPlants(model, FlowGainUp(), d);
  o.cvar_level = 0.5;
  const TuneSummary a = Tune(model, r, o);
  o.num_threads = 1;  // the thread count does not change a cost
  o.plants = DrawPlants(model, FlowGainUp(), d);
  const TuneSummary b = Tune(model, r, o);
  ASSERT_TRUE(a.ok()) << a.BriefReport();
  EXPECT_EQ(a.best.cost, b.best.cost);
  EXPECT_EQ(a.evaluations, b.evaluations);
  ASSERT_EQ(a.best.gains.values().size(), b.best.gains.values().size());
  for (std::size_t i = 0; i < a.best.gains.values().size(); ++i) {
    EXPECT_EQ(a.best.gains[i], b.best.gains[i]);
  }
  EXPECT_EQ(a.best.plants, 4);
}

TEST(RobustTuning, CalibrateVerifiesOnFreshDrawsOnlyWithUncertainty) {
  testing::TempDir dir;
  testing::ExpectHsdError(
      "calibrate --quiet --params " +
          testing::Quote(testing::SourcePath("datasets/nominal.toml")) +
          " --data " +
          testing::Quote(testing::SourcePath("datasets/rig_a/train.csv")) +
          " --validate " +
          testing::Quote(testing::SourcePath("datasets/rig_a/validate.csv")) +
          " --verify-draws 100 --out " + testing::Quote(dir.File("out")),
      "hsd calibrate: error: --verify-draws needs --uncertainty N\n");
}

TEST(RobustTuning, CalibrateChecksBothDesignsOnItsFreshDraws) {
  // A 2 s log of a rig worn in the three parameters the fit frees (the
  // worn rig_a's), a robust tune over 2 draws on small budgets, both
  // designs checked on 6 fresh draws.
  testing::TempDir dir;
  const Parameters rig_a =
      LoadParameterFile(testing::SourcePath("datasets/rig_a/truth.toml"));
  Parameters worn;
  for (const Param k : {Param::kBulkModulus, Param::kViscousFriction,
                        Param::kCoulombFriction}) {
    worn.Set(k, rig_a[k]);
  }
  SaveParameterFile(dir.File("truth.toml"), worn);
  const std::string truth = testing::Quote(dir.File("truth.toml"));
  const std::string excitation =
      " --excitation 'p2p:from=0.05,to=0.1,move_time=0.4 for 0.8 then "
      "multisine:amplitude=0.02,offset=0.1,f_min=0.5,f_max=6,count=8,seed=3 "
      "for 1.2'";
  for (const auto& [name, seed] : {std::pair{"train.csv", 7}, {"val.csv", 8}}) {
    const testing::CommandResult g = testing::RunHsd(
        "generate --quiet --params " + truth + excitation + " --seed " +
        std::to_string(seed) + " --out " + testing::Quote(dir.File(name)));
    ASSERT_EQ(g.exit_code, 0) << g.err;
  }
  const std::string out = dir.File("out");
  const testing::CommandResult r = testing::RunHsd(
      "calibrate --quiet --no-plots --data " +
      testing::Quote(dir.File("train.csv")) + " --validate " +
      testing::Quote(dir.File("val.csv")) +
      " --free fluid.bulk_modulus,friction.viscous,friction.coulomb"
      " --uncertainty 2 --verify-draws 6 --global-evals 20 --local-evals 5"
      " --out " +
      testing::Quote(out));
  ASSERT_NE(r.exit_code, 2) << r.err;
  const std::string summary = testing::ReadFile(out + "/summary.txt");
  EXPECT_NE(summary.find("uncertainty: each design on 6 fresh draws of the "
                         "calibrated model's identified uncertainty (seed "
                         "2), worst over the masses:\n"),
            std::string::npos)
      << summary;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadFile(out + "/report.json"));
  const auto& u = j["verify"]["uncertainty"];
  EXPECT_EQ(u["seed"], 2);
  ASSERT_EQ(u["designs"].size(), 2u);
  for (const auto& d : u["designs"]) {
    EXPECT_EQ(d["draws"], 6) << d.dump();
    const int k = d["meeting"];
    // The Wilson bound the summary prints, at the count of draws met.
    EXPECT_DOUBLE_EQ(d["lower_bound_95"].get<double>(),
                     WilsonLowerBound(k, 6, 0.95))
        << d.dump();
    char line[128];
    std::snprintf(line, sizeof line, "\n  %-12s%d of 6 meet the requirements",
                  d["design"].get<std::string>().c_str(), k);
    EXPECT_NE(summary.find(line), std::string::npos) << line << summary;
  }
}

}  // namespace
}  // namespace hsd
