// hsd identify: fit drive parameters to a rig log (multiple shooting,
// Ceres, CVODES sensitivities) and write a calibrated parameter file.
#include <iostream>
#include <memory>

#include "check_cli.h"
#include "cli_common.h"
#include "commands.h"
#include "diagnostics_cli.h"
#include "hsd/identify/identify.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/log.h"
#include "identify_cli.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "identify";

struct IdentifyCliOptions {
  std::string params;
  std::vector<std::string> overrides;
  FitDataCli data;
  LogFormatCli format;
  std::string out;
  std::string report;
  FitCliOptions fit;
  bool quiet = false;
};

int RunIdentify(const IdentifyCliOptions& c) {
  Parameters start;
  FitData data;
  IdentifyOptions o;
  std::string unresolved;
  int code = RunStage(kCmd, kExitBadInput, [&] {
    RequireFitData(c.data);
    OutputPlan plan;
    plan.Input("--params", c.params);
    for (const std::string& d : c.data.data) plan.Input("--data", d);
    plan.Input("--experiments", c.data.experiments);
    plan.Output("--out", c.out);
    plan.Output("--report", c.report);
    plan.Check();
    start = LoadParameters(c.params, c.overrides);
    data = LoadFitData(c.data, MakeLogReadOptions(c.format));
    // The logs an experiments file names are inputs too.
    OutputPlan logs;
    for (const std::string& d : data.paths) logs.Input("--experiments", d);
    logs.Output("--out", c.out);
    logs.Output("--report", c.report);
    logs.Check();
    o = MakeIdentifyOptions(c.fit);
    for (const Experiment& e : data.experiments) {
      RequireLogPassesChecks(e.log, start, o.free);
      if (unresolved.empty()) {
        unresolved = UnresolvedDynamicsWarning(start, e.log);
      }
    }
    if (!c.quiet) {
      o.progress = [](std::string_view line) {
        std::cerr << "hsd identify: " << line << "\n";
      };
    }
  });
  if (code != kExitOk) return code;
  // Before the fit, which it makes slow; the report keeps it too.
  if (!unresolved.empty()) PrintWarning(kCmd, unresolved);

  IdentifySummary summary;
  code = RunStage(kCmd, kExitForException,
                  [&] { summary = IdentifyFitData(start, data, o); });
  if (code != kExitOk) return code;
  if (!unresolved.empty()) {
    summary.warnings.insert(summary.warnings.begin(), unresolved);
  }
  if (!c.quiet) std::cerr << summary.BriefReport();
  if (!summary.ok()) {
    PrintError(kCmd, "the fit failed: " + summary.message);
    return kExitRunFailed;
  }
  PrintFitNotesAndWarnings(kCmd, summary, unresolved.empty() ? 0 : 1);
  PrintDiagnostics(kCmd, summary.diagnostics, c.quiet);

  code = RunStage(kCmd, kExitRunFailed, [&] {
    const IdentifyOutputs out =
        FormatIdentifyOutputs(summary, o, data.paths, c.params, "hsd identify");
    WriteFileAtomically(c.out, out.toml);
    if (!c.report.empty()) {
      WriteFileAtomically(c.report, out.report.dump(2) + "\n");
    }
  });
  if (code != kExitOk) return code;
  return kExitOk;
}

}  // namespace

void AddIdentifyCommand(CLI::App& app, Commands* commands) {
  const auto [sub, o] = AddCommand<IdentifyCliOptions>(
      app, commands, kCmd, RunIdentify,
      "Fit drive parameters (by default bulk modulus, leakages and friction) "
      "to a rig log by multiple shooting: output error on x_p, p1, p2 (and "
      "x_s when logged), each segment's start state estimated, the Jacobian "
      "from CVODES forward sensitivities. Writes a complete parameter file "
      "with an [identification] table.");
  AddParamsOptions(sub, &o->params, &o->overrides, "Start parameter file");
  AddFitDataOptions(sub, &o->data,
                    "Rig log (CSV) with t, u, x_p, p1, p2 (x_s, v_p, force "
                    "used when present)");
  AddLogFormatOptions(sub, &o->format, "--data");
  sub->add_option("--out", o->out, "Calibrated parameter file (TOML)")
      ->required();
  sub->add_option("--report", o->report,
                  "Report (JSON): estimates, correlation matrix, residual "
                  "statistics, fit %, multistart spread");
  AddFitOptions(sub, &o->fit);
  AddQuietOption(sub, &o->quiet,
                 "No per-iteration progress and no summary on stderr");
  sub->footer(
      ExitCodesHelp("the fit or a simulation failed, nothing written (an "
                    "iteration limit reached is 0, with a warning)"));
}

}  // namespace hsd::app
