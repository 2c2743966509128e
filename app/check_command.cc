// hsd check: the log checks before any long run. Prints the column mapping
// and units in use and every check of hsd/identify/log_check.h with its
// verdict; errors give exit code 2, the same errors that stop identify,
// compare and calibrate.
#include <iostream>
#include <memory>

#include "check_cli.h"
#include "cli_common.h"
#include "commands.h"
#include "hsd/identify/log_check.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/model/log.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "check";

struct CheckCliOptions {
  ParamsCli params;
  std::string data;
  LogFormatCli format;
  std::vector<std::string> free;
};

std::vector<Param> FreeList(const std::vector<std::string>& lists) {
  std::vector<Param> free;
  for (const std::string& f : lists) {
    for (const Param p : ParseParameterList(f)) free.push_back(p);
  }
  return free;
}

int RunCheck(const CheckCliOptions& c) {
  Parameters params;
  Log log;
  LogCheckOptions o;
  RunStage(kCmd, kExitBadInput, [&] {
    params = LoadParameters(c.params);
    log = ReadLog(c.data, MakeLogReadOptions(c.format));
    o.free = FreeList(c.free);
  });
  const LogCheckSummary s = CheckLog(log, params, o);
  std::cout << "data: " << c.data << "\n" << s.Report();
  const std::size_t errors = s.Errors().size();
  std::cout << errors << (errors == 1 ? " error, " : " errors, ")
            << s.num_warnings()
            << (s.num_warnings() == 1 ? " warning\n" : " warnings\n");
  return errors > 0 ? kExitBadInput : kExitOk;
}

}  // namespace

void RequireLogPassesChecks(const Log& log, const Parameters& params,
                            const std::vector<Param>& free) {
  LogCheckOptions o;
  o.free = free;
  const std::vector<std::string> errors = CheckLog(log, params, o).Errors();
  if (errors.empty()) return;
  std::string m = log.path + ": ";
  for (std::size_t i = 0; i < errors.size(); ++i) {
    m += (i == 0 ? "" : "; ") + errors[i];
  }
  throw InputError(m + " (hsd check --data '" + log.path +
                   "' reports every check)");
}

Command CheckCommand() {
  return MakeCommand<CheckCliOptions>(
      kCmd, RunCheck,
      "Check a rig log before a fit: the column mapping and units in use, "
      "the sample rate against controller.sample_time, gaps, position "
      "against [0, stroke] and end-stop contact, pressures against [0, "
      "supply.pressure], saturation of u, the optional channels, a load "
      "force the pressures show but the log lacks, and the excitation of "
      "each parameter to fit; each with a verdict ok, warning or error. "
      "identify, compare and calibrate run the same checks and stop on an "
      "error.",
      "\nExit codes: 0 no error (warnings allowed), 2 bad input: the log "
      "cannot be read or a check found an error.\n",
      [](CLI::App* sub, CheckCliOptions* o) {
        sub->add_option("--data", o->data, "Rig log (CSV) to check")
            ->required();
        AddParamsOptions(
            sub, &o->params,
            "Parameter file of the drive (stroke, supply pressure, "
            "controller.sample_time, friction)");
        AddLogFormatOptions(sub, &o->format, "--data");
        sub->add_option(
            "--free", o->free,
            "Parameters whose excitation is summarised, KEY,KEY,... "
            "(repeatable); default: identify's default free set");
      });
}

}  // namespace hsd::app
