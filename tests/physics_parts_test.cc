// The physics parts of hsd/model/physics/: each part's hand-written partial
// derivatives against the derivative ceres::Jet takes of the part's own
// value, in every branch (both valve directions, drops near zero, both end
// stops in and out of contact, velocities near zero); the value a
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
template <typename Outputs>
void ExpectReads(const char* part, std::span<const Param> declared,
                 const Outputs& outputs) {
  const ParamVector<double> base = Parameters().values();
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
  ExpectReads("ServoValve", ServoValve<double>::kParams,
              [](const ParamVector<double>& p) {
                const ServoValve<double> valve(p);
                std::vector<double> out;
                for (double xs : {3e-4, -3e-4}) {
                  const auto q = valve.Flows(2e6, 5e6, xs);
                  out.insert(out.end(), {q.q1, q.q2});
                }
                // A drop near p_eps, where the regularisation matters.
                out.push_back(valve.Flows(7.99e6, 5e6, 3e-4).q1);
                return out;
              });
  ExpectReads(
      "Leakage", Leakage<double>::kParams, [](const ParamVector<double>& p) {
        const Leakage<double> leak(p);
        return std::vector<double>{leak.Internal(3e6, 5e6), leak.External(5e6)};
      });
  ExpectReads(
      "Chamber", Chamber<double>::kParams, [](const ParamVector<double>& p) {
        std::vector<double> out;
        for (ChamberSide side : {ChamberSide::kCap, ChamberSide::kRod}) {
          const Chamber<double> c(p, side);
          const double v = c.Volume(0.05);
          out.insert(out.end(), {c.area(), v, c.CollapsePosition(),
                                 c.PressureRate(v, 4e6, 1e-5)});
        }
        return out;
      });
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
