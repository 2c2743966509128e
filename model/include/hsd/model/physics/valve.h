// The servo valve of docs/model.md section 2: a four-way spool whose opening
// meters P -> A and B -> T when x_s >= 0, and A -> T and P -> B when
// x_s < 0. Value and hand-derived partials together. The real-rig
// extensions of docs/model.md section 8 act here: the overlap (a
// closed-centre dead zone) turns the spool position x_s into the effective
// opening x_e, and the direction gains scale K_q per direction; with their
// defaults (overlap 0, gains 1) the flows are those of section 2 exactly.
#ifndef HSD_MODEL_PHYSICS_VALVE_H_
#define HSD_MODEL_PHYSICS_VALVE_H_

#include <algorithm>
#include <array>

#include "hsd/model/parameters.h"
#include "hsd/model/physics/orifice.h"
#include "hsd/model/physics/spool_dynamics.h"

namespace hsd::physics {

// The dead zone of an overlapped spool (docs/model.md section 8): the
// effective opening
//   x_e = x_s - x_ov (x_s > x_ov),  x_s + x_ov (x_s < -x_ov),  0 between,
// with each corner replaced by the parabola that joins the two lines C1
// over the width w centred on the corner (w shrinks to 2 x_ov when the
// overlap is narrower, so the two blends never meet at x_s = 0). Outside
// the blends x_e is exactly the piecewise-linear law, so the controller can
// invert it by adding the overlap back; with x_ov = 0 it is x_e = x_s.
template <typename T>
class DeadZone {
 public:
  static constexpr std::array<Param, 2> kParams = {Param::kValveOverlap,
                                                   Param::kOverlapSmoothing};

  explicit DeadZone(const ParamVector<T>& p)
      : overlap_(p[Index(Param::kValveOverlap)]),
        width_(p[Index(Param::kOverlapSmoothing)]) {}

  const T& overlap() const { return overlap_; }

  // x_e [m] at the spool position xs [m].
  T Opening(const T& xs) const {
    if (xs >= 0.0) return Edge(xs).opening;
    return -Edge(-xs).opening;
  }

  struct Linearization {
    T opening;
    T d_spool;  // dx_e/dx_s [-]
  };
  Linearization Linearize(const T& xs) const {
    if (xs >= 0.0) return Edge(xs);
    const Linearization e = Edge(-xs);
    return {-e.opening, e.d_spool};
  }

 private:
  // The opening and its slope at a spool position a >= 0.
  Linearization Edge(const T& a) const {
    const T z = a - overlap_;
    if (PrimalValue(overlap_) == 0.0) return {z, T(1.0)};
    const T w = overlap_ * 2.0 < width_ ? T(overlap_ * 2.0) : width_;
    const T half = 0.5 * w;
    if (z >= half) return {z, T(1.0)};
    if (z <= -half) return {T(0.0), T(0.0)};
    const T r = z + half;
    return {r * r / (2.0 * w), r / w};
  }

  T overlap_;
  T width_;
};

// The flows of the valve: Q1 into chamber 1 and Q2 out of chamber 2
// [m^3/s].
template <typename T>
struct ValveFlows {
  T q1;
  T q2;
};

// The flows and their nonzero partials (Q1 does not depend on p2, nor Q2 on
// p1), with the flow drawn from the supply port P [m^3/s] (Q1 for x_s >= 0,
// -Q2 for x_s < 0; negative when the load drives oil back into P) and the
// partials of both with respect to the supply pressure.
template <typename T>
struct ValveLinearization {
  T q1, q2;
  T dq1_dp1, dq1_dxs;
  T dq2_dp2, dq2_dxs;
  T dq1_dps, dq2_dps;
  T supply_flow;
};

template <typename T>
class ServoValve {
 public:
  static constexpr std::array<Param, 10> kParams = {
      Param::kSupplyPressure,
      Param::kTankPressure,
      Param::kDischargeCoefficient,
      Param::kSpoolDiameter,
      Param::kDensity,
      Param::kTransitionPressure,
      Param::kValveOverlap,
      Param::kOverlapSmoothing,
      Param::kGainExtend,
      Param::kGainRetract};

  explicit ServoValve(const ParamVector<T>& p)
      : edge_(p),
        dead_zone_(p),
        supply_(p[Index(Param::kSupplyPressure)]),
        tank_(p[Index(Param::kTankPressure)]),
        gain_extend_(p[Index(Param::kGainExtend)]),
        gain_retract_(p[Index(Param::kGainRetract)]) {}

  const TurbulentOrifice<T>& edge() const { return edge_; }
  const DeadZone<T>& dead_zone() const { return dead_zone_; }
  // The nominal supply pressure p_s0 [Pa] (supply.pressure).
  const T& supply_pressure() const { return supply_; }
  // The factor on K_q for an opening of the sign of xs [-].
  const T& DirectionGain(const T& xs) const {
    return xs >= 0.0 ? gain_extend_ : gain_retract_;
  }

  // The flows and their partials at the spool position xs with the supply
  // at p_s0.
  ValveFlows<T> Flows(const T& p1, const T& p2, const T& xs) const {
    return Flows(p1, p2, xs, supply_);
  }
  ValveLinearization<T> Linearize(const T& p1, const T& p2, const T& xs) const {
    return Linearize(p1, p2, xs, supply_);
  }

  // The flows with the supply port at ps [Pa] (a sagging supply or a logged
  // one, docs/model.md section 8).
  ValveFlows<T> Flows(const T& p1, const T& p2, const T& xs,
                      const T& ps) const {
    const Metering m = MeteringAt(p1, p2, xs, ps);
    const T xe = dead_zone_.Opening(xs);
    return {edge_.Flow(xe, m.drop1, m.gain), edge_.Flow(xe, m.drop2, m.gain)};
  }
  // The flow drawn from P [m^3/s] of the flows at xs.
  static T SupplyFlow(const ValveFlows<T>& q, const T& xs) {
    return xs >= 0.0 ? q.q1 : T(-q.q2);
  }

  ValveLinearization<T> Linearize(const T& p1, const T& p2, const T& xs,
                                  const T& ps) const {
    const Metering m = MeteringAt(p1, p2, xs, ps);
    const auto dz = dead_zone_.Linearize(xs);
    const auto e1 = edge_.Linearize(dz.opening, m.drop1, m.gain);
    const auto e2 = edge_.Linearize(dz.opening, m.drop2, m.gain);
    // The supply port feeds edge 1 for x_s >= 0 (drop p_s - p1) and edge 2
    // otherwise (drop p_s - p2).
    const bool extend = xs >= 0.0;
    return {e1.flow,
            e2.flow,
            m.slope1 * e1.d_drop,
            e1.d_opening * dz.d_spool,
            m.slope2 * e2.d_drop,
            e2.d_opening * dz.d_spool,
            extend ? e1.d_drop : T(0.0),
            extend ? T(0.0) : e2.d_drop,
            extend ? e1.flow : T(-e2.flow)};
  }

 private:
  // The two metering edges in use at xs: their drops, oriented so that a
  // positive opening times a positive drop is a positive Q1 / Q2, the
  // slopes of the drops with respect to p1 and p2 (+-1), and the direction
  // gain on K_q.
  struct Metering {
    T drop1, drop2;
    double slope1, slope2;
    const T& gain;
  };
  Metering MeteringAt(const T& p1, const T& p2, const T& xs,
                      const T& ps) const {
    if (xs >= 0.0) return {ps - p1, p2 - tank_, -1.0, 1.0, gain_extend_};
    return {p1 - tank_, ps - p2, 1.0, -1.0, gain_retract_};
  }

  TurbulentOrifice<T> edge_;
  DeadZone<T> dead_zone_;
  T supply_;
  T tank_;
  T gain_extend_;
  T gain_retract_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_VALVE_H_
