// Parameter files (TOML): loading with error messages that point at the file,
// line and key; writing complete, commented files that read back bit for bit;
// KEY=VALUE overrides from the command line; and the parameter reference
// (Markdown, help text). Everything is generated from ParameterTable() and,
// for the [controller] table, ControllerSectionTable(), so no key, unit or
// default is spelled here.
#ifndef HSD_MODEL_PARAM_FILE_H_
#define HSD_MODEL_PARAM_FILE_H_

#include <array>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>

#include "hsd/model/input_error.h"
#include "hsd/model/parameters.h"

namespace hsd {

// Top-level tables that are not parameters: later stages store their results
// there. The loader accepts and ignores them (whatever they hold); every other
// unknown name is an error.
inline constexpr std::array<std::string_view, 4> kReservedTables = {
    "identification", "tuning", "generator", "meta"};

bool IsReservedTable(std::string_view name);

// A parameter file that cannot be read, parsed or validated. what() is the
// full message, "file:line:column: detail", "file:line: detail" or
// "file: detail" depending on what is known; the parts are kept so callers
// (the CLI, tests) need not parse the message.
class ParamFileError : public InputError {
 public:
  ParamFileError(std::string file, int line, int column, std::string key,
                 std::string detail);

  const std::string& file() const { return file_; }
  int line() const { return line_; }               // 1-based; 0 when not known
  int column() const { return column_; }           // 1-based; 0 when not known
  const std::string& key() const { return key_; }  // "" when not one key
  const std::string& detail() const { return detail_; }

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
  std::string detail_;
};

// Reads and validates a parameter file. Keys the file does not give keep
// their nominal value; required keys must be given. Throws ParamFileError
// (a std::invalid_argument) naming path on every failure.
Parameters LoadParameterFile(const std::string& path);

// As LoadParameterFile, for TOML text; source_name stands for the file in
// messages.
Parameters ParseParameterToml(std::string_view text,
                              const std::string& source_name);

struct FormatOptions {
  // Written first, each line prefixed with "# " (empty lines with "#").
  std::string header;
  // Per-key comments (symbol, description, unit, range, source). Without
  // them the file is just the values.
  bool comments = true;
  // Per-key replacements of the table's "source" comment, e.g. "fitted by
  // hsd identify to run.csv" for the estimates of a calibrated file.
  std::map<Param, std::string> sources;
  // Raw TOML appended verbatim after the parameters, e.g. an
  // [identification] table. It may only hold the reserved tables, so the
  // result always loads again; FormatParameterToml throws
  // std::invalid_argument otherwise.
  std::string extra_toml;
};

// A complete parameter file: every key, grouped by section in table order,
// with values that read back to exactly the same doubles. initial.pressure_2
// is omitted (with a comment) while it is NaN, i.e. derived.
std::string FormatParameterToml(const Parameters& p,
                                const FormatOptions& options = {});

// Writes FormatParameterToml(p, options) to path atomically; throws
// std::runtime_error naming path when it cannot be written.
void SaveParameterFile(const std::string& path, const Parameters& p,
                       const FormatOptions& options = {});

// Applies one command-line override "section.name=VALUE" (spaces around the
// key and value are allowed). Throws std::invalid_argument for a malformed
// assignment, an unknown key (with a suggestion), a value that is not a
// number, a non-finite value or one outside the key's range; *p is unchanged
// then. Cross-parameter checks are the caller's (Parameters::IsValid after
// all overrides), since single overrides may pass through invalid states.
void ApplyOverride(Parameters* p, std::string_view assignment);

// The parameter reference as a Markdown table (key, symbol, description,
// unit, default, range, required, source), for the README.
std::string ParameterReferenceMarkdown();

// The parameter reference as plain text, one line per key, for --help.
std::string ParameterHelpText();

// Shortest text that reads back to exactly v, with a compact exponent
// ("8e6", "1.256e-3", "0.69", "100"); "nan", "inf", "-inf" otherwise.
// Used for every number this file writes, so messages match the files.
std::string FormatNumber(double v);

}  // namespace hsd

#endif  // HSD_MODEL_PARAM_FILE_H_
