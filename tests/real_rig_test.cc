// Known-truth tests of the real-rig extensions (docs/model.md section 8)
// through identification and its mismatch diagnostics: a short P-loop log
// of the worn rig with one effect, fitted with the default free set (the
// effect not freed), names the effect in a finding; fitted with it freed,
// it is recovered within its 95 % interval and the finding is gone. For
// the overlap, the design tuned on that fit comes to rest on the plant
// (no limit cycle). docs/model.md section 5.9 lists what fires.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <regex>
#include <stdexcept>
#include <string>
#include <vector>

#include "diagnostics_internal.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/rig_emulator.h"
#include "hsd/controller/sensor_model.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/verification.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/report.h"
#include "hsd/model/signal_spec.h"
#include "hsd/model/state_checks.h"
#include "identify_test_util.h"
#include "shooting_problem.h"
#include "shooting_test_util.h"
#include "tuner_test_util.h"

namespace hsd {
namespace {

// The logs of the sag recovery over several seeds [s].
constexpr double kSagSeconds = 1.0;

// 2.5 % of the spool's opening at 10 V (1 mm): the issue's emulated rig.
constexpr double kOverlap = 2.5e-5;

// duration s (2 by default) of the worn rig with the extensions of with
// on, noisy at the rig's sensor levels (seed 21, as the sensor-offset
// tests).
Log RigLog(const Parameters& with, std::uint64_t seed = 21,
           double duration = 2.0) {
  testing::TestLogOptions lo;
  lo.duration = duration;
  Log log = testing::MakeClosedLoopLog(with, lo);
  testing::AddNoise(&log, testing::kSigmaX, testing::kSigmaP, seed);
  return log;
}

// The worn rig whose supply loses 8 bar at the valve's full flow (the
// issue's rich rig), with the default lag of 0.05 s.
Parameters SagTruth() {
  Parameters p = testing::WornRigTruth();
  const double q_full =
      NoLoadSpeed(p) * p[Param::kPistonArea] * p[Param::kAreaRatio];
  p.Set(Param::kSagResistance, 8e5 / q_full);
  return p;
}

// The default free set and extra, from the nominal set.
IdentifySummary Fit(const Log& log, const std::vector<Param>& extra) {
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = DefaultFreeParameters();
  o.free.insert(o.free.end(), extra.begin(), extra.end());
  return Identify(Parameters(), log, o);
}

std::string Findings(const IdentifySummary& s) {
  return testing::FindingMessages(s.diagnostics);
}

const Finding* FindingOf(const IdentifySummary& s, const std::string& id) {
  return testing::FindFinding(s.diagnostics, id);
}

const ParameterEstimate& EstimateOf(const IdentifySummary& s, Param p) {
  for (const ParameterEstimate& e : s.estimates) {
    if (e.param == p) return e;
  }
  throw std::logic_error("not fitted");
}

// The nominal set with the fitted values: what calibrate writes.
Parameters Calibrated(const IdentifySummary& s) {
  Parameters p;
  for (const ParameterEstimate& e : s.estimates) p.Set(e.param, e.estimate);
  return p;
}

// The fit with the effect freed: it converges to the noise, gives each
// of the effect's parameters back within its 95 % interval, and leaves
// no named finding.
void ExpectRecovered(const IdentifySummary& s, const Parameters& truth,
                     const std::vector<Param>& effect) {
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.termination, IdentifyTermination::kConverged);
  EXPECT_NEAR(s.reduced_chi2, 1.0, 0.1);
  for (const Param p : effect) {
    const ParameterEstimate& e = EstimateOf(s, p);
    EXPECT_LE(e.lower95, truth[p]) << Spec(p).key << " = " << e.estimate;
    EXPECT_GE(e.upper95, truth[p]) << Spec(p).key << " = " << e.estimate;
    EXPECT_FALSE(e.negligible) << Spec(p).key;
  }
  EXPECT_TRUE(s.diagnostics.ok) << s.diagnostics.message;
  EXPECT_TRUE(s.diagnostics.findings.empty()) << Findings(s);
}

TEST(RealRig, OverlapNotFreedIsNamedValveOverlap) {
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kValveOverlap, kOverlap);
  const IdentifySummary s = Fit(RigLog(truth), {});
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_TRUE(s.diagnostics.ok) << s.diagnostics.message;
  // The fit absorbs the dead zone into dry friction and misses by far.
  EXPECT_GT(s.reduced_chi2, 100);
  EXPECT_GT(EstimateOf(s, Param::kCoulombFriction).estimate, 500);
  const Finding* f = FindingOf(s, "valve_overlap");
  ASSERT_NE(f, nullptr) << Findings(s);
  // Named first, on both pressures, with the parameter to free.
  EXPECT_EQ(&s.diagnostics.findings.front(), f) << Findings(s);
  EXPECT_NE(f->channel.find("p1"), std::string::npos) << f->Message();
  EXPECT_NE(f->channel.find("p2"), std::string::npos) << f->Message();
  EXPECT_GT(f->value, f->threshold);
  EXPECT_EQ(f->advice, std::vector<std::string>{"valve.overlap"});
  EXPECT_EQ(f->action, "free `valve.overlap`");
  EXPECT_EQ(FindingOf(s, "flow_asymmetry"), nullptr) << Findings(s);
}

TEST(RealRig, OverlapFreedIsRecoveredAndItsDesignComesToRest) {
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kValveOverlap, kOverlap);
  const IdentifySummary s = Fit(RigLog(truth), {Param::kValveOverlap});
  ExpectRecovered(s, truth, {Param::kValveOverlap});
  if (HasFatalFailure()) return;

  // The linearising design tuned on the calibrated model (dead-zone
  // inverse included), on a fifth of the default budget at the model's
  // mass, holds its steps on the plant without a limit cycle.
  const Parameters calibrated = Calibrated(s);
  Requirements r;
  r.masses.clear();
  const TunerOptions o = testing::SmallTuneBudget(1);
  const TuneSummary tune = Tune(calibrated, r, o);
  ASSERT_TRUE(tune.ok()) << tune.BriefReport();
  EXPECT_TRUE(tune.best.meets_requirements) << tune.BriefReport();
  const LinearizingGains gains = LinearizingGains::FromGainSet(tune.best.gains);
  VerificationOptions vo;
  vo.duration = r.duration;
  vo.simulator = o.simulator;
  SignalContext context;
  context.duration = r.duration;
  std::vector<VerificationRun> runs;
  for (const std::string& ref : ReferenceSet(r, calibrated)) {
    const std::unique_ptr<SpecSignal> x_ref = ParseSignalSpec(ref, context);
    runs.push_back(RunVerification(truth, calibrated, gains, *x_ref, vo));
    ASSERT_TRUE(runs.back().simulation.ok()) << runs.back().simulation.message;
  }
  const DesignFigures f = SummarizeRuns(truth[Param::kLoadMass], runs);
  EXPECT_FALSE(f.limit_cycle)
      << f.hold_peak_to_peak << " m, " << f.hold_sign_changes << " reversals";
  EXPECT_LE(f.hold_peak_to_peak, r.max_hold_peak_to_peak);
  EXPECT_LE(f.steady_state_error, r.steady_state_error);
}

TEST(RealRig, AsymmetryNotFreedIsNamedFlowAsymmetry) {
  // 8 % between the directions: 4 % more flow gain extending, 4 % less
  // retracting.
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kGainExtend, 1.04);
  truth.Set(Param::kGainRetract, 0.96);
  const IdentifySummary s = Fit(RigLog(truth), {});
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_TRUE(s.diagnostics.ok) << s.diagnostics.message;
  EXPECT_GT(s.reduced_chi2, 10);
  const Finding* f = FindingOf(s, "flow_asymmetry");
  ASSERT_NE(f, nullptr) << Findings(s);
  EXPECT_EQ(&s.diagnostics.findings.front(), f) << Findings(s);
  EXPECT_EQ(f->action, "free `valve.gain_extend` and `valve.gain_retract`");
  EXPECT_EQ(FindingOf(s, "valve_overlap"), nullptr) << Findings(s);
}

TEST(RealRig, AsymmetryFreedIsRecovered) {
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kGainExtend, 1.04);
  truth.Set(Param::kGainRetract, 0.96);
  const std::vector<Param> effect = {Param::kGainExtend, Param::kGainRetract};
  ExpectRecovered(Fit(RigLog(truth), effect), truth, effect);
}

TEST(RealRig, AirNotFreedIsNamedAir) {
  // 1 % air: 13 times softer at 0 gauge, within 0.5 % of E at 10 MPa.
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kAirFraction, 0.01);
  const IdentifySummary s = Fit(RigLog(truth), {});
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_TRUE(s.diagnostics.ok) << s.diagnostics.message;
  const Finding* f = FindingOf(s, "air");
  ASSERT_NE(f, nullptr) << Findings(s);
  EXPECT_EQ(f->action, "free `fluid.air_fraction`");
  EXPECT_GT(f->value, f->threshold);
  EXPECT_EQ(FindingOf(s, "supply_sag"), nullptr) << Findings(s);
}

TEST(RealRig, AirFreedIsRecovered) {
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kAirFraction, 0.01);
  ExpectRecovered(Fit(RigLog(truth), {Param::kAirFraction}), truth,
                  {Param::kAirFraction});
}

TEST(RealRig, SagNotFreedIsNamedSupplySag) {
  const IdentifySummary s = Fit(RigLog(SagTruth()), {});
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_TRUE(s.diagnostics.ok) << s.diagnostics.message;
  const Finding* f = FindingOf(s, "supply_sag");
  ASSERT_NE(f, nullptr) << Findings(s);
  EXPECT_EQ(f->pattern, "residuals grow with the flow drawn from P");
  EXPECT_EQ(f->advice, std::vector<std::string>{"supply.sag_resistance"});
  EXPECT_EQ(FindingOf(s, "air"), nullptr) << Findings(s);

  // Exact continuity lies far from the weighted fit of a plant the model
  // lacks (about 150 of its std): the steps to it are not started
  // (constrained.h, kRefineReach) and the note says how far it is.
  EXPECT_FALSE(s.constrained);
  EXPECT_EQ(s.constrained_steps, 0);
  const std::regex far(
      "the estimate and its uncertainty are those of the fit at continuity "
      "weight 1\\.000 \\(--continuity-weight\\) and depend on that weight: "
      "exact continuity lies ([0-9.]+) of its standard deviations from this "
      "fit, beyond the reach of Gauss-Newton steps \\(on a long log it makes "
      "each run of joined segments one single-shooting problem\\)");
  std::smatch match;
  const auto note = std::find_if(
      s.notes.begin(), s.notes.end(),
      [&](const std::string& n) { return std::regex_match(n, match, far); });
  ASSERT_NE(note, s.notes.end()) << ::testing::PrintToString(s.notes);
  EXPECT_GT(std::stod(match[1].str()), 20.0) << *note;

  // report.json carries the rate regression the finding is judged from:
  // the pressures' sag z values, the strongest that of the finding; x_p has
  // none.
  const nlohmann::json report =
      IdentificationReportJson(s, testing::GivenNoiseOptions(), {});
  const nlohmann::json& diagnostics = report["diagnostics"];
  double strongest = 0;
  for (const nlohmann::json& c : diagnostics["channels"]) {
    const nlohmann::json& rates = c["rates"];
    if (c["channel"] == "x_p") {
      EXPECT_TRUE(rates.is_null()) << rates;
      continue;
    }
    ASSERT_TRUE(rates.is_object()) << c["channel"];
    for (const char* key : {"air_coefficient", "air_z", "air_amplitude",
                            "sag_coefficient", "sag_z", "sag_amplitude"}) {
      EXPECT_TRUE(rates[key].is_number()) << c["channel"] << " " << key;
    }
    strongest = std::max(strongest, rates["sag_z"].get<double>());
  }
  EXPECT_EQ(strongest, f->value);
  EXPECT_GT(strongest, diagnostics["threshold_z"].get<double>());
}

TEST(RealRig, SagFreedIsRecovered) {
  // Each segment starts the sag state from the flow drawn before it: a
  // quasi-steady start at the segment's state misses the 0.05 s lag and
  // gave R_sag 22 standard deviations low on a 2 s log. One draw cannot
  // tell a bias of a few std from the tail (2.6 std at one seed), so the
  // errors of several noise seeds are tested together: their sum of
  // squares in std is chi-square with one degree per seed, below its 99 %
  // quantile for an unbiased estimate with honest std (RMS 1.74 of 5), and
  // a bias above that RMS fails; none may be beyond 3 std (0.27 % each).
  // The sag state restarts at every joint from the measured flow, so the
  // fit keeps its weighted covariance (analysis.cc): the constrained one
  // gave RMS 1.68 with one seed at -3.4 std on these logs.
  const Parameters truth = SagTruth();
  const double sag = truth[Param::kSagResistance];
  double sum_z2 = 0, worst = 0;
  std::string zs;
  const std::vector<std::uint64_t> seeds = {21, 22, 23, 24, 25};
  for (const std::uint64_t seed : seeds) {
    const IdentifySummary s =
        Fit(RigLog(truth, seed, kSagSeconds), {Param::kSagResistance});
    ASSERT_TRUE(s.ok()) << seed << ": " << s.message;
    EXPECT_EQ(s.termination, IdentifyTermination::kConverged) << seed;
    EXPECT_FALSE(s.constrained) << seed;
    EXPECT_NEAR(s.reduced_chi2, 1.0, 0.1) << seed;
    EXPECT_TRUE(s.diagnostics.ok) << seed << ": " << s.diagnostics.message;
    EXPECT_TRUE(s.diagnostics.findings.empty()) << seed << ": " << Findings(s);
    const ParameterEstimate& e = EstimateOf(s, Param::kSagResistance);
    EXPECT_FALSE(e.negligible) << seed;
    const double z = (e.estimate - sag) / e.std;
    sum_z2 += z * z;
    worst = std::max(worst, std::abs(z));
    zs += " " + std::to_string(z);
  }
  EXPECT_LT(std::sqrt(sum_z2 / seeds.size()), 1.74) << "z:" << zs;
  EXPECT_LT(worst, 3) << "z:" << zs;
}

TEST(SagStart, SensitivityJacobianMatchesCeresNumericJacobian) {
  // 0.2 s of the sagging rig in two segments: the second starts the sag
  // state from the flow history before it, whose derivatives enter every
  // parameter's column (the supply's and two that shape the pressures).
  const Parameters truth = SagTruth();
  testing::TestLogOptions lo;
  lo.duration = 0.2;
  const Log log = testing::MakeClosedLoopLog(truth, lo);
  IdentifyOptions o = testing::GivenNoiseOptions(1e-12, 1e-8);
  o.numeric_method = NumericMethod::kRidders;
  o.numeric_relative_step = 1e-3;
  const std::vector<Param> free = {Param::kBulkModulus, Param::kViscousFriction,
                                   Param::kSagResistance,
                                   Param::kSagTimeConstant};
  const internal::ShootingProblem sp(
      truth, log, MakeFreeParameters(truth, free, {}, nullptr), o);
  ASSERT_EQ(sp.num_segments(), 2);
  const Eigen::MatrixXd js = testing::ProblemJacobian(
      sp, JacobianMode::kSensitivity, sp.StartTheta(), sp.StartStates());
  const Eigen::MatrixXd jn = testing::ProblemJacobian(
      sp, JacobianMode::kNumeric, sp.StartTheta(), sp.StartStates());
  ASSERT_EQ(js.rows(), jn.rows());
  const int nt = static_cast<int>(free.size());
  ASSERT_EQ(js.cols(), nt + 4 * 2);
  // As the stiff supply's (Identify.SensitivityJacobianMatches...): the
  // difference is the differentiation's, 1e-4 per parameter column.
  for (int c = 0; c < nt; ++c) {
    EXPECT_LT((js.col(c) - jn.col(c)).norm() / jn.col(c).norm(), 1e-4)
        << Spec(free[static_cast<std::size_t>(c)]).key;
  }
  const Eigen::MatrixXd dz = js.rightCols(8) - jn.rightCols(8);
  EXPECT_LT(dz.norm() / jn.rightCols(8).norm(), 1e-5);
}

// A hand-made diagnosis: x_p's residual grows over the supply draw and
// p1's over its pressure (each slope 10 standard errors, over a range of
// the residual's standard deviation), with the pressures' rate regressions
// of the given z values (below the threshold themselves).
MismatchDiagnostics MapsAndRates(double sag_z_p1, double sag_z_p2,
                                 double air_z_p1) {
  MismatchDiagnostics d;
  d.ok = true;
  d.max_lag = 1;
  d.band_z = 2.58;
  d.num_tests = 250;
  d.family_level = 0.01;
  d.threshold = 4.11;
  d.sample_time = 1e-3;
  auto channel = [](const std::string& name, QuantityKind kind,
                    const std::string& variable) {
    ChannelDiagnostics c;
    c.name = name;
    c.kind = kind;
    c.samples = 1000;
    c.std = 1;
    c.autocorrelation = {1, 0};
    c.cross_correlation = {0, 0, 0};
    ResidualMap m;
    m.variable = variable;
    m.slope = 1;
    m.slope_z = 10;
    m.explained = 0.5;
    for (const double center : {0.0, 1.0}) {
      ResidualBin b;
      b.center = center;
      b.tested = true;
      m.bins.push_back(b);
    }
    c.maps = {m};
    return c;
  };
  d.channels.push_back(channel("x_p", QuantityKind::kLength, "supply_draw"));
  d.channels.push_back(channel("p1", QuantityKind::kPressure, "pressure"));
  d.channels.push_back(channel("p2", QuantityKind::kPressure, "t_unused"));
  for (ChannelDiagnostics* c : {&d.channels[1], &d.channels[2]}) {
    c->rates_ok = true;
  }
  d.channels[1].sag_z = sag_z_p1;
  d.channels[1].air_z = air_z_p1;
  d.channels[2].sag_z = sag_z_p2;
  return d;
}

bool Names(const std::vector<Finding>& findings, const std::string& id,
           const std::string& channel) {
  for (const Finding& f : findings) {
    if (f.id == id && f.channel == channel) return true;
  }
  return false;
}

TEST(DiagnosticRules, ARateRegressionOfTheOppositeSignContradictsAMapsCause) {
  const DiagnosticsOptions o;
  // x_p has no regression of its own: the pressures' decide, and only both
  // negative contradict its slope over the draw (air in the oil leaves
  // one there too).
  EXPECT_FALSE(Names(internal::DiagnosticFindings(MapsAndRates(-3, -1, 1), o),
                     "supply_sag", "x_p"));
  EXPECT_TRUE(Names(internal::DiagnosticFindings(MapsAndRates(-3, 1, 1), o),
                    "supply_sag", "x_p"));
  // A slope over the chamber pressure is air unless the air regression is
  // negative (a supply sag leaves one there too).
  EXPECT_FALSE(Names(internal::DiagnosticFindings(MapsAndRates(1, 1, -2), o),
                     "air", "p1"));
  EXPECT_TRUE(Names(internal::DiagnosticFindings(MapsAndRates(1, 1, 2), o),
                    "air", "p1"));
}

TEST(RealRig, CleanLogsNameNeitherAirNorSag) {
  // The false-positive side: logs of the model itself, three noise seeds.
  for (const std::uint64_t seed : {21u, 22u, 23u}) {
    const IdentifySummary s = Fit(RigLog(testing::WornRigTruth(), seed), {});
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_TRUE(s.diagnostics.ok) << s.diagnostics.message;
    EXPECT_EQ(FindingOf(s, "air"), nullptr) << seed << ": " << Findings(s);
    EXPECT_EQ(FindingOf(s, "supply_sag"), nullptr)
        << seed << ": " << Findings(s);
  }
}

TEST(SensorGain, ReadsTheTrueValueScaledByOnePlusTheGain) {
  SensorChannel p{0, 0, 3e4, 0, 25e6};
  // Without a gain error the reading is value + bias to the last bit.
  EXPECT_EQ(p.Read(1e7 / 3, 0.0), 1e7 / 3 + 3e4);
  p.gain = 0.01;
  EXPECT_DOUBLE_EQ(p.Read(1e7, 0.0), 1.01e7 + 3e4);
  // The gain acts before the converter's range.
  EXPECT_EQ(p.Read(24.9e6, 0.0), 25e6);
  std::string error;
  p.gain = -1;
  EXPECT_FALSE(p.IsValid(&error));
  EXPECT_EQ(error, "gain must be a finite number > -1, got -1");
}

TEST(SensorGain, EmulatedPressuresCarryTheirGainErrors) {
  // 0.3 s of the rig's P loop, the pressure sensors without noise and
  // quantisation: each logged pressure is its true value times 1 + gain.
  RigEmulatorOptions o;
  o.duration = 0.3;
  const double gain[] = {0.01, -0.01};
  const Channel channels[] = {Channel::kP1, Channel::kP2};
  for (int i = 0; i < 2; ++i) {
    SensorChannel& ch = o.sensor.channel(channels[i]);
    ch.noise_std = 0;
    ch.quantum = 0;
    ch.gain = gain[i];
  }
  SignalContext context;
  context.duration = o.duration;
  const auto ref =
      ParseSignalSpec("steps:times=0;0.1,levels=0.05;0.07", context);
  // (struct: RigLog is also this file's log maker.)
  struct RigLog log;
  ClosedLoopTrajectory run;
  const RigSummary s =
      EmulateRig(testing::WornRigTruth(), *ref, nullptr, o, &log, &run);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  ASSERT_EQ(log.size(), run.plant.t.size());
  const int state[] = {kP1, kP2};
  for (int i = 0; i < 2; ++i) {
    for (std::size_t k = 0; k < log.size(); k += 50) {
      const double truth = run.plant.x[k][static_cast<std::size_t>(state[i])];
      EXPECT_DOUBLE_EQ(log.get(channels[i])[k], (1 + gain[i]) * truth)
          << Spec(channels[i]).name << " at sample " << k;
    }
  }
}

}  // namespace
}  // namespace hsd
