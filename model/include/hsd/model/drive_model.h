// The valve-cylinder drive of docs/model.md section 2: one class that declares
// its state, inputs, parameters and outputs, and composes the physics parts
// of hsd/model/physics/ (valve, leakage, chambers, friction, end stops,
// spool). Each part holds its formula and its partial derivatives once;
// DriveModel::Derivatives and DriveModel::StateJacobian only connect them
// (continuity of the chambers, force balance of the piston). Templated on
// the scalar so the same code serves simulation (double) and parameter
// sensitivities (dual numbers).
#ifndef HSD_MODEL_DRIVE_MODEL_H_
#define HSD_MODEL_DRIVE_MODEL_H_

#include <array>

#include "hsd/model/parameters.h"
#include "hsd/model/physics/chamber.h"
#include "hsd/model/physics/end_stop.h"
#include "hsd/model/physics/friction.h"
#include "hsd/model/physics/orifice.h"
#include "hsd/model/physics/spool_dynamics.h"
#include "hsd/model/physics/valve.h"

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

class DriveModel {
 public:
  explicit DriveModel(const Parameters& params) : params_(params) {}

  const Parameters& params() const { return params_; }

  // The right-hand side dx/dt = f(x, input; p) of docs/model.md section 2. T is
  // double or a dual number (for example ceres::Jet) for derivatives with
  // respect to states and parameters.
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

  // The analytic Jacobian d(dx/dt)/dx: the chain rule over the parts'
  // hand-derived partials, checked against dual numbers and central
  // differences in the tests.
  static void StateJacobian(const ParamVector<double>& p, const double* x,
                            double u_raw, double force, Jacobian* jac);
  void StateJacobian(const State& x, const DriveInput& in,
                     Jacobian* jac) const {
    StateJacobian(params_.values(), x.data(), in.u, in.force, jac);
  }

  // The applied coil voltage: u clamped to [-u_max, u_max].
  static double SaturatedVoltage(const ParamVector<double>& p, double u) {
    return physics::SpoolDynamics<double>(p).SaturatedVoltage(u);
  }

 private:
  // The net inflows [m^3/s] of chamber 1 and chamber 2 (continuity,
  // docs/model.md section 2): valve flow, piston displacement, leakage.
  template <typename T>
  static std::array<T, 2> NetInflows(const T& q1, const T& q2, const T& qw1,
                                     const T& qw2, const T& a1, const T& a2,
                                     const T& vp) {
    return {q1 - a1 * vp - qw1, -q2 + a2 * vp + qw1 - qw2};
  }

  Parameters params_;
};

template <typename T>
void DriveModel::Derivatives(const ParamVector<T>& p, const T* x, double u_raw,
                             double force, T* dxdt, DriveTerms<T>* terms) {
  const physics::Chamber<T> cap(p, physics::ChamberSide::kCap);
  const physics::Chamber<T> rod(p, physics::ChamberSide::kRod);
  const physics::ServoValve<T> valve(p);
  const physics::Leakage<T> leakage(p);
  const physics::Friction<T> friction(p);
  const physics::EndStops<T> stops(p);
  const physics::SpoolDynamics<T> spool(p);
  const T& a1 = cap.area();
  const T& a2 = rod.area();

  const T& xp = x[kXp];
  const T& vp = x[kVp];
  const T& p1 = x[kP1];
  const T& p2 = x[kP2];
  const T& xs = x[kXs];
  const T& vs = x[kVs];

  const T v1 = cap.Volume(xp);
  const T v2 = rod.Volume(xp);
  const physics::ValveFlows<T> q = valve.Flows(p1, p2, xs);
  const T qw1 = leakage.Internal(p1, p2);
  const T qw2 = leakage.External(p2);
  const std::array<T, 2> inflow = NetInflows(q.q1, q.q2, qw1, qw2, a1, a2, vp);
  const T f_friction = friction.Force(vp, p1, p2);
  const T stop = stops.Force(xp, vp);
  const T accel = (a1 * p1 - a2 * p2 - f_friction - force + stop) /
                  p[Index(Param::kLoadMass)];

  dxdt[kXp] = vp;
  dxdt[kVp] = accel;
  dxdt[kP1] = cap.PressureRate(v1, p1, inflow[0]);
  dxdt[kP2] = rod.PressureRate(v2, p2, inflow[1]);
  dxdt[kXs] = vs;
  dxdt[kVs] = spool.Acceleration(xs, vs, u_raw);

  if (terms != nullptr) {
    terms->v1 = v1;
    terms->v2 = v2;
    terms->q1 = q.q1;
    terms->q2 = q.q2;
    terms->qw1 = qw1;
    terms->qw2 = qw2;
    terms->friction = f_friction;
    terms->stop_force = stop;
    terms->acceleration = accel;
  }
}

}  // namespace hsd

#endif  // HSD_MODEL_DRIVE_MODEL_H_
