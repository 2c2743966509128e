// The servo valve of docs/model.md section 2: a critically lapped four-way
// spool whose opening x_s meters P -> A and B -> T when x_s >= 0, and
// A -> T and P -> B when x_s < 0. Value and hand-derived partials together.
// The real-rig extensions of docs/model.md section 8 that act on the valve
// (overlap, direction gains) belong here: they change the opening and the
// gain each edge sees, not which edges there are.
#ifndef HSD_MODEL_PHYSICS_VALVE_H_
#define HSD_MODEL_PHYSICS_VALVE_H_

#include <array>

#include "hsd/model/parameters.h"
#include "hsd/model/physics/orifice.h"

namespace hsd::physics {

// The flows of the valve: Q1 into chamber 1 and Q2 out of chamber 2
// [m^3/s].
template <typename T>
struct ValveFlows {
  T q1;
  T q2;
};

// The flows and their nonzero partials (Q1 does not depend on p2, nor Q2 on
// p1).
template <typename T>
struct ValveLinearization {
  T q1, q2;
  T dq1_dp1, dq1_dxs;
  T dq2_dp2, dq2_dxs;
};

template <typename T>
class ServoValve {
 public:
  static constexpr std::array<Param, 6> kParams = {Param::kSupplyPressure,
                                                   Param::kTankPressure,
                                                   Param::kDischargeCoefficient,
                                                   Param::kSpoolDiameter,
                                                   Param::kDensity,
                                                   Param::kTransitionPressure};

  explicit ServoValve(const ParamVector<T>& p)
      : edge_(p),
        supply_(p[Index(Param::kSupplyPressure)]),
        tank_(p[Index(Param::kTankPressure)]) {}

  const TurbulentOrifice<T>& edge() const { return edge_; }

  ValveFlows<T> Flows(const T& p1, const T& p2, const T& xs) const {
    const Drops d = MeteringDrops(p1, p2, xs);
    return {edge_.Flow(xs, d.chamber1), edge_.Flow(xs, d.chamber2)};
  }

  ValveLinearization<T> Linearize(const T& p1, const T& p2, const T& xs) const {
    const Drops d = MeteringDrops(p1, p2, xs);
    const auto e1 = edge_.Linearize(xs, d.chamber1);
    const auto e2 = edge_.Linearize(xs, d.chamber2);
    return {e1.flow,
            e2.flow,
            d.slope1 * e1.d_drop,
            e1.d_opening,
            d.slope2 * e2.d_drop,
            e2.d_opening};
  }

 private:
  // The drops across the two metering edges in use, oriented so that a
  // positive opening times a positive drop is a positive Q1 / Q2, and their
  // slopes with respect to p1 and p2 (+-1).
  struct Drops {
    T chamber1, chamber2;
    double slope1, slope2;
  };
  Drops MeteringDrops(const T& p1, const T& p2, const T& xs) const {
    if (xs >= 0.0) return {supply_ - p1, p2 - tank_, -1.0, 1.0};
    return {p1 - tank_, supply_ - p2, 1.0, -1.0};
  }

  TurbulentOrifice<T> edge_;
  T supply_;
  T tank_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_VALVE_H_
