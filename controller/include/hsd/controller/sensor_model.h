// The sensors of an emulated test rig: what turns the true state of the
// drive into the numbers a rig's logger writes. Each channel adds a bias and
// Gaussian noise, rounds to its quantisation step and clips to its range
// (an ADC's span). The noise comes from std::mt19937_64, whose output the
// C++ standard fixes, through a Box-Muller transform written here, so the
// same seed gives the same numbers with every standard library
// (std::normal_distribution is not specified exactly).
#ifndef HSD_CONTROLLER_SENSOR_MODEL_H_
#define HSD_CONTROLLER_SENSOR_MODEL_H_

#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <type_traits>
#include <utility>

#include "hsd/model/log.h"

namespace hsd {

// Standard normal numbers from one seeded engine. Each pair of engine
// outputs gives two numbers: u1 in (0, 1] and u2 in [0, 1) from their top
// 53 bits, then sqrt(-2 ln u1) (cos, sin)(2 pi u2).
class NormalSource {
 public:
  explicit NormalSource(std::uint64_t seed) : engine_(seed) {}
  double Next();

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// A uniform number in [0, 1) from the top 53 bits of one engine output.
double UniformFromBits(std::uint64_t bits);

// Seed of an independent stream: SplitMix64 of seed and the stream number,
// so that each sensor channel and the dropped-sample draw have their own
// stream and enabling one channel leaves the others' noise unchanged.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream);

// One sensor channel, in the channel's SI unit.
struct SensorChannel {
  // Standard deviation of the additive Gaussian noise [unit]; 0: none.
  double noise_std = 0;
  // Quantisation step [unit]: readings are rounded to the nearest multiple
  // of it; 0: none.
  double quantum = 0;
  // Constant offset added to every reading [unit].
  double bias = 0;
  // Range of the converter [unit]: readings are clipped to [min, max].
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  // Relative gain error [-]: the sensor reads (1 + gain) times the true
  // value (0.01: a 1 % high span); must exceed -1. Last, so that the
  // positional initialisers {noise, quantum, bias, min, max} keep meaning.
  double gain = 0;

  // False with the first bad field in *error ("noise_std must be ...").
  bool IsValid(std::string* error) const;

  // The reading for a true value and one standard normal number z:
  // clip(quantise((1 + gain) value + bias + noise_std z)).
  double Read(double value, double z) const;
};

// The member of record named after the channel c if c has a sensor (x_p,
// p1, p2, x_s, v_p, force, p_s), else nullptr: the one mapping of those
// channels onto the members of the sensors and of the rig's log.
template <typename Record>
auto* SensorMember(Record& record, Channel c) {
  using R = std::remove_const_t<Record>;
  static constexpr std::pair<Channel, decltype(&R::x_p)> kMembers[] = {
      {Channel::kXp, &R::x_p}, {Channel::kP1, &R::p1},
      {Channel::kP2, &R::p2},  {Channel::kXs, &R::x_s},
      {Channel::kVp, &R::v_p}, {Channel::kForce, &R::force},
      {Channel::kPs, &R::p_s}};
  decltype(&(record.*kMembers[0].second)) found = nullptr;
  for (const auto& [channel, member] : kMembers) {
    if (channel == c) found = &(record.*member);
  }
  return found;
}

// The sensors of the rig and its logger.
struct SensorOptions {
  // Logger sample rate [Hz]; the controller rate must be a whole multiple.
  double sample_rate = 1000.0;
  // Piston position encoder [m]: 2 um noise, 1 um steps.
  SensorChannel x_p{2e-6, 1e-6};
  // Chamber pressure transducers [Pa]: 0.2 bar noise, 12 bits over 0 to
  // 25 MPa (steps of 25e6 / 4095 Pa), clipped to that span.
  SensorChannel p1{2e4, 25e6 / 4095.0, 0, 0, 25e6};
  SensorChannel p2{2e4, 25e6 / 4095.0, 0, 0, 25e6};
  // Spool position (LVDT) [m]: no noise, 10 nm steps.
  SensorChannel x_s{0, 1e-8};
  // Piston velocity [m/s]: no noise, 1 um/s steps.
  SensorChannel v_p{0, 1e-6};
  // Load cell [N]: no noise, 0.1 N steps.
  SensorChannel force{0, 0.1};
  // Supply pressure transducer at the valve [Pa]: as p1 and p2.
  SensorChannel p_s{2e4, 25e6 / 4095.0, 0, 0, 25e6};
  // Probability that a logged row is missing (a dropped sample) [-].
  double drop_probability = 0;
  // Seed of every random stream of the sensors.
  std::uint64_t seed = 1;

  // The channel of a sensor; std::invalid_argument for t, u and x_ref,
  // which have no sensor (u is the applied voltage, x_ref the set point).
  const SensorChannel& channel(Channel c) const;
  SensorChannel& channel(Channel c);
  // True for the channels with a sensor: x_p, p1, p2, x_s, v_p, force, p_s.
  static bool HasSensor(Channel c);

  // False with the first bad field in *error, named like "p1.quantum".
  bool IsValid(std::string* error) const;
};

}  // namespace hsd

#endif  // HSD_CONTROLLER_SENSOR_MODEL_H_
