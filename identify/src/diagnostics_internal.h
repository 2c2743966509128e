// What the parts of the mismatch diagnostics share. Internal to
// hsd_identify.
#ifndef HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_
#define HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_

#include <vector>

#include "hsd/identify/diagnostics.h"

namespace hsd::internal {

// 1 + 2 sum of the autocorrelations of e (mean removed, 0 where missing,
// n finite samples) over Sokal's window, at least 1 [samples].
double IntegratedAutocorrelationTime(const std::vector<double>& e, long n);

// The findings of a diagnosis whose statistics are computed, strongest
// first, one per cause.
std::vector<Finding> DiagnosticFindings(const MismatchDiagnostics& d,
                                        const DiagnosticsOptions& o);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_
