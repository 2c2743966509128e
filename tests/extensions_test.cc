// The real-rig extensions of docs/model.md section 8 composed in the drive:
// DriveModel's Jacobian with the supply coupling against ceres::Jet, the
// simulator's invariants for each effect (a spool in the dead zone meters
// nothing, air softens the pressure build-up by E_eff / E_ol, a sagging
// supply settles R_sag Q_P below p_s0, the direction gains scale the
// velocity), the linearising controller's dead-zone inverse in closed loop,
// and hsd generate's logs and sidecars of a plant that has them.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/param_file.h"
#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"
#include "hsd/model/simulator.h"
#include "test_util.h"

namespace hsd {
namespace {

// Every extension on: 20 um overlap (2 % of the spool's 1 mm opening at
// 10 V), 8 % flow-gain asymmetry, 1 % air, an 8 bar sag at 2e-4 m^3/s.
Parameters WithExtensions() {
  Parameters p;
  p.Set(Param::kValveOverlap, 2e-5);
  p.Set(Param::kGainExtend, 1.04);
  p.Set(Param::kGainRetract, 0.96);
  p.Set(Param::kAirFraction, 0.01);
  p.Set(Param::kSagResistance, 8e5 / 2e-4);
  return p;
}

TEST(ExtensionsDriveModel, JacobianWithTheSupplyMatchesJet) {
  using Jet = ceres::Jet<double, kNumStates + 1>;
  const Parameters params = WithExtensions();
  const DriveParts<double> parts(params.values());
  ParamVector<Jet> pj;
  for (int k = 0; k < kNumParams; ++k) pj[k] = Jet(params.values()[k]);
  const DriveParts<Jet> parts_jet(pj);
  int checked = 0;
  // Both directions, inside and in the blend of the dead zone, low and
  // high pressures (where the air matters most and least).
  for (double xs : {4e-4, 2.03e-5, 1e-5, -2.03e-5, -4e-4}) {
    for (double p1 : {2e5, 3e6}) {
      const double x[kNumStates] = {0.08, 0.03, p1, 4e6, xs, 0.01};
      const double ps = 7.7e6;
      Jacobian j;
      SupplyCoupling sc;
      DriveModel::StateJacobian(parts, x, 1.0, 200.0, ps, &j, &sc);
      Jet xj[kNumStates], dx[kNumStates];
      for (int i = 0; i < kNumStates; ++i) xj[i] = Jet(x[i], i);
      const Jet psj(ps, kPs);
      DriveTerms<Jet> terms;
      DriveModel::Derivatives<Jet>(parts_jet, xj, 1.0, 200.0, psj, dx, &terms);
      const Jet rate = parts_jet.supply.PressureRate(psj, terms.supply_flow);
      for (int r = 0; r < kNumStates; ++r) {
        for (int c = 0; c < kNumStates; ++c) {
          EXPECT_NEAR(j[r][c], dx[r].v[c], 1e-12 * std::abs(dx[r].v[c]) + 1e-30)
              << r << "," << c << " at x_s = " << xs;
        }
        EXPECT_NEAR(sc.column[r], dx[r].v[kPs], 1e-12 * std::abs(dx[r].v[kPs]))
            << r;
        EXPECT_NEAR(sc.row[r], rate.v[r], 1e-12 * std::abs(rate.v[r])) << r;
      }
      EXPECT_NEAR(sc.diagonal, rate.v[kPs], 1e-15 * std::abs(rate.v[kPs]));
      ++checked;
    }
  }
  EXPECT_EQ(checked, 10);
}

// An open-loop run of duration at the constant voltage u from rest at
// x_p = 0.05 with the spool already at its static position for u.
Trajectory RunConstant(const Parameters& p, double u, double duration,
                       const SimulatorOptions& options = {}, double dt = 1e-3) {
  Simulator sim(p, options);
  State x0 = p.InitialState();
  x0[kXs] = physics::kCoilForceFactor * p[Param::kForceGain] * u /
            p[Param::kSpringStiffness];
  const ConstantSignal signal(u);
  Trajectory out;
  const auto s =
      sim.Run(signal, nullptr, 0.0, x0, UniformTimes(0.0, duration, dt), &out);
  EXPECT_TRUE(s.ok()) << s.message;
  return out;
}

TEST(ExtensionsSimulator, SpoolInsideTheDeadZoneMetersNothing) {
  Parameters lapped;
  lapped.Set(Param::kValveOverlap, 2e-5);
  // 0.1 V holds the spool at 10 um, inside the 20 um overlap.
  const Trajectory in_zone = RunConstant(lapped, 0.1, 0.3);
  const Trajectory closed = RunConstant(lapped, 0.0, 0.3);
  const Trajectory plain = RunConstant(Parameters(), 0.1, 0.3);
  const DriveModel model(lapped);
  for (std::size_t k = 0; k < in_zone.t.size(); ++k) {
    const auto terms = model.Terms(in_zone.x[k], {0.1, 0.0});
    ASSERT_EQ(terms.q1, 0.0) << in_zone.t[k];
    ASSERT_EQ(terms.q2, 0.0) << in_zone.t[k];
  }
  // The same hydraulics as a closed valve, to the integrator's accuracy
  // (rtol 1e-6 of the 0.05 m position, well below the rig's 1 um quantum);
  // the critically lapped valve moves the piston by millimetres.
  EXPECT_NEAR(in_zone.x.back()[kXp], closed.x.back()[kXp], 1e-7);
  EXPECT_GT(plain.x.back()[kXp] - plain.x.front()[kXp], 1e-3);
}

TEST(ExtensionsSimulator, AirSoftensThePressureStepByTheEffectiveModulus) {
  // A blocked piston (1e6 kg barely moves in 0.5 ms) at 1 MPa, a small
  // constant opening: dp1 = E / V1 * Q dt, so the step with air is the
  // step without it times E_eff / E_ol at the mean pressure of the step.
  Parameters oil;
  oil.Set(Param::kLoadMass, 1e6);
  oil.Set(Param::kInitialPressure1, 1e6);
  Parameters air = oil;
  air.Set(Param::kAirFraction, 0.01);
  SimulatorOptions tight;
  tight.rtol = 1e-10;
  tight.atol = {1e-12, 1e-12, 1e-4, 1e-4, 1e-14, 1e-12};
  auto step = [&](const Parameters& p) {
    const Trajectory t = RunConstant(p, 0.1, 5e-4, tight, 5e-4);
    return t.x.back()[kP1] - t.x.front()[kP1];
  };
  const double dp_oil = step(oil);
  const double dp_air = step(air);
  const physics::Chamber<double> cap(air.values(), physics::ChamberSide::kCap);
  const double ratio =
      cap.EffectiveModulus(1e6 + 0.5 * dp_air) / air[Param::kBulkModulus];
  ASSERT_GT(dp_oil, 1e3);
  ASSERT_LT(ratio, 0.9);  // a visible effect: about 0.83 at 1 MPa
  // The midpoint rule for the integral of dp / E_eff over the step errs by
  // its curvature, and the flow K x_s sqrt(p_s - p1) differs between the
  // runs by (dp_oil - dp_air) / (4 (p_s - p1)), under 1e-4 of itself.
  EXPECT_NEAR(dp_air / dp_oil, ratio, 1e-3 * ratio);
}

TEST(ExtensionsSimulator, SagSettlesTheSupplyBelowItsNominalByTheDrawnFlow) {
  Parameters p;
  p.Set(Param::kSagResistance, 2e9);  // 4 bar at 2e-4 m^3/s
  // 2 V opens 0.2 mm: about 0.17 m/s, 0.07 m in 0.4 s.
  const Trajectory t = RunConstant(p, 2.0, 0.4);
  const DriveModel model(p);
  const double ps0 = p[Param::kSupplyPressure];
  EXPECT_EQ(t.supply.front(), ps0);
  // Means over the last 0.2 s (five periods of the 25 Hz hydraulic mode,
  // whose ripple they cancel), 4 time constants after the start.
  double mean_ps = 0, mean_q = 0;
  const std::size_t n = t.t.size();
  for (std::size_t k = n - 200; k < n; ++k) {
    DriveInput in{2.0, 0.0};
    in.supply_pressure = t.supply[k];
    mean_q += model.Terms(t.x[k], in).supply_flow / 200;
    mean_ps += t.supply[k] / 200;
  }
  const double sag = 2e9 * mean_q;
  ASSERT_GT(sag, 2e5);
  // What is left of the first-order lag after 4 time constants of a flow
  // that rose in the first 20 ms is e^-4 of the sag; 2 % bounds it.
  EXPECT_NEAR(mean_ps, ps0 - sag, 0.02 * sag);
  // The held-input path (closed loops) carries the same state, to the
  // accuracy of two integrations (rtol 1e-6, atol 100 Pa).
  Simulator sim(p, SimulatorOptions());
  State x = t.x.front();
  sim.Reset(0.0, x);
  for (int k = 1; k <= 400; ++k) {
    ASSERT_TRUE(sim.AdvanceTo(k * 1e-3, {2.0, 0.0}, &x).ok());
  }
  EXPECT_NEAR(sim.supply_pressure(), t.supply.back(), 1e-2 * sag);
  // Each path at rtol 1e-6 over the 0.08 m travel, one restarted at every
  // sample: a few um apart at most.
  EXPECT_NEAR(x[kXp], t.x.back()[kXp], 1e-5);
  // Without sag the supply is p_s0 throughout.
  const Trajectory stiff = RunConstant(Parameters(), 2.0, 0.1);
  for (double v : stiff.supply) ASSERT_EQ(v, ps0);
}

TEST(ExtensionsSimulator, DirectionGainsScaleTheVelocityOfTheirDirection) {
  // With friction that does not depend on the speed (Coulomb and seal
  // friction only, at speeds far above v_eps) and without leakage, the
  // steady chamber pressures are those of the plain valve and the speed
  // scales with the gain.
  Parameters plain;
  plain.Set(Param::kInitialPosition, 0.1);
  // Leakage (a fifth of the flow when retracting at this speed), viscous
  // and Stribeck friction do not scale with the valve gain: off.
  for (Param off : {Param::kInternalLeakage, Param::kExternalLeakage,
                    Param::kViscousFriction, Param::kStictionFriction}) {
    plain.Set(off, 0.0);
  }
  Parameters asym = plain;
  asym.Set(Param::kGainExtend, 1.1);
  asym.Set(Param::kGainRetract, 0.8);
  for (double u : {0.3, -0.3}) {
    const double gain = u > 0 ? 1.1 : 0.8;
    const Trajectory a = RunConstant(asym, u, 1.5);
    const Trajectory b = RunConstant(plain, u, 1.5);
    // The mean velocity over the last 0.2 s, five periods of the lightly
    // damped 25 Hz mode the start excites, which has decayed to a few
    // percent by then and averages out further.
    const std::size_t n = a.t.size() - 1;
    const double va = (a.x[n][kXp] - a.x[n - 200][kXp]) / 0.2;
    const double vb = (b.x[n][kXp] - b.x[n - 200][kXp]) / 0.2;
    ASSERT_GT(std::abs(vb), 0.01);
    EXPECT_NEAR(va / vb, gain, 5e-3) << "u = " << u;
  }
}

// The settled part of a closed-loop step: the peak-to-peak position and
// the sign changes of u over [t0, end].
struct Tail {
  double peak_to_peak = 0;
  int sign_changes = 0;
  double final_error = 0;
};
Tail SettledTail(const ClosedLoopTrajectory& run, double t0) {
  Tail tail;
  double lo = 1e9, hi = -1e9;
  double last_sign = 0;
  for (std::size_t k = 0; k < run.plant.t.size(); ++k) {
    if (run.plant.t[k] < t0) continue;
    lo = std::min(lo, run.plant.x[k][kXp]);
    hi = std::max(hi, run.plant.x[k][kXp]);
    const double u = run.plant.u[k];
    const double sign = u > 0 ? 1 : (u < 0 ? -1 : 0);
    if (sign != 0 && last_sign != 0 && sign != last_sign) ++tail.sign_changes;
    if (sign != 0) last_sign = sign;
  }
  tail.peak_to_peak = hi - lo;
  tail.final_error = run.x_ref.back() - run.plant.x.back()[kXp];
  return tail;
}

TEST(ExtensionsController, DeadZoneInverseSettlesAStepOnALappedPlant) {
  Parameters plant;
  plant.Set(Param::kValveOverlap, 2e-5);
  ClosedLoopOptions options;
  options.duration = 2.0;
  const FunctionSignal ref([](double t) { return t < 0.1 ? 0.05 : 0.07; },
                           {0.1});
  // The paper's law (k_i = 0) on the lapped plant, with and without the
  // overlap in the controller's model, and on the critically lapped plant.
  LinearizingController knows(plant, LinearizingGains{});
  LinearizingController unaware(Parameters{}, LinearizingGains{});
  ClosedLoopTrajectory run, blind, plain;
  ASSERT_TRUE(RunClosedLoop(plant, knows, ref, nullptr, options, &run).ok());
  ASSERT_TRUE(
      RunClosedLoop(plant, unaware, ref, nullptr, options, &blind).ok());
  LinearizingController plain_controller(Parameters{}, LinearizingGains{});
  ASSERT_TRUE(RunClosedLoop(Parameters(), plain_controller, ref, nullptr,
                            options, &plain)
                  .ok());
  const Tail tail = SettledTail(run, 1.2);
  const Tail blind_tail = SettledTail(blind, 1.2);
  const Tail plain_tail = SettledTail(plain, 1.2);
  // No cycle: u keeps its sign over the last 0.8 s.
  EXPECT_LE(tail.sign_changes, 1);
  // The inverse restores the critically lapped loop: the same static
  // friction offset (about 2.4 mm, a2 (F_tk + F_tu) / (m_p k_s) of section
  // 4) to within 0.1 mm, and the same slow creep; the controller that
  // ignores the overlap stops several times further off.
  EXPECT_NEAR(tail.final_error, plain_tail.final_error, 1e-4);
  EXPECT_LT(tail.peak_to_peak, 1.1 * plain_tail.peak_to_peak);
  EXPECT_GT(std::abs(blind_tail.final_error),
            5 * std::abs(plain_tail.final_error));

  // The inverse itself: outside the dead zone the commanded spool is the
  // critically lapped controller's x_e* plus the overlap. At a small
  // position error neither output saturates.
  LinearizingController lapped(plant, LinearizingGains{});
  LinearizingController zero(Parameters{}, LinearizingGains{});
  State x = plant.InitialState();
  const double x_ref = x[kXp] + 1e-4;
  const double u_lapped = lapped.Update(0.0, x, x_ref);
  const double u_zero = zero.Update(0.0, x, x_ref);
  ASSERT_FALSE(lapped.Saturated());
  ASSERT_GT(std::abs(u_zero), 0.01);
  const double u_per_xs =
      plant[Param::kSpringStiffness] /
      (physics::kCoilForceFactor * plant[Param::kForceGain]);
  EXPECT_NEAR(u_lapped - u_zero, std::copysign(2e-5, u_zero) * u_per_xs,
              1e-12 * std::abs(u_lapped));
}

TEST(ExtensionsGenerate, LogAndSidecarOfAPlantWithOverlapAndAir) {
  testing::TempDir dir;
  Parameters rich;
  rich.Set(Param::kValveOverlap, 2e-5);
  rich.Set(Param::kAirFraction, 0.01);
  SaveParameterFile(dir.File("rich.toml"), rich);
  SaveParameterFile(dir.File("plain.toml"), Parameters());
  const std::string common =
      "generate --quiet --duration 1 --seed 4 --excitation "
      "'p2p:from=0.05,to=0.08,move_time=0.5'";
  for (const char* name : {"rich", "plain"}) {
    const auto r = testing::RunHsd(
        common + " --params " +
        testing::Quote(dir.File(std::string(name) + ".toml")) + " --out " +
        testing::Quote(dir.File(std::string(name) + ".csv")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::string rich_log = testing::ReadFile(dir.File("rich.csv"));
  const std::string plain_log = testing::ReadFile(dir.File("plain.csv"));
  EXPECT_EQ(rich_log.substr(0, rich_log.find('\n')),
            plain_log.substr(0, plain_log.find('\n')));
  EXPECT_NE(rich_log, plain_log);
  const auto meta =
      nlohmann::json::parse(testing::ReadFile(dir.File("rich.csv.meta.json")));
  const auto& ext = meta["truth"]["extensions"];
  EXPECT_EQ(ext.size(), 2u) << ext.dump();
  EXPECT_EQ(ext["valve.overlap"], 2e-5);
  EXPECT_EQ(ext["fluid.air_fraction"], 0.01);
  // A plain plant's sidecar has no extensions block at all.
  const auto plain_meta =
      nlohmann::json::parse(testing::ReadFile(dir.File("plain.csv.meta.json")));
  EXPECT_FALSE(plain_meta["truth"].contains("extensions"));
}

}  // namespace
}  // namespace hsd
