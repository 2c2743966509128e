#include "hsd/controller/pid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hsd {

bool PidGains::IsValid(std::string* error) const {
  auto fail = [&](const char* msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  if (!std::isfinite(kp) || kp < 0) return fail("kp must be >= 0 [V/m]");
  if (!std::isfinite(ki) || ki < 0) return fail("ki must be >= 0 [V/(m s)]");
  if (!std::isfinite(kd) || kd < 0) return fail("kd must be >= 0 [V s/m]");
  if (!(u_max > 0) || !std::isfinite(u_max)) {
    return fail("u_max must be positive [V]");
  }
  if (!(sample_time > 0) || !std::isfinite(sample_time)) {
    return fail("sample_time must be positive [s]");
  }
  return true;
}

PidController::PidController(const PidGains& gains) : gains_(gains) {
  std::string error;
  if (!gains_.IsValid(&error)) {
    throw std::invalid_argument("invalid PID gains: " + error);
  }
}

void PidController::Reset() {
  integral_ = 0;
  saturated_ = false;
}

double PidController::Update(double /*t*/, const State& x, double x_ref) {
  const double e = x_ref - x[kXp];
  const double raw = gains_.kp * e + gains_.ki * integral_ - gains_.kd * x[kVp];
  const double u = std::clamp(raw, -gains_.u_max, gains_.u_max);
  saturated_ = u != raw;
  // Anti-windup: integrate only while the output is not clamped.
  if (!saturated_) integral_ += e * gains_.sample_time;
  return u;
}

}  // namespace hsd
