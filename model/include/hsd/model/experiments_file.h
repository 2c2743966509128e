// Experiments files (TOML): the logs of a fit over several experiments,
// one [[log]] table each, with the parameter values known for that log
// and how its file is laid out:
//
//   [[log]]
//   data = "m20.csv"                   # relative to this file
//   set = { "load.mass" = 20.0, "supply.pressure" = 7.0e6 }   # SI units
//   columns = { t = "time_ms:ms", x_p = "pos_mm:mm" }  # as --column
//   separator = ";"                    # as --separator
//
// Read by hsd identify / compare / calibrate --experiments and the Python
// module; the logs themselves are read with ReadLog (hsd/model/log.h).
#ifndef HSD_MODEL_EXPERIMENTS_FILE_H_
#define HSD_MODEL_EXPERIMENTS_FILE_H_

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd {

// The log separator named by text as users type it (--separator, an
// experiments file's separator): one character, "tab" (or "\\t") or
// "space"; "" gives 0 (detect, LogReadOptions::separator). Throws
// InputError "<what> takes one character (or 'tab', 'space'), got
// '<text>'".
char ParseLogSeparator(const std::string& text, const std::string& what);

// One [[log]] table of an experiments file.
struct ExperimentEntry {
  std::string data;  // the data file as written
  std::string path;  // data resolved against the experiments file's folder
  // Known parameter values of this log, in key order [SI unit of each].
  std::vector<std::pair<Param, double>> set;
  // How to read it: the defaults given to the reader, with this table's
  // columns (replacing the defaults' mapping) and separator.
  LogReadOptions read;
  int line = 0;  // line of its data key (0: not known)
};

// Reads an experiments file. Its only top-level key is log, an array of
// tables with the keys data (required, a string: an existing file,
// relative paths against the experiments file's folder), set (a table of
// parameter keys, "load.mass" = 20.0, each a number in its allowed
// range), columns (a table CHANNEL = "COLUMN[:UNIT[:MODIFIERS]]", as
// --column takes them) and separator (as --separator). Throws
// ParamFileError ("file:line:column: detail" where toml++ knows the
// place) for a file that cannot be read or parsed, an unknown key (with
// "did you mean"), a value of the wrong type, an unknown parameter or one
// out of range, a bad column mapping or separator, a missing data file
// and a file without a [[log]].
std::vector<ExperimentEntry> ReadExperimentsFile(
    const std::string& path, const LogReadOptions& defaults = {});

// As ReadExperimentsFile for TOML text: source_name stands for the file in
// messages, and relative data paths are resolved against base_dir ("" is
// the working directory).
std::vector<ExperimentEntry> ParseExperimentsToml(
    std::string_view text, const std::string& source_name,
    const std::string& base_dir, const LogReadOptions& defaults = {});

}  // namespace hsd

#endif  // HSD_MODEL_EXPERIMENTS_FILE_H_
