// What the parts of the mismatch diagnostics share. Internal to
// hsd_identify.
#ifndef HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_
#define HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_

#include <vector>

#include "hsd/identify/diagnostics.h"
#include "hsd/model/log.h"

namespace hsd::internal {

class ShootingProblem;

// The diagnosis of the shooting trajectory at theta (nullptr: the
// problem's start set) and the segment start states; a failed simulation
// or invalid options give ok = false with the reason, never a throw.
MismatchDiagnostics DiagnoseShooting(const ShootingProblem& problem,
                                     const double* theta, const double* states,
                                     const Log& log,
                                     const DiagnosticsOptions& options);

// 1 + 2 sum of the autocorrelations of e (mean removed, 0 where missing,
// n finite samples) over Sokal's window, at least 1 [samples].
double IntegratedAutocorrelationTime(const std::vector<double>& e, long n);

// The findings of a diagnosis whose statistics are computed, strongest
// first, one per cause.
std::vector<Finding> DiagnosticFindings(const MismatchDiagnostics& d,
                                        const DiagnosticsOptions& o);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_
