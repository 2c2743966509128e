// A chamber of the cylinder (docs/model.md section 2): its oil volume at a
// piston position and the pressure build-up dp/dt = E / V * Q_net of the
// compressed oil, with the effective modulus E_eff(p) of oil carrying free
// air (docs/model.md section 8; E_eff = E_ol exactly without air). Value
// and hand-derived partials together.
#ifndef HSD_MODEL_PHYSICS_CHAMBER_H_
#define HSD_MODEL_PHYSICS_CHAMBER_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>

#include "hsd/model/parameters.h"

namespace hsd::physics {

// The cap side (chamber 1, area A1, grows with x_p) or the rod side
// (chamber 2, area A2 = kappa A1, shrinks with x_p).
enum class ChamberSide { kCap, kRod };

template <typename T>
class Chamber {
 public:
  static constexpr std::array<Param, 8> kParams = {
      Param::kPistonArea,  Param::kAreaRatio,      Param::kStroke,
      Param::kDeadVolume1, Param::kDeadVolume2,    Param::kBulkModulus,
      Param::kAirFraction, Param::kPolytropicIndex};

  Chamber(const ParamVector<T>& p, ChamberSide side)
      : side_(side),
        area_(side == ChamberSide::kCap ? p[Index(Param::kPistonArea)]
                                        : T(p[Index(Param::kAreaRatio)] *
                                            p[Index(Param::kPistonArea)])),
        dead_volume_(p[Index(side == ChamberSide::kCap ? Param::kDeadVolume1
                                                       : Param::kDeadVolume2)]),
        stroke_(p[Index(Param::kStroke)]),
        bulk_modulus_(p[Index(Param::kBulkModulus)]),
        air_fraction_(p[Index(Param::kAirFraction)]),
        polytropic_index_(p[Index(Param::kPolytropicIndex)]) {}

  // The piston area the oil acts on [m^2].
  const T& area() const { return area_; }

  // The oil volume [m^3] at piston position xp [m]: V01 + A1 x_p or
  // V02 + A2 (L - x_p).
  T Volume(const T& xp) const {
    if (side_ == ChamberSide::kCap) return dead_volume_ + area_ * xp;
    return dead_volume_ + area_ * (stroke_ - xp);
  }

  // The piston position [m] at which the volume reaches zero: -V01 / A1 or
  // L + V02 / A2. A state beyond it has crushed the oil column.
  T CollapsePosition() const {
    if (side_ == ChamberSide::kCap) return -dead_volume_ / area_;
    return stroke_ + dead_volume_ / area_;
  }

  // The effective bulk modulus [Pa] at the gauge pressure p [Pa] of oil
  // with the free-air fraction alpha at atmospheric pressure
  // (docs/model.md section 8):
  //   E_eff = E_ol (v_l + v_a) / (v_l + v_a E_ol / (n p_abs)),
  //   v_a = alpha (p_atm / p_abs)^(1/n),  v_l = 1 - alpha,
  //   p_abs = max(p + p_atm, 0.02 p_atm).
  T EffectiveModulus(const T& pressure) const {
    return Modulus(pressure).value;
  }

  // dp/dt [Pa/s] of the oil of volume [m^3] at pressure [Pa] with the net
  // inflow [m^3/s].
  T PressureRate(const T& volume, const T& pressure, const T& inflow) const {
    return Modulus(pressure).value / volume * inflow;
  }

  // dp/dt and its partials with respect to the net inflow, the piston
  // position (through the volume) and the chamber's own pressure (through
  // E_eff).
  struct Linearization {
    T rate;
    T d_inflow;    // [Pa/m^3]
    T d_position;  // [Pa/(s m)]
    T d_pressure;  // [1/s]
  };
  Linearization Linearize(const T& volume, const T& pressure,
                          const T& inflow) const {
    const ModulusSlope e = Modulus(pressure);
    // dV/dx_p = A1 or -A2.
    const T dv_dx = side_ == ChamberSide::kCap ? area_ : T(-area_);
    return {e.value / volume * inflow, e.value / volume,
            -e.value * dv_dx / (volume * volume) * inflow,
            e.slope / volume * inflow};
  }

  // The atmospheric pressure [Pa] that turns gauge into absolute pressure.
  static constexpr double kAtmosphere = 101325.0;
  // The floor of p_abs, as a fraction of kAtmosphere: keeps E_eff finite
  // where a chamber cavitates.
  static constexpr double kMinAbsoluteFraction = 0.02;

 private:
  struct ModulusSlope {
    T value;  // E_eff [Pa]
    T slope;  // dE_eff/dp [-]
  };
  ModulusSlope Modulus(const T& pressure) const {
    // Without air E_eff is E_ol itself; double skips the formula (whose
    // value is then E_ol exactly too), a dual number keeps it for the
    // sensitivity with respect to the air fraction.
    if constexpr (std::is_same_v<T, double>) {
      if (air_fraction_ == 0.0) return {bulk_modulus_, 0.0};
    } else {
      // An air fraction that is 0 with no derivative (not fitted) gives
      // E_ol and a zero slope exactly through the formula too.
      if (air_fraction_.a == 0.0 && air_fraction_.v.isZero()) {
        return {bulk_modulus_, T(0.0)};
      }
    }
    using std::pow;
    const double floor = kMinAbsoluteFraction * kAtmosphere;
    const bool floored = pressure + kAtmosphere < floor;
    const T p_abs = floored ? T(floor) : T(pressure + kAtmosphere);
    const T v_l = 1.0 - air_fraction_;
    const T v_a =
        air_fraction_ * pow(kAtmosphere / p_abs, 1.0 / polytropic_index_);
    const T stiff = bulk_modulus_ / (polytropic_index_ * p_abs);  // E/(n P)
    const T num = v_l + v_a;
    const T den = v_l + v_a * stiff;
    const T value = bulk_modulus_ * num / den;
    if (floored) return {value, T(0.0)};
    // dv_a/dP = -v_a / (n P); d(v_a E/(n P))/dP = -(1 + 1/n) v_a E/(n P^2).
    const T dva = -v_a / (polytropic_index_ * p_abs);
    const T dden = -(1.0 + 1.0 / polytropic_index_) * v_a * stiff / p_abs;
    return {value, bulk_modulus_ * (dva * den - num * dden) / (den * den)};
  }

  ChamberSide side_;
  T area_;
  T dead_volume_;
  T stroke_;
  T bulk_modulus_;
  T air_fraction_;
  T polytropic_index_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_CHAMBER_H_
