#include "hsd/controller/pid.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using Tuning = GainSpec::Tuning;

// Columns as in the linearising family's table (model/src/parameters.cc).
// The search bounds span the loops the nominal drive can close: its
// velocity gain is about 0.08 m/s per V, so kp = 10 V/m is a 0.8 rad/s
// loop and 1e4 V/m lies far beyond the hydraulic natural frequency; kd
// damps on a linear scale from 0 (no derivative action).
const GainSpec kPidTable[] = {
    {"kp", "k_p", "proportional gain on the position error", "V/m", 200.0, 0,
     Bound::kInclusive, kInf, Bound::kNone, true, "this project",
     Tuning::kTuned, true, 10.0, 1e4},
    {"ki", "k_i", "integral gain on the position error", "V/(m s)", 0.0, 0,
     Bound::kInclusive, kInf, Bound::kNone, false, "off by default",
     Tuning::kIntegral, true, 1.0, 1e5},
    {"kd", "k_d", "derivative gain on the measured velocity", "V s/m", 0.0, 0,
     Bound::kInclusive, kInf, Bound::kNone, false, "off by default",
     Tuning::kTuned, false, 0.0, 20.0},
    {"u_max", "u_max", "output saturation", "V", 10.0, 0, Bound::kExclusive,
     kInf, Bound::kNone, false, "spool.max_voltage's default", Tuning::kFixed,
     false, 0, 0},
    {"sample_time", "T_s", "controller sample time (zero-order hold)", "s",
     1e-3, 1e-6, Bound::kInclusive, kInf, Bound::kNone, false,
     "docs/model.md default", Tuning::kFixed, false, 0, 0},
};
static_assert(std::size(kPidTable) == kNumPidGains);

constexpr double PidGains::*kFields[] = {&PidGains::kp, &PidGains::ki,
                                         &PidGains::kd, &PidGains::u_max,
                                         &PidGains::sample_time};
static_assert(std::size(kFields) == kNumPidGains);

std::unique_ptr<Controller> MakePid(const Parameters& /*model*/,
                                    const GainSet& gains) {
  return std::make_unique<PidController>(PidGains::FromGainSet(gains));
}

// A parameter file's [controller] table holds the linearising gains, so a
// PID design starts from the family's defaults.
GainSet PidStart(const Parameters& /*model*/) { return GainSet(PidFamily()); }

}  // namespace

std::span<const GainSpec> PidGainTable() { return kPidTable; }

const ControllerFamily& PidFamily() {
  static const ControllerFamily family{
      "pid",
      "the PID controller",
      kPidTable,
      kRowPidSampleTime,
      "# Gains of the PID position controller (hsd tune --controller pid).\n",
      &MakePid,
      &PidStart,
      "the pid controller's defaults",
      nullptr};
  return family;
}

bool PidGains::IsValid(std::string* error) const {
  for (std::size_t i = 0; i < kNumPidGains; ++i) {
    const GainSpec& s = kPidTable[i];
    if (!InRange(s, this->*kFields[i])) {
      // Every row's range is [0, inf) or (0, inf).
      if (error != nullptr) {
        *error = std::string(s.name) +
                 (s.min_kind == Bound::kInclusive ? " must be >= 0 ["
                                                  : " must be positive [") +
                 std::string(s.unit) + "]";
      }
      return false;
    }
  }
  return true;
}

PidGains PidGains::FromGainSet(const GainSet& gains) {
  gains.RequireFamily(PidFamily(), "PID");
  PidGains g;
  for (std::size_t i = 0; i < kNumPidGains; ++i) g.*kFields[i] = gains[i];
  return g;
}

GainSet PidGains::ToGainSet() const {
  std::vector<double> values;
  for (const auto field : kFields) values.push_back(this->*field);
  return GainSet(PidFamily(), std::move(values));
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
