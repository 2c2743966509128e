// The drive linearised through its state Jacobian against docs/model.md
// section 3.2, the linearised closed loops (the PID one against a
// time-domain run), and Welch's estimate on a signal
// whose response is known.
#include "hsd/controller/frequency_response.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "hsd/controller/pid.h"
#include "hsd/controller/verification.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

// The oscillatory pole pair of the piston and chambers is the hydraulic
// natural frequency of the formula, sqrt(E_ol (A1^2/V1 + A2^2/V2) / m_p),
// within 2 %: the formula neglects the leakage and the viscous damping the
// Jacobian keeps.
TEST(FrequencyResponse, NaturalFrequencyIsTheHydraulicFormula) {
  for (const double x : {0.03, 0.1, 0.17}) {
    for (const double m : {20.0, 100.0}) {
      OperatingPoint op;
      op.position = x;
      op.mass = m;
      const LinearizedDrive d = LinearizeDrive(Parameters(), op);
      Parameters p;
      p.Set(Param::kLoadMass, m);
      EXPECT_NEAR(d.natural_frequency / p.HydraulicNaturalFrequency(x), 1.0,
                  0.02)
          << x << " " << m;
      EXPECT_EQ(d.formula_natural_frequency, p.HydraulicNaturalFrequency(x));
      EXPECT_GT(d.damping, 0.0);
      EXPECT_LT(d.damping, 0.2);
    }
  }
  // docs/model.md section 3.2's printed value at x_p = 0.1 m: 157.8 rad/s.
  OperatingPoint mid;
  mid.position = 0.1;
  EXPECT_NEAR(LinearizeDrive(Parameters(), mid).natural_frequency, 157.8,
              0.02 * 157.8);
  mid.position = 0.3;
  EXPECT_THROW(LinearizeDrive(Parameters(), mid), std::invalid_argument);
}

// u to x_p integrates below the resonance: -20 dB per decade, -90 deg.
TEST(FrequencyResponse, OpenLoopIntegratesBelowTheResonance) {
  OperatingPoint op;
  op.position = 0.1;
  const LinearizedDrive d = LinearizeDrive(Parameters(), op);
  const std::complex<double> h1 = OpenLoopResponse(d, kXp, 0.5);
  const std::complex<double> h2 = OpenLoopResponse(d, kXp, 1.0);
  EXPECT_NEAR(std::abs(h1) / std::abs(h2), 2.0, 0.05);
}

// Slow references are followed: T near 1, S near 0, and T rolls off
// within the frequencies of the drive. Not exactly 1: at rest the law's
// commanded opening sits at the valve's branch point (x_s = 0), so its
// central differences average the two metering edges' g (docs/model.md
// section 4.1), which differ by a few % at the initial pressures.
TEST(FrequencyResponse, ClosedLoopFollowsSlowReferences) {
  OperatingPoint op;
  op.position = 0.1;
  const Parameters p;
  const LinearizedLoop loop =
      LinearizeLoop(LinearizeDrive(p, op), LinearizingFamily().start(p));
  const ClosedLoopPoint slow = ClosedLoopResponse(loop, 0.01);
  EXPECT_NEAR(std::abs(slow.t), 1.0, 0.05);
  EXPECT_LT(std::abs(slow.s), 0.05);
  const double bw = Bandwidth(loop, 0.1, 200);
  EXPECT_GT(bw, 0.5);
  EXPECT_LT(bw, 50.0);
}

// The PID loop with integral action follows slow references without
// error (T(0) = 1), rolls off at a finite bandwidth, and below it agrees
// with the nonlinear loop simulated on the linearised drive's own
// parameters (dry friction off) under a 1 mm sine about the operating
// point.
TEST(FrequencyResponse, PidClosedLoopAgainstATimeDomainRun) {
  // Both chambers at half the supply, the load force balancing them: the
  // metering edges into and out of each chamber see the same pressure
  // drop, so the valve's kink at x_s = 0 is symmetric and the sine's
  // describing function is the linearisation's average of the two edges.
  Parameters p;
  const double half = p[Param::kSupplyPressure] / 2;
  p.Set(Param::kInitialPressure1, half);
  p.Set(Param::kInitialPressure2, half);
  p.Set(Param::kLoadForce, (p[Param::kPistonArea] - p.RodArea()) * half);
  const LinearizedDrive d = LinearizeDrive(p, OperatingPoint());
  PidGains g;
  g.kp = 200;
  g.ki = 400;
  const LinearizedLoop loop = LinearizeLoop(d, g.ToGainSet());
  // u = kp (x_ref - x_p) + ki I: the differences of a linear law are exact
  // to rounding.
  EXPECT_NEAR(loop.k[kXp], -200, 1e-6);
  EXPECT_NEAR(loop.k_ref, 200, 1e-6);
  EXPECT_EQ(loop.k_integral, 400);
  EXPECT_NEAR(std::abs(ClosedLoopResponse(loop, 1e-4).t), 1.0, 1e-4);
  const double bw = Bandwidth(loop, 0.1, 200);
  EXPECT_GT(bw, 0.5);
  EXPECT_LT(bw, 50.0);

  const double f = bw / 2;
  const double x0 = d.x[kXp];
  SignalContext context;
  VerificationOptions o;
  o.duration = 8 / f;
  context.duration = o.duration;
  const auto ref =
      ParseSignalSpec("sine:amplitude=0.001,frequency=" + std::to_string(f) +
                          ",offset=" + std::to_string(x0),
                      context);
  const VerificationRun run =
      RunVerification(d.params, d.params, g.ToGainSet(), *ref, o);
  ASSERT_TRUE(run.simulation.ok()) << run.simulation.message;
  // The x_p harmonic at f over the last four periods, against x_ref's.
  const Trajectory& tr = run.trajectory.plant;
  std::complex<double> xp = 0, xr = 0;
  for (std::size_t k = 0; k < tr.t.size(); ++k) {
    if (tr.t[k] < 4 / f || tr.t[k] >= 8 / f) continue;
    const std::complex<double> w =
        std::polar(1.0, -2 * std::numbers::pi * f * tr.t[k]);
    xp += (tr.x[k][kXp] - x0) * w;
    xr += (run.trajectory.x_ref[k] - x0) * w;
  }
  const std::complex<double> measured = xp / xr;
  const std::complex<double> model = ClosedLoopResponse(loop, f).t;
  // What remains is the orifice's square root over the 1 mm stroke and
  // the hold taken as half a sample's delay: well under 1 % and 0.01 rad.
  EXPECT_NEAR(std::abs(measured) / std::abs(model), 1.0, 0.01) << f;
  EXPECT_NEAR(std::arg(measured / model), 0.0, 0.01) << f;
}

// y = 2 u: the estimate is 2 at every bin with coherence 1.
TEST(FrequencyResponse, WelchEstimateOfAKnownGain) {
  std::vector<double> t, u, y;
  unsigned s = 12345;
  for (int k = 0; k < 4096; ++k) {
    s = s * 1103515245u + 12345u;
    t.push_back(k * 1e-3);
    u.push_back(static_cast<double>((s >> 8) % 1000) / 500.0 - 1.0);
    y.push_back(2 * u.back());
  }
  const SpectralEstimate e = EstimateResponse(t, u, y, 256);
  ASSERT_EQ(e.f.size(), 128u);
  EXPECT_DOUBLE_EQ(e.f[0], 1.0 / (256 * 1e-3));
  for (std::size_t k = 0; k < e.f.size(); ++k) {
    EXPECT_NEAR(std::abs(e.h[k] - 2.0), 0.0, 1e-9) << k;
    EXPECT_NEAR(e.coherence[k], 1.0, 1e-9) << k;
  }
  EXPECT_THROW(EstimateResponse(t, u, y, 8192), std::invalid_argument);
}

}  // namespace
}  // namespace hsd
