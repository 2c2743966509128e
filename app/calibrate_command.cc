// hsd calibrate: the main job in one command. identify on a training log,
// compare nominal and calibrated on a validation log, tune the controller
// on both models, verify both designs in closed loop on the nominal and the
// calibrated model (and on a true plant when given), draw the pictures and
// print a summary. Each stage writes its outputs atomically into the output
// folder before the next starts, so a failing stage leaves the earlier ones.
//
// This file only sequences library calls and writes their results; the
// numerics live in identify/ and controller/.
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "cli_common.h"
#include "commands.h"
#include "figures_json.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/verification.h"
#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/report.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"
#include "identify_cli.h"
#include "tune_cli.h"

extern char** environ;

namespace hsd::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kCmd = "calibrate";

// Exit code of tools/plot.py when matplotlib (or pandas) is missing: the
// pictures are skipped, the run is not failed.
constexpr int kPlotLibraryMissing = 3;

struct CalibrateCliOptions {
  std::string params;
  std::vector<std::string> overrides;
  std::string data;
  std::string validate;
  std::string truth;
  std::string out;
  std::vector<std::string> columns;
  std::string separator;
  FitCliOptions fit;
  TunerCliOptions tuner;
  bool no_plots = false;
  bool quiet = false;
};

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

// The worst case of one design on one plant over the design masses.
struct VerifyCell {
  std::string plant, design;
  std::vector<DesignFigures> per_mass;
  DesignFigures worst;
  std::vector<std::string> violations;
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

// Display units of the summary: mm and bar, what rig engineers read.
struct Display {
  double scale;
  const char* unit;
};
Display DisplayOf(Channel c) {
  switch (c) {
    case Channel::kXp:
    case Channel::kXs:
      return {1e3, "mm"};
    case Channel::kP1:
    case Channel::kP2:
      return {1e-5, "bar"};
    default:
      return {1.0, "SI"};
  }
}

std::string Pad(const std::string& s, std::size_t width) {
  return s.size() >= width ? s + " " : s + std::string(width - s.size(), ' ');
}

std::string Sig(double v, int digits = 4) {
  if (!std::isfinite(v)) return Figure(v);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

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
  void StagePlots();
  std::string SummaryText() const;
  std::string Verdict() const;

  std::string OutPath(const std::string& name) const {
    return (dir_ / name).string();
  }
  void Progress(const std::string& line) const {
    if (!c_.quiet) std::cerr << "hsd calibrate: " << line << "\n";
  }
  // Adds a written file to the report under files[key].
  void Wrote(const std::string& key, const std::string& name) {
    report_["files"][key] = name;
    Progress("wrote " + OutPath(name));
  }
  void WriteReport() {
    WriteFileAtomically(OutPath("report.json"), report_.dump(2) + "\n");
  }
  // Runs one stage; false (with *exit_code set) when it failed.
  template <typename Fn>
  bool RunStage(const std::string& name, int index, int count, Fn&& fn,
                int* exit_code);

  const CalibrateCliOptions& c_;
  fs::path dir_;
  Parameters nominal_;
  std::optional<Parameters> truth_;
  LogReadOptions log_options_;
  Log train_;
  IdentifyOptions identify_options_;
  Requirements requirements_;
  TunerOptions tuner_options_;

  IdentifySummary identify_;
  Parameters calibrated_;
  CompareResult compare_;
  std::vector<Design> designs_;  // nominal, calibrated
  std::vector<VerifyCell> cells_;
  std::vector<double> masses_;
  std::vector<std::string> references_;
  std::vector<std::string> completed_;
  std::string plots_note_;
  json report_;
};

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
  std::string kept = "nothing of this run";
  if (!completed_.empty()) {
    kept.clear();
    for (const std::string& s : completed_) {
      kept += (kept.empty() ? "" : ", ") + s;
    }
    kept = "the outputs of " + kept;
  }
  PrintError(kCmd, "stage '" + name + "' failed: " + failure + " (" +
                       dir_.string() + " keeps " + kept + ")");
  *exit_code = code;
  return false;
}

void Calibration::Inputs() {
  OutputPlan plan;
  plan.Input("--params", c_.params);
  plan.Input("--data", c_.data);
  plan.Input("--validate", c_.validate);
  plan.Input("--truth", c_.truth);
  plan.Input("--requirements", c_.tuner.requirements);
  plan.OutputFolder("--out", c_.out);
  plan.Check();
  nominal_ = LoadParameters(c_.params, c_.overrides);
  if (!c_.truth.empty()) truth_ = LoadParameters(c_.truth, {});
  log_options_ = MakeLogReadOptions(c_.columns, c_.separator);
  identify_options_ = MakeIdentifyOptions(c_.fit);
  MakeTunerSetup(c_.tuner, &requirements_, &tuner_options_);
  tuner_options_.num_threads = c_.fit.threads;
  train_ = ReadLog(c_.data, log_options_);

  dir_ = c_.out;
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) {
    throw std::invalid_argument("--out '" + c_.out +
                                "' exists and is not a folder");
  }
  fs::create_directories(dir_, ec);
  if (ec) {
    throw std::invalid_argument("--out '" + c_.out +
                                "': cannot create the folder (" + ec.message() +
                                ")");
  }

  report_ = json::object();
  report_["tool"] = "hsd calibrate";
  report_["toolkit_version"] = ToolkitVersion();
  report_["date"] = UtcNow();
  report_["inputs"] = {
      {"params", c_.params},
      {"data", {{"file", c_.data}, {"sha256", Sha256File(c_.data)}}},
      {"validate", {{"file", c_.validate}}},
      {"truth", c_.truth},
      {"requirements", c_.tuner.requirements}};
  report_["stages"] = json::array();
  report_["files"] = json::object();
  report_["files"]["report"] = "report.json";
}

void Calibration::StageIdentify() {
  IdentifyOptions o = identify_options_;
  if (!c_.quiet) {
    o.progress = [](std::string_view line) {
      std::cerr << "hsd calibrate: identify: " << line << "\n";
    };
  }
  identify_ = Identify(nominal_, train_, o);
  if (!c_.quiet) std::cerr << identify_.BriefReport();
  if (!identify_.ok()) {
    throw StageFailure("the fit failed: " + identify_.message, kExitRunFailed);
  }
  for (const std::string& n : identify_.notes) PrintWarning(kCmd, n);
  for (const std::string& w : identify_.warnings) PrintWarning(kCmd, w);
  const IdentifyOutputs out = FormatIdentifyOutputs(
      identify_, identify_options_, c_.data, c_.params, "hsd calibrate");
  WriteFileAtomically(OutPath("calibrated.toml"), out.toml);
  Wrote("calibrated", "calibrated.toml");
  // Everything downstream uses the file as written, so what is tuned and
  // verified is exactly what a user gets.
  calibrated_ = LoadParameterFile(OutPath("calibrated.toml"));
  report_["identification"] = out.report;

  json params = json::array();
  for (const ParameterEstimate& e : identify_.estimates) {
    const ParamSpec& spec = Spec(e.param);
    json p = {{"key", spec.key},
              {"unit", spec.unit},
              {"log_scale", spec.log_scale},
              {"nominal", nominal_[e.param]},
              {"estimate", e.estimate},
              {"std", JsonFigure(e.std)},
              {"lower95", JsonFigure(e.lower95)},
              {"upper95", JsonFigure(e.upper95)},
              {"identifiable", e.identifiable}};
    if (truth_) {
      const double t = (*truth_)[e.param];
      p["truth"] = t;
      p["truth_inside95"] = t >= e.lower95 && t <= e.upper95;
    }
    params.push_back(p);
  }
  report_["parameters"] = params;
}

void Calibration::StageCompare() {
  // Read here rather than up front: the validation log is this stage's
  // input, and the identification is worth keeping when it is bad.
  const Log validate = ReadLog(c_.validate, log_options_);
  report_["inputs"]["validate"]["sha256"] = Sha256File(c_.validate);
  CompareOptions co;
  co.segment_length = identify_options_.segment_length;
  std::string error;
  if (!co.IsValid(&error)) throw std::invalid_argument(error);
  compare_ = Compare(validate, {nominal_, calibrated_}, co);
  WriteFileAtomically(OutPath("compare.csv"),
                      FormatCompareCsv(validate, compare_));
  Wrote("compare", "compare.csv");
  json sets = json::array();
  const char* labels[] = {"nominal", "calibrated"};
  std::string failed;
  for (std::size_t i = 0; i < compare_.runs.size(); ++i) {
    json set = {{"label", labels[i]}, {"column_suffix", i + 1}};
    for (const CompareRun& run : compare_.runs[i]) {
      json channels = json::array();
      for (const ChannelFit& f : run.channels) {
        channels.push_back({{"channel", Spec(f.channel).name},
                            {"fit_percent", JsonFigure(f.fit_percent)},
                            {"rms", JsonFigure(f.rms)}});
      }
      set[ToString(run.mode)] = {
          {"ok", run.ok}, {"message", run.message}, {"channels", channels}};
      if (!run.ok) {
        failed += std::string(failed.empty() ? "" : "; ") + labels[i] + " " +
                  ToString(run.mode) + ": " + run.message;
      }
    }
    sets.push_back(set);
  }
  report_["compare"] = {{"data", c_.validate},
                        {"samples", compare_.t.size()},
                        {"segment_length_s", co.segment_length},
                        {"segments", compare_.num_segments},
                        {"sets", sets}};
  if (!failed.empty()) {
    throw StageFailure("a simulation on " + c_.validate + " failed: " + failed,
                       kExitRunFailed);
  }
}

void Calibration::StageTune() {
  designs_.clear();
  designs_.push_back(
      {"nominal", nominal_, {}, "gains_nominal.toml", {}, false});
  designs_.push_back({"calibrated", calibrated_, {}, "gains.toml", {}, false});
  json tune = json::object();
  // The calibrated design first: it is the one the user came for.
  for (int k : {1, 0}) {
    Design& d = designs_[k];
    TunerOptions o = tuner_options_;
    if (!c_.quiet) {
      const std::string label = d.label;
      o.progress = [label](const TuneProgress& p) {
        std::fprintf(stderr,
                     "hsd calibrate: tune (%s model): %s: %d evaluations, "
                     "best cost %.6g, %.1f s\n",
                     label.c_str(), p.stage.c_str(), p.evaluations, p.best_cost,
                     p.elapsed);
      };
    }
    d.tune = Tune(d.model, requirements_, o);
    if (!c_.quiet) std::cerr << d.tune.BriefReport() << "\n";
    if (!d.tune.ok()) {
      throw StageFailure(
          "tuning on the " + d.label + " model: " + d.tune.message,
          kExitRunFailed);
    }
    d.gains = d.tune.best.gains;
    GainsRecord record;
    record.model_file = k == 1 ? OutPath("calibrated.toml")
                               : (c_.params.empty() ? "" : c_.params);
    record.model_sha256 =
        record.model_file.empty() ? "" : Sha256File(record.model_file);
    record.requirements = requirements_;
    record.references = ReferenceSet(requirements_, d.model);
    record.options = o;
    record.summary = d.tune;
    SaveGainsFile(OutPath(d.gains_file), d.gains, &record);
    Wrote(k == 1 ? "gains" : "gains_nominal", d.gains_file);
    bool missed = false;
    const std::string lines = FormatDesignLines(d.tune, requirements_, &missed);
    d.meets = !missed;
    if (missed) {
      PrintWarning(kCmd, "the gains tuned on the " + d.label +
                             " model miss the requirements on it:\n" + lines);
    }
    json figures = json::array();
    for (const DesignFigures& f : d.tune.best.figures) {
      figures.push_back(DesignFiguresJson(f));
    }
    tune[d.label] = {
        {"model", k == 1
                      ? "calibrated.toml"
                      : (c_.params.empty() ? "(built-in nominal)" : c_.params)},
        {"gains_file", d.gains_file},
        {"gains",
         {{"a0", d.gains.a0},
          {"a1", d.gains.a1},
          {"a2", d.gains.a2},
          {"k_s", d.gains.k_s},
          {"k_i", d.gains.k_i},
          {"sample_time", d.gains.sample_time}}},
        {"cost", JsonFigure(d.tune.best.cost)},
        {"evaluations", d.tune.evaluations},
        {"wall_time_s", d.tune.wall_time},
        {"meets_requirements", d.meets},
        {"figures", figures}};
  }
  report_["tune"] = tune;
}

void Calibration::StageVerify() {
  // The nominal plant too: each design on its own model is what its tuning
  // promised, and the other rows show what is left of it elsewhere.
  std::vector<Plant> plants = {{"nominal", nominal_},
                               {"calibrated", calibrated_}};
  if (truth_) plants.push_back({"truth", *truth_});
  // One reference set and mass list for every plant, so that the table
  // compares like with like: the calibrated model's.
  references_ = ReferenceSet(requirements_, calibrated_);
  masses_ = DesignMasses(requirements_, calibrated_);
  SignalContext context;
  context.duration = requirements_.duration;
  std::vector<std::unique_ptr<SpecSignal>> signals;
  for (const std::string& r : references_) {
    signals.push_back(ParseSignalSpec(r, context));
  }
  VerificationOptions vo;
  vo.duration = requirements_.duration;
  vo.simulator = tuner_options_.simulator;
  cells_.clear();
  json runs = json::array();
  json traces = json::array();
  for (const Plant& plant : plants) {
    for (const Design& d : designs_) {
      VerifyCell cell;
      cell.plant = plant.label;
      cell.design = d.label;
      for (const double m : masses_) {
        Parameters p = plant.params;
        p.Set(Param::kLoadMass, m);
        std::vector<VerificationRun> mass_runs;
        for (std::size_t r = 0; r < signals.size(); ++r) {
          VerificationRun run =
              RunVerification(p, d.model, d.gains, *signals[r], vo);
          json jr = ClosedLoopFiguresJson(run.figures);
          jr["plant"] = plant.label;
          jr["design"] = d.label;
          jr["mass"] = m;
          jr["reference"] = references_[r];
          jr["simulated"] = run.simulation.ok();
          if (!run.simulation.ok()) {
            jr["failure"] = run.simulation.message;
            PrintWarning(kCmd, "closed loop of the " + d.label +
                                   " design on the " + plant.label +
                                   " plant at " + FormatNumber(m) +
                                   " kg: " + run.simulation.message);
          }
          runs.push_back(jr);
          // Traces at the model's mass: the step responses plotted.
          if (m == calibrated_[Param::kLoadMass]) {
            std::string name = "closed_loop." + plant.label + "." + d.label;
            if (signals.size() > 1) name += ".r" + std::to_string(r + 1);
            name += ".csv";
            WriteFileAtomically(OutPath(name),
                                FormatClosedLoopCsv(run.trajectory));
            traces.push_back({{"plant", plant.label},
                              {"design", d.label},
                              {"mass", m},
                              {"reference", references_[r]},
                              {"file", name}});
            Progress("wrote " + OutPath(name));
          }
          mass_runs.push_back(std::move(run));
        }
        cell.per_mass.push_back(SummarizeRuns(m, mass_runs));
      }
      // Worst case over the masses, as the tuner scores a design.
      DesignFigures& w = cell.worst;
      w = cell.per_mass.front();
      for (const DesignFigures& f : cell.per_mass) {
        std::vector<std::string> v = Violations(requirements_, f);
        for (std::string& s : v) {
          cell.violations.push_back(FormatNumber(f.mass) + " kg: " + s);
        }
        w.simulated = w.simulated && f.simulated;
        w.itae = std::max(w.itae, f.itae);
        w.rms_error = std::max(w.rms_error, f.rms_error);
        w.settling_time = std::max(w.settling_time, f.settling_time);
        w.overshoot = std::max(w.overshoot, f.overshoot);
        w.steady_state_error =
            std::max(w.steady_state_error, f.steady_state_error);
        w.saturated_fraction =
            std::max(w.saturated_fraction, f.saturated_fraction);
        w.peak_u = std::max(w.peak_u, f.peak_u);
      }
      cells_.push_back(std::move(cell));
    }
  }
  report_["files"]["closed_loop"] = traces;
  json summary = json::array();
  for (const VerifyCell& cell : cells_) {
    json per_mass = json::array();
    for (const DesignFigures& f : cell.per_mass) {
      per_mass.push_back(DesignFiguresJson(f));
    }
    json worst = DesignFiguresJson(cell.worst);
    worst.erase("mass");
    summary.push_back({{"plant", cell.plant},
                       {"design", cell.design},
                       {"worst_over_masses", worst},
                       {"per_mass", per_mass},
                       {"requirements_met", cell.violations.empty()},
                       {"violations", cell.violations}});
  }
  report_["verify"] = {{"duration_s", requirements_.duration},
                       {"references", references_},
                       {"masses", masses_},
                       {"summary", summary},
                       {"runs", runs}};
}

// The interpreter and script of the pictures: HSD_PYTHON and
// HSD_PLOT_SCRIPT override the defaults (Debian's python3 and the source
// tree's tools/plot.py).
std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

void Calibration::StagePlots() {
  const std::string python = EnvOr("HSD_PYTHON", "/usr/bin/python3");
  const std::string script = EnvOr("HSD_PLOT_SCRIPT", HSD_PLOT_SCRIPT_DEFAULT);
  if (!fs::exists(python)) {
    plots_note_ = "no pictures: " + python +
                  " is missing (install python3 and python3-matplotlib)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  if (!fs::exists(script)) {
    plots_note_ = "no pictures: the plotting script " + script +
                  " is missing (set HSD_PLOT_SCRIPT to tools/plot.py)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  std::vector<std::string> args = {python, script, "calibrate", dir_.string()};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc =
      posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ);
  if (rc != 0) {
    throw StageFailure("cannot run " + python + ": " + std::strerror(rc),
                       kExitRunFailed);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      throw StageFailure("waiting for " + script + ": " + std::strerror(errno),
                         kExitRunFailed);
    }
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == kPlotLibraryMissing) {
    plots_note_ =
        "no pictures: matplotlib or pandas is missing (install "
        "python3-matplotlib and python3-pandas)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw StageFailure(
        script + " failed (" +
            (WIFEXITED(status)
                 ? "exit code " + std::to_string(WEXITSTATUS(status))
                 : std::string("killed by a signal")) +
            ")",
        kExitRunFailed);
  }
  // The script lists what it drew in plots.json next to the PNGs.
  std::ifstream in(OutPath("plots.json"));
  json listed = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!listed.is_array()) {
    throw StageFailure(script + " did not list its pictures in plots.json",
                       kExitRunFailed);
  }
  report_["files"]["plots"] = listed;
  for (const auto& f : listed)
    Progress("wrote " + OutPath(f.get<std::string>()));
}

std::string Calibration::SummaryText() const {
  std::ostringstream os;
  os << "hsd calibrate: " << c_.data << " -> " << dir_.string() << "\n\n";
  os << "identified on " << c_.data << ": " << identify_.num_samples
     << " samples, " << identify_.num_segments << " segments, "
     << ToString(identify_.termination) << " after " << identify_.iterations
     << " iterations, " << Sig(identify_.wall_time, 3) << " s\n";
  os << "  " << Pad("parameter", 28) << Pad("unit", 12) << Pad("nominal", 11)
     << Pad("calibrated", 11) << Pad("95 % interval", 26);
  if (truth_) os << Pad("truth", 11) << "in interval";
  os << "\n";
  for (const ParameterEstimate& e : identify_.estimates) {
    const ParamSpec& spec = Spec(e.param);
    os << "  " << Pad(std::string(spec.key), 28)
       << Pad(std::string(spec.unit), 12) << Pad(Sig(nominal_[e.param]), 11)
       << Pad(Sig(e.estimate), 11)
       << Pad("[" + Sig(e.lower95) + ", " + Sig(e.upper95) + "]" +
                  (e.identifiable ? "" : " *"),
              26);
    if (truth_) {
      const double t = (*truth_)[e.param];
      os << Pad(Sig(t), 11)
         << (t >= e.lower95 && t <= e.upper95 ? "yes" : "NO");
    }
    os << "\n";
  }
  bool undetermined = false;
  for (const ParameterEstimate& e : identify_.estimates) {
    undetermined = undetermined || !e.identifiable;
  }
  if (undetermined) {
    os << "  * not determined by this log (named in a warning on stderr, "
          "with the excitation that would help)\n";
  }

  if (compare_.runs.size() == 2) {
    os << "\nvalidation on " << c_.validate << " (" << compare_.t.size()
       << " samples): fit % (RMS)\n";
    os << "  " << Pad("", 20) << Pad("nominal", 22) << "calibrated\n";
    for (int mode = 1; mode >= 0; --mode) {
      for (std::size_t ch = 0; ch < compare_.channels.size(); ++ch) {
        const Channel channel = compare_.channels[ch];
        const Display disp = DisplayOf(channel);
        os << "  "
           << Pad(std::string(mode == 1 ? "segments " : "free run ") +
                      std::string(Spec(channel).name),
                  20);
        for (std::size_t i = 0; i < 2; ++i) {
          const CompareRun& run = compare_.runs[i][mode];
          std::string cell = "failed";
          if (run.ok && ch < run.channels.size()) {
            const ChannelFit& f = run.channels[ch];
            cell = Sig(f.fit_percent, 4) + " (" + Sig(f.rms * disp.scale, 3) +
                   " " + disp.unit + ")";
          }
          os << (i == 0 ? Pad(cell, 22) : cell);
        }
        os << "\n";
      }
    }
    os << "  segments: " << compare_.num_segments << " pieces of "
       << FormatNumber(identify_options_.segment_length)
       << " s re-started from the data (the meaningful x_p fit); free run: "
          "one run from the first sample (x_p drifts on a closed-loop "
          "log)\n";
  }

  if (!cells_.empty()) {
    std::string masses;
    for (const double m : masses_) {
      masses += (masses.empty() ? "" : ", ") + FormatNumber(m);
    }
    os << "\nclosed loop, worst case over the masses " << masses
       << " kg, reference " << references_.front()
       << (references_.size() > 1 ? " and others" : "") << " over "
       << FormatNumber(requirements_.duration) << " s:\n";
    os << "  " << Pad("plant", 12) << Pad("design", 12) << Pad("ITAE", 11)
       << Pad("overshoot", 11) << Pad("settling", 12) << Pad("ss error", 11)
       << "requirements\n";
    os << "  " << Pad("", 24) << Pad("[m s^2]", 11) << Pad("[%]", 11)
       << Pad("[s]", 12) << Pad("[mm]", 11) << "\n";
    for (const VerifyCell& cell : cells_) {
      const DesignFigures& w = cell.worst;
      os << "  " << Pad(cell.plant, 12) << Pad(cell.design, 12)
         << Pad(Sig(w.itae, 3), 11) << Pad(Sig(w.overshoot, 3), 11)
         << Pad(Sig(w.settling_time, 3), 12)
         << Pad(Sig(w.steady_state_error * 1e3, 3), 11)
         << (!w.simulated ? "a run failed"
             : cell.violations.empty()
                 ? "met"
                 : "MISSED (" + std::to_string(cell.violations.size()) + ")")
         << "\n";
    }
  }
  const std::string verdict = Verdict();
  if (!verdict.empty()) os << "\n" << verdict;
  if (!plots_note_.empty()) os << "\n" << plots_note_ << "\n";
  return os.str();
}

// Whether calibrating paid off, in two lines: on the validation log (the
// segment fit of every channel) and in closed loop on the truth plant (or
// the calibrated model without one), by worst-case ITAE.
std::string Calibration::Verdict() const {
  std::string out;
  if (compare_.runs.size() == 2 && compare_.runs[0][1].ok &&
      compare_.runs[1][1].ok) {
    const auto& nom = compare_.runs[0][1].channels;
    const auto& cal = compare_.runs[1][1].channels;
    std::string better, worse;
    for (std::size_t i = 0; i < nom.size() && i < cal.size(); ++i) {
      std::string& list =
          cal[i].fit_percent > nom[i].fit_percent ? better : worse;
      list +=
          (list.empty() ? "" : ", ") + std::string(Spec(nom[i].channel).name);
    }
    out += "validation: the calibrated model fits " +
           (worse.empty() ? "every channel better than nominal (" + better + ")"
                          : "worse than nominal on " + worse) +
           "\n";
  }
  const std::string plant = truth_ ? "truth" : "calibrated";
  const VerifyCell* nom = nullptr;
  const VerifyCell* cal = nullptr;
  for (const VerifyCell& c : cells_) {
    if (c.plant != plant) continue;
    (c.design == "nominal" ? nom : cal) = &c;
  }
  if (nom != nullptr && cal != nullptr) {
    const double a = cal->worst.itae, b = nom->worst.itae;
    out += "closed loop on the " + plant +
           " plant: the calibrated design's ITAE " + Sig(a, 3) + " m s^2 is " +
           (a < b ? Sig(100 * (b - a) / b, 2) + " % below"
                  : Sig(100 * (a - b) / b, 2) + " % above") +
           " the nominal design's " + Sig(b, 3) + " (steady-state error " +
           Sig(cal->worst.steady_state_error * 1e3, 3) + " mm against " +
           Sig(nom->worst.steady_state_error * 1e3, 3) + " mm)\n";
  }
  return out;
}

int Calibration::Run() {
  try {
    Inputs();
  } catch (const std::exception& e) {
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
    WriteFileAtomically(OutPath("summary.txt"), summary);
    report_["files"]["summary"] = "summary.txt";
    WriteReport();
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitRunFailed;
  }
  std::cout << summary;
  return kExitOk;
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<CalibrateCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "The main job in one command: identify the drive on --data, compare "
      "nominal and calibrated on --validate, tune the controller on both "
      "models, verify both designs in closed loop on the nominal and the "
      "calibrated model (and on --truth), draw the pictures and print a "
      "summary. --out DIR "
      "receives calibrated.toml, gains.toml (tuned on the calibrated model), "
      "gains_nominal.toml, report.json, compare.csv, closed_loop.*.csv, "
      "summary.txt and the PNGs; a failing stage is named and leaves the "
      "outputs of the earlier ones.");
  AddParamsOptions(sub, &o->params, &o->overrides,
                   "Nominal parameter file: the start of the fit and the "
                   "model it is compared with");
  sub->add_option("--data", o->data,
                  "Training log (CSV) with t, u, x_p, p1, p2 (x_s, v_p, force "
                  "used when present)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--validate", o->validate,
                  "Held-out validation log (CSV), same columns as --data")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--truth", o->truth,
                  "The true plant's parameter file when it is known (an "
                  "emulated rig): the estimates are checked against it and "
                  "both designs are verified on it")
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "Output folder (created when missing)")
      ->required();
  AddLogFormatOptions(sub, &o->columns, &o->separator, "both logs");
  AddFitOptions(sub, &o->fit);
  AddTunerOptions(sub, &o->tuner, /*thread_flag=*/"", /*rtol_flag=*/"");
  sub->add_flag("--no-plots", o->no_plots, "Skip the pictures");
  AddQuietOption(sub, &o->quiet, "No progress on stderr");
  sub->footer(
      "\nStages, in order: identify, compare, tune, verify, plots. --threads "
      "is used by identify and by tune. The pictures come from " +
      std::string(HSD_PLOT_SCRIPT_DEFAULT) +
      " run by /usr/bin/python3 (override with HSD_PLOT_SCRIPT and "
      "HSD_PYTHON); without Python or matplotlib they are skipped with a "
      "message.\n" +
      RequirementsHelp() +
      ExitCodesHelp("a stage's solver did not succeed; a design that misses "
                    "the requirements is a finding (MISSED in the summary, "
                    "exit 0), a bad --validate log is bad input (2, found "
                    "in the compare stage)"));
  commands->entries.emplace_back(sub, [o] { return Calibration(*o).Run(); });
}

}  // namespace hsd::app
