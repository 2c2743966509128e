// The restrictions of the hydraulic circuit (docs/model.md section 2): the
// turbulent metering edge Q = K_q x s(dp) and the laminar leakage Q = k dp.
// Each part gives its value and, next to it, its hand-derived partial
// derivatives, in the manner of Hopsan's TurbulentFlowFunction. Templated on
// the scalar: double for simulation, a dual number for sensitivities.
#ifndef HSD_MODEL_PHYSICS_ORIFICE_H_
#define HSD_MODEL_PHYSICS_ORIFICE_H_

#include <array>
#include <cmath>
#include <numbers>

#include "hsd/model/parameters.h"

namespace hsd::physics {

// Signed, regularised square root s(dp) = dp / (dp^2 + eps^2)^(1/4): the
// flow keeps its direction when the drop reverses and is smooth at dp = 0.
template <typename T>
T SignedRoot(const T& dp, const T& eps) {
  // Unqualified calls: double takes std::, a dual number its own overload
  // through argument-dependent lookup.
  using std::sqrt;
  return dp / sqrt(sqrt(dp * dp + eps * eps));
}

// ds/d(dp) = (dp^2 / 2 + eps^2) (dp^2 + eps^2)^(-5/4).
template <typename T>
T SignedRootSlope(const T& dp, const T& eps) {
  using std::pow;
  const T r = dp * dp + eps * eps;
  return (0.5 * dp * dp + eps * eps) * pow(r, -1.25);
}

// One metering edge of the spool: Q = K_q x s(dp) with
// K_q = C_q pi d sqrt(2 / rho), the full-circumference edge of diameter d.
template <typename T>
class TurbulentOrifice {
 public:
  static constexpr std::array<Param, 4> kParams = {
      Param::kDischargeCoefficient, Param::kSpoolDiameter, Param::kDensity,
      Param::kTransitionPressure};

  explicit TurbulentOrifice(const ParamVector<T>& p)
      : flow_gain_(p[Index(Param::kDischargeCoefficient)] * std::numbers::pi *
                   p[Index(Param::kSpoolDiameter)] *
                   Sqrt(2.0 / p[Index(Param::kDensity)])),
        eps_(p[Index(Param::kTransitionPressure)]) {}

  // K_q [m^2/(s Pa^0.5)].
  const T& flow_gain() const { return flow_gain_; }

  // The flow [m^3/s] through an opening x [m] under the drop dp [Pa], with
  // the edge's gain K_q scaled by factor [-] (the direction gains of
  // docs/model.md section 8; a factor of 1 gives K_q x s(dp) exactly).
  T Flow(const T& x, const T& dp, const T& factor = T(1.0)) const {
    return flow_gain_ * factor * x * SignedRoot(dp, eps_);
  }

  // The flow and its partials with respect to the opening and the drop.
  struct Linearization {
    T flow;
    T d_opening;  // dQ/dx [m^2/s]
    T d_drop;     // dQ/d(dp) [m^3/(s Pa)]
  };
  Linearization Linearize(const T& x, const T& dp,
                          const T& factor = T(1.0)) const {
    const T gain = flow_gain_ * factor;
    const T s = SignedRoot(dp, eps_);
    return {gain * x * s, gain * s, gain * x * SignedRootSlope(dp, eps_)};
  }

 private:
  static T Sqrt(const T& v) {
    using std::sqrt;
    return sqrt(v);
  }

  T flow_gain_;
  T eps_;
};

// The laminar leakage of the cylinder: internal across the piston,
// Q_w1 = k_w1 (p1 - p2), and external past the rod seal, Q_w2 = k_w2 p2.
template <typename T>
class Leakage {
 public:
  static constexpr std::array<Param, 2> kParams = {Param::kInternalLeakage,
                                                   Param::kExternalLeakage};

  explicit Leakage(const ParamVector<T>& p)
      : internal_(p[Index(Param::kInternalLeakage)]),
        external_(p[Index(Param::kExternalLeakage)]) {}

  // Q_w1 [m^3/s], chamber 1 to chamber 2.
  T Internal(const T& p1, const T& p2) const { return internal_ * (p1 - p2); }
  // Q_w2 [m^3/s], out of chamber 2.
  T External(const T& p2) const { return external_ * p2; }

  // dQ_w1/dp1 = -dQ_w1/dp2 = k_w1 and dQ_w2/dp2 = k_w2 [m^3/(s Pa)].
  const T& internal_conductance() const { return internal_; }
  const T& external_conductance() const { return external_; }

 private:
  T internal_;
  T external_;
};

}  // namespace hsd::physics

#endif  // HSD_MODEL_PHYSICS_ORIFICE_H_
