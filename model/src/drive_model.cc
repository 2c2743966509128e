#include "hsd/model/drive_model.h"

#include <cmath>

namespace hsd {
namespace {

// d s(dp) / d dp for s(dp) = dp (dp^2 + eps^2)^(-1/4).
double SignedRootSlope(double dp, double eps) {
  const double r = dp * dp + eps * eps;
  return (0.5 * dp * dp + eps * eps) * std::pow(r, -1.25);
}

}  // namespace

void DriveModel::StateJacobian(const ParamVector<double>& p, const double* x,
                               double /*u_raw*/, double /*force*/,
                               Jacobian* jac) {
  using internal::SignedRoot;
  auto at = [&p](Param k) { return p[Index(k)]; };
  const double ps = at(Param::kSupplyPressure);
  const double pt = at(Param::kTankPressure);
  const double a1 = at(Param::kPistonArea);
  const double a2 = at(Param::kAreaRatio) * a1;
  const double stroke = at(Param::kStroke);
  const double e = at(Param::kBulkModulus);
  const double kq = at(Param::kDischargeCoefficient) * std::numbers::pi *
                    at(Param::kSpoolDiameter) *
                    std::sqrt(2.0 / at(Param::kDensity));
  const double peps = at(Param::kTransitionPressure);
  const double kw1 = at(Param::kInternalLeakage);
  const double kw2 = at(Param::kExternalLeakage);
  const double m = at(Param::kLoadMass);

  const double xp = x[kXp], vp = x[kVp], p1 = x[kP1], p2 = x[kP2], xs = x[kXs];
  const double v1 = at(Param::kDeadVolume1) + a1 * xp;
  const double v2 = at(Param::kDeadVolume2) + a2 * (stroke - xp);

  double q1, q2, dq1_dp1, dq1_dxs, dq2_dp2, dq2_dxs;
  if (xs >= 0.0) {
    dq1_dxs = kq * SignedRoot(ps - p1, peps);
    dq2_dxs = kq * SignedRoot(p2 - pt, peps);
    dq1_dp1 = -kq * xs * SignedRootSlope(ps - p1, peps);
    dq2_dp2 = kq * xs * SignedRootSlope(p2 - pt, peps);
  } else {
    dq1_dxs = kq * SignedRoot(p1 - pt, peps);
    dq2_dxs = kq * SignedRoot(ps - p2, peps);
    dq1_dp1 = kq * xs * SignedRootSlope(p1 - pt, peps);
    dq2_dp2 = -kq * xs * SignedRootSlope(ps - p2, peps);
  }
  q1 = dq1_dxs * xs;
  q2 = dq2_dxs * xs;
  const double qw1 = kw1 * (p1 - p2);
  const double qw2 = kw2 * p2;

  // Friction F_tc(v_p, p1, p2).
  const double seal_half = 0.5 * at(Param::kSealCoefficient) *
                           std::numbers::pi * at(Param::kBore) *
                           at(Param::kSealLength);
  const double vst = at(Param::kStribeckVelocity);
  const double veps = at(Param::kSmoothingVelocity);
  const double r = vp / vst;
  const double stribeck = at(Param::kStictionFriction) * std::exp(-r * r);
  const double f_dry =
      at(Param::kCoulombFriction) + stribeck + seal_half * (p1 + p2);
  const double th = std::tanh(vp / veps);
  const double dfr_dv = at(Param::kViscousFriction) +
                        stribeck * (-2.0 * r / vst) * th +
                        f_dry * (1.0 - th * th) / veps;
  const double dfr_dp = seal_half * th;

  // End-stop contact, the same branches as Derivatives.
  double dstop_dx = 0, dstop_dv = 0;
  const double kc = at(Param::kStopStiffness);
  const double cc = at(Param::kStopDamping);
  if (xp < 0.0) {
    if (-kc * xp - cc * vp > 0.0) dstop_dx = -kc, dstop_dv = -cc;
  } else if (xp > stroke) {
    if (-kc * (xp - stroke) - cc * vp < 0.0) dstop_dx = -kc, dstop_dv = -cc;
  }

  for (auto& row : *jac) row.fill(0.0);
  auto& j = *jac;
  j[kXp][kVp] = 1.0;

  j[kVp][kXp] = dstop_dx / m;
  j[kVp][kVp] = (-dfr_dv + dstop_dv) / m;
  j[kVp][kP1] = (a1 - dfr_dp) / m;
  j[kVp][kP2] = (-a2 - dfr_dp) / m;

  const double n1 = q1 - a1 * vp - qw1;
  j[kP1][kXp] = -e * a1 / (v1 * v1) * n1;
  j[kP1][kVp] = -e * a1 / v1;
  j[kP1][kP1] = e / v1 * (dq1_dp1 - kw1);
  j[kP1][kP2] = e / v1 * kw1;
  j[kP1][kXs] = e / v1 * dq1_dxs;

  const double n2 = -q2 + a2 * vp + qw1 - qw2;
  j[kP2][kXp] = e * a2 / (v2 * v2) * n2;
  j[kP2][kVp] = e * a2 / v2;
  j[kP2][kP1] = e / v2 * kw1;
  j[kP2][kP2] = e / v2 * (-dq2_dp2 - kw1 - kw2);
  j[kP2][kXs] = -e / v2 * dq2_dxs;

  j[kXs][kVs] = 1.0;
  const double ms = at(Param::kSpoolMass);
  j[kVs][kXs] = -at(Param::kSpringStiffness) / ms;
  j[kVs][kVs] = -at(Param::kSpoolDamping) / ms;
}

}  // namespace hsd
