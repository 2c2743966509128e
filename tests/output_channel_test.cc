// Output channels as data: a derived channel added through
// IdentifyOptions::channels (the differential pressure p1 - kappa p2, a
// state function with a Jacobian of its own) drives the residual count, its
// residuals and Jacobian rows follow from those of p1 and p2, and it is
// fitted, reported and compared like the toolkit's own channels.
#include "hsd/identify/output_channel.h"

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/report.h"
#include "hsd/model/drive_model.h"
#include "identify_test_util.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

using internal::ShootingProblem;
using testing::kSigmaP;
using testing::WornRigTruth;

// p1 - kappa p2 [Pa]: the pressure that pushes the piston, per unit of A1.
// Measured from the logged pressures with the rig's area ratio kappa,
// predicted from the states with the parameter set's.
OutputChannel DifferentialPressure(double kappa) {
  OutputChannel c;
  c.name = "dp";
  c.kind = QuantityKind::kPressure;
  c.reads = {Channel::kP1, Channel::kP2};
  c.sigma_floor = 1.0;
  c.measure = [kappa](const Log& log) {
    const std::vector<double>& p1 = log.get(Channel::kP1);
    const std::vector<double>& p2 = log.get(Channel::kP2);
    std::vector<double> y(p1.size());
    for (std::size_t k = 0; k < y.size(); ++k) y[k] = p1[k] - kappa * p2[k];
    return y;
  };
  c.predict = [](const ModelOutput& x, const Parameters& p, double* gradient) {
    const double a = p[Param::kAreaRatio];
    if (gradient != nullptr) {
      gradient[kXp] = 0;
      gradient[kVp] = 0;
      gradient[kP1] = 1;
      gradient[kP2] = -a;
    }
    return x[kP1] - a * x[kP2];
  };
  c.depends_on = {Param::kAreaRatio};
  return c;
}

// Noise levels of x_p, p1, p2 given; dp's: the independent sum of p1's and
// kappa times p2's.
IdentifyOptions WithDifferentialPressure(double kappa) {
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.channels.push_back(DifferentialPressure(kappa));
  o.channels.back().noise_sigma = kSigmaP * std::sqrt(1 + kappa * kappa);
  return o;
}

struct Evaluation {
  std::vector<double> residuals;
  ceres::CRSMatrix jacobian;
};

Evaluation Evaluate(const ShootingProblem& sp) {
  std::vector<double> theta = sp.StartTheta();
  std::vector<double> states = sp.StartStates();
  ceres::Problem cp;
  sp.AddResidualBlocks(&cp, theta.data(), states.data(),
                       JacobianMode::kSensitivity, nullptr);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(theta.data());
  for (int j = 0; j < sp.num_segments(); ++j) {
    eo.parameter_blocks.push_back(states.data() + 4 * j);
  }
  Evaluation e;
  double cost = 0;
  EXPECT_TRUE(cp.Evaluate(eo, &cost, &e.residuals, nullptr, &e.jacobian));
  return e;
}

// Dense row r of a CRS matrix with cols columns.
std::vector<double> Row(const ceres::CRSMatrix& m, int r) {
  std::vector<double> row(static_cast<std::size_t>(m.num_cols), 0.0);
  for (int i = m.rows[r]; i < m.rows[r + 1]; ++i) {
    row[static_cast<std::size_t>(m.cols[i])] = m.values[i];
  }
  return row;
}

TEST(OutputChannels, TheDefaultTableIsXpP1P2AndAnOptionalXs) {
  const std::vector<OutputChannel> c = DefaultOutputChannels();
  ASSERT_EQ(c.size(), 4u);
  const char* names[] = {"x_p", "p1", "p2", "x_s"};
  const int states[] = {kXp, kP1, kP2, kXs};
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(c[i].name, names[i]);
    EXPECT_EQ(c[i].state, states[i]);
    EXPECT_EQ(c[i].optional, i == 3) << names[i];
    std::string error;
    EXPECT_TRUE(c[i].IsValid(&error)) << error;
  }
}

TEST(OutputChannels, AnAddedChannelAddsOneResidualPerSample) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3);
  const double kappa = truth[Param::kAreaRatio];
  IdentifyOptions three = WithDifferentialPressure(kappa);
  three.channels.pop_back();
  const IdentifyOptions four = WithDifferentialPressure(kappa);
  // Without the sensor offsets: dp is a channel without one, so its rows
  // are not p1 - kappa p2 rows in the offsets' columns.
  std::vector<Param> plant;
  for (const Param p : DefaultFreeParameters()) {
    if (!IsExtension(p, nullptr)) plant.push_back(p);
  }
  const auto free = MakeFreeParameters(truth, plant, {}, nullptr);
  const ShootingProblem sp3(truth, log, free, three);
  const ShootingProblem sp4(truth, log, free, four);
  const int n = log.num_rows;
  ASSERT_EQ(n, 301);
  ASSERT_EQ(sp3.num_segments(), 3);
  // Every sample is fitted once per channel, and the 2 joints carry 4
  // continuity residuals each.
  EXPECT_EQ(sp3.num_residuals(), 3 * n + 4 * 2);
  EXPECT_EQ(sp4.num_residuals(), 4 * n + 4 * 2);
  ASSERT_EQ(sp4.channels().size(), 4u);
  EXPECT_EQ(sp4.channels()[3].name, "dp");

  // Residual and Jacobian rows of dp are sigma-weighted p1 - kappa p2 rows:
  // sigma_dp r_dp = sigma_1 r_1 - kappa sigma_2 r_2 (no loss, finite data).
  const Evaluation e = Evaluate(sp4);
  ASSERT_EQ(static_cast<int>(e.residuals.size()), sp4.num_residuals());
  const double s1 = sp4.channels()[1].noise_sigma;
  const double s2 = sp4.channels()[2].noise_sigma;
  const double sd = sp4.channels()[3].noise_sigma;
  int row = 0, checked = 0;
  double worst = 0, scale = 0;
  for (int j = 0; j < sp4.num_segments(); ++j) {
    const auto [k0, k1] = sp4.segment(j);
    const bool last = j == sp4.num_segments() - 1;
    for (int k = k0; k <= (last ? k1 : k1 - 1); ++k, row += 4) {
      const double combined =
          (s1 * e.residuals[row + 1] - kappa * s2 * e.residuals[row + 2]) / sd;
      EXPECT_NEAR(e.residuals[row + 3], combined,
                  1e-9 * (1 + std::abs(combined)))
          << "sample " << k;
      const std::vector<double> r1 = Row(e.jacobian, row + 1);
      const std::vector<double> r2 = Row(e.jacobian, row + 2);
      const std::vector<double> rd = Row(e.jacobian, row + 3);
      for (std::size_t c = 0; c < rd.size(); ++c) {
        const double want = (s1 * r1[c] - kappa * s2 * r2[c]) / sd;
        worst = std::max(worst, std::abs(rd[c] - want));
        scale = std::max(scale, std::abs(want));
      }
      ++checked;
    }
    if (!last) row += 4;  // continuity
  }
  EXPECT_EQ(checked, n);
  // Rounding only: the rows are the same sensitivities combined.
  EXPECT_LT(worst, 1e-12 * scale);
}

TEST(OutputChannels, AnAddedChannelIsFittedReportedAndCompared) {
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(1.0, 5);
  const double kappa = truth[Param::kAreaRatio];
  IdentifyOptions o = WithDifferentialPressure(kappa);
  o.free = {Param::kBulkModulus, Param::kViscousFriction,
            Param::kInternalLeakage};
  // The rest at the truth, the free ones from their nominal values.
  Parameters start = truth;
  for (const Param p : o.free) start.Set(p, Parameters()[p]);
  const IdentifySummary s = Identify(start, log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.channels.size(), 4u);
  EXPECT_EQ(s.channels[3].name, "dp");
  EXPECT_EQ(s.channels[3].kind, QuantityKind::kPressure);
  EXPECT_FALSE(s.channels[3].sigma_estimated);
  // dp is not independent of p1 and p2, so the intervals are too narrow by
  // up to sqrt(2); the estimates still land within 4 of them.
  for (const ParameterEstimate& e : s.estimates) {
    ASSERT_TRUE(std::isfinite(e.std)) << Spec(e.param).key;
    EXPECT_LT(std::abs(e.estimate - truth[e.param]), 4 * e.std)
        << Spec(e.param).key;
  }
  // At the estimate dp's residuals are the noise it was given.
  const double sigma_dp = o.channels.back().noise_sigma;
  EXPECT_NEAR(s.channels[3].sigma, sigma_dp, 1e-9 * sigma_dp);
  EXPECT_NEAR(s.channels[3].rms, sigma_dp, 0.1 * sigma_dp);
  const IdentificationProvenance src;
  const nlohmann::json j = IdentificationReportJson(s, o, src);
  EXPECT_EQ(j["channels"][3]["channel"], "dp");
  EXPECT_EQ(j["channels"][3]["unit"], "Pa");
  EXPECT_NE(FormatIdentificationToml(s, o, src).find("\ndp = "),
            std::string::npos);

  CompareOptions co;
  co.channels.push_back(DifferentialPressure(kappa));
  const CompareResult r = Compare(log, {truth, s.calibrated}, co);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.channels.size(), 4u);
  // dp's prediction is that of p1 and p2 combined, and its fit % is the
  // MATLAB one of its measurement.
  const std::vector<double> dp = o.channels.back().measure(log);
  for (const auto& runs : r.runs) {
    for (const CompareRun& run : runs) {
      ASSERT_EQ(run.channels.size(), 4u);
      ASSERT_EQ(run.predicted.size(), 4u);
      EXPECT_EQ(run.channels[3].name, "dp");
      const std::vector<double>& y = run.predicted[3];
      ASSERT_EQ(y.size(), dp.size());
      for (std::size_t k = 0; k < y.size(); ++k) {
        const double want = run.predicted[1][k] - kappa * run.predicted[2][k];
        ASSERT_NEAR(y[k], want, 1e-12 * std::abs(want)) << k;
      }
      EXPECT_DOUBLE_EQ(run.channels[3].fit_percent, FitPercent(dp, y));
    }
  }
  const std::string csv = FormatCompareCsv(log, r);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t,x_p,p1,p2,dp,x_p_free_1,p1_free_1,p2_free_1,dp_free_1,"
            "x_p_segments_1,p1_segments_1,p2_segments_1,dp_segments_1,"
            "x_p_free_2,p1_free_2,p2_free_2,dp_free_2,x_p_segments_2,"
            "p1_segments_2,p2_segments_2,dp_segments_2");
  EXPECT_NE(FormatCompareTable(r, {"truth", "fit"}).find("segments  dp"),
            std::string::npos);
}

// The message of the std::invalid_argument Identify throws, or "no throw".
std::string IdentifyError(const Parameters& start, const Log& log,
                          const IdentifyOptions& o) {
  try {
    Identify(start, log, o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no throw";
}

TEST(OutputChannels, InvalidListsAndLogsAreInputErrors) {
  const Parameters truth = WornRigTruth();
  const Log log = testing::WornRigLog(0.3);
  const double kappa = truth[Param::kAreaRatio];

  // A channel whose prediction reads a fitted parameter.
  IdentifyOptions o = WithDifferentialPressure(kappa);
  o.free = {Param::kAreaRatio};
  EXPECT_EQ(IdentifyError(truth, log, o),
            "the output channel 'dp' depends on cylinder.area_ratio, which "
            "must not be fitted");

  // A channel that is not optional, on a log without its column.
  IdentifyOptions xs = WithDifferentialPressure(kappa);
  FindOutputChannel(xs.channels, "x_s")->optional = false;
  EXPECT_EQ(IdentifyError(truth, log, xs),
            "the log has no channel 'x_s', which the output channel 'x_s' "
            "reads");

  std::string error;
  IdentifyOptions twice = WithDifferentialPressure(kappa);
  twice.channels.push_back(DifferentialPressure(kappa));
  EXPECT_FALSE(twice.IsValid(&error));
  EXPECT_EQ(error, "output channel 'dp' is listed twice");

  IdentifyOptions no_p2;
  no_p2.channels.erase(no_p2.channels.begin() + 2);
  EXPECT_FALSE(no_p2.IsValid(&error));
  EXPECT_EQ(error,
            "the output channels must measure x_p, p1 and p2 as states "
            "(state 0, 2 and 3, not optional)");

  CompareOptions co;
  co.channels.back().predict = nullptr;
  co.channels.back().state = -1;
  EXPECT_FALSE(co.IsValid(&error));
  EXPECT_EQ(error, "output channel 'x_s': state -1 needs predict");
}

}  // namespace
}  // namespace hsd
