// The machine-readable report of a comparison (hsd compare --report, the
// Python module's compare): per parameter set and mode the per-channel fit
// % and RMS error, and the segment run's mismatch diagnostics, laid out
// like identify's report.json.
#ifndef HSD_IDENTIFY_COMPARE_REPORT_H_
#define HSD_IDENTIFY_COMPARE_REPORT_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/identify/compare.h"

namespace hsd {

// labels name the sets (their files), one per result.runs entry; data_file
// is the log as given. A fit % of -inf (a constant channel) is null.
nlohmann::json CompareReportJson(const CompareResult& result,
                                 const std::vector<std::string>& labels,
                                 const CompareOptions& options,
                                 const std::string& data_file);

}  // namespace hsd

#endif  // HSD_IDENTIFY_COMPARE_REPORT_H_
