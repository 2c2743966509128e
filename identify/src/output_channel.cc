// The table of the toolkit's output channels and what every channel needs
// to be fitted: its measurement from the log and its model prediction.
#include "hsd/identify/output_channel.h"

#include <cmath>

#include "channel_eval.h"
#include "hsd/model/drive_model.h"

namespace hsd {
namespace {

// A channel that is one entry of the model output and one log channel.
OutputChannel Direct(Channel c, int state, bool optional, double floor,
                     std::optional<Param> offset = std::nullopt) {
  OutputChannel ch;
  ch.name = std::string(Spec(c).name);
  ch.kind = Spec(c).kind;
  ch.reads = {c};
  ch.optional = optional;
  ch.sigma_floor = floor;
  ch.state = state;
  ch.offset = offset;
  return ch;
}

}  // namespace

bool OutputChannel::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "output channel '" + name + "': " + message;
    return false;
  };
  if (name.empty()) return fail("the name is empty");
  if (reads.empty()) return fail("it reads no log channel");
  if (!(noise_sigma >= 0) || !std::isfinite(noise_sigma)) {
    return fail("noise_sigma must be >= 0 (0: estimate)");
  }
  if (!(sigma_floor > 0) || !std::isfinite(sigma_floor)) {
    return fail("sigma_floor must be positive");
  }
  if (state < -1 || state > kXs) {
    return fail("state " + std::to_string(state) + " is not -1 or " +
                "a state index 0 .. " + std::to_string(kXs));
  }
  if (state == -1 && !predict) return fail("state -1 needs predict");
  return true;
}

std::vector<OutputChannel> DefaultOutputChannels() {
  // One pascal, one tenth of a micrometre: far below what a rig resolves.
  return {Direct(Channel::kXp, kXp, false, 1e-10),
          Direct(Channel::kP1, kP1, false, 1.0, Param::kSensorP1Offset),
          Direct(Channel::kP2, kP2, false, 1.0, Param::kSensorP2Offset),
          Direct(Channel::kXs, kXs, true, 1e-10)};
}

OutputChannel* FindOutputChannel(std::span<OutputChannel> channels,
                                 std::string_view name) {
  for (OutputChannel& c : channels) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

namespace internal {

bool LogHas(const OutputChannel& channel, const Log& log) {
  for (const Channel c : channel.reads) {
    if (!log.has(c)) return false;
  }
  return true;
}

bool ValidChannels(std::span<const OutputChannel> channels,
                   std::string* error) {
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const OutputChannel& c = channels[i];
    if (!c.IsValid(error)) return false;
    for (std::size_t j = 0; j < i; ++j) {
      if (channels[j].name == c.name) {
        if (error != nullptr) {
          *error = "output channel '" + c.name + "' is listed twice";
        }
        return false;
      }
    }
  }
  // Their noise scales the segment states (ShootingProblem).
  for (const int state : {kXp, kP1, kP2}) {
    bool measured = false;
    for (const OutputChannel& c : channels) {
      measured = measured || (c.state == state && !c.optional);
    }
    if (!measured) {
      if (error != nullptr) {
        *error =
            "the output channels must measure x_p, p1 and p2 as states "
            "(state 0, 2 and 3, not optional)";
      }
      return false;
    }
  }
  return true;
}

std::vector<double> Measure(const OutputChannel& channel, const Log& log) {
  return channel.measure ? channel.measure(log) : log.get(channel.reads[0]);
}

double Predict(const OutputChannel& channel, const ModelOutput& x,
               const Parameters& p) {
  const double model = channel.state >= 0
                           ? x[static_cast<std::size_t>(channel.state)]
                           : channel.predict(x, p, nullptr);
  return channel.offset ? model + p[*channel.offset] : model;
}

}  // namespace internal
}  // namespace hsd
