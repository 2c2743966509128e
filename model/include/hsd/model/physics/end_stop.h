// The end stops of the cylinder (docs/model.md section 2): a stiff
// spring-damper that acts only while the piston penetrates a stop at 0 or L
// and only pushes it back into the stroke, never pulls. Value and
// hand-derived partials together, sharing one copy of the contact branches.
#ifndef HSD_MODEL_PHYSICS_END_STOP_H_
#define HSD_MODEL_PHYSICS_END_STOP_H_

#include <array>

#include "hsd/model/parameters.h"

namespace hsd::physics {

template <typename T>
class EndStops {
 public:
  static constexpr std::array<Param, 3> kParams = {
      Param::kStopStiffness, Param::kStopDamping, Param::kStroke};

  explicit EndStops(const ParamVector<T>& p)
      : stiffness_(p[Index(Param::kStopStiffness)]),
        damping_(p[Index(Param::kStopDamping)]),
        stroke_(p[Index(Param::kStroke)]) {}

  // The contact force [N] at piston position x [m] and velocity v [m/s];
  // positive pushes towards +x, zero out of contact.
  T Force(const T& x, const T& v) const {
    T force(0.0);
    Contact(x, v, &force);
    return force;
  }

  struct Linearization {
    T force;
    T d_position;  // [N/m]
    T d_velocity;  // [N s/m]
  };
  Linearization Linearize(const T& x, const T& v) const {
    Linearization l{T(0.0), T(0.0), T(0.0)};
    if (Contact(x, v, &l.force)) {
      l.d_position = -stiffness_;
      l.d_velocity = -damping_;
    }
    return l;
  }

 private:
  // True, with *force set, while the piston is in contact with a stop.
  bool Contact(const T& x, const T& v, T* force) const {
    if (x < 0.0) {
      const T f = -stiffness_ * x - damping_ * v;
      if (f > 0.0) {
        *force = f;
        return true;
      }
    } else if (x > stroke_) {
      const T f = -stiffness_ * (x - stroke_) - damping_ * v;
      if (f < 0.0) {
        *force = f;
        return true;
      }
    }
    return false;
  }

  T stiffness_;
  T damping_;
  T stroke_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_END_STOP_H_
