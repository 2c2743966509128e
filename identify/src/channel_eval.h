// What the shooting problem and the comparison need of an OutputChannel:
// whether a log has it, its measurement and its prediction. Internal to
// hsd_identify.
#ifndef HSD_IDENTIFY_SRC_CHANNEL_EVAL_H_
#define HSD_IDENTIFY_SRC_CHANNEL_EVAL_H_

#include <span>
#include <string>
#include <vector>

#include "hsd/identify/output_channel.h"

namespace hsd::internal {

// Each channel valid, no name twice, and x_p, p1 and p2 measured as states
// by channels that are not optional; else false with *error.
bool ValidChannels(std::span<const OutputChannel> channels, std::string* error);

// Does the log have every channel the measurement reads?
bool LogHas(const OutputChannel& channel, const Log& log);

// The measurement at every sample [SI]; the log must have the channel.
std::vector<double> Measure(const OutputChannel& channel, const Log& log);

// The prediction at one sample [SI], the sensor offset included.
double Predict(const OutputChannel& channel, const ModelOutput& x,
               const Parameters& p);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_CHANNEL_EVAL_H_
