// gains.toml: the gains of one controller family, and how they were tuned.
// The [controller] keys are the family's GainSpec rows (controller.h), so
// their units, ranges and defaults are the rows'. For the linearising
// family (the default):
//
//   [controller]            # a0, a1, a2, k_s required; k_i, sample_time
//   a0 = 0.0                # and g_min optional (their row defaults)
//   a1 = 26243.1
//   a2 = 20.6
//   k_s = 446190.0
//   [tuning]                # written by hsd tune; ignored when loading,
//   model_file = "..."      # except model_sha256
//   model_sha256 = "..."
//   ...                     # cost, NLopt algorithms and result codes
//   [tuning.requirements]   # the req.toml keys the gains were tuned for
//   [[tuning.achieved]]     # the figures per mass
//
// A PID gains file holds kp (required), ki, kd, u_max and sample_time.
#ifndef HSD_CONTROLLER_GAINS_FILE_H_
#define HSD_CONTROLLER_GAINS_FILE_H_

#include <string>
#include <string_view>
#include <vector>

#include "hsd/controller/controller.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/tuner.h"

namespace hsd {

// What a gains file says besides the gains.
struct GainsFileInfo {
  bool has_tuning = false;   // a [tuning] table is present
  std::string model_sha256;  // its model_sha256, "" when absent
  std::string model_file;    // its model_file, "" when absent
};

// Reads a gains file of family. Throws ParamFileError
// (std::invalid_argument) naming the file, line and key: "FILE: missing
// required gain 'controller.a1'", "FILE:LINE: unknown gain 'controller.ks'
// (did you mean 'controller.k_s'?)", "FILE:LINE: 'controller.kp' is a gain
// of the pid controller, not of the linearizing one", "FILE:LINE:
// 'controller.a1' must be a number, not a string", "FILE:LINE:
// 'controller.a1' = -5 is outside its allowed range (0, inf) [1/s^2]", an
// unknown table, a file that is not TOML.
GainSet LoadGainsFile(const std::string& path, const ControllerFamily& family,
                      GainsFileInfo* info = nullptr);
GainSet ParseGainsToml(std::string_view text, const std::string& source_name,
                       const ControllerFamily& family,
                       GainsFileInfo* info = nullptr);
// The same for the linearising family.
LinearizingGains LoadGainsFile(const std::string& path,
                               GainsFileInfo* info = nullptr);
LinearizingGains ParseGainsToml(std::string_view text,
                                const std::string& source_name,
                                GainsFileInfo* info = nullptr);

// What hsd tune records in [tuning].
struct GainsRecord {
  std::string model_file;    // as given on the command line
  std::string model_sha256;  // Sha256File(model_file)
  Requirements requirements;
  std::vector<std::string> references;  // the reference set used
  TunerOptions options;                 // budgets and algorithms
  TuneSummary summary;
};

// The file text: the family's header, [controller] with numbers that read
// back bit for bit, then [tuning] when record is not null.
std::string FormatGainsToml(const GainSet& gains, const GainsRecord* record);
std::string FormatGainsToml(const LinearizingGains& gains,
                            const GainsRecord* record);

// Writes FormatGainsToml atomically; throws std::runtime_error naming the
// path when it cannot be written.
void SaveGainsFile(const std::string& path, const GainSet& gains,
                   const GainsRecord* record);
void SaveGainsFile(const std::string& path, const LinearizingGains& gains,
                   const GainsRecord* record);

}  // namespace hsd

#endif  // HSD_CONTROLLER_GAINS_FILE_H_
