// Identification on closed-loop logs made in the test: recovery from
// noise-free data, the statistics on noisy data, identifiability warnings,
// the sensitivity Jacobian against Ceres' numeric one, failures and the
// user-input errors.
#include "hsd/identify/identify.h"

#include <ceres/cost_function.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hsd/identify/report.h"
#include "hsd/model/param_file.h"
#include "identify_test_util.h"
#include "shooting_problem.h"
#include "shooting_test_util.h"
#include "test_util.h"

namespace hsd {
namespace {

using internal::ShootingProblem;
using testing::kSigmaP;
using testing::kSigmaX;
using testing::ProblemJacobian;
using testing::WornRigTruth;

double RelativeError(const ParameterEstimate& e, const Parameters& truth) {
  return (e.estimate - truth[e.param]) / truth[e.param];
}

TEST(Identify, NoiseFreeLogRecoversEveryFreeParameter) {
  // Truth: the worn rig, 17 % to 300 % away from the nominal start.
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(2.0);
  // The log is accurate to rtol 1e-10; so must the model be, or its
  // integration error biases the weakly seen parameters (measured: 1e-4 of
  // leakage.external at rtol 1e-7).
  const IdentifyOptions o = testing::GivenNoiseOptions(1e-10, 1e-6);
  const IdentifySummary s = Identify(Parameters(), log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.termination, IdentifyTermination::kConverged);
  ASSERT_EQ(s.estimates.size(), 10u);
  for (const ParameterEstimate& e : s.estimates) {
    if (truth[e.param] == 0) {
      // A sensor offset, off in the truth: within 10 Pa, 3e-6 of the
      // 3 MPa pressures (the 1e-4 relative of the others would be 300 Pa).
      EXPECT_NEAR(e.estimate, 0.0, 10.0) << Spec(e.param).key;
      EXPECT_DOUBLE_EQ(s.calibrated[e.param], e.estimate);
      continue;
    }
    // Measured: at most 2.1e-5.
    EXPECT_NEAR(RelativeError(e, truth), 0.0, 1e-4) << Spec(e.param).key;
    EXPECT_DOUBLE_EQ(s.calibrated[e.param], e.estimate);
  }
  // The residuals are integration error only: far below one noise level.
  EXPECT_LT(s.final_cost, 1e-2);
}

TEST(Identify, NoisyWornRigLogGivesEstimatesWithinTheirUncertainty) {
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(4.0, 7);
  // Noise estimated from the data, as on a rig.
  const IdentifySummary s = Identify(Parameters(), log, IdentifyOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.channels.size(), 3u);
  for (const ChannelResidualStats& c : s.channels) {
    EXPECT_TRUE(c.sigma_estimated);
    const double sigma = c.name == "x_p" ? kSigmaX : kSigmaP;
    // The third-difference estimate of 4000 samples: within 10 %.
    EXPECT_NEAR(c.sigma, sigma, 0.1 * sigma) << c.name;
    // At the estimate the residuals are the noise.
    EXPECT_NEAR(c.rms, sigma, 0.1 * sigma) << c.name;
  }
  EXPECT_NEAR(s.reduced_chi2, 1.0, 0.1);
  for (const ParameterEstimate& e : s.estimates) {
    ASSERT_TRUE(std::isfinite(e.std)) << Spec(e.param).key;
    EXPECT_LT(std::abs(e.estimate - truth[e.param]), 3 * e.std)
        << Spec(e.param).key;
  }
  for (const ParameterEstimate& e : s.estimates) {
    if (e.param == Param::kBulkModulus || e.param == Param::kViscousFriction ||
        e.param == Param::kCoulombFriction ||
        e.param == Param::kInternalLeakage) {
      EXPECT_NEAR(RelativeError(e, truth), 0.0, 0.1) << Spec(e.param).key;
    }
  }
  // A correlation matrix with a unit diagonal.
  ASSERT_EQ(s.correlation.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_DOUBLE_EQ(s.correlation[i][i], 1.0);
}

// Rig loggers lose rows. The input over a gap is unknown, so segments must
// not span one (measured before they were cut at gaps: 0.5 % of rows lost
// put bulk modulus and viscous friction 5 and 9 std off the truth, with a
// reduced chi-square of 1.0 that hid it). Rows go singly, in pairs, and so
// that one sample stands alone between two gaps.
TEST(Identify, LogWithLostRowsGivesEstimatesWithinTheirUncertainty) {
  const Parameters truth = WornRigTruth();
  Log full = testing::WornRigLog(4.0, 7);
  std::vector<bool> keep(static_cast<std::size_t>(full.num_rows), true);
  for (int k = 37; k < full.num_rows - 3; k += 97) {
    keep[static_cast<std::size_t>(k)] = false;
    if (k % 3 == 0) keep[static_cast<std::size_t>(k + 1)] = false;
    if (k % 3 == 1) keep[static_cast<std::size_t>(k + 2)] = false;
  }
  const Log log = testing::KeepRows(full, keep);
  int lost = 0;
  for (const bool k : keep) lost += !k;
  ASSERT_EQ(log.num_rows, full.num_rows - lost);
  ASSERT_GT(lost, 50);

  const IdentifySummary s = Identify(Parameters(), log, IdentifyOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  // Each gap closes a segment early: more segments than the 40 of 4 s.
  EXPECT_GT(s.num_segments, 40);
  EXPECT_NEAR(s.reduced_chi2, 1.0, 0.1);
  for (const ParameterEstimate& e : s.estimates) {
    ASSERT_TRUE(std::isfinite(e.std)) << Spec(e.param).key;
    EXPECT_LT(std::abs(e.estimate - truth[e.param]), 3 * e.std)
        << Spec(e.param).key;
  }
}

// From the nominal start the default run must end at the chi-square its
// noise gives, not at an early stop: with the noise levels given, a fit
// that explains the data has a reduced chi-square of 1 +- sqrt(2 / dof).
TEST(Identify, DefaultRunReachesTheChiSquareOfItsNoise) {
  for (const std::uint64_t seed : {31u, 32u}) {
    const Log log = testing::WornRigLog(2.0, seed);
    const IdentifySummary s =
        Identify(Parameters(), log, testing::GivenNoiseOptions());
    ASSERT_TRUE(s.ok()) << s.message;
    const double dof = s.num_residuals - s.num_unknowns;
    EXPECT_NEAR(s.reduced_chi2, 1.0, 4 * std::sqrt(2 / dof)) << "seed " << seed;
    // The estimate is within a fraction of one std (a cost change of 0.5)
    // of the optimum.
    EXPECT_LT(s.predicted_decrease, 0.5) << "seed " << seed;
    for (const std::string& w : s.warnings) {
      EXPECT_EQ(w.find("Gauss-Newton"), std::string::npos) << w;
    }
  }
}

TEST(Identify, NinetyFivePercentIntervalsCoverTheTruth) {
  // One noise-free run, 20 noise draws, each fit warm-started at the truth.
  const Parameters truth = WornRigTruth();
  const Log clean = testing::WornRigLog(1.0);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.staged_start = false;  // the start is the truth: no far-start warm-up
  int inside = 0, total = 0;
  // Per parameter: the sums of the squared errors and squared reported std
  // (in theta: relative for log-scale entries).
  std::vector<double> error2(10, 0.0), std2(10, 0.0);
  for (int seed = 1; seed <= 20; ++seed) {
    Log log = clean;
    testing::AddNoise(&log, kSigmaX, kSigmaP, 1000 + seed);
    const IdentifySummary s = Identify(truth, log, o);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(s.estimates.size(), 10u);
    for (std::size_t i = 0; i < s.estimates.size(); ++i) {
      const ParameterEstimate& e = s.estimates[i];
      ++total;
      if (e.lower95 <= truth[e.param] && truth[e.param] <= e.upper95) ++inside;
      const bool log_scale = Spec(e.param).log_scale;
      const double error = log_scale ? std::log(e.estimate / truth[e.param])
                                     : e.estimate - truth[e.param];
      const double sd = log_scale ? e.std / e.estimate : e.std;
      error2[i] += error * error;
      std2[i] += sd * sd;
    }
  }
  ASSERT_EQ(total, 200);
  RecordProperty("inside", inside);
  // Nominal 95 %: 190 of 200. The band 88-99 % fails intervals too narrow
  // and too wide (three times the std covers everything).
  EXPECT_GE(inside, 176) << inside << " of " << total;
  EXPECT_LE(inside, 198) << inside << " of " << total;
  // The empirical std about the truth against the reported one. Pooled
  // over the 200 standardised errors (chi-square, 200 degrees of freedom:
  // a right std gives 1 +- 0.05) within 0.75-1.33; per parameter, 20
  // squared errors put a right std within 0.6-1.67 with probability above
  // 0.995. A std three times too large or small fails both.
  double pooled = 0, count = 0;
  for (int i = 0; i < 10; ++i) {
    const double ratio = std::sqrt(error2[i] / std2[i]);
    EXPECT_GT(ratio, 0.6) << i;
    EXPECT_LT(ratio, 1.67) << i;
    pooled += error2[i] / std2[i] * 20;
    count += 20;
  }
  RecordProperty("pooled_ratio", std::to_string(std::sqrt(pooled / count)));
  EXPECT_GT(std::sqrt(pooled / count), 0.75);
  EXPECT_LT(std::sqrt(pooled / count), 1.33);
}

TEST(Identify, LogWithoutExcitationNamesTheUndeterminedParameters) {
  // The reference holds the piston where it starts: the friction never
  // acts, so no friction parameter can be determined.
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(1.0, 3, "constant:value=0.05");
  const IdentifySummary s = Identify(Parameters(), log, IdentifyOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_FALSE(s.warnings.empty());
  std::string all;
  for (const std::string& w : s.warnings) all += w + "\n";
  for (const ParameterEstimate& e : s.estimates) {
    const std::string key(Spec(e.param).key);
    if (key.rfind("friction.", 0) != 0) continue;
    EXPECT_FALSE(e.identifiable) << key;
    EXPECT_NE(all.find(key), std::string::npos) << key << "\n" << all;
  }
  // The warnings say what would help.
  EXPECT_NE(all.find("needs"), std::string::npos) << all;
  // However wide, an interval stays in the physical range: a log-scale
  // entry's by its logarithm, a linear one cut at its table bound (a
  // friction force is never negative).
  for (const ParameterEstimate& e : s.estimates) {
    const ParamSpec& spec = Spec(e.param);
    if (e.interval_kind == IntervalKind::kNone) continue;
    if (spec.min_kind != Bound::kNone) {
      EXPECT_GE(e.lower95, spec.min) << spec.key;
    }
    EXPECT_EQ(e.interval_kind,
              spec.log_scale ? IntervalKind::kLogWald
              : e.estimate - 1.959963984540054 * e.std < spec.min
                  ? IntervalKind::kClippedWald
                  : IntervalKind::kWald)
        << spec.key;
  }
  const ParameterEstimate* coulomb = nullptr;
  for (const ParameterEstimate& e : s.estimates) {
    if (e.param == Param::kCoulombFriction) coulomb = &e;
  }
  ASSERT_NE(coulomb, nullptr);
  ASSERT_TRUE(std::isfinite(coulomb->std));
  EXPECT_EQ(coulomb->interval_kind, IntervalKind::kClippedWald);
  EXPECT_EQ(coulomb->lower95, 0.0);
}

// The shooting problem of log from start with the default free parameters.
ShootingProblem DefaultProblem(const Parameters& start, const Log& log,
                               const IdentifyOptions& o) {
  return ShootingProblem(
      start, log,
      MakeFreeParameters(start, DefaultFreeParameters(), {}, nullptr), o);
}

TEST(Identify, SensitivityJacobianMatchesCeresNumericJacobian) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3);
  // Both at tight tolerances, so that the difference is the
  // differentiation; Ridders' extrapolation from 1e-3 steps, because
  // central differences of an adaptive integration are limited by its
  // noise (measured: 1e-4 at best).
  IdentifyOptions o = testing::GivenNoiseOptions(1e-12, 1e-8);
  o.numeric_method = NumericMethod::kRidders;
  o.numeric_relative_step = 1e-3;
  const Parameters start;  // nominal: far from the optimum for this log
  const ShootingProblem sp = DefaultProblem(start, log, o);
  ASSERT_EQ(sp.num_segments(), 3);
  const Eigen::MatrixXd js = ProblemJacobian(sp, JacobianMode::kSensitivity,
                                             sp.StartTheta(), sp.StartStates());
  const Eigen::MatrixXd jn = ProblemJacobian(sp, JacobianMode::kNumeric,
                                             sp.StartTheta(), sp.StartStates());
  ASSERT_EQ(js.rows(), jn.rows());
  ASSERT_EQ(js.cols(), 10 + 4 * 3);
  // Measured: 8e-7 for each block.
  const Eigen::MatrixXd dt = js.leftCols(8) - jn.leftCols(8);
  EXPECT_LT(dt.norm() / jn.leftCols(8).norm(), 1e-5);
  const Eigen::MatrixXd dz = js.rightCols(12) - jn.rightCols(12);
  EXPECT_LT(dz.norm() / jn.rightCols(12).norm(), 1e-5);
  // Column by column for the parameters; the worst measured 1.4e-5.
  for (int c = 0; c < 8; ++c) {
    EXPECT_LT((js.col(c) - jn.col(c)).norm() / jn.col(c).norm(), 1e-4)
        << "column " << c;
  }
}

TEST(Identify, ARepeatedResidualEvaluationIsAnsweredWithoutIntegrating) {
  // Ceres' projected line search evaluates its full step and then the same
  // candidate again: the segment answers the second from its memo.
  const Log log = testing::WornRigLog(0.3);
  const IdentifyOptions o = testing::GivenNoiseOptions();
  const ShootingProblem sp = DefaultProblem(Parameters(), log, o);
  internal::ShootingCounters counters;
  const std::unique_ptr<ceres::CostFunction> cost =
      sp.SegmentCostFunction(0, JacobianMode::kSensitivity, &counters);
  std::vector<double> theta = sp.StartTheta();
  std::vector<double> states = sp.StartStates();
  const double* blocks[] = {theta.data(), states.data(), states.data() + 4};
  const auto rows = static_cast<std::size_t>(cost->num_residuals());
  std::vector<double> first(rows), again(rows), moved(rows);
  ASSERT_TRUE(cost->Evaluate(blocks, first.data(), nullptr));
  ASSERT_TRUE(cost->Evaluate(blocks, again.data(), nullptr));
  EXPECT_EQ(counters.integrations, 1);
  EXPECT_EQ(first, again);
  // Another point integrates; so does the first one again (the memo holds
  // the last point only), to the same residuals.
  theta[0] += 1e-3;
  ASSERT_TRUE(cost->Evaluate(blocks, moved.data(), nullptr));
  EXPECT_EQ(counters.integrations, 2);
  EXPECT_NE(first, moved);
  theta[0] -= 1e-3;
  ASSERT_TRUE(cost->Evaluate(blocks, again.data(), nullptr));
  EXPECT_EQ(counters.integrations, 3);
  EXPECT_EQ(first, again);
  // A Jacobian evaluation always integrates.
  std::vector<double> jt(rows * theta.size()), jz(rows * 4), jn(rows * 4);
  double* jacobians[] = {jt.data(), jz.data(), jn.data()};
  ASSERT_TRUE(cost->Evaluate(blocks, again.data(), jacobians));
  EXPECT_EQ(counters.integrations, 4);
}

TEST(Identify, SimulationOnSeveralThreadsEqualsOneThread) {
  const Log log = testing::WornRigLog(0.3);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.segment_length = 0.05;
  const ShootingProblem one = DefaultProblem(Parameters(), log, o);
  o.num_threads = 3;
  const ShootingProblem three = DefaultProblem(Parameters(), log, o);
  ASSERT_EQ(one.num_segments(), 6);
  const std::vector<double> theta = one.StartTheta();
  const std::vector<double> states = one.StartStates();
  std::vector<ModelOutput> x1, x3;
  std::string error;
  ASSERT_TRUE(one.Simulate(theta.data(), states.data(), &x1, &error)) << error;
  ASSERT_TRUE(three.Simulate(theta.data(), states.data(), &x3, &error))
      << error;
  ASSERT_EQ(x1.size(), x3.size());
  for (std::size_t k = 0; k < x1.size(); ++k) {
    for (int i = 0; i < 5; ++i) {
      // Bit for bit (NaN where no segment covers a sample).
      const bool same = x1[k][i] == x3[k][i] ||
                        (std::isnan(x1[k][i]) && std::isnan(x3[k][i]));
      ASSERT_TRUE(same) << "sample " << k << " entry " << i;
    }
  }
}

TEST(Identify, CvodesFailureRejectsTheEvaluationAndFailsTheRunCleanly) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.max_steps = 1;  // no sample interval can be integrated in one step
  const Parameters start;
  const ShootingProblem sp = DefaultProblem(start, log, o);
  std::vector<double> theta = sp.StartTheta();
  std::vector<double> states = sp.StartStates();
  ceres::Problem cp;
  sp.AddResidualBlocks(&cp, theta.data(), states.data(),
                       JacobianMode::kSensitivity, nullptr);
  double cost = 0;
  EXPECT_FALSE(cp.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr,
                           nullptr, nullptr));
  const IdentifySummary s = Identify(start, log, o);
  EXPECT_EQ(s.termination, IdentifyTermination::kFailure);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(s.message.empty());
}

TEST(Identify, RobustLossResistsOutliers) {
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(2.0, 11);
  // 1 % of the p1 samples are spikes of 50 noise levels.
  std::vector<double>& p1 = log.channels[Index(Channel::kP1)].values;
  for (std::size_t k = 50; k < p1.size(); k += 100) p1[k] += 50 * kSigmaP;
  IdentifyOptions o = testing::GivenNoiseOptions();
  const IdentifySummary plain = Identify(Parameters(), log, o);
  o.loss = RobustLoss::kHuber;
  o.loss_scale = 3;
  const IdentifySummary huber = Identify(Parameters(), log, o);
  ASSERT_TRUE(plain.ok() && huber.ok());
  // Spikes of 50 sigma in 1 % of one of three channels: plain least
  // squares sees 1 + 0.01 * 50^2 / 3 = 9.3 times the noise variance
  // (measured 9.25), and its intervals widen by that; Huber's residuals are
  // near the noise (measured 1.96: the spikes still count linearly).
  EXPECT_GT(plain.reduced_chi2, 5.0);
  EXPECT_LT(huber.reduced_chi2, 2.5);
  ASSERT_EQ(huber.estimates.size(), plain.estimates.size());
  for (std::size_t i = 0; i < huber.estimates.size(); ++i) {
    const ParameterEstimate& e = huber.estimates[i];
    EXPECT_LT(std::abs(e.estimate - truth[e.param]), 3 * e.std)
        << Spec(e.param).key;
    // Measured: each Huber std at most 0.5 of the plain one.
    EXPECT_LT(e.std, 0.7 * plain.estimates[i].std) << Spec(e.param).key;
  }
}

TEST(Identify, MultistartKeepsTheBestAndReportsTheSpread) {
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(1.0, 5);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction,
            Param::kCoulombFriction};
  // Bounds near the truth keep the Latin hypercube starts integrable fast.
  o.bounds = {ParseBound("fluid.bulk_modulus=5e7:3e8"),
              ParseBound("friction.viscous=100:2000"),
              ParseBound("friction.coulomb=20:400")};
  o.starts = 3;
  o.num_threads = 2;
  const IdentifySummary s = Identify(Parameters(), log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.starts.size(), 3u);
  for (const StartResult& r : s.starts) {
    if (r.termination != IdentifyTermination::kFailure) {
      EXPECT_GE(r.final_cost, s.final_cost);
    }
  }
  EXPECT_DOUBLE_EQ(s.starts[s.best_start].final_cost, s.final_cost);
  // The start file, then Latin hypercube points: distinct, each inside the
  // bounds.
  for (std::size_t i = 0; i < s.starts.size(); ++i) {
    ASSERT_EQ(s.starts[i].start.size(), 3u);
    for (int d = 0; d < 3; ++d) {
      EXPECT_GE(s.starts[i].start[d], s.estimates[d].lower_bound) << i;
      EXPECT_LE(s.starts[i].start[d], s.estimates[d].upper_bound) << i;
      for (std::size_t k = 0; k < i; ++k) {
        EXPECT_NE(s.starts[i].start[d], s.starts[k].start[d]) << i << k;
      }
    }
  }
  ASSERT_EQ(s.spread_min.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(s.spread_min[i], s.estimates[i].estimate);
    EXPECT_GE(s.spread_max[i], s.estimates[i].estimate);
  }
  EXPECT_GE(s.starts_near_best, 1);
}

TEST(Identify, IdentificationTableLoadsAsAParameterFile) {
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(0.5, 2);
  IdentifyOptions o;
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  const IdentifySummary s = Identify(Parameters(), log, o);
  ASSERT_TRUE(s.ok());
  IdentificationProvenance src;
  src.data_file = "a \"quoted\" name.csv";
  src.data_sha256 = "00ff";
  src.date = UtcNow();
  src.version = ToolkitVersion();
  FormatOptions fo;
  fo.extra_toml = FormatIdentificationToml(s, o, src);
  const std::string text = FormatParameterToml(s.calibrated, fo);
  const Parameters back = ParseParameterToml(text, "calibrated.toml");
  for (int i = 0; i < kNumParams; ++i) {
    const double a = back.values()[i], b = s.calibrated.values()[i];
    EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << i;
  }
  EXPECT_NE(text.find("[identification.parameters.\"fluid.bulk_modulus\"]"),
            std::string::npos);
  EXPECT_NE(text.find("data_file = \"a \\\"quoted\\\" name.csv\""),
            std::string::npos);
  EXPECT_NE(text.find("toolkit_version = \"" + std::string(HSD_VERSION)),
            std::string::npos);
  const nlohmann::json j = IdentificationReportJson(s, o, src);
  EXPECT_EQ(j["correlation"]["matrix"].size(), 2u);
  EXPECT_EQ(j["channels"].size(), 3u);
}

TEST(Identify, BadInputIsRejectedWithAClearMessage) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3);
  auto message = [&](const Log& l, const IdentifyOptions& o) {
    try {
      Identify(Parameters(), l, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  Log no_p2 = log;
  no_p2.channels[Index(Channel::kP2)].present = false;
  EXPECT_EQ(message(no_p2, IdentifyOptions()),
            "the log has no channel 'p2'; identification needs t, u, x_p, p1 "
            "and p2");
  IdentifyOptions longer;
  longer.segment_length = 0.5;
  EXPECT_EQ(message(log, longer),
            "the log spans 0.3 s (301 samples), shorter than one shooting "
            "segment of 0.5 s; give a longer log or a shorter segment length");
  IdentifyOptions bounds;
  bounds.bounds = {ParseBound("friction.coulomb=500:100")};
  EXPECT_EQ(message(log, bounds),
            "bounds of friction.coulomb: lower bound 500 N is not below upper "
            "bound 100 N");
  IdentifyOptions spool;
  spool.free = {Param::kSpoolMass};
  EXPECT_EQ(message(log, spool),
            "parameter 'spool.mass' cannot be fitted: the spool trajectory is "
            "computed from u with the spool parameters fixed (docs/model.md "
            "section 5)");
  IdentifyOptions bad;
  bad.segment_length = -1;
  EXPECT_EQ(message(log, bad),
            "invalid identify options: segment_length = -1 s must be "
            "positive");
  IdentifyOptions stride;
  stride.staged_segment_stride = 0;
  EXPECT_EQ(message(log, stride),
            "invalid identify options: staged_segment_stride = 0 must be at "
            "least 1");
  IdentifyOptions kept;
  kept.staged_min_segments = 0;
  EXPECT_EQ(message(log, kept),
            "invalid identify options: staged_min_segments = 0 must be at "
            "least 1");
  EXPECT_EQ(testing::ThrownMessage([] {
              ParseParameterList("fluid.bulk_modulus, friction.coulom");
            }),
            "unknown parameter 'friction.coulom' (did you mean "
            "'friction.coulomb'?)");
  EXPECT_EQ(testing::ThrownMessage([] { ParseBound("friction.coulomb=5"); }),
            "bound 'friction.coulomb=5' is not KEY=LOWER:UPPER");
}

TEST(ParameterSpace, ThetaIsTheLogarithmOrTheScaledValue) {
  Parameters start;
  start.Set(Param::kInternalLeakage, 0.0);  // a start file without leakage
  std::vector<std::string> notes;
  const std::vector<FreeParameter> f = MakeFreeParameters(
      start, {Param::kInternalLeakage, Param::kCoulombFriction},
      {ParseBound("friction.coulomb=:400")}, &notes);
  ASSERT_EQ(f.size(), 2u);
  // Log scale: the default bounds span two decades either way of the
  // table nominal, and a zero start is floored at the lower bound.
  EXPECT_DOUBLE_EQ(f[0].lower, 1e-14);
  EXPECT_DOUBLE_EQ(f[0].upper, 1e-10);
  EXPECT_DOUBLE_EQ(f[0].start, 1e-14);
  EXPECT_DOUBLE_EQ(f[0].ToTheta(1e-12), std::log(1e-12));
  EXPECT_DOUBLE_EQ(f[0].Derivative(std::log(2e-12)), 2e-12);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("positive floor"), std::string::npos) << notes[0];
  // Linear: theta = p / start, lower bound from the table, upper given.
  EXPECT_DOUBLE_EQ(f[1].ToTheta(150), 1.5);
  EXPECT_DOUBLE_EQ(f[1].lower, 0);
  EXPECT_DOUBLE_EQ(f[1].upper, 400);
}

TEST(EstimateNoiseSigma, RecoversWhiteNoiseOnASmoothSignal) {
  testing::NormalSource normal(42);
  std::vector<double> y(20000);
  for (std::size_t k = 0; k < y.size(); ++k) {
    y[k] = 1e5 * std::sin(1e-3 * k) + 3.0 * normal.Next();
  }
  // 20000 samples: the MAD estimate has a relative std near 1 %.
  EXPECT_NEAR(EstimateNoiseSigma(y), 3.0, 0.1);
}

}  // namespace
}  // namespace hsd
