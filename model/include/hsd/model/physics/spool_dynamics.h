// The spool of the servo valve (docs/model.md section 2): a mass on a
// centring spring driven by the coil,
//   m_s dv_s/dt = c_u K_e u - c_s x_s - f_s v_s,  u saturated to +-u_max,
// with c_u = kCoilForceFactor. Value and hand-derived partials together.
// The closed-form solution for a held u is ExactSpool (hsd/model/spool.h).
#ifndef HSD_MODEL_PHYSICS_SPOOL_DYNAMICS_H_
#define HSD_MODEL_PHYSICS_SPOOL_DYNAMICS_H_

#include <algorithm>
#include <array>

#include "hsd/model/parameters.h"

namespace hsd::physics {

// The share of the coil force that a volt moves: the paper's electromagnet
// force is K_e (0.3 u + 6.5), and its constant 6.5 K_e is taken as balanced
// by the spring preload (docs/model.md section 6), so the net force on the
// spool is kCoilForceFactor K_e u. Every static spool gain x_s / u and its
// inverse derives from it.
inline constexpr double kCoilForceFactor = 0.3;

// The value part of a scalar: itself for double, .a of a dual number
// (ceres::Jet and the like).
inline double PrimalValue(double v) { return v; }
template <typename J>
auto PrimalValue(const J& j) -> decltype(double(j.a)) {
  return j.a;
}

template <typename T>
class SpoolDynamics {
 public:
  static constexpr std::array<Param, 5> kParams = {
      Param::kSpoolMass, Param::kSpringStiffness, Param::kSpoolDamping,
      Param::kForceGain, Param::kMaxVoltage};

  explicit SpoolDynamics(const ParamVector<T>& p)
      : mass_(p[Index(Param::kSpoolMass)]),
        stiffness_(p[Index(Param::kSpringStiffness)]),
        damping_(p[Index(Param::kSpoolDamping)]),
        force_gain_(p[Index(Param::kForceGain)]),
        // The saturation limit is a fixed rig setting, never differentiated.
        max_voltage_(PrimalValue(p[Index(Param::kMaxVoltage)])) {}

  // The applied coil voltage [V]: u clamped to [-u_max, u_max].
  double SaturatedVoltage(double u) const {
    return std::clamp(u, -max_voltage_, max_voltage_);
  }

  // dv_s/dt [m/s^2] at spool position x [m], velocity v [m/s] and coil
  // voltage u [V] before saturation.
  T Acceleration(const T& x, const T& v, double u) const {
    return (kCoilForceFactor * force_gain_ * SaturatedVoltage(u) -
            stiffness_ * x - damping_ * v) /
           mass_;
  }

  struct Linearization {
    T acceleration;
    T d_position;  // [1/s^2]
    T d_velocity;  // [1/s]
  };
  Linearization Linearize(const T& x, const T& v, double u) const {
    return {Acceleration(x, v, u), -stiffness_ / mass_, -damping_ / mass_};
  }

 private:
  T mass_;
  T stiffness_;
  T damping_;
  T force_gain_;
  double max_voltage_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_SPOOL_DYNAMICS_H_
