// The exact zero-order-hold spool solution against the spool rows of the
// model's right-hand side, integrated independently.
#include "hsd/model/spool.h"

#include <gtest/gtest.h>

#include <cmath>

#include "hsd/model/drive_model.h"

namespace hsd {
namespace {

// Classical RK4 on the spool rows of DriveModel::Derivatives (the hydraulic
// states are frozen; the spool rows do not depend on them).
SpoolState IntegrateSpool(const Parameters& p, SpoolState s, double u,
                          double tau, int steps) {
  State x = {0.1, 0, 3e6, 4e6, s.x, s.v};
  const double h = tau / steps;
  auto f = [&](const State& y) {
    State dx;
    DriveModel::Derivatives<double>(p.values(), y.data(), u, 0, dx.data(),
                                    nullptr);
    return dx;
  };
  for (int k = 0; k < steps; ++k) {
    State k1 = f(x), y = x;
    for (int i = kXs; i <= kVs; ++i) y[i] = x[i] + 0.5 * h * k1[i];
    State k2 = f(y);
    for (int i = kXs; i <= kVs; ++i) y[i] = x[i] + 0.5 * h * k2[i];
    State k3 = f(y);
    for (int i = kXs; i <= kVs; ++i) y[i] = x[i] + h * k3[i];
    State k4 = f(y);
    for (int i = kXs; i <= kVs; ++i) {
      x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
  }
  return {x[kXs], x[kVs]};
}

struct Case {
  double damping;  // spool.damping [N s/m]
  const char* name;
};

class ExactSpoolTest : public ::testing::TestWithParam<Case> {};

TEST_P(ExactSpoolTest, MatchesIntegratedSpoolRows) {
  Parameters p;
  p.Set(Param::kSpoolDamping, GetParam().damping);
  const ExactSpool spool(p);
  const SpoolState s0{2e-5, -3e-3};
  for (double u : {-12.0, -4.0, 0.0, 3.0, 7.5}) {
    for (double tau : {1e-4, 1e-3, 0.02, 0.3}) {
      const SpoolState exact = spool.Propagate(s0, u, tau);
      const SpoolState rk4 = IntegrateSpool(p, s0, u, tau, 20000);
      // RK4 at h <= 1.5e-5 s on an 11.6 Hz oscillator has a relative
      // error far below 1e-9; 1e-9 of the spool's 1 mm stroke (1e-12 m)
      // and of 1e-2 m/s bounds it.
      EXPECT_NEAR(exact.x, rk4.x, 1e-12) << "u " << u << " tau " << tau;
      EXPECT_NEAR(exact.v, rk4.v, 1e-11) << "u " << u << " tau " << tau;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Damping, ExactSpoolTest,
    ::testing::Values(Case{28.7, "underdamped"},
                      // 2 sqrt(c_s m_s): critically damped.
                      Case{2 * std::sqrt(1500 * 0.28), "critical"},
                      Case{120.0, "overdamped"}, Case{0.0, "undamped"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(SpoolTrajectory, ChainsIntervalsOfAHeldInput) {
  const Parameters p;
  const SampledSignal u({0.0, 0.01, 0.025, 0.04}, {1.0, -2.0, 5.0, 0.0});
  const SpoolTrajectory traj(p, u, {0.0, 0.0});
  const ExactSpool spool(p);
  // By hand: propagate piece by piece.
  SpoolState s = spool.Propagate({0, 0}, 1.0, 0.01);
  s = spool.Propagate(s, -2.0, 0.015);
  const SpoolState expected = spool.Propagate(s, 5.0, 0.005);
  const SpoolState got = traj.At(0.03);
  EXPECT_DOUBLE_EQ(got.x, expected.x);
  EXPECT_DOUBLE_EQ(got.v, expected.v);
  // Saturation: 12 V acts like u_max = 10 V.
  EXPECT_DOUBLE_EQ(spool.StaticPosition(12.0), spool.StaticPosition(10.0));
  EXPECT_DOUBLE_EQ(spool.StaticPosition(10.0), 0.3 * 0.5 * 10 / 1500);
}

// The hinted search finds the same sample as the plain one wherever the
// hint points: forward by one or many samples, backward, on a sample time,
// after the last sample and with a hint past the end; the state is the
// same bit for bit.
TEST(SpoolTrajectory, AHintedSearchGivesThePlainResult) {
  const Parameters p;
  const SampledSignal u({0.0, 0.01, 0.025, 0.04}, {1.0, -2.0, 5.0, 0.0});
  const SpoolTrajectory traj(p, u, {1e-5, 0.0});
  std::size_t hint = 0;
  for (const double t :
       {0.0, 0.005, 0.01, 0.012, 0.03, 0.05, 0.02, 0.0, 0.04, 0.039, 0.041}) {
    for (const std::size_t start :
         {hint, std::size_t{0}, std::size_t{3}, std::size_t{9}}) {
      std::size_t h = start;
      const SpoolState a = traj.At(t, &h), b = traj.At(t);
      EXPECT_EQ(a.x, b.x) << "t " << t << " hint " << start;
      EXPECT_EQ(a.v, b.v) << "t " << t << " hint " << start;
    }
    traj.At(t, &hint);
  }
  traj.At(0.03, &hint);
  EXPECT_EQ(hint, 2u);  // the sample at 0.025 s
}

}  // namespace
}  // namespace hsd
