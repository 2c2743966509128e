// hsd tune: NLopt tunes a controller (the linearising one by default, or
// --controller pid) on the nonlinear closed loop of a parameter file, worst
// case over a mass range, and writes gains.toml.
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/pid.h"
#include "hsd/model/file_hash.h"
#include "interrupt.h"
#include "tune_cli.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "tune";

struct TuneOptions {
  ParamsCli params;
  std::string out;
  TunerCliOptions tuner;
  bool quiet = false;
};

int RunTune(const TuneOptions& o) {
  Parameters model;
  Requirements requirements;
  TunerOptions options;
  GainsRecord record;
  PlantUncertainty uncertainty;
  RunStage(kCmd, kExitBadInput, [&] {
    OutputPlan::Check(
        {{"--params", o.params.file}, {"--requirements", o.tuner.requirements}},
        {{"--out", o.out}});
    model = LoadParameters(o.params);
    MakeTunerSetup(o.tuner, &requirements, &options);
    uncertainty = LoadTuningUncertainty(o.tuner, o.params.file);
    DrawTuningPlants(o.tuner, model, uncertainty, true, &options);
    record.model_file = o.params.file;
    record.model_sha256 =
        o.params.file.empty() ? "" : Sha256File(o.params.file);
  });
  for (const std::string& note : uncertainty.notes) PrintWarning(kCmd, note);
  if (!options.plants.empty() && !o.quiet) {
    char line[200];
    std::snprintf(line, sizeof line,
                  "hsd tune: %zu plants besides the model (%zu identified "
                  "parameters, %zu perturbations), each at %zu masses\n",
                  options.plants.size(), uncertainty.parameters.size(),
                  uncertainty.perturbations.size(),
                  DesignMasses(requirements, model).size());
    PrintToStderr(line);
  }
  if (!o.quiet) {
    options.progress = [](const TuneProgress& p) {
      PrintToStderr(TuneProgressLine("hsd tune", p));
    };
  }
  TuneSummary summary;
  RunStage(kCmd, kExitForException,
           [&] { summary = Tune(model, requirements, options); });
  PrintToStderr(summary.BriefReport() + "\n");
  if (!summary.ok()) return RunFailed(kCmd, summary.message);
  record.requirements = requirements;
  record.references = ReferenceSet(requirements, model);
  record.options = options;
  record.summary = summary;
  RunStage(kCmd, kExitRunFailed,
           [&] { SaveGainsFile(o.out, summary.best.gains, &record); });

  std::cout << "gains: " << SearchableGainsText(summary.best.gains, &Figure)
            << "\n";
  bool missed = false;
  std::cout << FormatDesignLines(summary, requirements, &missed);
  if (!options.plants.empty()) {
    const DesignEvaluation& b = summary.best;
    std::cout << "uncertainty: " << b.plants_meeting << " of " << b.plants
              << " plants (the model, the corners of the --perturb box and "
              << o.tuner.uncertainty
              << " draws) meet the requirements; costliest: "
              << (b.worst_plant == 0
                      ? std::string("the model")
                      : "plant " + std::to_string(b.worst_plant + 1) + " (" +
                            UncertainValuesText(
                                uncertainty,
                                options.plants[b.worst_plant - 1]) +
                            ")")
              << "\n";
    if (b.plants_meeting < b.plants) missed = true;
  }
  if (missed) {
    PrintWarning(kCmd,
                 "the best gains found miss the requirements; "
                 "they are written to " +
                     o.out + " all the same (exit code 1)");
    return kExitRunFailed;
  }
  return kExitOk;
}

}  // namespace

Command TuneCommand() {
  return MakeCommand<TuneOptions>(
      kCmd, RunTune,
      "Tune " + TunedGainsText(LinearizingFamily()) + " of " +
          std::string(LinearizingFamily().title) + ", or " +
          TunedGainsText(PidFamily()) + " of " +
          std::string(PidFamily().title) + " with --controller " +
          std::string(PidFamily().name) +
          ", with NLopt on the nonlinear closed loop of --params (spool "
          "dynamics, friction, saturation): a global stage, then a local one "
          "from its best point. The cost is the worst case over the masses "
          "of each reference step's ITAE (time from the step) over that of "
          "standing still, summed over the steps, with penalties for missed "
          "requirements, limit cycles and steps that never reach 90 % (see "
          "docs/model.md, tuning); with --uncertainty the worst case (or "
          "CVaR) over plants drawn from the identified uncertainty too; "
          "linearising gains whose linear closed loop is not "
          "Hurwitz are rejected without simulating. Progress goes to "
          "stderr.",
      RequirementsHelp() +
          ExitCodesHelp("no usable design, or the best misses the "
                        "requirements (the file is written then)"),
      [](CLI::App* sub, TuneOptions* o) {
        AddParamsOptions(sub, &o->params, "Model parameter file");
        sub->add_option("--out", o->out, "Gains file to write (gains.toml)")
            ->required();
        AddControllerOption(sub, &o->tuner.controller);
        AddTunerOptions(sub, &o->tuner);
        AddQuietOption(sub, &o->quiet, "No progress lines on stderr");
      });
}

}  // namespace hsd::app
