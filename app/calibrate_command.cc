// hsd calibrate: the main job in one command. identify on a training log,
// compare nominal and calibrated on a validation log, tune the controller
// on both models, verify both designs in closed loop on the nominal and the
// calibrated model (and on a true plant when given), draw the pictures and
// print a summary. Each stage writes its outputs atomically into a staging
// folder before the next starts; at the end, or when a stage fails (a
// failing stage leaves the earlier ones' outputs), the staging folder
// replaces --out as a whole, so --out is always one run's folder.
//
// This file sequences the stages and registers the command; the numerics
// live in identify/ and controller/.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "calibrate.h"
#include "check_cli.h"
#include "cli_common.h"
#include "commands.h"
#include "hsd/identify/report.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "interrupt.h"

namespace hsd::app {
namespace calibrate {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

// --out's previous folder as the user would spell it.
std::string PreviousOf(std::string out) {
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  return out + ".prev";
}

}  // namespace

void Calibration::Progress(const std::string& line) const {
  if (!c_.quiet) PrintToStderr("hsd calibrate: " + line + "\n");
}

void Calibration::Wrote(const std::string& key, const std::string& name) {
  report_["files"][key] = name;
  Progress("wrote " + OutPath(name));
}

void Calibration::WriteReport() {
  WriteFileAtomically(StagedPath("report.json"), report_.dump(2) + "\n");
}

bool Calibration::Commit() {
  try {
    folder_->Commit();
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return false;
  }
  return true;
}

template <typename Fn>
bool Calibration::RunStage(const std::string& name, int index, int count,
                           Fn&& fn, int* exit_code) {
  Progress("[" + std::to_string(index) + "/" + std::to_string(count) + "] " +
           name);
  const auto t0 = std::chrono::steady_clock::now();
  std::string failure;
  int code = kExitOk;
  try {
    fn();
  } catch (const StageFailure& e) {
    failure = e.what();
    code = e.exit_code;
  } catch (const std::exception& e) {  // a bad --validate log is input
    failure = e.what();
    code = ExitCodeFor(e);
  }
  // An interrupt removes the staging folder under a running stage: its
  // failure is the interrupt's, which reports itself.
  WaitIfInterrupted();
  json stage = {{"name", name}, {"wall_time_s", Seconds(t0)}};
  stage["status"] = code == kExitOk ? "done" : "failed";
  if (code != kExitOk) stage["message"] = failure;
  report_["stages"].push_back(stage);
  if (code == kExitOk) completed_.push_back(name);
  try {
    WriteReport();
  } catch (const std::exception& e) {
    if (code == kExitOk) {
      failure = e.what();
      code = kExitRunFailed;
    }
  }
  if (code == kExitOk) return true;
  *exit_code = code;
  // The failed run's folder replaces --out too: what it holds is one run's,
  // and its report.json says which stage failed.
  const bool had_previous = fs::exists(folder_->path());
  if (!Commit()) return false;
  std::string kept = "nothing of this run";
  if (!completed_.empty()) {
    kept.clear();
    for (const std::string& s : completed_) {
      kept += (kept.empty() ? "" : ", ") + s;
    }
    kept = "the outputs of " + kept;
  }
  PrintError(kCmd, "stage '" + name + "' failed: " + failure + " (" +
                       dir_.string() + " keeps " + kept +
                       (had_previous ? "; the previous run's folder is " +
                                           PreviousOf(c_.out)
                                     : std::string()) +
                       ")");
  return false;
}

namespace {

// The training logs of the report: one {file, sha256}, or a list of them.
json DataJson(const std::vector<std::string>& paths) {
  if (paths.size() == 1) {
    return {{"file", paths[0]}, {"sha256", Sha256File(paths[0])}};
  }
  json logs = json::array();
  for (const std::string& p : paths) {
    logs.push_back({{"file", p}, {"sha256", Sha256File(p)}});
  }
  return logs;
}

}  // namespace

void Calibration::Inputs() {
  OutputPlan plan;
  plan.Input("--params", c_.params);
  RequireFitData(c_.data);
  for (const std::string& d : c_.data.data) plan.Input("--data", d);
  plan.Input("--experiments", c_.data.experiments);
  plan.Input("--validate", c_.validate);
  plan.Input("--truth", c_.truth);
  plan.Input("--requirements", c_.tuner.requirements);
  // --out itself is checked by StagedOutputFolder below: it also knows the
  // .prev folder that the swap replaces.
  plan.Check();
  nominal_ = LoadParameters(c_.params, c_.overrides);
  if (!c_.truth.empty()) truth_ = LoadParameters(c_.truth, {});
  log_options_ = MakeLogReadOptions(c_.format);
  identify_options_ = MakeIdentifyOptions(c_.fit);
  MakeTunerSetup(c_.tuner, &requirements_, &tuner_options_);
  tuner_options_.num_threads = c_.fit.threads;

  // The folder before the logs: a second run on the same --out fails at
  // once, not after reading them.
  dir_ = c_.out;
  folder_ = std::make_unique<StagedOutputFolder>(
      c_.out, [](const std::string& w) { PrintWarning(kCmd, w); });
  on_interrupt_ =
      std::make_unique<OnInterrupt>([this] { return folder_->Abandon(); });
  std::vector<std::pair<std::string, const std::string*>> inputs = {
      {"--params", &c_.params},
      {"--experiments", &c_.data.experiments},
      {"--validate", &c_.validate},
      {"--truth", &c_.truth},
      {"--requirements", &c_.tuner.requirements}};
  for (const std::string& d : c_.data.data) inputs.emplace_back("--data", &d);
  for (const auto& [flag, path] : inputs) {
    if (!path->empty() && folder_->Contains(*path)) {
      throw std::invalid_argument(
          std::string(flag) + " '" + *path + "' is inside '" + c_.out +
          "' or '" + PreviousOf(c_.out) +
          "', which this run replaces; copy it out of there first");
    }
  }
  train_data_ = LoadFitData(c_.data, log_options_);
  for (const Experiment& e : train_data_.experiments) {
    if (folder_->Contains(e.name)) {
      throw std::invalid_argument(
          "--experiments log '" + e.name + "' is inside '" + c_.out +
          "', which this run replaces; copy it out of there first");
    }
    RequireLogPassesChecks(e.log, nominal_, identify_options_.free);
    data_ += (data_.empty() ? "" : ", ") + e.name;
  }
  train_ = train_data_.experiments[0].log;

  report_ = json::object();
  report_["tool"] = "hsd calibrate";
  report_["toolkit_version"] = ToolkitVersion();
  report_["date"] = UtcNow();
  report_["inputs"] = {{"params", c_.params},
                       {"data", DataJson(train_data_.paths)},
                       {"validate", {{"file", c_.validate}}},
                       {"truth", c_.truth},
                       {"requirements", c_.tuner.requirements}};
  report_["stages"] = json::array();
  report_["files"] = json::object();
  report_["files"]["report"] = "report.json";
}

int Calibration::Run() {
  try {
    Inputs();
  } catch (const std::exception& e) {
    WaitIfInterrupted();
    PrintError(kCmd, e.what());
    return kExitBadInput;
  }
  int code = kExitOk;
  const int n = c_.no_plots ? 4 : 5;
  if (!RunStage(
          "identify", 1, n, [&] { StageIdentify(); }, &code) ||
      !RunStage(
          "compare", 2, n, [&] { StageCompare(); }, &code) ||
      !RunStage(
          "tune", 3, n, [&] { StageTune(); }, &code) ||
      !RunStage(
          "verify", 4, n, [&] { StageVerify(); }, &code)) {
    return code;
  }
  if (!c_.no_plots && !RunStage(
                          "plots", 5, n, [&] { StagePlots(); }, &code)) {
    return code;
  }
  const std::string summary = SummaryText();
  try {
    WriteFileAtomically(StagedPath("summary.txt"), summary);
    report_["files"]["summary"] = "summary.txt";
    WriteReport();
  } catch (const std::exception& e) {
    WaitIfInterrupted();
    PrintError(kCmd, e.what());
    return kExitRunFailed;
  }
  const bool had_previous = fs::exists(folder_->path());
  if (!Commit()) return kExitRunFailed;
  Progress("moved the outputs into " + dir_.string() +
           (had_previous
                ? " (the previous run's are in " + PreviousOf(c_.out) + ")"
                : std::string()));
  std::cout << summary;
  // Every file is written all the same: they show why.
  return verdict_.level == VerdictLevel::kNotToBeUsed ? kExitNotToBeUsed
                                                      : kExitOk;
}

}  // namespace calibrate

void AddCalibrateCommand(CLI::App& app, Commands* commands) {
  using calibrate::CalibrateCliOptions;
  const auto [sub, o] = AddCommand<CalibrateCliOptions>(
      app, commands, calibrate::kCmd,
      [](const CalibrateCliOptions& c) {
        return calibrate::Calibration(c).Run();
      },
      "The main job in one command: identify the drive on --data, compare "
      "nominal and calibrated on --validate, tune the controller on both "
      "models, verify both designs in closed loop on the nominal and the "
      "calibrated model (and on --truth), draw the pictures and print a "
      "summary. --out DIR "
      "receives calibrated.toml, gains.toml (tuned on the calibrated model), "
      "gains_nominal.toml, report.json, compare.csv, closed_loop.*.csv, "
      "summary.txt and the PNGs; a failing stage is named and leaves the "
      "outputs of the earlier ones. The summary ends with the verdict: "
      "usable, usable with reservations or not to be used, each reason "
      "named.");
  AddParamsOptions(sub, &o->params, &o->overrides,
                   "Nominal parameter file: the start of the fit and the "
                   "model it is compared with");
  AddFitDataOptions(sub, &o->data,
                    "Training log (CSV) with t, u, x_p, p1, p2 (x_s, v_p, "
                    "force used when present)")
      ->check(CLI::ExistingFile);
  AddInputFileOption(sub, "--validate", &o->validate,
                     "Held-out validation log (CSV), same columns as --data")
      ->required();
  AddInputFileOption(sub, "--truth", &o->truth,
                     "The true plant's parameter file when it is known (an "
                     "emulated rig): the estimates are checked against it and "
                     "both designs are verified on it");
  sub->add_option("--out", o->out,
                  "Output folder (created when missing), replaced as a whole "
                  "at the end of the run; the previous one is kept as "
                  "DIR.prev")
      ->required();
  AddLogFormatOptions(sub, &o->format, "both logs");
  AddFitOptions(sub, &o->fit);
  AddTunerOptions(sub, &o->tuner, /*thread_flag=*/"", /*rtol_flag=*/"");
  AddVerifyDrawsOption(sub, &o->tuner);
  sub->add_flag("--no-plots", o->no_plots, "Skip the pictures");
  AddQuietOption(sub, &o->quiet, "No progress on stderr");
  sub->footer(
      "\nStages, in order: identify, compare, tune, verify, plots. --threads "
      "is used by identify and by tune. The pictures come from " +
      calibrate::PlotScript() + " run by " + calibrate::PlotPython() +
      " (override with HSD_PLOT_SCRIPT and "
      "HSD_PYTHON); without Python or matplotlib they are skipped with a "
      "message.\n" +
      RequirementsHelp() +
      "\nThe output folder is always one run's. The stages write into a "
      "staging folder beside it (.DIR.incomplete.PID); at the end, or when "
      "a stage fails, it replaces DIR, and the previous DIR becomes "
      "DIR.prev (an older DIR.prev is removed). DIR must be new, empty or "
      "an earlier calibrate's. DIR.lock, held while a run lasts, makes a "
      "second run on DIR fail at once naming the first's PID. Ctrl-C "
      "(SIGINT) or SIGTERM stops the run, removes the staging folder and "
      "leaves DIR as it was; a run killed otherwise leaves its staging "
      "folder, removed by the next run.\n"
      "\nThe verdict, the summary's last line and report.json's 'verdict': "
      "usable when the fit's reduced chi-square is within 3 standard "
      "deviations of 1 (its spread from the sampling and the estimated "
      "noise levels), the calibrated model fits every channel of --validate "
      "(segments) at least as well as nominal (RMS within 1 %) and the "
      "residuals show no structure; usable with reservations names what "
      "limits it (a chi-square moderately outside its band, parameters the "
      "log does not determine, residual structure, the calibrated design "
      "limit-cycling on the calibrated model); not to be used names "
      "each reason with its figures (a reduced chi-square above 1.5 and its "
      "band, a channel fitted worse than nominal, a parameter on a bound, a "
      "fit that did not converge, the calibrated design limit-cycling on "
      "--truth: a hold requirement missed). Only a usable calibration "
      "headlines the "
      "closed-loop comparison as an improvement.\n" +
      ExitCodesHelp("a stage's solver did not succeed; a design that misses "
                    "the requirements is a finding (MISSED in the summary, "
                    "exit 0), a bad --validate log and a DIR in use by "
                    "another run are bad input (2, the log found in the "
                    "compare stage)",
                    "the verdict is \"not to be used\" (a reduced "
                    "chi-square far above its spread, a channel fitted "
                    "worse than nominal on --validate, a parameter on a "
                    "bound, a fit that did not converge, the calibrated "
                    "design limit-cycling on --truth; every file is "
                    "written for inspection; \"usable with reservations\" "
                    "exits 0)"));
}

}  // namespace hsd::app
