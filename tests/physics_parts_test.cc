// The physics parts of hsd/model/physics/: each part's hand-written partial
// derivatives against the derivative ceres::Jet takes of the part's own
// value, in every branch (both valve directions, drops near zero, both end
// stops in and out of contact, velocities near zero, each piece of the
// valve's dead zone, the floored and free air pressure, the supply drawn
// from and fed back); that the real-rig extensions of docs/model.md
// section 8 reduce exactly to section 2 at their defaults; the value a
// linearization returns against the value function; and each part's
// declared parameter list against the parameters it really reads.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hsd/model/parameters.h"
#include "hsd/model/physics/chamber.h"
#include "hsd/model/physics/end_stop.h"
#include "hsd/model/physics/friction.h"
#include "hsd/model/physics/orifice.h"
#include "hsd/model/physics/spool_dynamics.h"
#include "hsd/model/physics/supply.h"
#include "hsd/model/physics/valve.h"

namespace hsd::physics {
namespace {

// A part has at most three state-like inputs.
using Jet = ceres::Jet<double, 3>;

ParamVector<Jet> ToJet(const ParamVector<double>& p) {
  ParamVector<Jet> j;
  for (int k = 0; k < kNumParams; ++k) j[k] = Jet(p[k]);
  return j;
}

// Both sides are exact derivatives of the same rounded function, evaluated
// in a different order: they differ by a few units in the last place of the
// largest term summed. `scale` bounds that term (it is the derivative itself
// where no terms cancel); 1e-13 leaves a margin of several hundred ulps and
// is far below any dropped or wrong term (the smallest modelled terms are
// over 1e-6 of their sums).
constexpr double kRel = 1e-13;

void ExpectPartial(double hand, double jet, double scale,
                   const std::string& what) {
  const double tol = kRel * std::max(std::abs(jet), scale);
  EXPECT_LE(std::abs(hand - jet), tol)
      << what << ": hand-written " << hand << ", Jet " << jet;
}

// Parameter sets the parts are checked with: the nominal one, and one with
// a tank pressure, so that a drop written against 0 instead of p_t shows.
std::vector<ParamVector<double>> ParameterSets() {
  Parameters nominal;
  Parameters other;
  other.Set(Param::kTankPressure, 3.0e5);
  other.Set(Param::kTransitionPressure, 5.0e4);
  other.Set(Param::kStribeckVelocity, 0.02);
  other.Set(Param::kSmoothingVelocity, 2e-3);
  other.Set(Param::kAreaRatio, 0.5);
  return {nominal.values(), other.values()};
}

// The nominal set with every real-rig extension of docs/model.md section 8
// switched on: 20 um overlap with a 1 um blend, 8 % flow-gain asymmetry,
// 1 % air, an 8 bar sag at 2e-4 m^3/s.
ParamVector<double> WithExtensions() {
  Parameters p;
  p.Set(Param::kValveOverlap, 2e-5);
  p.Set(Param::kGainExtend, 1.04);
  p.Set(Param::kGainRetract, 0.96);
  p.Set(Param::kAirFraction, 0.01);
  p.Set(Param::kPolytropicIndex, 1.2);
  p.Set(Param::kSagResistance, 8e5 / 2e-4);
  return p.values();
}

TEST(PhysicsSignedRoot, SlopeMatchesJetAroundZero) {
  for (double eps : {1e4, 5e4}) {
    for (double f : {0.0, 1e-3, -0.3, 0.3, -1.0, 1.0, 3.0, -3.0, 50.0, 800.0}) {
      const double dp = f * eps;
      const Jet s = SignedRoot(Jet(dp, 0), Jet(eps));
      ExpectPartial(SignedRootSlope(dp, eps), s.v[0], 0.0,
                    "ds/ddp at dp = " + std::to_string(dp));
    }
  }
}

TEST(PhysicsValve, PartialsMatchJetInBothDirectionsAndNearZeroDrop) {
  int checked = 0;
  for (const ParamVector<double>& p : ParameterSets()) {
    const ServoValve<double> valve(p);
    const ServoValve<Jet> valve_jet(ToJet(p));
    const double ps = p[Index(Param::kSupplyPressure)];
    const double pt = p[Index(Param::kTankPressure)];
    const double eps = p[Index(Param::kTransitionPressure)];
    // Drops of 0, +-0.3, +-3 p_eps and generic ones, at both metering edges
    // of each direction.
    const std::vector<double> near = {0.0, 0.3, -0.3, 3.0, -3.0};
    std::vector<std::pair<double, double>> pressures = {
        {3e6, 4e6}, {0.6 * ps, 0.1 * ps}, {1.1 * ps, -0.01 * ps}};
    for (double f : near) {
      pressures.push_back({ps - f * eps, pt + f * eps});  // x_s >= 0 edges
      pressures.push_back({pt + f * eps, ps - f * eps});  // x_s < 0 edges
      pressures.push_back({ps - f * eps, 0.5 * ps});
      pressures.push_back({0.5 * ps, ps - f * eps});
    }
    for (double xs : {0.0, 1e-6, 4e-4, 1.2e-3, -1e-6, -4e-4, -1.2e-3}) {
      for (const auto& [p1, p2] : pressures) {
        const ValveLinearization<double> l = valve.Linearize(p1, p2, xs);
        const ValveFlows<double> q = valve.Flows(p1, p2, xs);
        EXPECT_EQ(l.q1, q.q1);
        EXPECT_EQ(l.q2, q.q2);
        const ValveFlows<Jet> qj =
            valve_jet.Flows(Jet(p1, 0), Jet(p2, 1), Jet(xs, 2));
        const std::string at = "x_s = " + std::to_string(xs) +
                               ", p1 = " + std::to_string(p1) +
                               ", p2 = " + std::to_string(p2);
        ExpectPartial(l.dq1_dp1, qj.q1.v[0], 0.0, "dQ1/dp1 " + at);
        ExpectPartial(0.0, qj.q1.v[1], 0.0, "dQ1/dp2 " + at);
        ExpectPartial(l.dq1_dxs, qj.q1.v[2], 0.0, "dQ1/dx_s " + at);
        ExpectPartial(0.0, qj.q2.v[0], 0.0, "dQ2/dp1 " + at);
        ExpectPartial(l.dq2_dp2, qj.q2.v[1], 0.0, "dQ2/dp2 " + at);
        ExpectPartial(l.dq2_dxs, qj.q2.v[2], 0.0, "dQ2/dx_s " + at);
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 2 * 7 * (3 + 4 * 5));
}

TEST(PhysicsValve, DirectionPicksTheMeteringEdges) {
  const Parameters params;
  const ServoValve<double> valve(params.values());
  const double ps = params[Param::kSupplyPressure];
  const double pt = params[Param::kTankPressure];
  const double eps = params[Param::kTransitionPressure];
  const double kq = params.FlowGain();
  // x_s > 0 meters P -> A and B -> T; x_s < 0 meters A -> T and P -> B.
  const ValveFlows<double> pos = valve.Flows(2e6, 5e6, 3e-4);
  // The same arithmetic as the part: equal to rounding.
  EXPECT_DOUBLE_EQ(pos.q1, kq * 3e-4 * SignedRoot(ps - 2e6, eps));
  EXPECT_DOUBLE_EQ(pos.q2, kq * 3e-4 * SignedRoot(5e6 - pt, eps));
  const ValveFlows<double> neg = valve.Flows(2e6, 5e6, -3e-4);
  EXPECT_DOUBLE_EQ(neg.q1, -kq * 3e-4 * SignedRoot(2e6 - pt, eps));
  EXPECT_DOUBLE_EQ(neg.q2, -kq * 3e-4 * SignedRoot(ps - 5e6, eps));
}

TEST(PhysicsDeadZone, SlopeMatchesJetInEveryPiece) {
  int checked = 0;
  // An overlap wider than the blend and one narrower than half of it (the
  // blend then shrinks to 2 x_ov so both edges meet smoothly at 0).
  for (double overlap : {2e-5, 3e-7}) {
    ParamVector<double> p = Parameters().values();
    p[Index(Param::kValveOverlap)] = overlap;
    const DeadZone<double> dz(p);
    const DeadZone<Jet> dzj(ToJet(p));
    const double w = std::min(p[Index(Param::kOverlapSmoothing)], 2 * overlap);
    // Inside, in the lower and upper half of the blend, beyond it, each
    // side, and the blend's ends themselves.
    for (double f : {0.0, 0.3, 0.9, 1.0, 1.0 + 0.2 * w / overlap,
                     1.0 + 0.5 * w / overlap, 1.0 + 2 * w / overlap, 50.0}) {
      for (double sign : {1.0, -1.0}) {
        const double xs = sign * f * overlap;
        const auto l = dz.Linearize(xs);
        EXPECT_EQ(l.opening, dz.Opening(xs));
        const Jet xe = dzj.Opening(Jet(xs, 0));
        ExpectPartial(l.d_spool, xe.v[0], 1.0,
                      "dx_e/dx_s at x_s = " + std::to_string(xs));
        ++checked;
      }
    }
    // The law outside the blend is exactly x_s -+ x_ov, and nothing flows
    // inside the dead zone short of the blend.
    EXPECT_EQ(dz.Opening(5 * overlap), 5 * overlap - overlap);
    EXPECT_EQ(dz.Opening(-5 * overlap), -(5 * overlap - overlap));
    if (overlap > w) {
      EXPECT_EQ(dz.Opening(overlap - 0.51 * w), 0.0);
      EXPECT_EQ(dz.Opening(-(overlap - 0.51 * w)), 0.0);
    }
    // C1 at the blend's ends: value and slope continuous to rounding.
    for (double edge : {overlap - 0.5 * w, overlap + 0.5 * w}) {
      const double h = 1e-6 * w;
      const auto lo = dz.Linearize(edge - h);
      const auto hi = dz.Linearize(edge + h);
      EXPECT_NEAR(lo.opening, hi.opening, 2.1 * h) << edge;
      EXPECT_NEAR(lo.d_spool, hi.d_spool, 1e-5) << edge;
    }
  }
  EXPECT_EQ(checked, 2 * 8 * 2);
}

TEST(PhysicsDeadZone, ZeroOverlapIsTheSpoolPositionExactly) {
  const DeadZone<double> dz(Parameters().values());
  for (double xs : {0.0, 1e-12, -1e-12, 3.7e-7, -3.7e-7, 4e-4, -1.2e-3}) {
    const auto l = dz.Linearize(xs);
    EXPECT_EQ(l.opening, xs);
    EXPECT_EQ(l.d_spool, 1.0);
  }
  // A dual number still sees the overlap's effect at 0 (it closes the
  // opening), so identification can free it from its default.
  const DeadZone<Jet> dzj(ToJet(Parameters().values()));
  ParamVector<Jet> pj = ToJet(Parameters().values());
  pj[Index(Param::kValveOverlap)] = Jet(0.0, 0);
  const DeadZone<Jet> free(pj);
  EXPECT_EQ(free.Opening(Jet(4e-4)).v[0], -1.0);
  EXPECT_EQ(free.Opening(Jet(-4e-4)).v[0], 1.0);
  EXPECT_EQ(dzj.Opening(Jet(4e-4)).a, 4e-4);
}

TEST(PhysicsValve, ExtendedPartialsMatchJetIncludingTheSupply) {
  int checked = 0;
  const ParamVector<double> p = WithExtensions();
  const ServoValve<double> valve(p);
  const ServoValve<Jet> valve_jet(ToJet(p));
  const double ps = 7.6e6;
  for (double xs : {0.0, 1e-5, 2.02e-5, 4e-4, -1e-5, -2.02e-5, -4e-4}) {
    for (const auto& [p1, p2] : std::vector<std::pair<double, double>>{
             {3e6, 4e6}, {7.59e6, 1e4}, {1e4, 7.59e6}, {8.1e6, -1e5}}) {
      const ValveLinearization<double> l = valve.Linearize(p1, p2, xs, ps);
      const ValveFlows<double> q = valve.Flows(p1, p2, xs, ps);
      EXPECT_EQ(l.q1, q.q1);
      EXPECT_EQ(l.q2, q.q2);
      EXPECT_EQ(l.supply_flow, (ServoValve<double>::SupplyFlow(q, xs)));
      // Three slots: p1, x_s, p_s (p2's partials are checked above).
      const ValveFlows<Jet> qj =
          valve_jet.Flows(Jet(p1, 0), Jet(p2), Jet(xs, 1), Jet(ps, 2));
      const std::string at = "x_s = " + std::to_string(xs) +
                             ", p1 = " + std::to_string(p1) +
                             ", p2 = " + std::to_string(p2);
      ExpectPartial(l.dq1_dp1, qj.q1.v[0], 0.0, "dQ1/dp1 " + at);
      ExpectPartial(l.dq1_dxs, qj.q1.v[1], 0.0, "dQ1/dx_s " + at);
      ExpectPartial(l.dq2_dxs, qj.q2.v[1], 0.0, "dQ2/dx_s " + at);
      ExpectPartial(l.dq1_dps, qj.q1.v[2], 0.0, "dQ1/dp_s " + at);
      ExpectPartial(l.dq2_dps, qj.q2.v[2], 0.0, "dQ2/dp_s " + at);
      const ValveFlows<Jet> qj2 =
          valve_jet.Flows(Jet(p1), Jet(p2, 0), Jet(xs), Jet(ps));
      ExpectPartial(l.dq2_dp2, qj2.q2.v[0], 0.0, "dQ2/dp2 " + at);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 7 * 4);
}

TEST(PhysicsValve, OverlapClosesAndDirectionGainsScaleTheFlows) {
  ParamVector<double> p = Parameters().values();
  const ServoValve<double> plain(p);
  p[Index(Param::kGainExtend)] = 1.08;
  p[Index(Param::kGainRetract)] = 0.9;
  const ServoValve<double> asym(p);
  for (double xs : {3e-4, -3e-4}) {
    const double k = xs > 0 ? 1.08 : 0.9;
    const auto a = asym.Flows(2e6, 5e6, xs);
    const auto b = plain.Flows(2e6, 5e6, xs);
    EXPECT_NEAR(a.q1, k * b.q1, 1e-15 * std::abs(b.q1));
    EXPECT_NEAR(a.q2, k * b.q2, 1e-15 * std::abs(b.q2));
  }
  p[Index(Param::kValveOverlap)] = 2e-5;
  const ServoValve<double> lapped(p);
  for (double xs : {0.0, 1e-5, -1e-5, 1.9e-5, -1.9e-5}) {
    const auto q = lapped.Flows(2e6, 5e6, xs);
    EXPECT_EQ(q.q1, 0.0) << xs;
    EXPECT_EQ(q.q2, 0.0) << xs;
  }
  // Beyond the blend the opening is x_s - x_ov.
  const auto q = lapped.Flows(2e6, 5e6, 3e-4);
  EXPECT_NEAR(q.q1, 1.08 * plain.Flows(2e6, 5e6, 3e-4 - 2e-5).q1,
              1e-15 * std::abs(q.q1));
}

TEST(PhysicsChamber, AirPartialsMatchJetAlsoWhereThePressureIsFloored) {
  const ParamVector<double> p = WithExtensions();
  for (ChamberSide side : {ChamberSide::kCap, ChamberSide::kRod}) {
    const Chamber<double> c(p, side);
    const Chamber<Jet> cj(ToJet(p), side);
    // Below the floor (p_abs < 0.02 p_atm), near it, and up to 20 MPa.
    for (double pressure : {-1e5, -0.99e5, -0.9e5, 0.0, 1e5, 2e6, 2e7}) {
      for (double inflow : {-2e-4, 3e-5}) {
        const double v = c.Volume(0.08);
        const auto l = c.Linearize(v, pressure, inflow);
        EXPECT_EQ(l.rate, c.PressureRate(v, pressure, inflow));
        const Jet rate = cj.PressureRate(cj.Volume(Jet(0.08, 0)),
                                         Jet(pressure, 1), Jet(inflow, 2));
        const std::string at = "p = " + std::to_string(pressure);
        ExpectPartial(l.d_position, rate.v[0], 0.0, "d/dx_p " + at);
        ExpectPartial(l.d_pressure, rate.v[1], 0.0, "d/dp " + at);
        ExpectPartial(l.d_inflow, rate.v[2], 0.0, "d/dQ " + at);
      }
    }
  }
}

TEST(PhysicsChamber, EffectiveModulusAnalyticValues) {
  // Without air E_eff is E_ol exactly, at any pressure, also for a dual
  // number, whose sensitivity to the air fraction is then nonzero.
  const ParamVector<double> nominal = Parameters().values();
  const Chamber<double> oil(nominal, ChamberSide::kCap);
  const double e = nominal[Index(Param::kBulkModulus)];
  for (double pressure : {-2e5, 0.0, 3e6, 2e7}) {
    EXPECT_EQ(oil.EffectiveModulus(pressure), e);
    EXPECT_EQ(oil.Linearize(1e-4, pressure, 1e-5).d_pressure, 0.0);
  }
  ParamVector<Jet> pj = ToJet(nominal);
  pj[Index(Param::kAirFraction)] = Jet(0.0, 0);
  const Jet ej = Chamber<Jet>(pj, ChamberSide::kCap).EffectiveModulus(Jet(0.0));
  EXPECT_EQ(ej.a, e);
  EXPECT_LT(ej.v[0], 0.0);

  // With air: isothermal (n = 1) in closed form, v_a = alpha p_atm / P, and
  // adiabatic at atmospheric pressure, where v_a = alpha for any n.
  const double atm = Chamber<double>::kAtmosphere;
  const double alpha = 0.01;
  ParamVector<double> p = nominal;
  p[Index(Param::kAirFraction)] = alpha;
  p[Index(Param::kPolytropicIndex)] = 1.0;
  const Chamber<double> iso(p, ChamberSide::kRod);
  for (double gauge : {0.0, 1e6, 1e7}) {
    const double big_p = gauge + atm;
    const double expected = e * (1 - alpha + alpha * atm / big_p) /
                            (1 - alpha + alpha * atm * e / (big_p * big_p));
    EXPECT_NEAR(iso.EffectiveModulus(gauge), expected, 1e-13 * expected)
        << gauge;
  }
  // At 0 gauge: 172e6 / (0.99 + 0.01 * 172e6 / 101325) = 9.62 MPa.
  EXPECT_NEAR(iso.EffectiveModulus(0.0), e / (0.99 + 0.01 * e / atm), 1e-6);
  p[Index(Param::kPolytropicIndex)] = 1.4;
  const Chamber<double> adiabatic(p, ChamberSide::kRod);
  EXPECT_NEAR(adiabatic.EffectiveModulus(0.0),
              e / (0.99 + 0.01 * e / (1.4 * atm)), 1e-6);
  // The floor: below -0.98 p_atm the modulus is that at 0.02 p_atm.
  EXPECT_EQ(iso.EffectiveModulus(-1e5), iso.EffectiveModulus(-0.98 * atm));
  // Air softens the oil most at low pressure, less as it is compressed.
  EXPECT_LT(iso.EffectiveModulus(0.0), iso.EffectiveModulus(1e6));
  EXPECT_LT(iso.EffectiveModulus(1e6), iso.EffectiveModulus(1e7));
  EXPECT_LT(iso.EffectiveModulus(1e7), e);
}

TEST(PhysicsSupply, PartialsMatchJetDrawnAndFedBack) {
  const ParamVector<double> p = WithExtensions();
  const Supply<double> supply(p);
  const Supply<Jet> supply_jet(ToJet(p));
  EXPECT_TRUE(supply.sags());
  EXPECT_FALSE(Supply<double>(Parameters().values()).sags());
  for (double q : {-1e-4, 1e-9, 2e-4}) {
    for (double ps : {7.2e6, 8e6}) {
      const auto l = supply.Linearize(ps, q);
      EXPECT_EQ(l.rate, supply.PressureRate(ps, q));
      const Jet r = supply_jet.PressureRate(Jet(ps, 0), Jet(q, 1));
      ExpectPartial(l.d_pressure, r.v[0], 0.0, "d/dp_s");
      ExpectPartial(l.d_flow, r.v[1], 0.0, "d/dQ_P at " + std::to_string(q));
    }
  }
  // In steady flow the pressure settles R_sag Q_P below p_s0; oil pushed
  // back into P does not raise it.
  const double r_sag = p[Index(Param::kSagResistance)];
  const double settled = 8e6 - r_sag * 2e-4;
  EXPECT_NEAR(supply.PressureRate(settled, 2e-4), 0.0, 1e-9);
  EXPECT_EQ(supply.PressureRate(8e6, -1e-4), 0.0);
}

TEST(PhysicsLeakage, ConductancesAreThePartials) {
  const ParamVector<double> p = Parameters().values();
  const Leakage<double> leak(p);
  const Leakage<Jet> leak_jet(ToJet(p));
  const Jet qw1 = leak_jet.Internal(Jet(3e6, 0), Jet(5e6, 1));
  const Jet qw2 = leak_jet.External(Jet(5e6, 1));
  ExpectPartial(leak.internal_conductance(), qw1.v[0], 0.0, "dQw1/dp1");
  ExpectPartial(-leak.internal_conductance(), qw1.v[1], 0.0, "dQw1/dp2");
  ExpectPartial(leak.external_conductance(), qw2.v[1], 0.0, "dQw2/dp2");
}

TEST(PhysicsChamber, PartialsMatchJetOnBothSides) {
  for (const ParamVector<double>& p : ParameterSets()) {
    for (ChamberSide side : {ChamberSide::kCap, ChamberSide::kRod}) {
      const Chamber<double> c(p, side);
      const Chamber<Jet> cj(ToJet(p), side);
      const std::string name = side == ChamberSide::kCap ? "cap" : "rod";
      for (double xp : {-1e-4, 0.0, 0.05, 0.15, 0.2, 0.2001}) {
        for (double inflow : {-2e-4, -1e-7, 0.0, 3e-5, 4e-4}) {
          const double pressure = 4e6;
          const double v = c.Volume(xp);
          const auto l = c.Linearize(v, pressure, inflow);
          EXPECT_EQ(l.rate, c.PressureRate(v, pressure, inflow));
          const Jet rate = cj.PressureRate(cj.Volume(Jet(xp, 0)),
                                           Jet(pressure, 1), Jet(inflow, 2));
          const std::string at = name + " x_p = " + std::to_string(xp) +
                                 ", Q = " + std::to_string(inflow);
          ExpectPartial(l.d_position, rate.v[0], 0.0, "d/dx_p " + at);
          ExpectPartial(l.d_pressure, rate.v[1], 0.0, "d/dp " + at);
          ExpectPartial(l.d_inflow, rate.v[2], 0.0, "d/dQ " + at);
        }
      }
      // The volume vanishes at the collapse position, to the rounding of
      // that position (an ulp of it, times the area) and of the sum, and
      // the chambers grow in opposite directions.
      const double dead =
          p[Index(side == ChamberSide::kCap ? Param::kDeadVolume1
                                            : Param::kDeadVolume2)];
      const double collapse = c.CollapsePosition();
      EXPECT_LE(std::abs(c.Volume(collapse)),
                4e-16 * (dead + c.area() * std::abs(collapse)))
          << name;
      const double grow = c.Volume(0.1) - c.Volume(0.05);
      EXPECT_NEAR(grow, (side == ChamberSide::kCap ? 0.05 : -0.05) * c.area(),
                  1e-12 * std::abs(grow))
          << name;
    }
  }
}

TEST(PhysicsFriction, PartialsMatchJetAroundZeroVelocity) {
  int checked = 0;
  for (const ParamVector<double>& p : ParameterSets()) {
    const Friction<double> fr(p);
    const Friction<Jet> fr_jet(ToJet(p));
    const double veps = p[Index(Param::kSmoothingVelocity)];
    const double vst = p[Index(Param::kStribeckVelocity)];
    // The largest term of dF/dv: the viscous slope, the Stribeck slope
    // (at most F_tp sqrt(2/e) 2 / v_st) and the dry force over v_eps.
    const double dry_max =
        p[Index(Param::kCoulombFriction)] + p[Index(Param::kStictionFriction)] +
        p[Index(Param::kSealCoefficient)] * 0.5 * std::numbers::pi *
            p[Index(Param::kBore)] * p[Index(Param::kSealLength)] * 2 * 9.6e6;
    const double dv_scale = p[Index(Param::kViscousFriction)] +
                            2 * p[Index(Param::kStictionFriction)] / vst +
                            dry_max / veps;
    std::vector<double> velocities = {0.0, 0.2, -0.2, vst, -vst, 0.7 * vst};
    for (double f : {0.01, 0.3, 1.0, 3.0}) {
      velocities.push_back(f * veps);
      velocities.push_back(-f * veps);
    }
    for (double v : velocities) {
      for (const auto& [p1, p2] : std::vector<std::pair<double, double>>{
               {0.0, 0.0}, {3e6, 4.3e6}, {8e6, 9.6e6}, {-1e5, 2e5}}) {
        const auto l = fr.Linearize(v, p1, p2);
        EXPECT_EQ(l.force, fr.Force(v, p1, p2));
        const Jet f = fr_jet.Force(Jet(v, 0), Jet(p1, 1), Jet(p2, 2));
        const std::string at = "v = " + std::to_string(v) +
                               ", p1 = " + std::to_string(p1) +
                               ", p2 = " + std::to_string(p2);
        ExpectPartial(l.d_velocity, f.v[0], dv_scale, "dF/dv " + at);
        ExpectPartial(l.d_pressure, f.v[1], 0.0, "dF/dp1 " + at);
        ExpectPartial(l.d_pressure, f.v[2], 0.0, "dF/dp2 " + at);
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 2 * 14 * 4);
}

TEST(PhysicsEndStops, PartialsMatchJetInAndOutOfContact) {
  const ParamVector<double> p = Parameters().values();
  const EndStops<double> stops(p);
  const EndStops<Jet> stops_jet(ToJet(p));
  const double stroke = p[Index(Param::kStroke)];
  const double kc = p[Index(Param::kStopStiffness)];
  const double cc = p[Index(Param::kStopDamping)];
  struct Case {
    double x, v;
    int sign;  // of the expected force: +1 pushes out of 0, -1 out of L
  };
  const double depth = 2e-5;
  const double v_switch = kc * depth / cc;  // the force changes sign here
  const std::vector<Case> cases = {{-depth, 0.0, 1},
                                   {-depth, 0.5 * v_switch, 1},
                                   {-depth, -2.0, 1},
                                   {-depth, 2.0 * v_switch, 0},
                                   {stroke + depth, 0.0, -1},
                                   {stroke + depth, -0.5 * v_switch, -1},
                                   {stroke + depth, 2.0, -1},
                                   {stroke + depth, -2.0 * v_switch, 0},
                                   {0.0, -1.0, 0},
                                   {stroke, 1.0, 0},
                                   {0.1, 0.3, 0},
                                   {0.1, -0.3, 0}};
  for (const Case& c : cases) {
    const auto l = stops.Linearize(c.x, c.v);
    EXPECT_EQ(l.force, stops.Force(c.x, c.v));
    const Jet f = stops_jet.Force(Jet(c.x, 0), Jet(c.v, 1));
    const std::string at =
        "x = " + std::to_string(c.x) + ", v = " + std::to_string(c.v);
    const bool expected_sign = c.sign > 0   ? l.force > 0
                               : c.sign < 0 ? l.force < 0
                                            : l.force == 0;
    EXPECT_TRUE(expected_sign) << at << ": force " << l.force;
    ExpectPartial(l.d_position, f.v[0], 0.0, "dF/dx " + at);
    ExpectPartial(l.d_velocity, f.v[1], 0.0, "dF/dv " + at);
    EXPECT_EQ(l.d_position, c.sign == 0 ? 0.0 : -kc) << at;
  }
}

TEST(PhysicsSpool, PartialsMatchJetAndTheCoilFactorIsThePapers) {
  const ParamVector<double> p = Parameters().values();
  const SpoolDynamics<double> spool(p);
  const SpoolDynamics<Jet> spool_jet(ToJet(p));
  for (double u : {-15.0, -10.0, -2.5, 0.0, 3.0, 10.0, 12.0}) {
    for (double xs : {-1e-3, 0.0, 2e-4}) {
      const double vs = 0.01;
      const auto l = spool.Linearize(xs, vs, u);
      EXPECT_EQ(l.acceleration, spool.Acceleration(xs, vs, u));
      const Jet a = spool_jet.Acceleration(Jet(xs, 0), Jet(vs, 1), u);
      ExpectPartial(l.d_position, a.v[0], 0.0, "d/dx_s");
      ExpectPartial(l.d_velocity, a.v[1], 0.0, "d/dv_s");
    }
  }
  // Eq. 11 of the paper, the balanced preload taken out: the spool rests
  // where the spring carries 0.3 K_e u, u saturated at u_max = 10 V.
  const double ke = p[Index(Param::kForceGain)];
  const double cs = p[Index(Param::kSpringStiffness)];
  for (double u : {-4.0, 7.0, 30.0}) {
    const double rest = 0.3 * ke * std::clamp(u, -10.0, 10.0) / cs;
    EXPECT_NEAR(spool.Acceleration(rest, 0.0, u), 0.0,
                1e-12 * 0.3 * ke * 10.0 / p[Index(Param::kSpoolMass)]);
  }
}

// Each part's kParams is what it reads: changing any declared parameter
// changes one of its outputs at some evaluation point, and changing any
// other leaves all of them unchanged.
// base is where the extensions are switched on, so that the parameters
// that only act with them (the overlap's blend width, the polytropic index)
// are read.
template <typename Outputs>
void ExpectReads(const char* part, std::span<const Param> declared,
                 const Outputs& outputs,
                 const ParamVector<double>& base = Parameters().values()) {
  const std::vector<double> at_base = outputs(base);
  for (int k = 0; k < kNumParams; ++k) {
    ParamVector<double> p = base;
    const double v = p[k];
    p[k] = (std::isnan(v) || v == 0) ? 1e5 : 1.25 * v;
    const bool changed = outputs(p) != at_base;
    const bool listed = std::find(declared.begin(), declared.end(),
                                  static_cast<Param>(k)) != declared.end();
    EXPECT_EQ(changed, listed)
        << part << " and '" << Spec(static_cast<Param>(k)).key << "': "
        << (listed ? "declared but not read" : "read but not declared");
  }
}

TEST(PhysicsParts, DeclareExactlyTheParametersTheyRead) {
  ExpectReads(
      "ServoValve", ServoValve<double>::kParams,
      [](const ParamVector<double>& p) {
        const ServoValve<double> valve(p);
        std::vector<double> out;
        for (double xs : {3e-4, -3e-4}) {
          const auto q = valve.Flows(2e6, 5e6, xs);
          out.insert(out.end(), {q.q1, q.q2});
        }
        // A drop near p_eps, where the regularisation matters.
        out.push_back(valve.Flows(7.99e6, 5e6, 3e-4).q1);
        // In the blend of the dead zone's edge.
        out.push_back(valve.Flows(2e6, 5e6, 2.02e-5).q1);
        return out;
      },
      WithExtensions());
  ExpectReads(
      "Leakage", Leakage<double>::kParams, [](const ParamVector<double>& p) {
        const Leakage<double> leak(p);
        return std::vector<double>{leak.Internal(3e6, 5e6), leak.External(5e6)};
      });
  ExpectReads(
      "Chamber", Chamber<double>::kParams,
      [](const ParamVector<double>& p) {
        std::vector<double> out;
        for (ChamberSide side : {ChamberSide::kCap, ChamberSide::kRod}) {
          const Chamber<double> c(p, side);
          const double v = c.Volume(0.05);
          out.insert(out.end(), {c.area(), v, c.CollapsePosition(),
                                 c.PressureRate(v, 4e6, 1e-5)});
        }
        return out;
      },
      WithExtensions());
  ExpectReads(
      "Supply", Supply<double>::kParams,
      [](const ParamVector<double>& p) {
        const Supply<double> supply(p);
        return std::vector<double>{supply.PressureRate(7.5e6, 2e-4),
                                   supply.PressureRate(7.5e6, -1e-4)};
      },
      WithExtensions());
  ExpectReads("Friction", Friction<double>::kParams,
              [](const ParamVector<double>& p) {
                const Friction<double> fr(p);
                return std::vector<double>{fr.Force(0.008, 3e6, 4e6),
                                           fr.Force(4e-4, 3e6, 4e6)};
              });
  ExpectReads("EndStops", EndStops<double>::kParams,
              [](const ParamVector<double>& p) {
                const EndStops<double> stops(p);
                return std::vector<double>{stops.Force(-1e-5, 0.01),
                                           stops.Force(0.20001, 0.01)};
              });
  ExpectReads("SpoolDynamics", SpoolDynamics<double>::kParams,
              [](const ParamVector<double>& p) {
                const SpoolDynamics<double> spool(p);
                // 20 V saturates: u_max is read there.
                return std::vector<double>{spool.Acceleration(1e-4, 0.01, 2.0),
                                           spool.Acceleration(0.0, 0.0, 20.0)};
              });
}

}  // namespace
}  // namespace hsd::physics
