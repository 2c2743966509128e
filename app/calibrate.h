// hsd calibrate's parts, shared by its files: the options, the results of
// each stage and the class that runs them. calibrate_command.cc sequences
// the stages and registers the command, calibrate_stages.cc runs identify,
// compare, tune and verify, calibrate_plots.cc runs the plotting script,
// calibrate_summary.cc writes the summary, output_folder.cc makes the
// output folder all-or-nothing.
#ifndef HSD_APP_CALIBRATE_H_
#define HSD_APP_CALIBRATE_H_

#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "hsd/controller/verification.h"
#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/verdict.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"
#include "identify_cli.h"
#include "interrupt.h"
#include "output_folder.h"
#include "tune_cli.h"

namespace hsd::app::calibrate {

inline constexpr const char* kCmd = "calibrate";

struct CalibrateCliOptions {
  std::string params;
  std::vector<std::string> overrides;
  FitDataCli data;  // --data (repeatable), --experiments, --per-log
  std::string validate;
  std::string truth;
  std::string out;
  LogFormatCli format;
  FitCliOptions fit;
  TunerCliOptions tuner;
  bool no_plots = false;
  bool quiet = false;
};

// The pictures' interpreter: HSD_PYTHON, else /usr/bin/python3.
std::string PlotPython();

// The places the plotting script is looked for, in order: only
// HSD_PLOT_SCRIPT when it is set; else the installed copy beside the
// executable (<prefix>/share/hsd/plot.py for <prefix>/bin/hsd, found
// through /proc/self/exe), then the source tree's tools/plot.py of this
// build.
std::vector<std::string> PlotScriptCandidates();

// The first of PlotScriptCandidates that exists, else the first: the
// script the plots stage runs (and --help shows).
std::string PlotScript();

// A stage that did not succeed; the exit code says whether its input was
// bad (2) or a solver did not succeed (1).
struct StageFailure : std::runtime_error {
  StageFailure(const std::string& what, int code)
      : std::runtime_error(what), exit_code(code) {}
  int exit_code;
};

// One controller design: the model it linearises with and the gains tuned
// on that model.
struct Design {
  std::string label;  // "nominal", "calibrated"
  Parameters model;
  LinearizingGains gains;
  std::string gains_file;  // in the output folder
  TuneSummary tune;
  bool meets = false;  // the requirements, on its own model
};

struct Plant {
  std::string label;  // "calibrated", "truth"
  Parameters params;
};

// One design on fresh draws of the identified uncertainty (--uncertainty).
struct DrawCell {
  std::string design;
  DesignEvaluation evaluation;
  double lower_bound = 0;  // one-sided 95 %, Wilson score
  std::string worst;       // the costliest draw's parameters
};

// The worst case of one design on one plant over the design masses.
struct VerifyCell {
  std::string plant, design;
  std::vector<DesignFigures> per_mass;
  DesignFigures worst;
  std::vector<std::string> violations;
};

class Calibration {
 public:
  explicit Calibration(const CalibrateCliOptions& c) : c_(c) {}

  int Run();

 private:
  void Inputs();
  void StageIdentify();
  void StageCompare();
  void StageTune();
  void StageVerify();
  // Both designs on fresh draws of uncertainty_ (after StageVerify).
  void VerifyOnDraws();
  void StagePlots();
  // The verdict on the calibration from the fit, the validation and
  // structure_; into report.json.
  void Judge();
  // The verdict into report.json (again after verify weighs the closed
  // loop).
  void VerdictJson();
  std::string SummaryText() const;
  // The validation and closed-loop comparison lines of the summary; the
  // closed loop claims no improvement unless the verdict is usable.
  std::string Comparison() const;
  // The findings of the mismatch diagnostics, on the training fit and the
  // calibrated set's validation segments (calibrate_diagnostics.cc).
  std::string DiagnosticsText() const;

  // Where a file of this run is written (the staging folder) and where it
  // is once the run ends (what the progress lines and records name).
  std::string StagedPath(const std::string& name) const {
    return (folder_->staging() / name).string();
  }
  std::string OutPath(const std::string& name) const {
    return (dir_ / name).string();
  }
  void Progress(const std::string& line) const;
  // Adds a written file to the report under files[key].
  void Wrote(const std::string& key, const std::string& name);
  void WriteReport();
  // Swaps the staging folder in; false (with the error printed) when that
  // failed.
  bool Commit();
  // Runs one stage; false (with *exit_code set) when it failed.
  template <typename Fn>
  bool RunStage(const std::string& name, int index, int count, Fn&& fn,
                int* exit_code);

  const CalibrateCliOptions& c_;
  std::filesystem::path dir_;  // --out as given
  std::unique_ptr<StagedOutputFolder> folder_;
  // After folder_: it closes before the folder goes.
  std::unique_ptr<OnInterrupt> on_interrupt_;
  Parameters nominal_;
  std::optional<Parameters> truth_;
  LogReadOptions log_options_;
  FitData train_data_;  // the training logs
  Log train_;           // the first of them
  std::string data_;    // their paths, for the texts
  IdentifyOptions identify_options_;
  Requirements requirements_;
  TunerOptions tuner_options_;

  IdentifySummary identify_;
  Parameters calibrated_;
  CompareResult compare_;
  // The mismatch diagnostics' findings, each a reservation of the verdict.
  std::vector<StructureFinding> structure_;
  VerdictOptions verdict_options_;
  CalibrationVerdict verdict_;
  std::vector<Design> designs_;  // nominal, calibrated
  std::vector<VerifyCell> cells_;
  // The identified uncertainty with --perturb, and both designs on fresh
  // draws of it (empty without --uncertainty).
  PlantUncertainty uncertainty_;
  std::vector<DrawCell> draw_cells_;
  std::vector<double> masses_;
  std::vector<std::string> references_;
  std::vector<std::string> completed_;
  std::string plots_note_;
  nlohmann::json report_;
};

}  // namespace hsd::app::calibrate

#endif  // HSD_APP_CALIBRATE_H_
