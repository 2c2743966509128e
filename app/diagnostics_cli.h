// How the commands show the mismatch diagnostics of a fit or a comparison
// on stderr.
#ifndef HSD_APP_DIAGNOSTICS_CLI_H_
#define HSD_APP_DIAGNOSTICS_CLI_H_

#include <string_view>

#include "hsd/identify/diagnostics.h"

namespace hsd::app {

// Each finding as "hsd <command>: warning: <message>" (prefix, when not
// empty, says which set it is about); unless quiet, the per-channel lines of
// the diagnosis before them.
void PrintDiagnostics(std::string_view command, const MismatchDiagnostics& d,
                      bool quiet, std::string_view prefix = "");

}  // namespace hsd::app

#endif  // HSD_APP_DIAGNOSTICS_CLI_H_
