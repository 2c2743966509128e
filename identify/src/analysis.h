// Uncertainty, identifiability and residual statistics at an estimate.
// Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_ANALYSIS_H_
#define HSD_IDENTIFY_SRC_ANALYSIS_H_

#include <vector>

#include "hsd/identify/identify.h"
#include "shooting_problem.h"

namespace hsd::internal {

// Fills summary->estimates (std, intervals, identifiable), correlation,
// covariance_ok, jacobian_rank, reduced_chi2, channels and the
// identifiability warnings for the estimate (theta, states).
void Analyze(const ShootingProblem& problem, const std::vector<double>& theta,
             const std::vector<double>& states, const IdentifyOptions& options,
             IdentifySummary* summary);

// What excitation helps determine p, for the warnings.
std::string ExcitationHint(Param p);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_ANALYSIS_H_
