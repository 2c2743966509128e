// The supply of the valve's P port (docs/model.md section 8): a source at
// the nominal pressure p_s0 whose pressure sags with the flow drawn from it,
// as a pump with a finite flow reserve or a long supply line does,
//   dp_s/dt = (p_s0 - R_sag max(Q_P, 0) - p_s) / T_sag.
// With R_sag = 0 the supply is stiff (p_s = p_s0) and carries no state.
// Value and hand-derived partials together.
#ifndef HSD_MODEL_PHYSICS_SUPPLY_H_
#define HSD_MODEL_PHYSICS_SUPPLY_H_

#include <array>

#include "hsd/model/parameters.h"
#include "hsd/model/physics/spool_dynamics.h"

namespace hsd::physics {

template <typename T>
class Supply {
 public:
  static constexpr std::array<Param, 3> kParams = {
      Param::kSupplyPressure, Param::kSagResistance, Param::kSagTimeConstant};

  explicit Supply(const ParamVector<T>& p)
      : nominal_(p[Index(Param::kSupplyPressure)]),
        resistance_(p[Index(Param::kSagResistance)]),
        time_constant_(p[Index(Param::kSagTimeConstant)]) {}

  // Does the supply pressure carry a state (R_sag > 0)? Decided on the
  // value, so a dual number's sensitivity does not change the structure.
  bool sags() const { return PrimalValue(resistance_) > 0.0; }
  // p_s0 [Pa].
  const T& nominal() const { return nominal_; }

  // dp_s/dt [Pa/s] at the supply pressure ps [Pa] with the flow drawn from
  // P, supply_flow [m^3/s] (negative when oil is pushed back into P, which
  // does not raise the pressure above p_s0's set point).
  T PressureRate(const T& ps, const T& supply_flow) const {
    const T drawn = supply_flow > 0.0 ? supply_flow : T(0.0);
    return (nominal_ - resistance_ * drawn - ps) / time_constant_;
  }

  struct Linearization {
    T rate;
    T d_pressure;  // d(dp_s/dt)/dp_s [1/s]
    T d_flow;      // d(dp_s/dt)/dQ_P [Pa/m^3]
  };
  Linearization Linearize(const T& ps, const T& supply_flow) const {
    return {PressureRate(ps, supply_flow), -1.0 / time_constant_,
            supply_flow > 0.0 ? T(-resistance_ / time_constant_) : T(0.0)};
  }

 private:
  T nominal_;
  T resistance_;
  T time_constant_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_SUPPLY_H_
