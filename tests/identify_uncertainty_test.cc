// Tests that catch a wrong uncertainty: the covariance against a dense
// reference computed here, and each uncertainty warning
// (at-bound, chi-square, spread, rank deficiency, collinearity, open
// joints) against a case that must raise it.
#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis.h"
#include "constrained.h"
#include "covariance.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/profile.h"
#include "hsd/model/param_file.h"
#include "identify_test_util.h"
#include "shooting_problem.h"
#include "solve_start.h"
#include "test_util.h"

namespace hsd {
namespace {

using internal::ShootingProblem;
using testing::kSigmaP;
using testing::kSigmaX;
using testing::WornRigTruth;

constexpr double kZ95 = 1.959963984540054;

std::string AllWarnings(const IdentifySummary& s) {
  std::string all;
  for (const std::string& w : s.warnings) all += w + "\n";
  return all;
}

std::string AllNotes(const IdentifySummary& s) {
  std::string all;
  for (const std::string& n : s.notes) all += n + "\n";
  return all;
}

// Analyze at (theta, states) as Identify calls it after a converged fit.
IdentifySummary AnalyzeAt(const ShootingProblem& sp, std::vector<double> theta,
                          std::vector<double> states,
                          const IdentifyOptions& o) {
  IdentifySummary s;
  s.num_residuals = sp.num_residuals();
  s.termination = IdentifyTermination::kConverged;
  internal::Analyze(sp, &theta, &states, o, &s);
  return s;
}

// The covariance of theta from the dense Jacobian of every residual block:
// the measurement rows J_m and the continuity rows C. With B = J_m^T S J_m,
// S each channel's variance ratio (the sandwich of a least-squares fit
// whose residuals have those variances in units of the sigmas it was
// weighted by), it is the theta block of M B M, for M the top-left block
// of the inverse of the KKT matrix [J_m^T J_m, C^T; C, 0] (constrained:
// the continuity exact) or M = (J_m^T J_m + C^T C)^-1 (the weighted fit,
// the continuity rows at their weight and free of noise).
Eigen::MatrixXd DenseCovariance(const ShootingProblem& sp,
                                std::vector<double> theta,
                                std::vector<double> states,
                                const std::vector<double>& ratio,
                                bool constrained = true) {
  ceres::Problem cp;
  sp.AddResidualBlocks(&cp, theta.data(), states.data(),
                       JacobianMode::kSensitivity, nullptr);
  std::vector<ceres::ResidualBlockId> ids;
  cp.GetResidualBlocks(&ids);
  const int nt = sp.num_theta();
  const int n = nt + 4 * sp.num_segments();
  const int nc = static_cast<int>(sp.channels().size());
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(theta.data());
  for (int j = 0; j < sp.num_segments(); ++j) {
    eo.parameter_blocks.push_back(states.data() + 4 * j);
  }
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, n);
  std::vector<Eigen::RowVectorXd> continuity;
  for (const ceres::ResidualBlockId id : ids) {
    std::vector<double*> blocks;
    cp.GetParameterBlocksForResidualBlock(id, &blocks);
    eo.residual_blocks = {id};
    double cost = 0;
    ceres::CRSMatrix crs;
    EXPECT_TRUE(cp.Evaluate(eo, &cost, nullptr, nullptr, &crs));
    const int measured = blocks.size() == 2 ? crs.num_rows : crs.num_rows - 4;
    for (int r = 0; r < crs.num_rows; ++r) {
      Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(n);
      for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) {
        row[crs.cols[i]] = crs.values[i];
      }
      if (r >= measured) {
        continuity.push_back(row);
        continue;
      }
      h += row.transpose() * row;
      b += ratio[static_cast<std::size_t>(r % nc)] * row.transpose() * row;
    }
  }
  const int k = static_cast<int>(continuity.size());
  Eigen::MatrixXd m;
  if (constrained) {
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(n + k, n + k);
    kkt.topLeftCorner(n, n) = h;
    for (int r = 0; r < k; ++r) {
      kkt.block(n + r, 0, 1, n) = continuity[r];
      kkt.block(0, n + r, n, 1) = continuity[r].transpose();
    }
    m = kkt.inverse().topLeftCorner(n, n);
  } else {
    for (const Eigen::RowVectorXd& row : continuity) {
      h += row.transpose() * row;
    }
    m = h.inverse();
  }
  const Eigen::MatrixXd cov = m * b * m;
  return cov.topLeftCorner(nt, nt);
}

// The given noise levels, and four parameters free that the half-second
// worn-rig log determines well (a small dense reference).
IdentifyOptions FourFreeOptions() {
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction,
            Param::kCoulombFriction, Param::kInternalLeakage};
  return o;
}

TEST(IdentifyUncertainty, CovarianceMatchesADenseReference) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.5, 21);
  IdentifyOptions o = FourFreeOptions();
  const ShootingProblem sp(truth, log,
                           MakeFreeParameters(truth, o.free, {}, nullptr), o);
  // The weighted fit's optimum, which Analyze takes to exact continuity.
  internal::ShootingCounters counters;
  std::mutex mutex;
  const internal::StartRun run =
      internal::SolveStart(sp, sp.StartTheta(), sp.StartStates(), o, 0, 1,
                           &counters, &mutex, internal::Clock::now());
  ASSERT_EQ(run.result.termination, IdentifyTermination::kConverged);
  // The weighted fit's own covariance (PenaltyInformation, kept where
  // joints are open): its sandwich against the dense one, the continuity
  // rows free of noise.
  {
    std::vector<double> th = run.theta, z = run.states;
    std::vector<internal::SegmentInformation> blocks;
    ASSERT_TRUE(internal::EvaluateBlocks(sp, &th, &z, o, &blocks));
    const internal::PenaltySystem pen = internal::PenaltyInformation(
        blocks, sp.num_theta(), o.continuity_weight,
        std::vector<std::vector<double>>(blocks.size(),
                                         std::vector<double>(3, 1.0)));
    ASSERT_TRUE(pen.eliminated);
    const Eigen::MatrixXd inverse = pen.info.inverse();
    const Eigen::MatrixXd got = inverse * pen.meat * inverse;
    const Eigen::MatrixXd want =
        DenseCovariance(sp, th, z, {1.0, 1.0, 1.0}, false);
    for (int a = 0; a < sp.num_theta(); ++a) {
      for (int b = 0; b < sp.num_theta(); ++b) {
        EXPECT_NEAR(got(a, b), want(a, b),
                    1e-6 * std::sqrt(want(a, a) * want(b, b)))
            << a << ", " << b;
      }
    }
    // Its bread (the defects counted as measurements) is wider: (J^T J)^-1
    // - (J^T J)^-1 J_m^T J_m (J^T J)^-1 is (J^T J)^-1 C^T C (J^T J)^-1.
    for (int a = 0; a < sp.num_theta(); ++a) {
      EXPECT_GT(inverse(a, a), got(a, a)) << a;
    }
  }
  std::vector<double> theta = run.theta;
  std::vector<double> states = run.states;
  IdentifySummary s;
  s.num_residuals = sp.num_residuals();
  s.termination = run.result.termination;
  internal::Analyze(sp, &theta, &states, o, &s);
  ASSERT_TRUE(s.covariance_ok);
  ASSERT_TRUE(s.constrained) << AllWarnings(s);
  // The information is divided by max(1, reduced chi-square).
  for (const ChannelResidualStats& c : s.channels) {
    EXPECT_GT(c.sigma_optimum, 0) << c.name;
  }
  const std::vector<double> ratio(s.channels.size(),
                                  std::max(1.0, s.reduced_chi2));
  const Eigen::MatrixXd cov = DenseCovariance(sp, theta, states, ratio);
  const int nt = sp.num_theta();
  double largest_correlation = 0;
  for (int a = 0; a < nt; ++a) {
    const FreeParameter& f = sp.free()[a];
    const ParameterEstimate& e = s.estimates[a];
    const double st = std::sqrt(cov(a, a));
    // The same algebra in another order: measured 1e-9 relative.
    EXPECT_NEAR(e.std, f.log_scale ? e.estimate * st : f.ref * st, 1e-6 * e.std)
        << Spec(e.param).key;
    if (f.log_scale) {
      EXPECT_EQ(e.interval_kind, IntervalKind::kLogWald);
      EXPECT_NEAR(e.lower95, e.estimate * std::exp(-kZ95 * st),
                  1e-6 * e.lower95);
      EXPECT_NEAR(e.upper95, e.estimate * std::exp(kZ95 * st),
                  1e-6 * e.upper95);
    }
    for (int b = 0; b < nt; ++b) {
      if (a == b) continue;
      const double r = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
      largest_correlation = std::max(largest_correlation, std::abs(r));
      EXPECT_NEAR(s.correlation[a][b], r, 1e-6) << a << ", " << b;
    }
  }
  // The reference has correlations worth comparing.
  EXPECT_GT(largest_correlation, 0.3);
}

// The noise level given for p1 is half the log's: with reestimate_noise
// the covariance is that of the fit's real residual variances (4 times
// the given one in p1, 1 in x_p and p2), which the dense reference
// computes from the truth. Without the re-estimate every channel's
// information is divided by the reduced chi-square alike (about 2 here),
// 0.7 or 1.4 times the reference's std.
TEST(IdentifyUncertainty, ReestimatedNoiseGivesTheCovarianceOfAWrongSigma) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.5, 21);
  IdentifyOptions o = FourFreeOptions();
  ASSERT_EQ(o.channels[1].name, "p1");
  o.channels[1].noise_sigma /= 2;
  const ShootingProblem sp(truth, log,
                           MakeFreeParameters(truth, o.free, {}, nullptr), o);
  const std::vector<double> theta = sp.StartTheta();
  const std::vector<double> states = sp.StartStates();
  // At the truth the Jacobian is that of the estimate to a few % (the
  // estimate is within its std of the truth).
  const Eigen::MatrixXd cov =
      DenseCovariance(sp, theta, states, {1.0, 4.0, 1.0});
  o.staged_start = false;
  o.reestimate_noise = true;
  const IdentifySummary s = Identify(truth, log, o);
  ASSERT_TRUE(s.ok() && s.covariance_ok) << s.message;
  // sigma_optimum: the real noise, within 3 sampling std of sigma's
  // estimate from 500 samples (sqrt(1 / 1000) = 3 %).
  EXPECT_NEAR(s.channels[1].sigma_optimum, kSigmaP, 0.1 * kSigmaP);
  EXPECT_NEAR(s.channels[0].sigma_optimum, kSigmaX, 0.1 * kSigmaX);
  o.reestimate_noise = false;
  const IdentifySummary flat = Identify(truth, log, o);
  ASSERT_TRUE(flat.ok() && flat.covariance_ok) << flat.message;
  int off = 0;
  for (int a = 0; a < sp.num_theta(); ++a) {
    const FreeParameter& f = sp.free()[a];
    const double st = std::sqrt(cov(a, a));
    const double reference =
        f.log_scale ? s.estimates[a].estimate * st : f.ref * st;
    // The same 10 % as sigma_optimum's.
    EXPECT_NEAR(s.estimates[a].std, reference, 0.1 * reference)
        << Spec(f.param).key;
    off += std::abs(flat.estimates[a].std / reference - 1) > 0.2;
  }
  // The parameters that p1 determines most, and the others, are far off
  // without the re-estimate.
  EXPECT_GE(off, 3);
}

TEST(IdentifyUncertainty, AnEstimateOnABoundIsWarned) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3, 4);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  // The start sits on the lower bound of friction.viscous.
  const ShootingProblem sp(
      truth, log,
      MakeFreeParameters(
          truth, o.free,
          {ParseBound("friction.viscous=" +
                      FormatNumber(truth[Param::kViscousFriction]) + ":5000")},
          nullptr),
      o);
  const IdentifySummary s = AnalyzeAt(sp, sp.StartTheta(), sp.StartStates(), o);
  EXPECT_FALSE(s.estimates[0].at_bound);
  EXPECT_TRUE(s.estimates[1].at_bound);
  EXPECT_NE(AllWarnings(s).find(
                "friction.viscous ended on a bound (" +
                FormatNumber(truth[Param::kViscousFriction]) + " in [" +
                FormatNumber(truth[Param::kViscousFriction]) + ", " +
                FormatNumber(5000.0) + "]): widen the bound"),
            std::string::npos)
      << AllWarnings(s);
}

TEST(IdentifyUncertainty, AChiSquareAboveItsSpreadIsWarned) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.5, 6);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  o.staged_start = false;
  const IdentifySummary right = Identify(truth, log, o);
  ASSERT_TRUE(right.ok()) << right.message;
  // A fit to the noise: within the verdict's band of 3 spreads.
  EXPECT_LT(std::abs(right.chi2_spreads), 3) << right.reduced_chi2;
  EXPECT_EQ(AllWarnings(right).find("chi-square"), std::string::npos);
  // Noise levels given at half the real ones: 4 times the variance.
  for (OutputChannel& c : o.channels) c.noise_sigma /= 2;
  const IdentifySummary low = Identify(truth, log, o);
  ASSERT_TRUE(low.ok()) << low.message;
  EXPECT_NEAR(low.reduced_chi2, 4.0, 0.4);
  const double dof = low.num_residuals - low.num_unknowns;
  EXPECT_NEAR(low.chi2_spreads, (low.reduced_chi2 - 1) / std::sqrt(2 / dof),
              1e-9);
  EXPECT_NE(AllWarnings(low).find("the reduced chi-square is "),
            std::string::npos)
      << AllWarnings(low);
  EXPECT_NE(AllWarnings(low).find("spreads of"), std::string::npos);
  // The intervals are widened by the square root of the chi-square: the
  // same as the right fit's.
  for (std::size_t i = 0; i < low.estimates.size(); ++i) {
    EXPECT_NEAR(low.estimates[i].std / right.estimates[i].std, 1.0, 0.1) << i;
  }
}

TEST(IdentifyUncertainty, StartsOutsideTheIntervalAreWarned) {
  IdentifySummary s;
  ParameterEstimate e;
  e.param = Param::kCoulombFriction;
  e.estimate = 100;
  e.lower95 = 90;
  e.upper95 = 110;
  s.estimates = {e, e};
  s.estimates[1].param = Param::kViscousFriction;
  s.spread_min = {95, 80};
  s.spread_max = {105, 101};
  internal::WarnSpreadOutsideIntervals(&s);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_EQ(s.warnings[0],
            "friction.viscous: starts within 1 % of the best cost reach 80 .. "
            "101, outside its 95 % interval: the cost is flat or has several "
            "minima there");
}

TEST(IdentifyUncertainty, ARankDeficientJacobianNamesItsNullDirection) {
  // The discharge coefficient and the density enter the model only as
  // C_q sqrt(2 / rho) (docs/model.md section 2): no log tells them apart.
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3, 4);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kDischargeCoefficient, Param::kDensity};
  const ShootingProblem sp(truth, log,
                           MakeFreeParameters(truth, o.free, {}, nullptr), o);
  const IdentifySummary s = AnalyzeAt(sp, sp.StartTheta(), sp.StartStates(), o);
  EXPECT_EQ(s.jacobian_rank, 2);
  const std::string all = AllWarnings(s);
  EXPECT_NE(all.find("the Jacobian is rank deficient (rank 2 of 3): this log "
                     "does not determine "),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("valve.discharge_coefficient"), std::string::npos) << all;
  EXPECT_NE(all.find("fluid.density"), std::string::npos) << all;
  EXPECT_TRUE(std::isfinite(s.estimates[0].std));
  EXPECT_FALSE(std::isfinite(s.estimates[1].std));
  EXPECT_FALSE(std::isfinite(s.estimates[2].std));
}

TEST(IdentifyUncertainty, CollinearityOfFourParametersIsFoundWhereNoPairIs) {
  // A correlation-scaled information a I + b 1 1^T with b = -0.32 over four
  // parameters: its eigenvalue along (1, 1, 1, 1) is 1 + 3 b = 0.04, below
  // 1 - 0.95, while every pair's correlation is (-b / (a + 4 b)) /
  // (1 + ...) = 0.889, below 0.95.
  const int n = 4;
  const double b = -0.32;
  Eigen::MatrixXd info = (1 - b) * Eigen::MatrixXd::Identity(n, n) +
                         b * Eigen::MatrixXd::Ones(n, n);
  const Eigen::MatrixXd cov = info.inverse();
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      EXPECT_LT(std::abs(cov(i, j) / std::sqrt(cov(i, i) * cov(j, j))), 0.95);
    }
  }
  // Units must not matter: scale the parameters.
  const Eigen::Vector4d unit(1e9, 1, 1e-3, 1e12);
  info = unit.asDiagonal() * info * unit.asDiagonal();
  const std::vector<internal::CollinearDirection> d =
      internal::CollinearDirections(info, 0.95);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].eigenvalue, 0.04, 1e-12);
  EXPECT_EQ(d[0].members, (std::vector<int>{0, 1, 2, 3}));

  const std::vector<Param> ps = {Param::kBulkModulus, Param::kViscousFriction,
                                 Param::kCoulombFriction,
                                 Param::kInternalLeakage};
  const std::vector<FreeParameter> free =
      MakeFreeParameters(Parameters(), ps, {}, nullptr);
  IdentifySummary s;
  s.estimates.resize(4);
  internal::WarnCollinear(info, {0, 1, 2, 3}, free, 0.95, &s);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_EQ(s.warnings[0],
            "fluid.bulk_modulus, friction.viscous, friction.coulomb, "
            "leakage.internal cannot be told apart by this log: their "
            "normalised information has the eigenvalue 0.0400, below 1 - "
            "0.95, along (0.50 fluid.bulk_modulus, 0.50 friction.viscous, "
            "0.50 friction.coulomb, 0.50 leakage.internal): only a "
            "combination of them is determined, which no pair's correlation "
            "shows; excite the drive more or fix one of them (--fix)");
  for (const ParameterEstimate& e : s.estimates) EXPECT_FALSE(e.identifiable);
}

// The continuity defects carry no noise: the estimate and its std are
// those of exact continuity, whatever weight the fit used to get there.
TEST(IdentifyUncertainty, TheContinuityWeightMovesNeitherEstimateNorStd) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(1.0, 41);
  IdentifyOptions o = FourFreeOptions();
  o.staged_start = false;
  std::vector<IdentifySummary> fits;
  for (const double w : {0.1, 1.0, 10.0}) {
    o.continuity_weight = w;
    fits.push_back(Identify(truth, log, o));
    const IdentifySummary& s = fits.back();
    ASSERT_TRUE(s.ok() && s.covariance_ok) << s.message;
    EXPECT_TRUE(s.constrained) << w << "\n" << AllWarnings(s);
    EXPECT_GE(s.constrained_steps, 1) << w;
  }
  // Each refinement ends within kRefineConverged (0.1 std) of the
  // constrained optimum, so two are within 0.2 std of each other (measured
  // 0.02), and their covariances are evaluated that close: the std agree
  // to 1 % (measured 0.03 %). The weighted fits themselves are up to 0.8
  // std apart (friction.viscous), which the refinement must remove.
  double weighted_apart = 0;
  for (std::size_t i = 0; i < fits[1].estimates.size(); ++i) {
    const ParameterEstimate& ref = fits[1].estimates[i];
    for (const IdentifySummary& s : fits) {
      const ParameterEstimate& e = s.estimates[i];
      EXPECT_NEAR(e.estimate, ref.estimate, 0.2 * ref.std)
          << Spec(e.param).key << " at weight index " << &s - fits.data();
      EXPECT_NEAR(e.std, ref.std, 0.01 * ref.std)
          << Spec(e.param).key << " at weight index " << &s - fits.data();
      weighted_apart = std::max(
          weighted_apart,
          std::abs(s.starts[0].estimates[i] - fits[1].starts[0].estimates[i]) /
              ref.std);
    }
  }
  EXPECT_GT(weighted_apart, 0.5);
}

// A fit stopped at the iteration limit is its last iterate, as its
// warning says: refined, it would be continued on the constrained cost and
// look converged. Its cost is the weighted fit's (what a profile of it
// compares).
TEST(IdentifyUncertainty, AFitAtTheIterationLimitIsNotRefined) {
  const Parameters truth = WornRigTruth();
  Parameters start = truth;
  start.Set(Param::kViscousFriction, 1.02 * truth[Param::kViscousFriction]);
  IdentifyOptions o = FourFreeOptions();
  o.staged_start = false;
  o.max_iterations = 3;
  const IdentifySummary s = Identify(start, testing::WornRigLog(0.5, 21), o);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.termination, IdentifyTermination::kMaxIterations);
  EXPECT_FALSE(s.constrained);
  EXPECT_EQ(s.constrained_steps, 0);
  EXPECT_EQ(s.estimate_cost, s.final_cost);
  const std::string note =
      "the estimate and its uncertainty are those of the last iterate at "
      "continuity weight 1.000 (--continuity-weight): a fit that did not "
      "converge is not taken to exact continuity";
  EXPECT_NE(std::find(s.notes.begin(), s.notes.end(), note), s.notes.end())
      << AllNotes(s) << AllWarnings(s);
  // The reported estimate is the last iterate's.
  for (std::size_t i = 0; i < s.estimates.size(); ++i) {
    EXPECT_EQ(s.estimates[i].estimate, s.starts[0].estimates[i])
        << Spec(s.estimates[i].param).key;
  }
}

TEST(IdentifyUncertainty, AnOpenJointIsWarned) {
  // x_p jumps by 200 noise levels at the joint of 0.5 s (a sensor that
  // slipped): the model's position cannot jump, so that joint opens.
  const Parameters truth = WornRigTruth();
  const Log clean = testing::WornRigLog(1.0, 8);
  Log log = clean;
  std::vector<double>& x = log.channels[Index(Channel::kXp)].values;
  for (std::size_t k = 500; k < x.size(); ++k) x[k] += 200 * kSigmaX;
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  o.staged_start = false;
  const IdentifySummary s = Identify(truth, log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.open_joints, 1) << AllWarnings(s);
  EXPECT_NE(AllWarnings(s).find("1 of 9 segment joints are open (a state "
                                "defect above 10 noise levels; the largest "),
            std::string::npos)
      << AllWarnings(s);
  EXPECT_NE(AllWarnings(s).find(" at t = 0.5 s)"), std::string::npos);
  // The fit of the clean log closes every joint.
  const IdentifySummary c = Identify(truth, clean, o);
  ASSERT_TRUE(c.ok()) << c.message;
  EXPECT_EQ(c.open_joints, 0) << AllWarnings(c);
}

}  // namespace
}  // namespace hsd

namespace hsd {
namespace {

// A profile point compares with the full fit at the same kind of optimum:
// re-fits stopped at the iteration limit stay at the weight, whose cost
// counts the defects, while the full fit is at exact continuity.
TEST(ProfileLikelihood, PointsShortOfExactContinuityAreNotCompared) {
  const Parameters truth = testing::WornRigTruth();
  const Log log = testing::WornRigLog(0.5, 12);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  o.staged_start = false;
  const IdentifySummary fit = Identify(truth, log, o);
  ASSERT_TRUE(fit.ok() && fit.constrained) << fit.message;
  ProfileOptions po;
  po.parameter = Param::kViscousFriction;
  po.points = 3;
  o.max_iterations = 1;
  try {
    ProfileLikelihood(fit, log, o, po);
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "no profile point of friction.viscous could be fitted; the "
              "first: the re-fit did not reach exact continuity, where the "
              "full fit is: their costs do not compare");
  }
}

TEST(ProfileLikelihood, MatchesTheWaldIntervalOfANearlyQuadraticCost) {
  const Parameters truth = testing::WornRigTruth();
  const Log log = testing::WornRigLog(0.5, 12);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  o.staged_start = false;
  // The shape is checked to 0.05 in cost: at the default rtol 1e-7 the
  // adaptive integration's own noise in the cost is about 0.1 on this log
  // (a re-fit at the estimate ended 0.115 above the full fit, whose
  // Gauss-Newton step predicted 0.01 more), at 1e-9 about 0.01.
  o.rtol = 1e-9;
  const IdentifySummary fit = Identify(truth, log, o);
  ASSERT_TRUE(fit.ok()) << fit.message;
  ProfileOptions po;
  po.parameter = Param::kViscousFriction;
  po.points = 5;  // -4, -2, 0, 2, 4 Wald std
  po.num_threads = 2;
  const ProfileSummary p = ProfileLikelihood(fit, log, o, po);
  ASSERT_EQ(p.points.size(), 5u);
  const ParameterEstimate& e = fit.estimates[1];
  EXPECT_NEAR(p.points[0].value, e.estimate - 4 * e.std, 1e-9 * e.estimate);
  EXPECT_NEAR(p.points[4].value, e.estimate + 4 * e.std, 1e-9 * e.estimate);
  for (const ProfilePoint& q : p.points) {
    ASSERT_TRUE(q.ok) << q.message;
    ASSERT_EQ(q.others.size(), 1u);
  }
  // A quadratic cost rises by (k std)^2 / 2 at k std: 8 at the ends, 2 at
  // +-2 std (the re-fitted bulk modulus takes up a little of it).
  EXPECT_NEAR(p.points[2].delta, 0.0, 0.05);
  EXPECT_NEAR(p.points[1].delta, 2.0, 0.3);
  EXPECT_NEAR(p.points[3].delta, 2.0, 0.3);
  EXPECT_NEAR(p.points[0].delta, 8.0, 1.2);
  EXPECT_NEAR(p.points[4].delta, 8.0, 1.2);
  EXPECT_FALSE(p.lower_open);
  EXPECT_FALSE(p.upper_open);
  // Linear between the points of a quadratic: 1.92 std instead of 1.96.
  const double width = e.upper95 - e.lower95;
  // Measured: 7 % and 6 % of the width.
  EXPECT_NEAR(p.lower95, e.lower95, 0.1 * width);
  EXPECT_NEAR(p.upper95, e.upper95, 0.1 * width);
  EXPECT_FALSE(p.DisagreesWithWald());
  const std::string csv = ProfileCsv(p);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "friction.viscous,ok,cost,delta,iterations,fluid.bulk_modulus");

  // A range inside the interval: the profile never crosses, both sides
  // open at the range's ends.
  po.lower = e.estimate - 0.5 * e.std;
  po.upper = e.estimate + 0.5 * e.std;
  po.points = 3;
  const ProfileSummary inside = ProfileLikelihood(fit, log, o, po);
  EXPECT_TRUE(inside.lower_open);
  EXPECT_TRUE(inside.upper_open);
  EXPECT_DOUBLE_EQ(inside.lower95, po.lower);
  EXPECT_DOUBLE_EQ(inside.upper95, po.upper);
  EXPECT_TRUE(inside.DisagreesWithWald());
  EXPECT_NE(inside.Brief().find("open below"), std::string::npos);

  po.parameter = Param::kCoulombFriction;
  EXPECT_EQ(testing::ThrownMessage<std::invalid_argument>(
                [&] { ProfileLikelihood(fit, log, o, po); }, "none"),
            "the profiled parameter friction.coulomb is not free in the fit");
}

}  // namespace
}  // namespace hsd
