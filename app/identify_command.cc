// hsd identify: fit drive parameters to a rig log (multiple shooting,
// Ceres, CVODES sensitivities) and write a calibrated parameter file.
#include <cmath>
#include <memory>

#include "check_cli.h"
#include "cli_common.h"
#include "commands.h"
#include "diagnostics_cli.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/profile.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/log.h"
#include "identify_cli.h"
#include "interrupt.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "identify";

struct IdentifyCliOptions {
  ParamsCli params;
  FitDataCli data;
  LogFormatCli format;
  std::string out;
  std::string report;
  FitCliOptions fit;
  std::string profile;  // KEY,... or all
  bool quiet = false;
};

// The profile intervals of keys ("all": every determined free parameter)
// into summary's estimates, and a note per parameter that says whether
// they agree with the Wald ones.
void AddProfileIntervals(const std::string& keys, const Log& log,
                         const IdentifyOptions& o, IdentifySummary* summary) {
  std::vector<Param> ps;
  if (keys == "all") {
    for (const ParameterEstimate& e : summary->estimates) {
      if (std::isfinite(e.std)) ps.push_back(e.param);
    }
  } else {
    ps = ParseParameterList(keys);
  }
  for (const Param p : ps) {
    ProfileOptions po;
    po.parameter = p;
    po.num_threads = o.num_threads;
    const ProfileSummary r = ProfileLikelihood(*summary, log, o, po);
    for (ParameterEstimate& e : summary->estimates) {
      if (e.param != p) continue;
      e.profile_lower95 = r.lower95;
      e.profile_upper95 = r.upper95;
      e.profile_open = r.lower_open || r.upper_open;
    }
    summary->notes.push_back(r.Brief());
  }
}

int RunIdentify(const IdentifyCliOptions& c) {
  Parameters start;
  FitData data;
  IdentifyOptions o;
  std::string unresolved;
  RunStage(kCmd, kExitBadInput, [&] {
    RequireFitData(c.data);
    OutputPlan plan;
    plan.Input("--params", c.params.file);
    for (const std::string& d : c.data.data) plan.Input("--data", d);
    plan.Input("--experiments", c.data.experiments);
    plan.Output("--out", c.out);
    plan.Output("--report", c.report);
    plan.Check();
    start = LoadParameters(c.params);
    data = LoadFitData(c.data, MakeLogReadOptions(c.format));
    // The logs an experiments file names are inputs too.
    OutputPlan logs;
    for (const std::string& d : data.paths) logs.Input("--experiments", d);
    logs.Output("--out", c.out);
    logs.Output("--report", c.report);
    logs.Check();
    o = MakeIdentifyOptions(c.fit);
    if (!c.profile.empty() && data.experiments.size() != 1) {
      throw InputError("--profile takes one log; profile each log alone");
    }
    for (const Experiment& e : data.experiments) {
      RequireLogPassesChecks(e.log, start, o.free);
      if (unresolved.empty()) {
        unresolved = UnresolvedDynamicsWarning(start, e.log);
      }
    }
    if (!c.quiet) {
      o.progress = [](std::string_view line) {
        PrintToStderr("hsd identify: " + std::string(line) + "\n");
      };
    }
  });
  // Before the fit, which it makes slow; the report keeps it too.
  if (!unresolved.empty()) PrintWarning(kCmd, unresolved);

  IdentifySummary summary;
  RunStage(kCmd, kExitForException,
           [&] { summary = IdentifyFitData(start, data, o); });
  if (!unresolved.empty()) {
    summary.warnings.insert(summary.warnings.begin(), unresolved);
  }
  if (!c.quiet) PrintToStderr(summary.BriefReport());
  if (!summary.ok())
    return RunFailed(kCmd, "the fit failed: " + summary.message);
  if (!c.profile.empty()) {
    RunStage(kCmd, kExitForException, [&] {
      AddProfileIntervals(c.profile, data.experiments.front().log, o, &summary);
    });
  }
  PrintFitNotesAndWarnings(kCmd, summary, unresolved.empty() ? 0 : 1);
  PrintDiagnostics(kCmd, summary.diagnostics, c.quiet);

  RunStage(kCmd, kExitRunFailed, [&] {
    const IdentifyOutputs out = FormatIdentifyOutputs(
        summary, o, data.paths, c.params.file, "hsd identify");
    WriteFileAtomically(c.out, out.toml);
    if (!c.report.empty()) {
      WriteFileAtomically(c.report, out.report.dump(2) + "\n");
    }
  });
  return kExitOk;
}

}  // namespace

Command IdentifyCommand() {
  return MakeCommand<IdentifyCliOptions>(
      kCmd, RunIdentify,
      "Fit drive parameters (by default bulk modulus, leakages and friction) "
      "to a rig log by multiple shooting: output error on x_p, p1, p2 (and "
      "x_s when logged), each segment's start state estimated, the Jacobian "
      "from CVODES forward sensitivities. Writes a complete parameter file "
      "with an [identification] table.",

      ExitCodesHelp("the fit or a simulation failed, nothing written (an "
                    "iteration limit reached is 0, with a warning)"),
      [](CLI::App* sub, IdentifyCliOptions* o) {
        AddParamsOptions(sub, &o->params, "Start parameter file");
        AddFitDataOptions(
            sub, &o->data,
            "Rig log (CSV) with t, u, x_p, p1, p2 (x_s, v_p, force "
            "used when present)");
        AddLogFormatOptions(sub, &o->format, "--data");
        sub->add_option("--out", o->out, "Calibrated parameter file (TOML)")
            ->required();
        sub->add_option(
            "--report", o->report,
            "Report (JSON): estimates, correlation matrix, residual "
            "statistics, fit %, multistart spread");
        AddFitOptions(sub, &o->fit);
        sub->add_option(
            "--profile", o->profile,
            "KEY,... or all: add the profile-likelihood 95 % interval "
            "of these free parameters (hsd profile, " +
                std::to_string(ProfileOptions().points) +
                " points each) next to the Wald one");
        AddQuietOption(sub, &o->quiet,
                       "No per-iteration progress and no summary on stderr");
      });
}

}  // namespace hsd::app
