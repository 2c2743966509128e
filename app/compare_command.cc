// hsd compare: simulate parameter sets on a log and report how well each
// reproduces the measured channels.
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "check_cli.h"
#include "cli_common.h"
#include "commands.h"
#include "diagnostics_cli.h"
#include "hsd/identify/compare.h"
#include "hsd/identify/compare_report.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/identify/identify.h"
#include "hsd/model/log.h"
#include "identify_cli.h"
#include "interrupt.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "compare";

struct CompareCliOptions {
  FitDataCli data;
  std::vector<std::string> params;
  LogFormatCli format;
  std::string out;
  std::string diagnostics;
  std::string report;
  double segment_length = CompareOptions().segment_length;
  double rtol = CompareOptions().rtol;
  bool fit_end_stops = false;
};

// Several logs (--data repeated, --experiments): one table per log, each
// set with the log's known values; the files take one log.
int RunCompareLogs(const CompareCliOptions& c) {
  FitData data;
  std::vector<Parameters> sets;
  CompareOptions o;
  RunStage(kCmd, kExitBadInput, [&] {
    if (!c.out.empty() || !c.diagnostics.empty() || !c.report.empty()) {
      throw InputError(
          "--out, --diagnostics and --report take one log; compare several "
          "logs without them, or one --data at a time");
    }
    for (const std::string& p : c.params) sets.push_back(LoadParameters(p, {}));
    data = LoadFitData(c.data, MakeLogReadOptions(c.format));
    o.segment_length = c.segment_length;
    o.rtol = c.rtol;
    o.fit_end_stops = c.fit_end_stops;
    std::string error;
    if (!o.IsValid(&error)) throw std::invalid_argument(error);
  });
  bool ok = true;
  for (const Experiment& e : data.experiments) {
    CompareResult result;
    RunStage(kCmd, kExitForException, [&] {
      const std::vector<Parameters> at = SetsForExperiment(sets, e);
      RequireLogPassesChecks(e.log, at.front());
      result = Compare(e.log, at, o);
    });
    std::cout << "data: " << e.name << " (" << result.t.size()
              << " samples, segments of " << c.segment_length << " s)\n"
              << FormatCompareTable(result, c.params) << "\n";
    ok = ok && result.ok();
  }
  if (!ok) return RunFailed(kCmd, "a simulation failed (see the tables)");
  return kExitOk;
}

int RunCompare(const CompareCliOptions& c) {
  if (c.data.data.size() > 1 || !c.data.experiments.empty()) {
    return RunCompareLogs(c);
  }
  Log log;
  std::vector<Parameters> sets;
  CompareOptions o;
  const std::string data = c.data.data.empty() ? "" : c.data.data[0];
  RunStage(kCmd, kExitBadInput, [&] {
    RequireFitData(c.data);
    OutputPlan plan;
    plan.Input("--data", data);
    for (const std::string& p : c.params) plan.Input("--params", p);
    plan.Output("--out", c.out);
    plan.Output("--diagnostics", c.diagnostics);
    plan.Output("--report", c.report);
    plan.Check();
    for (const std::string& p : c.params) sets.push_back(LoadParameters(p, {}));
    log = ReadLog(data, MakeLogReadOptions(c.format));
    RequireLogPassesChecks(log, sets.front());
    o.segment_length = c.segment_length;
    o.rtol = c.rtol;
    o.fit_end_stops = c.fit_end_stops;
    std::string error;
    if (!o.IsValid(&error)) throw std::invalid_argument(error);
  });
  CompareResult result;
  RunStage(kCmd, kExitForException, [&] { result = Compare(log, sets, o); });
  std::cout << "data: " << data << " (" << result.t.size() << " samples)\n"
            << "free-run: one simulation over the whole log on its u, from "
               "its first sample (x_p, p1, p2 measured, v_p logged or from a "
               "local fit, spool from initial.spool_* or the logged x_s); "
               "the logs are taken in closed loop and the cylinder "
               "integrates flow, so its x_p drifts whatever the parameters\n"
            << "segments: " << result.num_segments << " pieces of "
            << c.segment_length
            << " s, each re-initialised from the data at its start (the "
               "meaningful fit for x_p)\n"
            << "fit = 100 (1 - ||y - y_hat|| / ||y - mean(y)||)\n\n"
            << FormatCompareTable(result, c.params);
  for (std::size_t i = 0; i < result.runs.size(); ++i) {
    const std::string set = "set " + std::to_string(i + 1) + ": ";
    if (result.runs[i][1].ok) {
      PrintToStderr(set);
      PrintDiagnostics(kCmd, result.runs[i][1].diagnostics, false, set);
    }
  }
  WriteOutput(kCmd, c.out, [&] { return FormatCompareCsv(log, result); });
  WriteOutput(kCmd, c.diagnostics, [&] {
    nlohmann::json sets = nlohmann::json::array();
    for (std::size_t i = 0; i < result.runs.size(); ++i) {
      sets.push_back(
          {{"params", c.params[i]},
           {"mode", "segments"},
           {"diagnostics", DiagnosticsJson(result.runs[i][1].diagnostics)}});
    }
    return nlohmann::json{{"data", data}, {"sets", sets}}.dump(1) + "\n";
  });
  WriteOutput(kCmd, c.report, [&] {
    return CompareReportJson(result, c.params, o, data).dump(2) + "\n";
  });
  if (!result.ok())
    return RunFailed(kCmd, "a simulation failed (see the table)");
  return kExitOk;
}

}  // namespace

Command CompareCommand() {
  return MakeCommand<CompareCliOptions>(
      kCmd, RunCompare,
      "Simulate parameter sets on a log's u and print the per-channel fit "
      "% (MATLAB compare) and RMS error, for a free run over the whole log "
      "and for shooting segments re-initialised from the data.",
      ExitCodesHelp("a simulation failed (the table says which)"),
      [](CLI::App* sub, CompareCliOptions* o) {
        AddFitDataOptions(sub, &o->data, "Log (CSV) with t, u, x_p, p1, p2",
                          /*per_log=*/false);
        AddInputFileOption(
            sub, "--params", &o->params,
            "Parameter file (TOML) to compare; repeat for each set")
            ->required();
        AddLogFormatOptions(sub, &o->format, "--data");
        sub->add_option(
            "--out", o->out,
            "Traces (CSV): t, the measured channels, then per set i "
            "and mode x_p_free_i, ..., x_p_segments_i, ... (SI)");
        sub->add_option(
            "--diagnostics", o->diagnostics,
            "Mismatch diagnostics of each set's segment run (JSON): "
            "residual correlations with their bands, binned residual "
            "maps, findings; tools/plot.py diagnostics draws it");
        sub->add_option(
            "--report", o->report,
            "Report (JSON) like identify's: per set and mode each "
            "channel's fit % and RMS, the segment run's diagnostics");
        AddDefaultedOption(sub, "--segment-length", &o->segment_length,
                           "Length of a segment of the segment fit [s]")
            ->check(PositiveNumber());
        AddFitEndStopsOption(sub, &o->fit_end_stops,
                             IdentifyOptions().end_stop_distance,
                             "the segment fit");
        AddRtolOption(sub, &o->rtol, "the free runs and segments",
                      "tighter than identify's, since the free run integrates "
                      "over the whole log and its error accumulates");
      });
}

}  // namespace hsd::app
