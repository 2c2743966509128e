// The friction force F_tc of the piston seals (docs/model.md section 2):
// viscous, plus Coulomb, Stribeck and pressure-loaded seal friction times a
// smoothed sign,
//   F_tc = f_l v + (F_tk + F_tp exp(-(v/v_st)^2) + F_tu) tanh(v/v_eps),
//   F_tu = (f_u A_u / 2)(p1 + p2),  A_u = pi D l_u.
// Value and hand-derived partials together; a new friction law is a change
// of this file (and its parameter rows and test) only.
#ifndef HSD_MODEL_PHYSICS_FRICTION_H_
#define HSD_MODEL_PHYSICS_FRICTION_H_

#include <array>
#include <cmath>
#include <numbers>

#include "hsd/model/parameters.h"

namespace hsd::physics {

template <typename T>
class Friction {
 public:
  static constexpr std::array<Param, 8> kParams = {Param::kViscousFriction,
                                                   Param::kCoulombFriction,
                                                   Param::kStictionFriction,
                                                   Param::kStribeckVelocity,
                                                   Param::kSmoothingVelocity,
                                                   Param::kSealCoefficient,
                                                   Param::kBore,
                                                   Param::kSealLength};

  explicit Friction(const ParamVector<T>& p)
      : viscous_(p[Index(Param::kViscousFriction)]),
        coulomb_(p[Index(Param::kCoulombFriction)]),
        stiction_(p[Index(Param::kStictionFriction)]),
        stribeck_velocity_(p[Index(Param::kStribeckVelocity)]),
        smoothing_velocity_(p[Index(Param::kSmoothingVelocity)]),
        seal_half_(p[Index(Param::kSealCoefficient)] *
                   (std::numbers::pi * p[Index(Param::kBore)] *
                    p[Index(Param::kSealLength)]) *
                   0.5) {}

  // F_tc [N] at piston velocity v [m/s] and chamber pressures p1, p2 [Pa];
  // positive opposes extension.
  T Force(const T& v, const T& p1, const T& p2) const {
    return ForceOf(v, Evaluate(v, p1, p2));
  }

  struct Linearization {
    T force;
    T d_velocity;  // [N s/m]
    T d_pressure;  // dF/dp1 = dF/dp2 [N/Pa]
  };
  Linearization Linearize(const T& v, const T& p1, const T& p2) const {
    const Terms k = Evaluate(v, p1, p2);
    return {ForceOf(v, k),
            viscous_ +
                k.stribeck * (-2.0 * k.ratio / stribeck_velocity_) * k.sign +
                (k.dry * (1.0 - k.sign * k.sign)) / smoothing_velocity_,
            seal_half_ * k.sign};
  }

 private:
  struct Terms {
    T ratio;     // v / v_st
    T stribeck;  // F_tp exp(-(v/v_st)^2)
    T dry;       // F_tk + F_tp exp(-(v/v_st)^2) + F_tu
    T sign;      // tanh(v / v_eps)
  };
  Terms Evaluate(const T& v, const T& p1, const T& p2) const {
    using std::exp;
    using std::tanh;
    Terms k;
    k.ratio = v / stribeck_velocity_;
    k.stribeck = stiction_ * exp(-k.ratio * k.ratio);
    k.dry = coulomb_ + k.stribeck + seal_half_ * (p1 + p2);
    k.sign = tanh(v / smoothing_velocity_);
    return k;
  }
  T ForceOf(const T& v, const Terms& k) const {
    return viscous_ * v + k.dry * k.sign;
  }

  T viscous_;
  T coulomb_;
  T stiction_;
  T stribeck_velocity_;
  T smoothing_velocity_;
  T seal_half_;  // f_u A_u / 2 [N/Pa]
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_FRICTION_H_
