// Small pieces shared by the hsd subcommands: the exit codes and the one
// mapping of exceptions onto them, error reporting, the options every
// command spells alike (--params/--set, --column/--separator, --threads,
// --rtol, --quiet), and the up-front check of the output paths. No physics
// or numerics live here.
#ifndef HSD_APP_CLI_COMMON_H_
#define HSD_APP_CLI_COMMON_H_

#include <CLI/CLI.hpp>
#include <exception>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/input_error.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd::app {

// Exit codes of every subcommand.
enum ExitCode : int {
  kExitOk = 0,
  kExitRunFailed = 1,  // a solver or fit did not succeed
  kExitBadInput = 2,   // bad arguments or input files; nothing written
  // hsd calibrate's verdict "not to be used": a calibration that ran but
  // whose result must not be trusted (its files are written).
  kExitNotToBeUsed = 3,
};

// The one mapping of a failure onto an exit code: InputError and
// std::invalid_argument (the libraries' option checks), and CLI11's parse
// errors, are bad input (2); anything else is a run that failed (1).
int ExitCodeFor(const std::exception& e);

// "\nExit codes: 0 ok, 1 <failed>, 2 bad input (...).\n" for a help footer;
// failed says what exit code 1 means for the command, not_to_be_used (when
// not empty) what 3 means.
std::string ExitCodesHelp(std::string_view failed,
                          std::string_view not_to_be_used = {});

// Prints "hsd <command>: error: <message>" on stderr.
void PrintError(std::string_view command, std::string_view message);
void PrintWarning(std::string_view command, std::string_view message);
// "hsd <command>: note: <message>": information that asks for no action
// (warnings are kept for what the user should act on).
void PrintNote(std::string_view command, std::string_view message);

// Ends a command with code once its failure is reported: thrown by
// RunStage, caught by RunCommand. Not an std::exception, so that no handler
// of a stage's own takes it for a failure of that stage.
struct CommandExit {
  int code;
};

// What a failed RunStage ends the command with: ExitCodeFor the exception.
inline constexpr int kExitForException = -1;

// Runs one stage of a command (reading its inputs, the run, writing its
// outputs). A stage that throws is reported by PrintError and ends the
// command with on_failure (kExitForException: ExitCodeFor the exception),
// by throwing CommandExit.
void RunStage(std::string_view command, int on_failure,
              const std::function<void()>& stage);

// The output stage of one file: writes text() to path atomically, nothing
// for an empty path. A failure of text or of the write is reported and
// ends the command with kExitRunFailed.
void WriteOutput(std::string_view command, const std::string& path,
                 const std::function<std::string()>& text);
void WriteOutput(std::string_view command, const std::string& path,
                 std::string_view text);

// Reports a run that did not succeed (PrintError) and gives kExitRunFailed.
int RunFailed(std::string_view command, std::string_view message);

// Runs a command's body and gives its exit code: the body's own, the one a
// stage ended it with (CommandExit), or for an exception it lets through,
// ExitCodeFor that exception after PrintError.
int RunCommand(std::string_view command, const std::function<int()>& body);

// Loads a parameter file (or the built-in nominal set when path is empty)
// and applies --set KEY=VALUE overrides. Throws on bad input.
Parameters LoadParameters(const std::string& path,
                          const std::vector<std::string>& overrides);

// The options of AddParamsOptions: the parameter set a command starts from.
struct ParamsCli {
  std::string file;                    // --params; "": the nominal set
  std::vector<std::string> overrides;  // --set KEY=VALUE (repeatable)
};

// The set of --params with --set applied. Throws on bad input.
Parameters LoadParameters(const ParamsCli& params);

// A figure in a table: "%.4g", "n/a" for NaN, "not settled" for +inf.
std::string Figure(double v);

// The options of AddLogFormatOptions: how a log file is laid out.
struct LogFormatCli {
  std::vector<std::string> columns;   // --column CHANNEL=COLUMN[:UNIT[:MODS]]
  std::string separator;              // --separator; "" = detect
  int skip_lines = -1;                // --skip-lines; -1 = detect a preamble
  std::vector<std::string> windows;   // --window T0:T1
  std::vector<std::string> excludes;  // --exclude T0:T1 (repeatable)
  bool drop_missing = false;          // --drop-missing
};

// The log reading options of a LogFormatCli. Throws std::invalid_argument
// for a bad value.
LogReadOptions MakeLogReadOptions(const LogFormatCli& format);

// --- Options every command spells alike ---------------------------------

// An option naming an input file, which must exist.
template <typename T>
CLI::Option* AddInputFileOption(CLI::App* sub, const std::string& name,
                                T* value, const std::string& help) {
  return sub->add_option(name, *value, help)->check(CLI::ExistingFile);
}

// An option whose --help shows its default, the current *value.
template <typename T>
CLI::Option* AddDefaultedOption(CLI::App* sub, const std::string& name,
                                T* value, const std::string& help) {
  return sub->add_option(name, *value, help)->capture_default_str();
}

// --params FILE (what: "Start parameter file", ...) and, when
// overrides is not null, --set KEY=VALUE (repeatable).
void AddParamsOptions(CLI::App* sub, std::string* params,
                      std::vector<std::string>* overrides,
                      const std::string& what);
void AddParamsOptions(CLI::App* sub, ParamsCli* params,
                      const std::string& what);

// --column, --separator, --skip-lines, --window, --exclude and
// --drop-missing for the log given by log_flag ("--data", "--input", "both
// logs").
void AddLogFormatOptions(CLI::App* sub, LogFormatCli* format,
                         const std::string& log_flag);

// The default of every --threads: the available cores
// (std::thread::hardware_concurrency, at least 1).
int DefaultThreads();
// --threads N (what: what runs in parallel); 0 also means DefaultThreads().
void AddThreadsOption(CLI::App* sub, int* threads, const std::string& what);

// --rtol R: the relative tolerance of CVODES for what, its default the
// current *rtol and why that default.
void AddRtolOption(CLI::App* sub, double* rtol, const std::string& what,
                   const std::string& why);

// --quiet (what: what it silences).
void AddQuietOption(CLI::App* sub, bool* quiet, const std::string& what);

// --fit-end-stops: fit the samples within distance [m] of an end of the
// stroke (IdentifyOptions::fit_end_stops); what: what leaves them out
// otherwise.
void AddFitEndStopsOption(CLI::App* sub, bool* fit, double distance,
                          const std::string& what);

// Validators whose messages stay readable ("must be a positive number, got
// 0") where CLI11's print the double range in 300 digits.
const CLI::Validator& PositiveNumber();
const CLI::Validator& NonNegativeNumber();
// A whole number in [lo, hi].
CLI::Validator WholeNumberIn(long long lo, long long hi);

// --- Output paths --------------------------------------------------------

// The inputs and outputs of one command, checked once before any work: no
// output may resolve (after symlinks and "..", or as a hard link) to an
// input or to another output, and every output's folder must exist and be
// writable. Empty paths are skipped.
class OutputPlan {
 public:
  struct Path {
    std::string flag;  // "--out"
    std::string path;  // "" is skipped
  };
  // The plan of these inputs and outputs, checked (throws as Check does).
  static void Check(std::initializer_list<Path> inputs,
                    std::initializer_list<Path> outputs);

  void Input(std::string flag, std::string path);
  void Output(std::string flag, std::string path);
  // A folder the command fills (created when missing): no input may lie in
  // it, and its nearest existing ancestor must be a writable folder.
  void OutputFolder(std::string flag, std::string path);

  // Throws InputError naming both paths, e.g. "--out 'run.csv' is the same
  // file as --data 'run.csv'; nothing was written".
  void Check() const;

 private:
  struct Entry {
    std::string flag;
    std::string path;
  };
  std::vector<Entry> inputs_, outputs_, folders_;
};

}  // namespace hsd::app

#endif  // HSD_APP_CLI_COMMON_H_
