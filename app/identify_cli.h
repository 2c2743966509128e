// The fit options shared by hsd identify and hsd calibrate: one definition
// of the flags, their help text and their translation into IdentifyOptions.
#ifndef HSD_APP_IDENTIFY_CLI_H_
#define HSD_APP_IDENTIFY_CLI_H_

#include <CLI/CLI.hpp>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/model/log.h"

namespace hsd::app {

struct FitCliOptions {
  std::vector<std::string> free;
  std::vector<std::string> fix;
  std::vector<std::string> bounds;
  std::vector<std::string> noise;
  double segment_length = IdentifyOptions().segment_length;
  double continuity_weight = IdentifyOptions().continuity_weight;
  std::string jacobian = "sensitivity";
  std::string loss = "none";
  double loss_scale = IdentifyOptions().loss_scale;
  int starts = 1;
  std::uint64_t seed = 1;
  int threads = 1;  // AddFitOptions makes it DefaultThreads()
  int max_iterations = IdentifyOptions().max_iterations;
  double rtol = IdentifyOptions().rtol;
  std::string max_memory;  // "": DefaultMaxMemory()
  bool fit_end_stops = false;
};

// Half the physical memory [bytes]: the default of --max-memory.
double DefaultMaxMemory();
// --max-memory's SIZE: bytes, or a number with K, M, G or T (powers of
// 1000, an optional trailing B), e.g. 512M, 2.5G; 0: no limit. Throws
// InputError.
double ParseMemorySize(const std::string& text);

// Adds --free, --fix, --bound, --noise, --segment-length, ... to sub.
void AddFitOptions(CLI::App* sub, FitCliOptions* o);

// The IdentifyOptions of the flags (progress unset). Throws
// std::invalid_argument naming the flag for a bad value.
IdentifyOptions MakeIdentifyOptions(const FitCliOptions& c);

// Empty, or a warning when the hydraulic natural frequency at mid-stroke of
// start (docs/model.md section 3.2) lies above the Nyquist frequency of
// log's sampling: such dynamics (e.g. --set load.mass=1e-3) cannot be seen
// in the log, the fit is ill-conditioned, and its stiff integrations are
// many times slower than a fit of a resolvable model.
std::string UnresolvedDynamicsWarning(const Parameters& start, const Log& log);

// Prints summary's notes ("note:") and its warnings but the first
// `printed` ones, which are already on the terminal.
void PrintFitNotesAndWarnings(std::string_view command,
                              const IdentifySummary& summary,
                              std::size_t printed);

// The calibrated parameter file (the estimates, with the [identification]
// table) and report.json of a fit of data_path from start_path ("" = the
// built-in nominal set), both stamped with the tool that made them. Throws
// std::runtime_error when the data file cannot be hashed.
struct IdentifyOutputs {
  std::string toml;
  nlohmann::json report;
};
IdentifyOutputs FormatIdentifyOutputs(const IdentifySummary& summary,
                                      const IdentifyOptions& options,
                                      const std::string& data_path,
                                      const std::string& start_path,
                                      std::string_view tool);
// The same for a fit over several logs (one path: as above).
IdentifyOutputs FormatIdentifyOutputs(
    const IdentifySummary& summary, const IdentifyOptions& options,
    const std::vector<std::string>& data_paths, const std::string& start_path,
    std::string_view tool);

// The logs of a fit: --data (repeatable), --experiments, --per-log.
struct FitDataCli {
  std::vector<std::string> data;     // --data FILE (repeatable)
  std::string experiments;           // --experiments FILE
  std::vector<std::string> per_log;  // --per-log KEY[,KEY] (repeatable)
};

// Adds --data (data_help says what the log holds; repeatable),
// --experiments (excludes --data) and, when per_log, --per-log to sub;
// returns --data.
CLI::Option* AddFitDataOptions(CLI::App* sub, FitDataCli* o,
                               const std::string& data_help,
                               bool per_log = true);

// Throws InputError when neither --data nor --experiments is given.
void RequireFitData(const FitDataCli& o);

// The logs read: each --data with format, or each [[log]] of the
// experiments file (its columns and separator replacing format's).
struct FitData {
  std::vector<Experiment> experiments;  // named by their paths
  std::vector<std::string> paths;       // the data files, in order
  std::vector<Param> per_log;           // --per-log
  // More than one --data, or an experiments file: the several-log fit.
  bool several = false;
};
// Throws InputError (or LogError, ParamFileError) for bad input,
// including --per-log with one --data.
FitData LoadFitData(const FitDataCli& o, const LogReadOptions& format);

// The parameter sets of one log of several (compare --experiments):
// each of sets with e's known values (Experiment::set); throws InputError
// "<e.name>: <why>" for a value a set rejects.
std::vector<Parameters> SetsForExperiment(const std::vector<Parameters>& sets,
                                          const Experiment& e);

// The one-log Identify on a single --data, else the several-log one with
// data.per_log.
IdentifySummary IdentifyFitData(const Parameters& start, const FitData& data,
                                IdentifyOptions options);

}  // namespace hsd::app

#endif  // HSD_APP_IDENTIFY_CLI_H_
