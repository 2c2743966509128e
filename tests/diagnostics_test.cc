// hsd::DiagnoseResiduals on synthetic residuals with known structure: white
// residuals give no finding (at a rate the family-wise level bounds),
// coloured ones only the whiteness finding, and each planted pattern the
// finding that names its cause.
#include "hsd/identify/diagnostics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <set>
#include <string>

#include "hsd/identify/compare.h"
#include "hsd/model/drive_model.h"
#include "identify_test_util.h"
#include "options_test_util.h"

namespace hsd {
namespace {

// Standard normal draws from the raw 64-bit engine (Box-Muller), so the
// pinned messages do not depend on a library's normal_distribution.
class Gauss {
 public:
  explicit Gauss(std::uint64_t seed) : engine_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (static_cast<double>(engine_() >> 11) + 0.5) * 0x1p-53;
    const double u2 = static_cast<double>(engine_() >> 11) * 0x1p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

constexpr double kSigmaX = 1e-6;  // [m]
constexpr double kSigmaP = 5e3;   // [Pa]
constexpr int kSamples = 6000;    // 6 s at 1 kHz

// A P-loop-like trajectory: u coloured noise, the spool a first-order lag
// of it, the piston velocity partly following the spool, the pressures
// swinging about half supply with a slow load of their own; white
// residuals on x_p, p1, p2.
ResidualTrace MakeTrace(std::uint64_t seed) {
  Gauss g(seed);
  const Parameters p;
  const double xs_max = 0.5 * 10 / 1500;  // K_e u_max / c_s [m]
  const double ps = p[Param::kSupplyPressure];
  ResidualTrace tr;
  double u = 0, xs = 0, xp = 0.1, load = 0, w = 0;
  for (int k = 0; k < kSamples; ++k) {
    u = 0.8 * u + 0.6 * 4.0 * g();
    xs += 0.1 * (u / 10 * xs_max - xs);
    load = 0.995 * load + 0.1 * g();  // std 1
    w = 0.99 * w + 0.14 * g();        // std 1
    const double vp = 0.05 * (0.5 * xs / xs_max + 0.5 * w);
    xp += 1e-3 * vp;
    tr.t.push_back(1e-3 * k);
    tr.u.push_back(u);
    tr.model.push_back({xp, vp, 0.5 * ps + 0.25 * ps * std::tanh(load),
                        0.5 * ps - 0.25 * ps * std::tanh(load), xs});
  }
  const std::pair<const char*, int> names[] = {
      {"x_p", kXp}, {"p1", kP1}, {"p2", kP2}};
  for (const auto& [name, state] : names) {
    ResidualTrace::Channel c;
    c.name = name;
    c.kind = state == kXp ? QuantityKind::kLength : QuantityKind::kPressure;
    c.state = state;
    const double s = state == kXp ? kSigmaX : kSigmaP;
    for (int k = 0; k < kSamples; ++k) c.residual.push_back(s * g());
    tr.channels.push_back(std::move(c));
  }
  return tr;
}

std::set<std::string> Ids(const MismatchDiagnostics& d) {
  std::set<std::string> ids;
  for (const Finding& f : d.findings) ids.insert(f.id);
  return ids;
}

constexpr auto Find = testing::FindFinding;
constexpr auto AllMessages = testing::FindingMessages;

TEST(DiagnosticsMath, ChiSquareAndNormalQuantilesAreTheTabulatedOnes) {
  // Tables: chi2(1) 95 % 3.841459, chi2(20) 99 % 37.566235, chi2(25) at its
  // mean 25 has upper tail 0.4624; normal 97.5 % 1.959964, 99.5 % 2.575829.
  EXPECT_NEAR(ChiSquareSurvival(3.841459, 1), 0.05, 1e-6);
  EXPECT_NEAR(ChiSquareSurvival(37.566235, 20), 0.01, 1e-7);
  EXPECT_NEAR(ChiSquareSurvival(25, 25), 0.462, 1e-3);
  EXPECT_DOUBLE_EQ(ChiSquareSurvival(0, 3), 1.0);
  EXPECT_NEAR(NormalQuantile(0.975), 1.959964, 1e-6);
  EXPECT_NEAR(NormalQuantile(0.995), 2.575829, 1e-6);
  EXPECT_NEAR(NormalQuantile(1 - 1e-9), 5.997807, 1e-5);
  EXPECT_NEAR(NormalQuantile(0.5), 0.0, 1e-12);
}

TEST(DiagnosticsOptions, RejectsBadFieldsByName) {
  DiagnosticsOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  EXPECT_EQ(testing::InvalidBecause(&DiagnosticsOptions::family_level, 1.5),
            "family_level = 1.5 must lie in (0, 1)");
  EXPECT_EQ(testing::InvalidBecause(&DiagnosticsOptions::max_lag, 0),
            "max_lag = 0 must be at least 1 sample");
  o.max_lag = 0;
  EXPECT_THROW(DiagnoseResiduals(MakeTrace(1), Parameters(), o),
               std::invalid_argument);
}

TEST(Diagnostics, BandsAreMatlabResidsForWhiteResiduals) {
  const MismatchDiagnostics d =
      DiagnoseResiduals(MakeTrace(1), Parameters(), DiagnosticsOptions());
  ASSERT_TRUE(d.ok) << d.message;
  ASSERT_EQ(d.channels.size(), 3u);
  for (const ChannelDiagnostics& c : d.channels) {
    EXPECT_EQ(c.samples, kSamples);
    EXPECT_DOUBLE_EQ(c.autocorrelation[0], 1.0);
    // 2.5758 / sqrt(N) for the 99 % band.
    EXPECT_NEAR(c.autocorrelation_band, 2.575829 / std::sqrt(kSamples), 1e-6);
    // White residuals: P = sum rho_e rho_u is 1 up to sampling noise, so
    // the cross band is within a few % of the auto band.
    EXPECT_GE(c.cross_correlation_band, c.autocorrelation_band);
    EXPECT_LT(c.cross_correlation_band, 1.2 * c.autocorrelation_band);
    EXPECT_LT(c.autocorrelation_time, 1.5);
    EXPECT_GT(c.ljung_box_p, 1e-3);
  }
}

TEST(Diagnostics, WhiteResidualsGiveNoFinding) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const MismatchDiagnostics d =
        DiagnoseResiduals(MakeTrace(seed), Parameters(), DiagnosticsOptions());
    ASSERT_TRUE(d.ok);
    EXPECT_TRUE(d.findings.empty()) << "seed " << seed << "\n"
                                    << AllMessages(d);
  }
}

TEST(Diagnostics, FalseFindingRateIsBoundedByTheFamilyLevel) {
  // At a family-wise level of 0.2 at most 20 % of white traces may give a
  // finding; of 40, more than 16 has probability 3e-4 under that bound.
  // Without the Bonferroni split nearly every trace would fire.
  DiagnosticsOptions o;
  o.family_level = 0.2;
  o.min_effect = 0;
  o.min_correlation = 0;
  int with_findings = 0;
  double p_sum = 0;
  int p_count = 0;
  for (std::uint64_t seed = 100; seed < 140; ++seed) {
    const MismatchDiagnostics d =
        DiagnoseResiduals(MakeTrace(seed), Parameters(), o);
    ASSERT_TRUE(d.ok);
    if (!d.findings.empty()) ++with_findings;
    for (const ChannelDiagnostics& c : d.channels) {
      p_sum += c.ljung_box_p;
      ++p_count;
    }
  }
  EXPECT_LE(with_findings, 16);
  // Ljung-Box p-values of white residuals are uniform: the mean of 120 has
  // standard deviation 0.026 about 0.5.
  EXPECT_NEAR(p_sum / p_count, 0.5, 0.1);
}

TEST(Diagnostics, ColouredResidualsAreOnlyNotWhite) {
  // AR(1) with phi = 0.6: tau = 1.6 / 0.4 = 4 samples. The maps must use
  // N / tau, or about a quarter of their bins would look significant.
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    ResidualTrace tr = MakeTrace(seed);
    for (ResidualTrace::Channel& c : tr.channels) {
      for (std::size_t k = 1; k < c.residual.size(); ++k) {
        c.residual[k] += 0.6 * c.residual[k - 1];
      }
    }
    const MismatchDiagnostics d =
        DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
    ASSERT_TRUE(d.ok);
    EXPECT_EQ(Ids(d), std::set<std::string>{"not_white"})
        << "seed " << seed << "\n"
        << AllMessages(d);
    const Finding* f = Find(d, "not_white");
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->channel, "x_p, p1, p2");
    for (const ChannelDiagnostics& c : d.channels) {
      EXPECT_NEAR(c.autocorrelation[1], 0.6, 0.05);
      // The windowed estimate's standard deviation is about
      // tau sqrt(2 (2 W + 1) / N) = 0.5 at W = 5 tau = 20, N = 6000.
      EXPECT_NEAR(c.autocorrelation_time, 4.0, 1.5);
    }
  }
}

TEST(Diagnostics, PressureOffsetsAreSensorOffsets) {
  ResidualTrace tr = MakeTrace(7);
  // 0.3 sigma: z = 0.3 sqrt(6000) = 23.
  for (double& r : tr.channels[1].residual) r += 0.3 * kSigmaP;
  for (double& r : tr.channels[2].residual) r -= 0.3 * kSigmaP;
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  ASSERT_EQ(d.findings.size(), 1u) << AllMessages(d);
  const Finding& f = d.findings[0];
  EXPECT_EQ(f.id, "sensor_offset");
  EXPECT_EQ(f.severity, FindingSeverity::kWarning);
  EXPECT_EQ(f.advice,
            (std::vector<std::string>{"sensor.p1_offset", "sensor.p2_offset"}));
  EXPECT_EQ(f.Message(),
            "p1, p2: residual means are not zero (|z| = 22.3 > 4.11): "
            "pressure-sensor offsets, free `sensor.p1_offset` and "
            "`sensor.p2_offset`");
}

TEST(Diagnostics, AJumpAtZeroOpeningIsValveOverlap) {
  // The model meters flow where the rig has none: its chamber-1 pressure
  // is too high while the spool is open to P->A and too low while open to
  // A->T, and the reverse in chamber 2.
  ResidualTrace tr = MakeTrace(3);
  for (int k = 0; k < kSamples; ++k) {
    const double s = tr.model[k][kXs] >= 0 ? 1.0 : -1.0;
    tr.channels[1].residual[k] += 0.4 * kSigmaP * s;
    tr.channels[2].residual[k] -= 0.4 * kSigmaP * s;
  }
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  const Finding* f = Find(d, "valve_overlap");
  ASSERT_NE(f, nullptr) << AllMessages(d);
  EXPECT_EQ(f->channel, "p1, p2");
  EXPECT_EQ(f->advice, std::vector<std::string>{"valve.overlap"});
  EXPECT_EQ(f->Message(),
            "p1, p2: residuals jump at x_s = 0 in both directions "
            "(|z| = 23.6 > 4.11): valve overlap, free `valve.overlap`");
  // The jump follows u through the spool and colours the residuals; the
  // velocity, which half follows the spool, sees it too but explains less
  // and is not named.
  EXPECT_EQ(Ids(d), (std::set<std::string>{"valve_overlap", "input_correlation",
                                           "not_white"}))
      << AllMessages(d);
  EXPECT_EQ(d.findings[0].id, "valve_overlap") << AllMessages(d);
}

TEST(Diagnostics, AGainErrorOnOneSideIsFlowAsymmetry) {
  ResidualTrace tr = MakeTrace(4);
  const double xs_max = 0.5 * 10 / 1500;
  for (int k = 0; k < kSamples; ++k) {
    const double xs = tr.model[k][kXs];
    tr.channels[1].residual[k] += 3.0 * kSigmaP * std::max(xs, 0.0) / xs_max;
  }
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  const Finding* f = Find(d, "flow_asymmetry");
  ASSERT_NE(f, nullptr) << AllMessages(d);
  EXPECT_EQ(f->channel, "p1");
  EXPECT_EQ(Find(d, "valve_overlap"), nullptr) << AllMessages(d);
}

TEST(Diagnostics, ResidualsGrowingWithSupplyDrawAreSupplySag) {
  ResidualTrace tr = MakeTrace(5);
  const std::vector<double> q = SupplyDraw(Parameters(), tr.model);
  const double q_max = *std::max_element(q.begin(), q.end());
  ASSERT_GT(q_max, 0);
  for (int k = 0; k < kSamples; ++k) {
    // The rig delivers less than the model at high draw: both chambers'
    // residuals follow the draw.
    tr.channels[1].residual[k] += 1.0 * kSigmaP * q[k] / q_max;
    tr.channels[2].residual[k] += 1.0 * kSigmaP * q[k] / q_max;
  }
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  const Finding* f = Find(d, "supply_sag");
  ASSERT_NE(f, nullptr) << AllMessages(d);
  EXPECT_EQ(f->advice, (std::vector<std::string>{"supply.sag_resistance"}));
  EXPECT_NE(f->Message().find("residuals grow with the flow drawn from P"),
            std::string::npos);
  EXPECT_NE(f->Message().find(
                "supply sag, log the supply pressure at the valve as `p_s` "
                "(`--column p_s=COLUMN:UNIT`) or free `supply.sag_resistance`"),
            std::string::npos);
  EXPECT_EQ(Find(d, "valve_overlap"), nullptr) << AllMessages(d);
  EXPECT_EQ(Find(d, "flow_asymmetry"), nullptr) << AllMessages(d);
}

TEST(Diagnostics, SupplyDrawIsTheFlowOutOfP) {
  const Parameters p;
  const DriveModel drive(p);
  const ModelOutput open_a = {0.1, 0, 40e5, 30e5, 1e-4};
  const ModelOutput open_b = {0.1, 0, 40e5, 30e5, -1e-4};
  const std::vector<double> q = SupplyDraw(p, {open_a, open_b});
  const auto ta = drive.Terms({0.1, 0, 40e5, 30e5, 1e-4, 0}, DriveInput{});
  const auto tb = drive.Terms({0.1, 0, 40e5, 30e5, -1e-4, 0}, DriveInput{});
  EXPECT_DOUBLE_EQ(q[0], ta.q1);   // P -> A
  EXPECT_DOUBLE_EQ(q[1], -tb.q2);  // P -> B
  EXPECT_GT(q[0], 0);
  EXPECT_GT(q[1], 0);
}

TEST(Diagnostics, ResidualFollowingEarlierUIsInputCorrelation) {
  ResidualTrace tr = MakeTrace(6);
  double su = 0;
  for (const double v : tr.u) su += v * v;
  su = std::sqrt(su / kSamples);
  std::vector<double>& r = tr.channels[0].residual;
  for (int k = 5; k < kSamples; ++k) r[k] += 0.3 * kSigmaX * tr.u[k - 5] / su;
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  const Finding* f = Find(d, "input_correlation");
  ASSERT_NE(f, nullptr) << AllMessages(d);
  EXPECT_EQ(f->channel, "x_p");
  EXPECT_NE(f->statistic.find("at lag 5 (5 ms)"), std::string::npos)
      << f->statistic;
  // The lag-5 cross-correlation is 0.3 / sqrt(1.09) = 0.29.
  EXPECT_NEAR(d.channels[0].cross_correlation[5 + 25], 0.287, 0.03);
}

TEST(Diagnostics, PressureLevelAndTimeTrendsAreAirAndDrift) {
  ResidualTrace air = MakeTrace(8);
  ResidualTrace drift = MakeTrace(8);
  const double ps = Parameters()[Param::kSupplyPressure];
  for (int k = 0; k < kSamples; ++k) {
    air.channels[1].residual[k] +=
        kSigmaP * (air.model[k][kP1] - 0.5 * ps) / (0.1 * ps);
    drift.channels[2].residual[k] += 0.5 * kSigmaP * k / kSamples;
  }
  const MismatchDiagnostics da =
      DiagnoseResiduals(air, Parameters(), DiagnosticsOptions());
  ASSERT_NE(Find(da, "air"), nullptr) << AllMessages(da);
  EXPECT_EQ(Find(da, "air")->advice,
            std::vector<std::string>{"fluid.air_fraction"});
  const MismatchDiagnostics dd =
      DiagnoseResiduals(drift, Parameters(), DiagnosticsOptions());
  ASSERT_NE(Find(dd, "drift"), nullptr) << AllMessages(dd);
  EXPECT_EQ(Find(dd, "drift")->channel, "p2");
}

TEST(Diagnostics, ATooShortTraceIsNoDiagnosis) {
  ResidualTrace tr = MakeTrace(1);
  for (ResidualTrace::Channel& c : tr.channels) {
    std::fill(c.residual.begin() + 50, c.residual.end(), std::nan(""));
  }
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  EXPECT_FALSE(d.ok);
  EXPECT_EQ(d.message,
            "channel 'x_p' has 50 finite residuals, fewer than the 110 the "
            "diagnosis needs");
  EXPECT_EQ(d.BriefReport(),
            "mismatch diagnostics: none (channel 'x_p' has 50 finite "
            "residuals, fewer than the 110 the diagnosis needs)\n");
}

TEST(Diagnostics, JsonCarriesTheFindingsAndTheStatistics) {
  ResidualTrace tr = MakeTrace(7);
  for (double& r : tr.channels[1].residual) r += 0.3 * kSigmaP;
  const MismatchDiagnostics d =
      DiagnoseResiduals(tr, Parameters(), DiagnosticsOptions());
  const nlohmann::json j = DiagnosticsJson(d);
  ASSERT_EQ(j["findings"].size(), d.findings.size());
  ASSERT_FALSE(d.findings.empty());
  EXPECT_EQ(j["findings"][0]["message"], d.findings[0].Message());
  EXPECT_EQ(j["findings"][0]["advice"],
            nlohmann::json::array({"sensor.p1_offset"}));
  ASSERT_EQ(j["channels"].size(), 3u);
  EXPECT_EQ(j["channels"][1]["autocorrelation"].size(), 26u);
  EXPECT_EQ(j["channels"][1]["cross_correlation"].size(), 51u);
  EXPECT_EQ(j["channels"][1]["maps"].size(), 5u);
  EXPECT_EQ(j["channels"][1]["maps"][0]["bins"].size(), 10u);
}

TEST(Diagnostics, CompareDiagnosesEachSetsSegments) {
  // The truth on its own noisy log has no structure to find; the nominal
  // set, whose friction and leakage are not the worn rig's, has.
  const Log log = testing::WornRigLog(4.0, 3);
  const CompareResult r =
      Compare(log, {testing::WornRigTruth(), Parameters()}, CompareOptions());
  ASSERT_TRUE(r.ok());
  const MismatchDiagnostics& truth = r.runs[0][1].diagnostics;
  const MismatchDiagnostics& nominal = r.runs[1][1].diagnostics;
  ASSERT_TRUE(truth.ok) << truth.message;
  ASSERT_TRUE(nominal.ok) << nominal.message;
  EXPECT_TRUE(truth.findings.empty()) << AllMessages(truth);
  EXPECT_FALSE(nominal.findings.empty());
  EXPECT_FALSE(r.runs[0][0].diagnostics.ok);  // the free run is not diagnosed
}

}  // namespace
}  // namespace hsd
