// A chamber of the cylinder (docs/model.md section 2): its oil volume at a
// piston position and the pressure build-up dp/dt = E / V * Q_net of the
// compressed oil. Value and hand-derived partials together. The real-rig
// air fraction of docs/model.md section 8, an effective modulus E_eff(p),
// belongs here: the pressure is already an argument and d_pressure a
// partial, so the composition in DriveModel needs no change for it.
#ifndef HSD_MODEL_PHYSICS_CHAMBER_H_
#define HSD_MODEL_PHYSICS_CHAMBER_H_

#include <array>

#include "hsd/model/parameters.h"

namespace hsd::physics {

// The cap side (chamber 1, area A1, grows with x_p) or the rod side
// (chamber 2, area A2 = kappa A1, shrinks with x_p).
enum class ChamberSide { kCap, kRod };

template <typename T>
class Chamber {
 public:
  static constexpr std::array<Param, 6> kParams = {
      Param::kPistonArea,  Param::kAreaRatio,   Param::kStroke,
      Param::kDeadVolume1, Param::kDeadVolume2, Param::kBulkModulus};

  Chamber(const ParamVector<T>& p, ChamberSide side)
      : side_(side),
        area_(side == ChamberSide::kCap ? p[Index(Param::kPistonArea)]
                                        : T(p[Index(Param::kAreaRatio)] *
                                            p[Index(Param::kPistonArea)])),
        dead_volume_(p[Index(side == ChamberSide::kCap ? Param::kDeadVolume1
                                                       : Param::kDeadVolume2)]),
        stroke_(p[Index(Param::kStroke)]),
        bulk_modulus_(p[Index(Param::kBulkModulus)]) {}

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

  // dp/dt [Pa/s] of the oil of volume [m^3] at pressure [Pa] with the net
  // inflow [m^3/s].
  T PressureRate(const T& volume, const T& /*pressure*/,
                 const T& inflow) const {
    return bulk_modulus_ / volume * inflow;
  }

  // dp/dt and its partials with respect to the net inflow, the piston
  // position (through the volume) and the chamber's own pressure.
  struct Linearization {
    T rate;
    T d_inflow;    // [Pa/m^3]
    T d_position;  // [Pa/(s m)]
    T d_pressure;  // [1/s]
  };
  Linearization Linearize(const T& volume, const T& pressure,
                          const T& inflow) const {
    // dV/dx_p = A1 or -A2.
    const T dv_dx = side_ == ChamberSide::kCap ? area_ : T(-area_);
    return {PressureRate(volume, pressure, inflow), bulk_modulus_ / volume,
            -bulk_modulus_ * dv_dx / (volume * volume) * inflow, T(0.0)};
  }

 private:
  ChamberSide side_;
  T area_;
  T dead_volume_;
  T stroke_;
  T bulk_modulus_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_CHAMBER_H_
