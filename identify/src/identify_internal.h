// The fit of a built shooting problem, shared by the one-log Identify and
// the several-log one (identify_logs.cc). Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_IDENTIFY_INTERNAL_H_
#define HSD_IDENTIFY_SRC_IDENTIFY_INTERNAL_H_

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "hsd/identify/identify.h"
#include "shooting_problem.h"

namespace hsd::internal {

// The mismatch diagnostics at the best start's theta and segment states.
using DiagnoseAt = std::function<MismatchDiagnostics(
    const std::vector<double>& theta, const std::vector<double>& states)>;

// The memory check, the starts (free: the problem's free list, for the
// Latin hypercube), the best one analysed and diagnosed, and the
// summary's warnings, added to summary (its notes and start set kept).
IdentifySummary SolveProblem(const ShootingProblem& problem,
                             const std::vector<FreeParameter>& free,
                             const IdentifyOptions& options,
                             IdentifySummary summary,
                             std::chrono::steady_clock::time_point t0,
                             const DiagnoseAt& diagnose);

// "KEY = VALUE UNIT  (std S UNIT, 95 % [LO, HI] UNIT)" and its flags, as
// IdentifySummary::BriefReport lists the estimates.
std::string EstimateLine(const ParameterEstimate& e);

// BriefReport's lines on each log of a fit over several logs: samples,
// each channel's noise sigma, RMS residual and fit %, and its per-log
// estimates.
std::string LogsReport(const IdentifySummary& summary);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_IDENTIFY_INTERNAL_H_
