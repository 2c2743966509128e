// The measured channels that identification fits and comparison compares,
// as data: one OutputChannel per channel says what it is called, its unit,
// its noise level, what of the log it reads and how the model predicts it
// from the state. DefaultOutputChannels() is the table of the toolkit's
// channels; a new channel (a supply pressure, a differential pressure, a
// load cell) is one more entry there or in IdentifyOptions::channels.
#ifndef HSD_IDENTIFY_OUTPUT_CHANNEL_H_
#define HSD_IDENTIFY_OUTPUT_CHANNEL_H_

#include <array>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/log.h"
#include "hsd/model/parameters.h"
#include "hsd/model/units.h"

namespace hsd {

// The model at one sample as the channels see it, in StateIndex order:
// x_p, v_p, p1, p2 (the integrated hydraulic states) and x_s (the spool
// trajectory, which no unknown moves) [m, m/s, Pa, Pa, m].
using ModelOutput = std::array<double, 5>;

struct OutputChannel {
  // Name in reports, --noise and compare's CSV ("x_p").
  std::string name;
  // Its unit is SiUnit(kind).
  QuantityKind kind = QuantityKind::kDimensionless;
  // Log channels the measurement reads; the first when measure is empty.
  std::vector<Channel> reads;
  // true: used only when the log has every channel of reads; false: a log
  // without one is an input error.
  bool optional = false;
  // Noise standard deviation [SI unit]; 0: EstimateNoiseSigma of the
  // measurement, at least sigma_floor.
  double noise_sigma = 0;
  // Smallest estimated sigma [SI unit]: a constant channel has no
  // measurable noise, and a zero would divide its residuals by zero.
  double sigma_floor = 1e-10;
  // The entry of ModelOutput that is the prediction (kXp ... kXs), or -1:
  // predict gives it.
  int state = -1;
  // The measurement at every sample (NaN where missing) from the log; empty:
  // the values of reads[0].
  std::function<std::vector<double>(const Log& log)> measure;
  // The prediction at one sample from the model output and the parameter
  // set; when gradient is not nullptr, it receives d prediction / d (x_p,
  // v_p, p1, p2) (4 values). Used when state is -1.
  std::function<double(const ModelOutput& x, const Parameters& p,
                       double* gradient)>
      predict;
  // Parameters that predict reads: they must not be fitted (the residual
  // Jacobian has no term for them).
  std::vector<Param> depends_on;
  // The sensor's offset (docs/model.md section 8): the logged value is the
  // prediction plus this parameter, which may be fitted; it never enters the
  // plant. nullopt: no offset.
  std::optional<Param> offset;

  // false with the reason in *error for an empty name or reads, a negative
  // or non-finite noise_sigma, a sigma_floor that is not positive, a state
  // out of range, or state -1 without predict.
  bool IsValid(std::string* error) const;
};

// The toolkit's channels, in residual order: x_p, p1, p2 (with the offsets
// sensor.p1_offset, sensor.p2_offset) and, when the log has it, x_s.
std::vector<OutputChannel> DefaultOutputChannels();

// The channel named name, or nullptr.
OutputChannel* FindOutputChannel(std::span<OutputChannel> channels,
                                 std::string_view name);

}  // namespace hsd

#endif  // HSD_IDENTIFY_OUTPUT_CHANNEL_H_
