// The emulated rig: the sensor model's statistics and quantisation, the P
// loop against its predicted steady state, holds, dropped rows, end stops,
// the reference check and the log format.
#include "hsd/controller/rig_emulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "hsd/controller/sensor_model.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/log.h"
#include "hsd/model/signal_spec.h"
#include "test_util.h"

namespace hsd {
namespace {

std::unique_ptr<SpecSignal> Reference(const std::string& spec,
                                      double duration) {
  SignalContext context;
  context.duration = duration;
  return ParseSignalSpec(spec, context);
}

double Mean(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) /
         static_cast<double>(v.size());
}

double StdDev(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

// The message of the std::invalid_argument f throws, or "(no error)".
template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(NormalSourceTest, IsStandardNormalAndRepeatable) {
  // 10^5 draws: the standard errors are 0.0032 for the mean, 0.0022 for the
  // standard deviation and 0.0015 for the fraction within one sigma; the
  // bounds are four of them.
  constexpr int kN = 100000;
  NormalSource a(42), b(42), c(43);
  std::vector<double> z(kN);
  int within_one = 0, same = 0, same_other = 0;
  for (int i = 0; i < kN; ++i) {
    z[i] = a.Next();
    if (std::abs(z[i]) < 1) ++within_one;
    if (b.Next() == z[i]) ++same;
    if (c.Next() == z[i]) ++same_other;
  }
  EXPECT_NEAR(Mean(z), 0.0, 4 * 0.0032);
  EXPECT_NEAR(StdDev(z), 1.0, 4 * 0.0022);
  EXPECT_NEAR(within_one / static_cast<double>(kN), 0.682689, 4 * 0.0015);
  EXPECT_EQ(same, kN);
  EXPECT_EQ(same_other, 0);
}

TEST(SensorChannelTest, QuantisesBiasesAndClips) {
  SensorChannel p{0, 25e6 / 4095.0, 5e3, 0, 25e6};
  const double q = 25e6 / 4095.0;
  // 3e6 + 5e3 Pa is 492.2 steps: rounds to 492.
  EXPECT_DOUBLE_EQ(p.Read(3e6, 0.0), 492 * q);
  EXPECT_EQ(p.Read(-2e5, 0.0), 0.0);
  EXPECT_EQ(p.Read(30e6, 0.0), 25e6);
  SensorChannel x{2e-6, 1e-6};
  // 0.05 m plus 1.4 sigma of noise is 2.8 um above: rounds to 3 um.
  EXPECT_NEAR(x.Read(0.05, 1.4), 0.050003, 1e-15);
  std::string error;
  EXPECT_FALSE((SensorChannel{-1, 0}).IsValid(&error));
  EXPECT_EQ(error, "noise_std must be a finite number >= 0, got -1");
  EXPECT_FALSE((SensorChannel{0, 0, 0, 1, 1}).IsValid(&error));
  EXPECT_EQ(error, "the range needs min < max, got [1, 1]");
}

class RigEmulatorTest : public ::testing::Test {
 protected:
  // 20 s at 1 kHz: long enough for the statistics below, 0.2 s to run.
  RigEmulatorOptions Options(double duration = 20.0) const {
    RigEmulatorOptions o;
    o.duration = duration;
    return o;
  }
  const std::string kSpec =
      "p2p:from=0.05,to=0.1,move_time=1 for 2 then "
      "multisine:amplitude=0.02,offset=0.1,f_min=0.2,f_max=3,count=8,seed=3 "
      "for 6 then hold for 3 then triangle:amplitude=0.03,period=6,offset=0.1";
  Parameters truth_;
};

TEST_F(RigEmulatorTest, NoiseHasItsStandardDeviationAndBias) {
  RigEmulatorOptions o = Options();
  // Unquantised, so that reading - truth is the noise alone; a different
  // sigma and bias on every channel.
  const Channel channels[] = {Channel::kXp, Channel::kP1, Channel::kP2,
                              Channel::kXs, Channel::kVp, Channel::kForce};
  const double sigma[] = {2e-6, 2e4, 3e4, 1e-7, 1e-4, 5.0};
  const double bias[] = {5e-6, -1e4, 2e4, 0, 1e-4, 20.0};
  for (int i = 0; i < 6; ++i) {
    SensorChannel& ch = o.sensor.channel(channels[i]);
    ch = SensorChannel{sigma[i], 0, bias[i]};
  }
  const auto ref = Reference(kSpec, o.duration);
  SignalContext context;
  context.duration = o.duration;
  const auto force =
      ParseSignalSpec("square:amplitude=500,frequency=0.5", context);
  RigLog log;
  ClosedLoopTrajectory run;
  const RigSummary s = EmulateRig(truth_, *ref, force.get(), o, &log, &run);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  ASSERT_EQ(log.size(), 20001u);
  ASSERT_EQ(run.plant.t.size(), 20001u);
  for (int i = 0; i < 6; ++i) {
    const Channel c = channels[i];
    std::vector<double> residual(log.size());
    for (std::size_t k = 0; k < log.size(); ++k) {
      const double truth = c == Channel::kForce ? run.force[k]
                           : c == Channel::kXp  ? run.plant.x[k][kXp]
                           : c == Channel::kP1  ? run.plant.x[k][kP1]
                           : c == Channel::kP2  ? run.plant.x[k][kP2]
                           : c == Channel::kXs  ? run.plant.x[k][kXs]
                                                : run.plant.x[k][kVp];
      residual[k] = log.get(c)[k] - truth;
    }
    SCOPED_TRACE(std::string(Spec(c).name));
    // With N = 20001 the standard error of a sample standard deviation is
    // sigma / sqrt(2 N) = 0.5 %: 5 % is ten of them. The mean's standard
    // error is sigma / sqrt(N); the bound is four.
    EXPECT_NEAR(StdDev(residual) / sigma[i], 1.0, 0.05);
    EXPECT_NEAR(Mean(residual), bias[i], 4 * sigma[i] / std::sqrt(20001.0));
  }
  // u, t and x_ref have no sensor.
  for (std::size_t k = 0; k < log.size(); ++k) {
    ASSERT_EQ(log.u[k], run.plant.u[k]);
    ASSERT_EQ(log.x_ref[k], run.x_ref[k]);
  }
}

TEST_F(RigEmulatorTest, ReadingsSitOnTheQuantisationGrid) {
  const RigEmulatorOptions o = Options();
  const auto ref = Reference(kSpec, o.duration);
  RigLog log;
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &log).ok());
  struct Check {
    Channel c;
    double q;
  };
  for (const Check check :
       {Check{Channel::kXp, 1e-6}, Check{Channel::kP1, 25e6 / 4095.0},
        Check{Channel::kP2, 25e6 / 4095.0}}) {
    SCOPED_TRACE(std::string(Spec(check.c).name));
    std::set<double> levels;
    for (double v : log.get(check.c)) {
      const double steps = v / check.q;
      ASSERT_NEAR(steps, std::round(steps), 1e-6) << v;
      levels.insert(v);
    }
    // The noise (2 sigma per step for x_p, 3.3 steps per sigma for the
    // pressures) fills neighbouring levels, so the smallest gap between
    // distinct readings is one step.
    double smallest = 1e300;
    for (auto it = std::next(levels.begin()); it != levels.end(); ++it) {
      smallest = std::min(smallest, *it - *std::prev(it));
    }
    EXPECT_NEAR(smallest, check.q, check.q * 1e-9);
  }
  // The applied voltage sits on the analog output's 0.1 mV grid.
  for (double u : log.u) ASSERT_NEAR(u / 1e-4, std::round(u / 1e-4), 1e-6);
}

TEST_F(RigEmulatorTest, SameSeedSameLogOtherSeedOtherNoise) {
  RigEmulatorOptions o = Options(12.0);
  o.sensor.drop_probability = 0.01;
  const auto ref = Reference(kSpec, o.duration);
  RigLog a, b, c;
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &a).ok());
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &b).ok());
  o.sensor.seed = 2;
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &c).ok());
  for (const ChannelSpec& spec : ChannelTable()) {
    EXPECT_EQ(a.get(spec.id), b.get(spec.id)) << spec.name;
  }
  EXPECT_NE(a.p1, c.p1);
  EXPECT_NE(a.t, c.t);  // other rows dropped
}

TEST_F(RigEmulatorTest, ReferenceStaysInsideTheStroke) {
  const RigEmulatorOptions o = Options();
  const auto ref = Reference(
      kSpec + " for 3 then aprbs:low=0.02,high=0.18,hold_min=0.5,rise=0.4",
      23.0);
  RigEmulatorOptions longer = o;
  longer.duration = 23.0;
  RigLog log;
  ClosedLoopTrajectory run;
  const RigSummary s = EmulateRig(truth_, *ref, nullptr, longer, &log, &run);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  for (std::size_t k = 0; k < log.size(); ++k) {
    ASSERT_GE(log.x_ref[k], 0.01);
    ASSERT_LE(log.x_ref[k], 0.19);
    ASSERT_GT(run.plant.x[k][kXp], 0.0);
    ASSERT_LT(run.plant.x[k][kXp], 0.2);
  }
  // One step past the margin on either side is refused.
  EXPECT_EQ(ErrorOf([&] {
              CheckReference(*Reference("sine:amplitude=0.095,offset=0.1", 1),
                             truth_, 0.01);
            }),
            "x_ref spans [0.005, 0.195] m, outside [margin, stroke - margin] "
            "= [0.01, 0.19] m (cylinder.stroke 0.2 m, margin 0.01 m)");
  EXPECT_EQ(ErrorOf([&] {
              CheckReference(*Reference("constant:value=0.195", 1), truth_,
                             0.01);
            }),
            "x_ref spans [0.195, 0.195] m, outside [margin, stroke - margin] "
            "= [0.01, 0.19] m (cylinder.stroke 0.2 m, margin 0.01 m)");
  EXPECT_EQ(ErrorOf([&] {
              CheckReference(*Reference("constant:value=0.1", 1), truth_, 0.15);
            }),
            "margin 0.15 m leaves no room in the stroke of 0.2 m");
  RigLog unused;
  EXPECT_EQ(ErrorOf([&] {
              EmulateRig(truth_, *Reference("constant:value=0.005", 1), nullptr,
                         o, &unused);
            }),
            "x_ref spans [0.005, 0.005] m, outside [margin, stroke - margin] "
            "= [0.01, 0.19] m (cylinder.stroke 0.2 m, margin 0.01 m)");
}

// Solves the 3x3 system m y = r by Gaussian elimination with partial
// pivoting on rows scaled to unit maximum (the entries span 1e-5 to 1e13).
std::array<double, 3> Solve3(std::array<std::array<double, 3>, 3> m,
                             std::array<double, 3> r) {
  for (int i = 0; i < 3; ++i) {
    const double scale =
        std::max({std::abs(m[i][0]), std::abs(m[i][1]), std::abs(m[i][2])});
    for (double& v : m[i]) v /= scale;
    r[i] /= scale;
  }
  for (int c = 0; c < 3; ++c) {
    int pivot = c;
    for (int i = c + 1; i < 3; ++i) {
      if (std::abs(m[i][c]) > std::abs(m[pivot][c])) pivot = i;
    }
    std::swap(m[c], m[pivot]);
    std::swap(r[c], r[pivot]);
    for (int i = c + 1; i < 3; ++i) {
      const double f = m[i][c] / m[c][c];
      for (int j = c; j < 3; ++j) m[i][j] -= f * m[c][j];
      r[i] -= f * r[c];
    }
  }
  std::array<double, 3> y{};
  for (int i = 2; i >= 0; --i) {
    double s = r[i];
    for (int j = i + 1; j < 3; ++j) s -= m[i][j] * y[j];
    y[i] = s / m[i][i];
  }
  return y;
}

TEST_F(RigEmulatorTest, PLoopHoldsPositionWithItsPredictedSteadyError) {
  // Under a constant load the valve must stay open by just the leakage
  // flow, so a P loop settles with an error e = x_s c_s / (0.3 K_e kp).
  // Dry friction is zeroed so that the rest point is unique.
  Parameters p;
  p.Set(Param::kCoulombFriction, 0);
  p.Set(Param::kStictionFriction, 0);
  p.Set(Param::kSealCoefficient, 0);
  p.Set(Param::kInternalLeakage, 1e-11);
  p.Set(Param::kExternalLeakage, 2e-12);
  p.Set(Param::kLoadForce, 2000);
  const double x_ref = 0.1;

  // The rest point from the model itself: dv/dt = dp1/dt = dp2/dt = 0 at
  // v = 0, with the spool at its static position, solved by Newton steps
  // on (p1, p2, x_s) with the analytic Jacobian.
  const DriveModel model(p);
  const double spool_gain =
      0.3 * p[Param::kForceGain] / p[Param::kSpringStiffness];  // x_s per volt
  State x{x_ref, 0, 3e6, 4e6, 0, 0};
  for (int it = 0; it < 50; ++it) {
    const DriveInput in{x[kXs] / spool_gain, p[Param::kLoadForce]};
    State dx;
    model.Derivatives(x, in, &dx);
    Jacobian j;
    model.StateJacobian(x, in, &j);
    const int rows[3] = {kVp, kP1, kP2};
    const int cols[3] = {kP1, kP2, kXs};
    std::array<std::array<double, 3>, 3> m;
    std::array<double, 3> r;
    for (int a = 0; a < 3; ++a) {
      r[a] = -dx[rows[a]];
      for (int b = 0; b < 3; ++b) m[a][b] = j[rows[a]][cols[b]];
    }
    const auto step = Solve3(m, r);
    x[kP1] += step[0];
    x[kP2] += step[1];
    x[kXs] += step[2];
  }
  State dx;
  model.Derivatives(x, {x[kXs] / spool_gain, p[Param::kLoadForce]}, &dx);
  ASSERT_LT(std::abs(dx[kVp]), 1e-9);
  ASSERT_LT(std::abs(dx[kP1]), 1e-3);
  RigEmulatorOptions o = Options(4.0);
  o.u_resolution = 0;  // no output rounding, so the loop comes to rest
  const double predicted = x[kXs] / spool_gain / o.kp;
  // Large against every resolution below, so the check can fail.
  ASSERT_GT(std::abs(predicted), 50e-6);

  RigLog log;
  ClosedLoopTrajectory run;
  const auto ref = Reference("constant:value=0.1", o.duration);
  const RigSummary s = EmulateRig(p, *ref, nullptr, o, &log, &run);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  // The slowest closed-loop mode at rest decays within about 0.3 s, so the
  // last second is settled to far below 1 % of the error.
  const std::size_t n = run.plant.t.size();
  for (std::size_t k = n - 1000; k < n; ++k) {
    ASSERT_NEAR(x_ref - run.plant.x[k][kXp], predicted,
                0.01 * std::abs(predicted))
        << "t = " << run.plant.t[k];
  }
  EXPECT_NEAR(run.plant.x[n - 1][kP1], x[kP1], 0.01 * x[kP1]);
  EXPECT_NEAR(run.plant.x[n - 1][kP2], x[kP2], 0.01 * x[kP2]);
}

TEST_F(RigEmulatorTest, DefaultGainIsWellDampedFrom20To125Kg) {
  // A 10 mm step (1.5 V, far from saturation) on the nonlinear loop. The
  // linearised slowest pair has damping >= 0.63 at these masses, which
  // alone would overshoot by at most 8 %; friction and the real pole cut
  // that to about 1 % (measured). kp = 300 overshoots by 21 %, so 5 %
  // separates a well-damped loop from a lively one.
  for (double mass : {20.0, 100.0, 125.0}) {
    Parameters p;
    p.Set(Param::kLoadMass, mass);
    RigEmulatorOptions o = Options(2.5);
    const auto ref =
        Reference("steps:times=0.5,levels=0.06,initial=0.05", o.duration);
    RigLog log;
    ClosedLoopTrajectory run;
    ASSERT_TRUE(EmulateRig(p, *ref, nullptr, o, &log, &run).ok());
    double peak = 0, t90 = -1;
    for (std::size_t k = 0; k < run.plant.t.size(); ++k) {
      const double x = run.plant.x[k][kXp];
      peak = std::max(peak, x);
      if (t90 < 0 && x >= 0.059) t90 = run.plant.t[k] - 0.5;
    }
    SCOPED_TRACE(mass);
    EXPECT_LT((peak - 0.06) / 0.01, 0.05);
    // kp K_v = 15.7 / s: 90 % in about 0.11 s (measured), far from a
    // sluggish loop.
    EXPECT_GT(t90, 0.05);
    EXPECT_LT(t90, 0.2);
  }
}

TEST_F(RigEmulatorTest, HoldsCloseTheValve) {
  const RigEmulatorOptions o = Options();
  const auto ref = Reference(kSpec, o.duration);
  RigLog log;
  ClosedLoopTrajectory run;
  const RigSummary s = EmulateRig(truth_, *ref, nullptr, o, &log, &run);
  ASSERT_TRUE(s.ok());
  int held = 0;
  for (std::size_t k = 0; k < log.size(); ++k) {
    if (log.t[k] >= 8.0 && log.t[k] < 11.0) {
      ASSERT_EQ(log.u[k], 0.0) << log.t[k];
      ++held;
    }
  }
  EXPECT_EQ(held, 3000);
  EXPECT_NEAR(s.hold_fraction, 3000 / 20001.0, 1e-12);
  // The valve is shut: the spool has returned to centre by the end of the
  // hold (its time constant is 1 / (zeta omega_s) = 20 ms).
  EXPECT_LT(std::abs(run.plant.x[10999][kXs]), 1e-9);
  // Outside the holds the loop acts.
  EXPECT_NE(log.u[7000], 0.0);
}

TEST_F(RigEmulatorTest, DroppedRowsAndSlowerLogger) {
  RigEmulatorOptions o = Options();
  o.sensor.drop_probability = 0.1;
  const auto ref = Reference(kSpec, o.duration);
  RigLog log;
  const RigSummary s = EmulateRig(truth_, *ref, nullptr, o, &log);
  ASSERT_TRUE(s.ok());
  // The dropped fraction's standard error is sqrt(0.09 / 20001) = 0.21 %;
  // the bound is four.
  EXPECT_EQ(s.rows + s.dropped_rows, 20001);
  EXPECT_EQ(static_cast<long>(log.size()), s.rows);
  EXPECT_NEAR(s.dropped_rows / 20001.0, 0.1, 4 * 0.0021);
  for (std::size_t k = 1; k < log.size(); ++k) {
    const double gap = (log.t[k] - log.t[k - 1]) / 1e-3;
    ASSERT_GE(gap, 1 - 1e-9);
    ASSERT_NEAR(gap, std::round(gap), 1e-6);
  }

  o.sensor.drop_probability = 0;
  o.sensor.sample_rate = 250;  // every 4th controller sample
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &log).ok());
  ASSERT_EQ(log.size(), 5001u);
  EXPECT_NEAR(log.t[1], 0.004, 1e-15);
  EXPECT_NEAR(log.t.back(), 20.0, 1e-12);
}

TEST_F(RigEmulatorTest, MeasuredFeedbackPassesTheNoiseToTheValve) {
  RigEmulatorOptions o = Options(6.0);
  const auto ref = Reference("p2p:from=0.05,to=0.1,move_time=1", o.duration);
  RigLog ideal, noisy;
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &ideal).ok());
  o.feedback = RigFeedback::kMeasured;
  ASSERT_TRUE(EmulateRig(truth_, *ref, nullptr, o, &noisy).ok());
  // At rest (the last 3 s) u = kp (x_ref - reading) carries the reading's
  // white noise, of standard deviation sqrt(sigma^2 + q^2 / 12) = 2.02e-6
  // m, times kp: 3.0e-4 V. The piston creeps there, so the spread is taken
  // from sample-to-sample differences, whose standard deviation is sqrt(2)
  // times the noise's; the plant (15 rad/s of loop bandwidth against 500 Hz
  // of noise) takes up a negligible part of it. Over 3000 differences the
  // estimate's standard error is 1.3 %; the bound is 10 %. With the true
  // position fed back, u changes by less than a tenth of that.
  const auto diff_spread = [](const std::vector<double>& u) {
    std::vector<double> d;
    for (std::size_t k = u.size() - 3000; k < u.size(); ++k) {
      d.push_back(u[k] - u[k - 1]);
    }
    return StdDev(d) / std::sqrt(2.0);
  };
  const double expected = o.kp * std::sqrt(4e-12 + 1e-12 / 12);
  EXPECT_NEAR(diff_spread(noisy.u) / expected, 1.0, 0.1);
  EXPECT_LT(diff_spread(ideal.u), 0.1 * expected);
}

TEST_F(RigEmulatorTest, EndStopEndsTheRunUnlessAllowed) {
  // A pull of 20 kN beats the rod side's 6.9 kN at supply pressure.
  Parameters p;
  p.Set(Param::kLoadForce, -20000);
  RigEmulatorOptions o = Options(1.0);
  const auto ref = Reference("constant:value=0.05", o.duration);
  RigLog log;
  RigSummary s = EmulateRig(p, *ref, nullptr, o, &log);
  EXPECT_EQ(s.status, RigStatus::kEndStop);
  EXPECT_FALSE(s.message.empty());
  EXPECT_GT(log.size(), 10u);  // the rows before the stop
  EXPECT_LT(log.size(), 1001u);
  o.allow_end_stops = true;
  s = EmulateRig(p, *ref, nullptr, o, &log);
  EXPECT_TRUE(s.ok()) << s.BriefReport();
  EXPECT_TRUE(s.end_stop_contact);
  EXPECT_EQ(log.size(), 1001u);
}

TEST_F(RigEmulatorTest, InvalidOptionsAreNamed) {
  const auto ref = Reference("constant:value=0.1", 1.0);
  RigLog log;
  const auto error = [&](RigEmulatorOptions o) {
    return ErrorOf([&] { EmulateRig(truth_, *ref, nullptr, o, &log); });
  };
  RigEmulatorOptions o = Options(1.0);
  o.sensor.sample_rate = 300;
  EXPECT_EQ(error(o),
            "invalid rig options: controller_rate (1000 Hz) must be a whole "
            "multiple of sensor.sample_rate (300 Hz)");
  o = Options(1.0);
  o.sensor.sample_rate = -5;
  EXPECT_EQ(error(o),
            "invalid rig options: sensor.sample_rate must be a positive "
            "number of Hz, got -5");
  o = Options(1.0);
  o.sensor.p1.noise_std = -1;
  EXPECT_EQ(error(o),
            "invalid rig options: sensor.p1.noise_std must be a finite "
            "number >= 0, got -1");
  o = Options(1.0);
  o.sensor.drop_probability = 1;
  EXPECT_EQ(error(o),
            "invalid rig options: sensor.drop_probability must lie in [0, 1), "
            "got 1");
  o = Options(1.0);
  o.kp = -1;
  EXPECT_EQ(error(o), "invalid rig options: kp must be >= 0 [V/m]");
}

TEST(RigLogFormatTest, PrintsAsFewDigitsAsTheQuantisationAllows) {
  RigLog log;
  log.t = {0.0, 0.001};
  log.u = {1.2345, -0.0000000001};
  log.x_p = {0.050123, 0.1};
  log.p1 = {492 * (25e6 / 4095.0), 0};
  log.p2 = {25e6, 6105.0061050061};
  log.x_s = log.v_p = log.force = {0, 0};
  log.x_ref = {0.05, 0.0500004};
  RigLogFormat si;
  si.resolution = LogResolutions(RigEmulatorOptions());
  si.channels.push_back(Channel::kXref);
  EXPECT_EQ(FormatRigLog(log, si),
            "t,u,x_p,p1,p2,x_ref\n"
            "0.000,1.2345,0.050123,3003663,25000000,0.050000\n"
            "0.001,0.0000,0.100000,0,6105,0.050000\n");

  RigLogFormat rig = si;
  rig.columns = ColumnMap::Parse(std::vector<std::string>{
      "t=time[ms]:ms", "x_p=pos[mm]:mm", "p1=pA;bar:bar", "p2=pB[bar]:bar"});
  rig.separator = ';';
  rig.decimal_comma = true;
  rig.comments = {"RigLogger", ""};
  // mm: 1e-3 mm steps, 3 decimals; bar: steps of 0.061 bar, 4 decimals; a
  // column name holding the separator is quoted.
  EXPECT_EQ(FormatRigLog(log, rig),
            "# RigLogger\n#\n"
            "time[ms];u;pos[mm];\"pA;bar\";pB[bar];x_ref\n"
            "0;1,2345;50,123;30,0366;250,0000;0,050000\n"
            "1;0,0000;100,000;0,0000;0,0611;0,050000\n");

  // A 500 Hz logger's 2 ms steps print exactly with 3 decimals too.
  RigLog slow;
  slow.t = {0.0, 0.002};
  slow.u = slow.x_p = slow.p1 = slow.p2 = {0, 0};
  RigLogFormat t_only = si;
  t_only.channels = {Channel::kT};
  t_only.resolution[Index(Channel::kT)] = 0.002;
  EXPECT_EQ(FormatRigLog(slow, t_only), "t\n0.000\n0.002\n");

  std::string error;
  RigLogFormat bad = si;
  bad.decimal_comma = true;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_EQ(error, "a decimal comma needs the separator ';' or a tab");
  bad = si;
  bad.channels = {Channel::kXp, Channel::kT};
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_EQ(error, "the first column must be the time t");
}

TEST(RigLogFormatTest, ReadsBackThroughTheLogReader) {
  const Parameters truth;
  RigEmulatorOptions o;
  o.duration = 2.0;
  const auto ref = Reference("p2p:from=0.05,to=0.12,move_time=1.5", 2.0);
  RigLog log;
  ASSERT_TRUE(EmulateRig(truth, *ref, nullptr, o, &log).ok());
  RigLogFormat format;
  format.resolution = LogResolutions(o);
  testing::TempDir dir;
  const std::string path = dir.File("log.csv");
  testing::WriteFile(path, FormatRigLog(log, format));
  const Log back = ReadLog(path);
  ASSERT_EQ(back.num_rows, 2001);
  // Every value is printed to a hundredth of its step or exactly.
  for (std::size_t k = 0; k < log.size(); ++k) {
    ASSERT_NEAR(back.get(Channel::kT)[k], log.t[k], 1e-12);
    ASSERT_NEAR(back.get(Channel::kU)[k], log.u[k], 1e-12);
    ASSERT_NEAR(back.get(Channel::kXp)[k], log.x_p[k], 1e-12);
    ASSERT_NEAR(back.get(Channel::kP1)[k], log.p1[k], 0.5);
    ASSERT_NEAR(back.get(Channel::kP2)[k], log.p2[k], 0.5);
  }
}

}  // namespace
}  // namespace hsd
