// The valve-cylinder drive of MODEL.md section 2: one class that declares
// its state, inputs, parameters and outputs. The physics is written once, in
// DriveModel::Derivatives, templated on the scalar type so that the same code
// serves simulation (double) and parameter sensitivities (dual numbers).
#ifndef HSD_MODEL_DRIVE_MODEL_H_
#define HSD_MODEL_DRIVE_MODEL_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "hsd/model/parameters.h"

namespace hsd {

// State order of every state vector in the toolkit.
enum StateIndex : int {
  kXp = 0,  // piston position [m], 0 = fully retracted
  kVp = 1,  // piston velocity [m/s]
  kP1 = 2,  // cap-side pressure [Pa]
  kP2 = 3,  // rod-side pressure [Pa]
  kXs = 4,  // spool displacement [m]
  kVs = 5,  // spool velocity [m/s]
};
inline constexpr int kNumStates = 6;

using State = std::array<double, kNumStates>;
using Jacobian = std::array<std::array<double, kNumStates>, kNumStates>;

// The inputs of the drive: coil voltage (saturated inside the model to
// [-u_max, u_max]) and the external load force.
struct DriveInput {
  double u = 0;      // coil voltage [V]
  double force = 0;  // external load force F opposing extension [N]
};

// Intermediate quantities of one evaluation, for outputs and the controller.
template <typename T>
struct DriveTerms {
  T v1, v2;        // chamber volumes [m^3]
  T q1, q2;        // valve flows into chamber 1 / out of chamber 2 [m^3/s]
  T qw1, qw2;      // internal / external leakage [m^3/s]
  T friction;      // F_tc [N]
  T stop_force;    // end-stop contact force, positive pushes to +x [N]
  T acceleration;  // dv_p/dt [m/s^2]
};

namespace internal {

using std::exp;
using std::pow;
using std::sqrt;
using std::tanh;

inline double PrimalValue(double v) { return v; }
// The value part of a dual number (ceres::Jet and the like).
template <typename J>
auto PrimalValue(const J& j) -> decltype(double(j.a)) {
  return j.a;
}

// Signed, regularised square root s(dp) = dp / (dp^2 + eps^2)^(1/4).
template <typename T>
T SignedRoot(const T& dp, const T& eps) {
  return dp / sqrt(sqrt(dp * dp + eps * eps));
}

}  // namespace internal

class DriveModel {
 public:
  explicit DriveModel(const Parameters& params) : params_(params) {}

  const Parameters& params() const { return params_; }

  // The right-hand side dx/dt = f(x, input; p) of MODEL.md section 2, the
  // only copy of the physics. T is double or a dual number (for example
  // ceres::Jet) for derivatives with respect to states and parameters.
  template <typename T>
  static void Derivatives(const ParamVector<T>& p, const T* x, double u_raw,
                          double force, T* dxdt, DriveTerms<T>* terms);

  // Convenience for double parameters of this model.
  void Derivatives(const State& x, const DriveInput& in, State* dxdt) const {
    Derivatives<double>(params_.values(), x.data(), in.u, in.force,
                        dxdt->data(), nullptr);
  }
  DriveTerms<double> Terms(const State& x, const DriveInput& in) const {
    DriveTerms<double> t;
    State dx;
    Derivatives<double>(params_.values(), x.data(), in.u, in.force, dx.data(),
                        &t);
    return t;
  }

  // The analytic Jacobian d(dx/dt)/dx, hand-derived from Derivatives and
  // checked against central differences in the tests.
  static void StateJacobian(const ParamVector<double>& p, const double* x,
                            double u_raw, double force, Jacobian* jac);
  void StateJacobian(const State& x, const DriveInput& in,
                     Jacobian* jac) const {
    StateJacobian(params_.values(), x.data(), in.u, in.force, jac);
  }

  // The applied coil voltage: u clamped to [-u_max, u_max].
  static double SaturatedVoltage(const ParamVector<double>& p, double u) {
    const double u_max = p[Index(Param::kMaxVoltage)];
    return std::clamp(u, -u_max, u_max);
  }

 private:
  Parameters params_;
};

template <typename T>
void DriveModel::Derivatives(const ParamVector<T>& p, const T* x, double u_raw,
                             double force, T* dxdt, DriveTerms<T>* terms) {
  using internal::SignedRoot;
  // Unqualified calls after these using-declarations: double takes the std
  // overloads, and a dual number finds its own through argument-dependent
  // lookup (a qualified call would turn that lookup off).
  using std::exp;
  using std::sqrt;
  using std::tanh;
  auto at = [&p](Param k) -> const T& { return p[Index(k)]; };
  const T& ps = at(Param::kSupplyPressure);
  const T& pt = at(Param::kTankPressure);
  const T& a1 = at(Param::kPistonArea);
  const T a2 = at(Param::kAreaRatio) * a1;
  const T& stroke = at(Param::kStroke);
  const T& e = at(Param::kBulkModulus);
  const T kq = at(Param::kDischargeCoefficient) * std::numbers::pi *
               at(Param::kSpoolDiameter) * sqrt(2.0 / at(Param::kDensity));
  const T& peps = at(Param::kTransitionPressure);

  const T& xp = x[kXp];
  const T& vp = x[kVp];
  const T& p1 = x[kP1];
  const T& p2 = x[kP2];
  const T& xs = x[kXs];
  const T& vs = x[kVs];

  const T v1 = at(Param::kDeadVolume1) + a1 * xp;
  const T v2 = at(Param::kDeadVolume2) + a2 * (stroke - xp);

  // Valve: the metering edges are chosen by the sign of the opening.
  T q1, q2;
  if (xs >= 0.0) {
    q1 = kq * xs * SignedRoot<T>(ps - p1, peps);
    q2 = kq * xs * SignedRoot<T>(p2 - pt, peps);
  } else {
    q1 = kq * xs * SignedRoot<T>(p1 - pt, peps);
    q2 = kq * xs * SignedRoot<T>(ps - p2, peps);
  }
  const T qw1 = at(Param::kInternalLeakage) * (p1 - p2);
  const T qw2 = at(Param::kExternalLeakage) * p2;

  // Friction: viscous + (Coulomb + Stribeck + seal) times a smoothed sign.
  const T seal_area =
      std::numbers::pi * at(Param::kBore) * at(Param::kSealLength);
  const T f_seal = at(Param::kSealCoefficient) * seal_area * 0.5 * (p1 + p2);
  const T ratio = vp / at(Param::kStribeckVelocity);
  const T f_dry = at(Param::kCoulombFriction) +
                  at(Param::kStictionFriction) * exp(-ratio * ratio) + f_seal;
  const T friction = at(Param::kViscousFriction) * vp +
                     f_dry * tanh(vp / at(Param::kSmoothingVelocity));

  // End stops: a spring-damper that acts only while the piston penetrates a
  // stop and only pushes (never pulls) it back into the stroke.
  T stop(0.0);
  const T& kc = at(Param::kStopStiffness);
  const T& cc = at(Param::kStopDamping);
  if (xp < 0.0) {
    const T f = -kc * xp - cc * vp;
    if (f > 0.0) stop = f;
  } else if (xp > stroke) {
    const T f = -kc * (xp - stroke) - cc * vp;
    if (f < 0.0) stop = f;
  }

  const T accel =
      (a1 * p1 - a2 * p2 - friction - force + stop) / at(Param::kLoadMass);

  // The saturation limit is a fixed rig setting, never differentiated.
  const double u_max = internal::PrimalValue(at(Param::kMaxVoltage));
  const double u = std::clamp(u_raw, -u_max, u_max);

  dxdt[kXp] = vp;
  dxdt[kVp] = accel;
  dxdt[kP1] = e / v1 * (q1 - a1 * vp - qw1);
  dxdt[kP2] = e / v2 * (-q2 + a2 * vp + qw1 - qw2);
  dxdt[kXs] = vs;
  dxdt[kVs] =
      (0.3 * at(Param::kForceGain) * u - at(Param::kSpringStiffness) * xs -
       at(Param::kSpoolDamping) * vs) /
      at(Param::kSpoolMass);

  if (terms != nullptr) {
    terms->v1 = v1;
    terms->v2 = v2;
    terms->q1 = q1;
    terms->q2 = q2;
    terms->qw1 = qw1;
    terms->qw2 = qw2;
    terms->friction = friction;
    terms->stop_force = stop;
    terms->acceleration = accel;
  }
}

}  // namespace hsd

#endif  // HSD_MODEL_DRIVE_MODEL_H_
