// Robust tuning (TunerOptions::plants from uncertainty.h): a design tuned
// over the uncertain plants holds on fresh draws where a design tuned on
// the model alone does not, and the search is deterministic for a seed.
#include <gtest/gtest.h>

#include <limits>

#include "hsd/controller/pid.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/uncertainty.h"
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

}  // namespace
}  // namespace hsd
