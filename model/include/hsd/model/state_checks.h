// Physically impossible states of the drive (docs/model.md section 7). The
// model has no cavitation, no empty chamber and no flow beyond the valve's,
// so a state with any of them is outside what it describes, whatever the
// solver says:
//   - an absolute chamber pressure below zero, p_i + p_atm < 0 with
//     p_atm = 101325 Pa (cavitation: oil cannot be under tension);
//   - a chamber volume at or below zero, V01 + A1 x_p or
//     V02 + A2 (L - x_p);
//   - |p_i| above kPressureMultiple times the supply pressure;
//   - |v_p| above kSpeedMultiple times the no-load speed of the open valve,
//     v_max = K_q x_s,max sqrt(p_s - p_T) / A2, with x_s,max the spool's
//     static travel at full voltage (k_F u_max / k_s).
// The simulator and identification call these; each finding names the
// quantity and its figure.
#ifndef HSD_MODEL_STATE_CHECKS_H_
#define HSD_MODEL_STATE_CHECKS_H_

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "hsd/model/drive_model.h"
#include "hsd/model/parameters.h"

namespace hsd {

inline constexpr double kAtmosphericPressure = 101325;  // [Pa]
// A pressure beyond 3 p_s has no source in the circuit (pressure relief
// keeps a real one near p_s); a speed beyond 10 v_max cannot be fed by
// the valve.
inline constexpr double kPressureMultiple = 3;
inline constexpr double kSpeedMultiple = 10;

// The no-load speed of the fully open valve [m/s] (see above).
inline double NoLoadSpeed(const Parameters& p) {
  const double kq = p[Param::kDischargeCoefficient] * std::numbers::pi *
                    p[Param::kSpoolDiameter] *
                    std::sqrt(2.0 / p[Param::kDensity]);
  const double xs_max =
      p[Param::kForceGain] * p[Param::kMaxVoltage] / p[Param::kSpringStiffness];
  const double dp =
      std::max(0.0, p[Param::kSupplyPressure] - p[Param::kTankPressure]);
  return kq * xs_max * std::sqrt(dp) /
         (p[Param::kPistonArea] * p[Param::kAreaRatio]);
}

// Empty when the hydraulic states x_p, v_p, p1, p2 (x[kXp..kP2]) are
// possible, else what is impossible, e.g. "cavitation: p1 = -2.5e+06 Pa
// gauge, below -101325 Pa (absolute pressure below zero)".
inline std::string ImpossibleState(const Parameters& p, const double* x) {
  char buf[200];
  const double ps = p[Param::kSupplyPressure];
  for (int i : {kP1, kP2}) {
    const char* name = i == kP1 ? "p1" : "p2";
    if (x[i] + kAtmosphericPressure < 0) {
      std::snprintf(buf, sizeof buf,
                    "cavitation: %s = %.4g Pa gauge, below -%.6g Pa "
                    "(absolute pressure below zero)",
                    name, x[i], kAtmosphericPressure);
      return buf;
    }
    if (std::abs(x[i]) > kPressureMultiple * ps) {
      std::snprintf(buf, sizeof buf,
                    "%s = %.4g Pa, beyond %g times the supply pressure "
                    "%.4g Pa",
                    name, x[i], kPressureMultiple, ps);
      return buf;
    }
  }
  const double a1 = p[Param::kPistonArea];
  const double v1 = p[Param::kDeadVolume1] + a1 * x[kXp];
  const double v2 = p[Param::kDeadVolume2] +
                    a1 * p[Param::kAreaRatio] * (p[Param::kStroke] - x[kXp]);
  if (v1 <= 0 || v2 <= 0) {
    std::snprintf(buf, sizeof buf,
                  "the %s chamber volume is %.4g m^3 (at or below zero) at "
                  "x_p = %.6g m",
                  v1 <= 0 ? "cap-side" : "rod-side", v1 <= 0 ? v1 : v2, x[kXp]);
    return buf;
  }
  const double v_max = NoLoadSpeed(p);
  if (std::abs(x[kVp]) > kSpeedMultiple * v_max) {
    std::snprintf(buf, sizeof buf,
                  "v_p = %.4g m/s, beyond %g times the valve's no-load "
                  "speed %.4g m/s",
                  x[kVp], kSpeedMultiple, v_max);
    return buf;
  }
  return "";
}

}  // namespace hsd

#endif  // HSD_MODEL_STATE_CHECKS_H_
