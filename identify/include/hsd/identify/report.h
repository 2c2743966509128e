// The outputs of an identification: the [identification] table appended to
// the calibrated parameter file, and report.json with everything else.
#ifndef HSD_IDENTIFY_REPORT_H_
#define HSD_IDENTIFY_REPORT_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/identify/identify.h"

namespace hsd {

// Where the result came from.
struct IdentificationProvenance {
  std::string data_file;    // the log as given
  std::string data_sha256;  // SHA-256 of its bytes
  std::string start_file;   // the start parameter file ("" = built in)
  std::string date;         // UTC, ISO 8601 ("2024-05-01T12:00:00Z")
  std::string version;      // toolkit version (HSD_VERSION)
  // A fit over several logs: the SHA-256 of each log of summary.logs.
  std::vector<std::string> log_sha256;
};

// The current UTC time as ISO 8601 with seconds.
std::string UtcNow();

// The toolkit version this library was built as (HSD_VERSION).
std::string ToolkitVersion();

// TOML for FormatOptions::extra_toml: an [identification] table with the
// run (data hash, samples, cost, iterations, termination, wall time,
// version, date, noise levels, warnings) and one sub-table per fitted
// parameter, [identification.parameters."KEY"], with estimate, std, the 95 %
// interval and whether the data determine it.
std::string FormatIdentificationToml(const IdentifySummary& summary,
                                     const IdentifyOptions& options,
                                     const IdentificationProvenance& source);

// report.json: the same plus the correlation matrix, per-channel residual
// statistics and fit %, the multistart spread, notes and counters; for a
// fit over several logs also per_log (the keys fitted per log) and logs
// (each log's file, hash, residual statistics and per-log estimates).
nlohmann::json IdentificationReportJson(const IdentifySummary& summary,
                                        const IdentifyOptions& options,
                                        const IdentificationProvenance& source);

}  // namespace hsd

#endif  // HSD_IDENTIFY_REPORT_H_
