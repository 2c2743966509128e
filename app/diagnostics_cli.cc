#include "diagnostics_cli.h"

#include <string>

#include "cli_common.h"
#include "interrupt.h"

namespace hsd::app {

void PrintDiagnostics(std::string_view command, const MismatchDiagnostics& d,
                      bool quiet, std::string_view prefix) {
  if (!quiet) PrintToStderr(d.BriefReport());
  for (const Finding& f : d.findings) {
    PrintWarning(command, std::string(prefix) + f.Message());
  }
}

}  // namespace hsd::app
