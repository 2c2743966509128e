// Small pieces shared by the hsd subcommands: the exit codes, error
// reporting and output writing. No physics or numerics live here.
#ifndef HSD_APP_CLI_COMMON_H_
#define HSD_APP_CLI_COMMON_H_

#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/parameters.h"

namespace hsd::app {

// Exit codes of every subcommand.
enum ExitCode : int {
  kExitOk = 0,
  kExitRunFailed = 1,  // a solver or fit did not succeed
  kExitBadInput = 2,   // bad arguments or input files
};

// Prints "hsd <command>: error: <message>" on stderr.
void PrintError(std::string_view command, std::string_view message);
void PrintWarning(std::string_view command, std::string_view message);

// Loads a parameter file (or the built-in nominal set when path is empty)
// and applies --set KEY=VALUE overrides. Throws on bad input.
Parameters LoadParameters(const std::string& path,
                          const std::vector<std::string>& overrides);

}  // namespace hsd::app

#endif  // HSD_APP_CLI_COMMON_H_
