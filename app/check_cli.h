// The log checks of hsd check, as the first step of identify, compare and
// calibrate: a log the checks find an error in is refused before any fit.
#ifndef HSD_APP_CHECK_CLI_H_
#define HSD_APP_CHECK_CLI_H_

#include <vector>

#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd::app {

// Runs CheckLog (hsd/identify/log_check.h) on log against params, summarising
// the excitation of free (empty: the default free set). Throws InputError
// "LOG: TOPIC: MESSAGE (hsd check --data LOG reports every check)" for the
// first error found, all errors joined by "; ".
void RequireLogPassesChecks(const Log& log, const Parameters& params,
                            const std::vector<Param>& free = {});

}  // namespace hsd::app

#endif  // HSD_APP_CHECK_CLI_H_
