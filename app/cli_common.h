// Small pieces shared by the hsd subcommands: the exit codes, error
// reporting and output writing. No physics or numerics live here.
#ifndef HSD_APP_CLI_COMMON_H_
#define HSD_APP_CLI_COMMON_H_

#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/log.h"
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

// A figure in a table: "%.4g", "n/a" for NaN, "not settled" for +inf.
std::string Figure(double v);

// The log reading options of --column CHANNEL=COLUMN[:UNIT] and
// --separator ("" = detect). Throws std::invalid_argument for a bad value.
LogReadOptions MakeLogReadOptions(const std::vector<std::string>& columns,
                                  const std::string& separator);

}  // namespace hsd::app

#endif  // HSD_APP_CLI_COMMON_H_
