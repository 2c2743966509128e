#include "hsd/controller/sensor_model.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "hsd/model/internal/text.h"
#include "hsd/model/internal/validation.h"

namespace hsd {
namespace {

// Numbers in messages: six significant digits, "0.005" rather than
// "5e-3".
constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

}  // namespace

double UniformFromBits(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1p-53;
}

double NormalSource::Next() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // u1 is kept off 0 so that the logarithm is finite.
  const double u1 = static_cast<double>((engine_() >> 11) + 1) * 0x1p-53;
  const double u2 = UniformFromBits(engine_());
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(angle);
  has_spare_ = true;
  return r * std::cos(angle);
}

std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  // SplitMix64 (Steele, Lea and Flood 2014) of the combined value: nearby
  // seeds and streams give unrelated engine seeds.
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

bool SensorChannel::IsValid(std::string* error) const {
  const auto fail = internal::FailInto(error);
  if (!(noise_std >= 0) || !std::isfinite(noise_std)) {
    return fail("noise_std must be a finite number >= 0, got " +
                Num(noise_std));
  }
  if (!(quantum >= 0) || !std::isfinite(quantum)) {
    return fail("quantum must be a finite number >= 0, got " + Num(quantum));
  }
  if (!std::isfinite(bias)) {
    return fail("bias must be a finite number, got " + Num(bias));
  }
  if (!(gain > -1) || !std::isfinite(gain)) {
    return fail("gain must be a finite number > -1, got " + Num(gain));
  }
  if (std::isnan(min) || std::isnan(max) || !(min < max)) {
    return fail("the range needs min < max, got [" + Num(min) + ", " +
                Num(max) + "]");
  }
  return true;
}

double SensorChannel::Read(double value, double z) const {
  // (1 + 0) * value is value exactly, so a channel without a gain error
  // reads as before.
  double v = (1.0 + gain) * value + bias + noise_std * z;
  // Rounding half away from zero (std::round) is exact and the same on
  // every platform.
  if (quantum > 0) v = quantum * std::round(v / quantum);
  return std::clamp(v, min, max);
}

bool SensorOptions::HasSensor(Channel c) {
  const SensorOptions none;
  return SensorMember(none, c) != nullptr;
}

const SensorChannel& SensorOptions::channel(Channel c) const {
  if (const SensorChannel* s = SensorMember(*this, c)) return *s;
  throw std::invalid_argument("channel '" + std::string(Spec(c).name) +
                              "' has no sensor");
}

SensorChannel& SensorOptions::channel(Channel c) {
  return const_cast<SensorChannel&>(
      static_cast<const SensorOptions&>(*this).channel(c));
}

bool SensorOptions::IsValid(std::string* error) const {
  const auto fail = internal::FailInto(error);
  if (!(sample_rate > 0) || !std::isfinite(sample_rate)) {
    return fail("sample_rate must be a positive number of Hz, got " +
                Num(sample_rate));
  }
  if (!(drop_probability >= 0 && drop_probability < 1)) {
    return fail("drop_probability must lie in [0, 1), got " +
                Num(drop_probability));
  }
  for (const ChannelSpec& spec : ChannelTable()) {
    if (!HasSensor(spec.id)) continue;
    std::string what;
    if (!channel(spec.id).IsValid(&what)) {
      return fail(std::string(spec.name) + "." + what);
    }
  }
  return true;
}

}  // namespace hsd
