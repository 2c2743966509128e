// The valve-cylinder drive of docs/model.md section 2: one class that declares
// its state, inputs, parameters and outputs, and composes the physics parts
// of hsd/model/physics/ (valve, leakage, chambers, friction, end stops,
// spool, supply). Each part holds its formula and its partial derivatives
// once; DriveParts builds them once from a parameter set, and
// DriveModel::Derivatives and DriveModel::StateJacobian only connect them
// (continuity of the chambers, force balance of the piston). Templated on
// the scalar so the same code serves simulation (double) and parameter
// sensitivities (dual numbers).
//
// The supply pressure p_s at the valve is an argument, not one of the six
// states: it is p_s0 (supply.pressure) for a stiff supply, a logged channel
// when the rig has one, or the state of the sagging supply of docs/model.md
// section 8 (supply.sag_resistance > 0), which the integrators carry as an
// extra equation after the six (kPs) only then. So a drive without sag
// integrates exactly the six equations of section 2.
#ifndef HSD_MODEL_DRIVE_MODEL_H_
#define HSD_MODEL_DRIVE_MODEL_H_

#include <array>
#include <cmath>
#include <limits>

#include "hsd/model/parameters.h"
#include "hsd/model/physics/chamber.h"
#include "hsd/model/physics/end_stop.h"
#include "hsd/model/physics/friction.h"
#include "hsd/model/physics/orifice.h"
#include "hsd/model/physics/spool_dynamics.h"
#include "hsd/model/physics/supply.h"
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
// The index of the supply pressure [Pa] in an integrator's vector when the
// supply sags (docs/model.md section 8): after the six states.
inline constexpr int kPs = kNumStates;

using State = std::array<double, kNumStates>;
using Jacobian = std::array<std::array<double, kNumStates>, kNumStates>;

// The inputs of the drive: coil voltage (saturated inside the model to
// [-u_max, u_max]), the external load force and, optionally, the supply
// pressure at the valve.
struct DriveInput {
  double u = 0;      // coil voltage [V]
  double force = 0;  // external load force F opposing extension [N]
  // A logged supply pressure [Pa] that replaces the supply model
  // (docs/model.md section 8); NaN: the model's (p_s0, or the sag state).
  double supply_pressure = std::numeric_limits<double>::quiet_NaN();
  bool has_supply_pressure() const { return !std::isnan(supply_pressure); }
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
  T supply_flow;   // Q_P, the flow drawn from the supply port [m^3/s]
};

// The physics parts of the drive, built once from a parameter set.
template <typename T>
struct DriveParts {
  explicit DriveParts(const ParamVector<T>& p)
      : cap(p, physics::ChamberSide::kCap),
        rod(p, physics::ChamberSide::kRod),
        valve(p),
        leakage(p),
        friction(p),
        stops(p),
        spool(p),
        supply(p),
        load_mass(p[Index(Param::kLoadMass)]) {}

  physics::Chamber<T> cap;
  physics::Chamber<T> rod;
  physics::ServoValve<T> valve;
  physics::Leakage<T> leakage;
  physics::Friction<T> friction;
  physics::EndStops<T> stops;
  physics::SpoolDynamics<T> spool;
  physics::Supply<T> supply;
  T load_mass;  // m_p [kg]
};

// How the supply pressure couples into the six states' Jacobian, and the
// row of the sag state (docs/model.md section 8).
struct SupplyCoupling {
  std::array<double, kNumStates> column{};  // d(dx_i/dt)/dp_s
  std::array<double, kNumStates> row{};     // d(dp_s/dt)/dx_j
  double diagonal = 0;                      // d(dp_s/dt)/dp_s [1/s]
};

class DriveModel {
 public:
  explicit DriveModel(const Parameters& params)
      : params_(params), parts_(params_.values()) {}

  const Parameters& params() const { return params_; }

  // The right-hand side dx/dt = f(x, input; p) of docs/model.md section 2,
  // with the supply port at supply_pressure [Pa]. T is double or a dual
  // number (for example ceres::Jet) for derivatives with respect to states
  // and parameters. terms (may be nullptr) receives the intermediate
  // quantities, among them the flow Q_P that drives the sag state.
  template <typename T>
  static void Derivatives(const DriveParts<T>& parts, const T* x, double u_raw,
                          double force, const T& supply_pressure, T* dxdt,
                          DriveTerms<T>* terms);
  // The same with the supply at p_s0.
  template <typename T>
  static void Derivatives(const ParamVector<T>& p, const T* x, double u_raw,
                          double force, T* dxdt, DriveTerms<T>* terms) {
    const DriveParts<T> parts(p);
    Derivatives(parts, x, u_raw, force, parts.valve.supply_pressure(), dxdt,
                terms);
  }

  // Convenience for double parameters of this model, with the input's
  // supply pressure when it has one and p_s0 otherwise.
  void Derivatives(const State& x, const DriveInput& in, State* dxdt) const {
    Derivatives<double>(parts_, x.data(), in.u, in.force, SupplyOf(in),
                        dxdt->data(), nullptr);
  }
  DriveTerms<double> Terms(const State& x, const DriveInput& in) const {
    DriveTerms<double> t;
    State dx;
    Derivatives<double>(parts_, x.data(), in.u, in.force, SupplyOf(in),
                        dx.data(), &t);
    return t;
  }

  // The analytic Jacobian d(dx/dt)/dx: the chain rule over the parts'
  // hand-derived partials, checked against dual numbers and central
  // differences in the tests. supply (may be nullptr) receives the
  // coupling to the supply pressure and the sag state's own row.
  static void StateJacobian(const DriveParts<double>& parts, const double* x,
                            double u_raw, double force, double supply_pressure,
                            Jacobian* jac, SupplyCoupling* supply);
  static void StateJacobian(const ParamVector<double>& p, const double* x,
                            double u_raw, double force, Jacobian* jac) {
    const DriveParts<double> parts(p);
    StateJacobian(parts, x, u_raw, force, parts.valve.supply_pressure(), jac,
                  nullptr);
  }
  void StateJacobian(const State& x, const DriveInput& in,
                     Jacobian* jac) const {
    StateJacobian(parts_, x.data(), in.u, in.force, SupplyOf(in), jac, nullptr);
  }

  // The number of supply states an integrator carries after the six: 1 when
  // supply.sag_resistance > 0, else 0.
  static int NumSupplyStates(const ParamVector<double>& p) {
    return physics::Supply<double>(p).sags() ? 1 : 0;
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

  double SupplyOf(const DriveInput& in) const {
    return in.has_supply_pressure() ? in.supply_pressure
                                    : parts_.valve.supply_pressure();
  }

  Parameters params_;
  DriveParts<double> parts_;
};

template <typename T>
void DriveModel::Derivatives(const DriveParts<T>& parts, const T* x,
                             double u_raw, double force,
                             const T& supply_pressure, T* dxdt,
                             DriveTerms<T>* terms) {
  const T& a1 = parts.cap.area();
  const T& a2 = parts.rod.area();

  const T& xp = x[kXp];
  const T& vp = x[kVp];
  const T& p1 = x[kP1];
  const T& p2 = x[kP2];
  const T& xs = x[kXs];
  const T& vs = x[kVs];

  const T v1 = parts.cap.Volume(xp);
  const T v2 = parts.rod.Volume(xp);
  const physics::ValveFlows<T> q =
      parts.valve.Flows(p1, p2, xs, supply_pressure);
  const T qw1 = parts.leakage.Internal(p1, p2);
  const T qw2 = parts.leakage.External(p2);
  const std::array<T, 2> inflow = NetInflows(q.q1, q.q2, qw1, qw2, a1, a2, vp);
  const T f_friction = parts.friction.Force(vp, p1, p2);
  const T stop = parts.stops.Force(xp, vp);
  const T accel =
      (a1 * p1 - a2 * p2 - f_friction - force + stop) / parts.load_mass;

  dxdt[kXp] = vp;
  dxdt[kVp] = accel;
  dxdt[kP1] = parts.cap.PressureRate(v1, p1, inflow[0]);
  dxdt[kP2] = parts.rod.PressureRate(v2, p2, inflow[1]);
  dxdt[kXs] = vs;
  dxdt[kVs] = parts.spool.Acceleration(xs, vs, u_raw);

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
    terms->supply_flow = physics::ServoValve<T>::SupplyFlow(q, xs);
  }
}

}  // namespace hsd

#endif  // HSD_MODEL_DRIVE_MODEL_H_
