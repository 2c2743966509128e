// hsd::JudgeCalibration: each level and each named reason with its exact
// message, on summaries built by hand; the reduced chi-square's spread;
// and the noise estimator's spread that the spread assumes.
#include "hsd/identify/verdict.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// An estimate with its bounds and 95 % interval.
ParameterEstimate Estimate(Param param, double estimate, double std,
                           std::pair<double, double> bounds,
                           std::pair<double, double> interval95) {
  ParameterEstimate e;
  e.param = param;
  e.estimate = estimate;
  e.std = std;
  e.lower_bound = bounds.first;
  e.upper_bound = bounds.second;
  e.lower95 = interval95.first;
  e.upper95 = interval95.second;
  return e;
}

// A fit that is what it should be: converged, three channels of 10000
// samples with estimated noise levels, 30000 degrees of freedom, two
// determined parameters.
IdentifySummary GoodFit() {
  IdentifySummary s;
  s.termination = IdentifyTermination::kConverged;
  s.message = "Function tolerance reached.";
  s.covariance_ok = true;
  s.reduced_chi2 = 1.01;
  s.num_residuals = 30400;
  s.num_unknowns = 400;
  s.iterations = 12;
  for (const char* name : {"x_p", "p1", "p2"}) {
    ChannelResidualStats c;
    c.name = name;
    c.samples = 10000;
    c.sigma_estimated = true;
    s.channels.push_back(c);
  }
  s.estimates = {
      Estimate(Param::kBulkModulus, 1.2e8, 1e5, {1.72e6, 1.72e10},
               {1.198e8, 1.202e8}),
      Estimate(Param::kCoulombFriction, 160, 1, {0, 1000}, {158, 162})};
  s.correlation = {{1.0, 0.3}, {0.3, 1.0}};
  s.starts.resize(1);
  return s;
}

// The validation: the calibrated model better than nominal on every
// channel, both in segments and in the free run.
CompareResult GoodValidation() {
  CompareResult r;
  r.runs.resize(2);
  const double nominal_fit[] = {98.58, 84.61, 88.24};
  const double nominal_rms[] = {2.93e-4, 1.34e5, 1.47e5};
  const double calibrated_fit[] = {99.9, 97.15, 97.88};
  const double calibrated_rms[] = {2.07e-5, 2.48e4, 2.64e4};
  const char* names[] = {"x_p", "p1", "p2"};
  for (int set = 0; set < 2; ++set) {
    for (int mode = 0; mode < 2; ++mode) {
      CompareRun& run = r.runs[set][mode];
      run.mode = mode == 0 ? CompareMode::kFreeRun : CompareMode::kSegments;
      run.ok = true;
      for (int c = 0; c < 3; ++c) {
        ChannelFit f;
        f.name = names[c];
        f.fit_percent = set == 0 ? nominal_fit[c] : calibrated_fit[c];
        f.rms = set == 0 ? nominal_rms[c] : calibrated_rms[c];
        run.channels.push_back(f);
      }
    }
  }
  return r;
}

// The spread of GoodFit: sampling, and three estimated noise levels each
// with a third of the samples.
double GoodSpread() {
  const double term = 2 * (1.0 / 3.0) * 1.54 / std::sqrt(10000.0);
  return std::sqrt(2.0 / 30000 + 3 * term * term);
}

TEST(ReducedChi2Spread, IsSamplingAndTheEstimatedNoiseLevels) {
  IdentifySummary fit = GoodFit();
  EXPECT_NEAR(ReducedChi2Spread(fit, 1.54), GoodSpread(), 1e-15);
  // Given noise levels are exact: only the sampling spread is left.
  for (ChannelResidualStats& c : fit.channels) c.sigma_estimated = false;
  EXPECT_NEAR(ReducedChi2Spread(fit, 1.54), std::sqrt(2.0 / 30000), 1e-15);
  fit.num_unknowns = fit.num_residuals;
  EXPECT_TRUE(std::isnan(ReducedChi2Spread(fit, 1.54)));
}

// The 1.54 of VerdictOptions: the standard deviation of EstimateNoiseSigma
// on white Gaussian noise of n samples is 1.54 sigma / sqrt(n). With 400
// series its sample standard deviation is good to 3.5 %, so 12 % is over
// three of its own standard deviations.
TEST(ReducedChi2Spread, NoiseEstimatorSpreadIsTheOptionsDefault) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = 2000, series = 400;
  double sum = 0, sum2 = 0;
  std::vector<double> y(n);
  for (int k = 0; k < series; ++k) {
    for (double& v : y) v = normal(rng);
    const double s = EstimateNoiseSigma(y);
    sum += s;
    sum2 += s * s;
  }
  const double mean = sum / series;
  const double sd = std::sqrt((sum2 - series * mean * mean) / (series - 1));
  EXPECT_NEAR(mean, 1.0, 0.01);
  EXPECT_NEAR(sd * std::sqrt(static_cast<double>(n)),
              VerdictOptions().noise_estimate_relative_std,
              0.12 * VerdictOptions().noise_estimate_relative_std);
}

TEST(JudgeCalibration, UsableWhenItFitsToItsNoiseAndValidates) {
  const CalibrationVerdict v =
      JudgeCalibration(GoodFit(), GoodValidation(), {});
  EXPECT_EQ(v.level, VerdictLevel::kUsable);
  EXPECT_TRUE(v.reasons.empty());
  EXPECT_TRUE(v.reservations.empty());
  EXPECT_EQ(v.Line(), "verdict: usable");
  EXPECT_DOUBLE_EQ(v.reduced_chi2, 1.01);
  EXPECT_NEAR(v.chi2_spread, GoodSpread(), 1e-15);
  EXPECT_NEAR(v.chi2_band, 3 * GoodSpread(), 1e-15);
  ASSERT_EQ(v.validation.size(), 3u);
  EXPECT_EQ(v.validation[1].name, "p1");
  EXPECT_DOUBLE_EQ(v.validation[1].nominal_fit_percent, 84.61);
  EXPECT_DOUBLE_EQ(v.validation[1].calibrated_fit_percent, 97.15);
  EXPECT_FALSE(v.validation[1].worse);
}

TEST(JudgeCalibration, ChiSquareFarAboveItsSpreadIsNotToBeUsed) {
  IdentifySummary fit = GoodFit();
  fit.reduced_chi2 = 4000;
  const CalibrationVerdict v = JudgeCalibration(fit, GoodValidation(), {});
  EXPECT_EQ(v.level, VerdictLevel::kNotToBeUsed);
  EXPECT_EQ(v.Line(),
            "verdict: not to be used: reduced chi-square 4000 (expected 1 "
            "+- 0.059)");
  // Just above the limit, and just above the band.
  fit.reduced_chi2 = 1.51;
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).reasons,
            std::vector<std::string>{
                "reduced chi-square 1.51 (expected 1 +- 0.059)"});
}

TEST(JudgeCalibration, ChiSquareModeratelyOutsideItsBandIsAReservation) {
  IdentifySummary fit = GoodFit();
  fit.reduced_chi2 = 1.2;
  CalibrationVerdict v = JudgeCalibration(fit, GoodValidation(), {});
  EXPECT_EQ(v.level, VerdictLevel::kUsableWithReservations);
  EXPECT_EQ(v.Line(),
            "verdict: usable with reservations: reduced chi-square 1.2 "
            "(expected 1 +- 0.059): the model misses part of the signal");
  fit.reduced_chi2 = 0.8;
  v = JudgeCalibration(fit, GoodValidation(), {});
  EXPECT_EQ(v.reservations,
            std::vector<std::string>{
                "reduced chi-square 0.8 (expected 1 +- 0.059): the noise "
                "levels are larger than the residuals, the intervals too "
                "wide"});
  // Inside the band on either side: nothing to say.
  for (const double chi2 : {1 + 2.9 * GoodSpread(), 1 - 2.9 * GoodSpread()}) {
    fit.reduced_chi2 = chi2;
    EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).level,
              VerdictLevel::kUsable)
        << chi2;
  }
}

TEST(JudgeCalibration, TheChiSquareLimitOnlyAppliesBeyondTheBand) {
  // A tiny log with given noise levels: 20 degrees of freedom spread the
  // reduced chi-square by sqrt(2 / 20) = 0.32, so 1.6 is no evidence.
  IdentifySummary fit = GoodFit();
  for (ChannelResidualStats& c : fit.channels) c.sigma_estimated = false;
  fit.num_residuals = 30;
  fit.num_unknowns = 10;
  fit.reduced_chi2 = 1.6;
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).level,
            VerdictLevel::kUsable);
  fit.reduced_chi2 = 2.0;
  EXPECT_EQ(
      JudgeCalibration(fit, GoodValidation(), {}).reasons,
      std::vector<std::string>{"reduced chi-square 2 (expected 1 +- 0.95)"});
}

TEST(JudgeCalibration, ValidationWorseThanNominalIsNotToBeUsed) {
  IdentifySummary fit = GoodFit();
  fit.reduced_chi2 = 4000;
  CompareResult val = GoodValidation();
  ChannelFit& p1 = val.runs[1][1].channels[1];
  p1.fit_percent = 71.2;
  p1.rms = 2.1e5;
  val.runs[0][1].channels[1].fit_percent = 83.1;
  // The free run is not judged.
  val.runs[1][0].channels[2].rms = 1e9;
  const CalibrationVerdict v = JudgeCalibration(fit, val, {});
  EXPECT_EQ(v.level, VerdictLevel::kNotToBeUsed);
  EXPECT_EQ(v.Line(),
            "verdict: not to be used: validation p1 fit 71.2 % vs nominal "
            "83.1 %; reduced chi-square 4000 (expected 1 +- 0.059)");
  EXPECT_TRUE(v.validation[1].worse);
  EXPECT_FALSE(v.validation[2].worse);
}

TEST(JudgeCalibration, ValidationWithinTheToleranceCountsAsAsGood) {
  CompareResult val = GoodValidation();
  ChannelFit& nom = val.runs[0][1].channels[0];
  ChannelFit& cal = val.runs[1][1].channels[0];
  nom.fit_percent = 99.9;
  nom.rms = 2e-5;
  cal.fit_percent = 99.899;
  cal.rms = 2e-5 * 1.009;
  CalibrationVerdict v = JudgeCalibration(GoodFit(), val, {});
  EXPECT_EQ(v.level, VerdictLevel::kUsable);
  EXPECT_FALSE(v.validation[0].worse);
  // Beyond the 1 %: worse, with the digits that tell the fits apart.
  cal.fit_percent = 99.898;
  cal.rms = 2e-5 * 1.011;
  v = JudgeCalibration(GoodFit(), val, {});
  EXPECT_EQ(v.reasons, std::vector<std::string>{
                           "validation x_p fit 99.898 % vs nominal 99.9 %"});
  VerdictOptions o;
  o.validation_rms_tolerance = 0.02;
  EXPECT_EQ(JudgeCalibration(GoodFit(), val, {}, o).level,
            VerdictLevel::kUsable);
  // The free run judged instead: its channels are the same here.
  o.validation_mode = CompareMode::kFreeRun;
  val.runs[1][0].channels[2].rms = 1e9;
  val.runs[1][0].channels[2].fit_percent = -50;
  EXPECT_EQ(
      JudgeCalibration(GoodFit(), val, {}, o).reasons,
      std::vector<std::string>{"validation p2 fit -50 % vs nominal 88.2 %"});
}

TEST(JudgeCalibration, FailedValidationRuns) {
  CompareResult val = GoodValidation();
  val.runs[1][1].ok = false;
  val.runs[1][1].message = "CVODES failed at t = 0.3 s";
  CalibrationVerdict v = JudgeCalibration(GoodFit(), val, {});
  EXPECT_EQ(v.Line(),
            "verdict: not to be used: validation: the calibrated model's "
            "simulation failed (CVODES failed at t = 0.3 s)");
  EXPECT_TRUE(v.validation.empty());
  val = GoodValidation();
  val.runs[0][1].ok = false;
  v = JudgeCalibration(GoodFit(), val, {});
  EXPECT_EQ(v.Line(),
            "verdict: usable with reservations: validation: the nominal "
            "model's simulation failed, so the calibrated one is not "
            "compared with it");
}

TEST(JudgeCalibration, AFitThatDidNotConvergeIsNotToBeUsed) {
  IdentifySummary fit = GoodFit();
  fit.termination = IdentifyTermination::kMaxIterations;
  fit.iterations = 100;
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).Line(),
            "verdict: not to be used: the fit did not converge (it stopped "
            "at the iteration limit after 100 iterations)");
  // A failed fit says only that: its other figures mean nothing.
  fit.termination = IdentifyTermination::kFailure;
  fit.message = "every start failed";
  fit.reduced_chi2 = std::nan("");
  const CalibrationVerdict v = JudgeCalibration(fit, GoodValidation(), {});
  EXPECT_EQ(v.Line(),
            "verdict: not to be used: the fit failed: every start "
            "failed");
  EXPECT_TRUE(v.reservations.empty());
  EXPECT_TRUE(v.validation.empty());
}

TEST(JudgeCalibration, AParameterOnABoundIsNotToBeUsed) {
  IdentifySummary fit = GoodFit();
  fit.estimates[1].estimate = 1000;
  fit.estimates[1].at_bound = true;
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).Line(),
            "verdict: not to be used: friction.coulomb ended on its upper "
            "bound (1000 N)");
  fit.estimates[1].estimate = 0;
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).reasons,
            std::vector<std::string>{
                "friction.coulomb ended on its lower bound (0 N)"});
}

TEST(JudgeCalibration, AChiSquareThatCannotBeComputedIsNotToBeUsed) {
  IdentifySummary fit = GoodFit();
  fit.reduced_chi2 = std::nan("");
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).Line(),
            "verdict: not to be used: the reduced chi-square could not be "
            "computed");
}

TEST(JudgeCalibration, WhatTheLogDoesNotDetermineIsAReservation) {
  IdentifySummary fit = GoodFit();
  fit.estimates[1].identifiable = false;
  fit.estimates[1].std = 128;  // 80 % of 160 N
  fit.correlation = {{1.0, -0.97}, {-0.97, 1.0}};
  CalibrationVerdict v = JudgeCalibration(fit, GoodValidation(), {});
  EXPECT_EQ(v.Line(),
            "verdict: usable with reservations: friction.coulomb is not "
            "determined by this log (relative std 80 %, correlation -0.970 "
            "with fluid.bulk_modulus)");
  fit.estimates[1].std = kInf;
  fit.correlation = {{1.0, std::nan("")}, {std::nan(""), std::nan("")}};
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).reservations,
            std::vector<std::string>{
                "friction.coulomb is not determined by this log (no finite "
                "std)"});
  // Without a covariance nothing is determined: one reservation says so.
  fit.covariance_ok = false;
  fit.estimates[0].identifiable = false;
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).reservations,
            std::vector<std::string>{
                "no parameter's uncertainty could be computed (the "
                "covariance failed)"});
}

TEST(JudgeCalibration, MultistartSpreadBeyondAnIntervalIsAReservation) {
  IdentifySummary fit = GoodFit();
  fit.starts.resize(4);
  fit.spread_min = {1.199e8, 150};
  fit.spread_max = {1.201e8, 161};
  EXPECT_EQ(JudgeCalibration(fit, GoodValidation(), {}).Line(),
            "verdict: usable with reservations: friction.coulomb: starts "
            "within 1 % of the best cost reach 150 .. 161, outside its 95 % "
            "interval");
}

TEST(JudgeCalibration, EachStructureFindingIsAReservation) {
  const std::vector<StructureFinding> findings = {
      {"p1", "non-zero mean residual: a sensor offset",
       "free sensor.p1_offset"},
      {"", "residuals jump at x_s = 0 in both directions: valve overlap", ""}};
  CalibrationVerdict v =
      JudgeCalibration(GoodFit(), GoodValidation(), findings);
  EXPECT_EQ(v.level, VerdictLevel::kUsableWithReservations);
  EXPECT_EQ(v.Line(),
            "verdict: usable with reservations: p1: non-zero mean residual: "
            "a sensor offset (free sensor.p1_offset); residuals jump at x_s "
            "= 0 in both directions: valve overlap");
  // With a reason besides, the line names the reasons; the reservations
  // are kept.
  IdentifySummary fit = GoodFit();
  fit.reduced_chi2 = 4000;
  v = JudgeCalibration(fit, GoodValidation(), findings);
  EXPECT_EQ(v.Line(),
            "verdict: not to be used: reduced chi-square 4000 (expected 1 "
            "+- 0.059)");
  EXPECT_EQ(v.reservations.size(), 2u);
}

TEST(JudgeCalibration, RejectsBadOptionsAndAValidationOfOneSet) {
  const struct {
    void (*set)(VerdictOptions*);
    const char* error;
  } cases[] = {
      {[](VerdictOptions* o) { o->chi2_sigmas = 0; },
       "VerdictOptions: chi2_sigmas must be positive and finite"},
      {[](VerdictOptions* o) { o->noise_estimate_relative_std = -1; },
       "VerdictOptions: noise_estimate_relative_std must be >= 0 and finite"},
      {[](VerdictOptions* o) { o->max_reduced_chi2 = 1; },
       "VerdictOptions: max_reduced_chi2 must be above 1"},
      {[](VerdictOptions* o) { o->validation_rms_tolerance = std::nan(""); },
       "VerdictOptions: validation_rms_tolerance must be >= 0 and finite"},
  };
  for (const auto& c : cases) {
    VerdictOptions o;
    c.set(&o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_EQ(error, c.error);
    try {
      JudgeCalibration(GoodFit(), GoodValidation(), {}, o);
      ADD_FAILURE() << "no throw: " << c.error;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), c.error);
    }
  }
  EXPECT_TRUE(VerdictOptions().IsValid(nullptr));
  CompareResult one = GoodValidation();
  one.runs.resize(1);
  try {
    JudgeCalibration(GoodFit(), one, {});
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "JudgeCalibration: the validation must compare two sets "
              "(nominal, calibrated), got 1");
  }
}

// The calibrated design's holds at the three design masses on one plant:
// 0.8 um and 2 reversals at 20 and 100 kg (a settled loop), the given
// figures at 125 kg; the default hold limit of 0.5 mm.
std::vector<ClosedLoopHold> Holds(const std::string& plant, bool true_plant,
                                  double peak_to_peak, int sign_changes,
                                  double max_sign_changes = kInf) {
  std::vector<ClosedLoopHold> h;
  for (const double m : {20.0, 100.0, 125.0}) {
    ClosedLoopHold c;
    c.plant = plant;
    c.true_plant = true_plant;
    c.mass = m;
    c.peak_to_peak = m == 125.0 ? peak_to_peak : 8e-7;
    c.sign_changes = m == 125.0 ? sign_changes : 2;
    c.max_peak_to_peak = 5e-4;
    c.max_sign_changes = max_sign_changes;
    c.limit_cycle = m == 125.0 && peak_to_peak > 5e-4;
    c.cycle_frequency = c.limit_cycle ? 2.04 : std::nan("");
    h.push_back(c);
  }
  return h;
}

// The holds on the calibrated model followed by those on the truth plant,
// as calibrate with --truth passes them.
std::vector<ClosedLoopHold> BothPlants(
    std::vector<ClosedLoopHold> calibrated,
    const std::vector<ClosedLoopHold>& truth) {
  calibrated.insert(calibrated.end(), truth.begin(), truth.end());
  return calibrated;
}

// The verdict of a good fit and validation once holds are judged.
CalibrationVerdict GoodCalibrationWith(
    const std::vector<ClosedLoopHold>& holds) {
  CalibrationVerdict v = JudgeCalibration(GoodFit(), GoodValidation(), {});
  JudgeClosedLoop(holds, &v);
  return v;
}

// A good calibration whose holds make one finding: of level, with line,
// and nothing of the other kind (a reason makes no reservation and back).
void ExpectOneCycleFinding(const std::vector<ClosedLoopHold>& holds,
                           VerdictLevel level, const std::string& line) {
  const CalibrationVerdict v = GoodCalibrationWith(holds);
  EXPECT_EQ(v.level, level);
  EXPECT_TRUE(level == VerdictLevel::kNotToBeUsed ? v.reservations.empty()
                                                  : v.reasons.empty());
  EXPECT_EQ(v.Line(), line);
}

TEST(JudgeClosedLoop, ADesignThatCyclesOnTheTruthIsNotToBeUsed) {
  ExpectOneCycleFinding(
      BothPlants(Holds("calibrated", false, 3e-6, 2),
                 Holds("truth", true, 1.02e-3, 9)),
      VerdictLevel::kNotToBeUsed,
      "verdict: not to be used: the calibrated design limit-cycles on "
      "the truth plant at 125 kg (hold peak-to-peak 1.02 mm > 0.5 mm, "
      "9 sign changes of u, 2.04 Hz)");
}

TEST(JudgeClosedLoop, ACycleOnTheCalibratedModelIsAReservation) {
  // Within the peak-to-peak limit, but more reversals than allowed.
  ExpectOneCycleFinding(Holds("calibrated", false, 2e-4, 12, 4),
                        VerdictLevel::kUsableWithReservations,
                        "verdict: usable with reservations: the calibrated "
                        "design limit-cycles on the calibrated plant at 125 "
                        "kg (hold peak-to-peak 0.2 mm, 12 sign changes of u "
                        "> 4)");
}

TEST(JudgeClosedLoop, HoldsWithinTheirRequirementsLeaveTheVerdict) {
  const CalibrationVerdict v =
      GoodCalibrationWith(BothPlants(Holds("calibrated", false, 4.9e-4, 40),
                                     Holds("truth", true, 4.9e-4, 40)));
  EXPECT_EQ(v.level, VerdictLevel::kUsable);
  EXPECT_EQ(v.Line(), "verdict: usable");
  // A verdict already not to be used stays so, with the cycle added.
  IdentifySummary fit = GoodFit();
  fit.reduced_chi2 = 4000;
  CalibrationVerdict bad = JudgeCalibration(fit, GoodValidation(), {});
  JudgeClosedLoop(Holds("truth", true, 1.02e-3, 9), &bad);
  EXPECT_EQ(bad.level, VerdictLevel::kNotToBeUsed);
  ASSERT_EQ(bad.reasons.size(), 2u);
  EXPECT_EQ(bad.reasons[1].rfind("the calibrated design limit-cycles on the "
                                 "truth plant at 125 kg",
                                 0),
            0u);
}

TEST(VerdictLevel, Names) {
  EXPECT_EQ(ToString(VerdictLevel::kUsable), "usable");
  EXPECT_EQ(ToString(VerdictLevel::kUsableWithReservations),
            "usable with reservations");
  EXPECT_EQ(ToString(VerdictLevel::kNotToBeUsed), "not to be used");
}

}  // namespace
}  // namespace hsd
