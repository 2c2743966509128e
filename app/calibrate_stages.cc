// hsd calibrate's stages identify, compare, tune and verify: each calls the
// libraries and writes its outputs atomically into the staging folder.
#include <algorithm>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calibrate.h"
#include "cli_common.h"
#include "figures_json.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/verification.h"
#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/report.h"
#include "hsd/identify/verdict.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"
#include "interrupt.h"
#include "tune_cli.h"

namespace hsd::app::calibrate {

using nlohmann::json;

namespace {

// The fit's estimates with their full correlation, in the fitting scale;
// parameters the data does not determine are left out (with a note).
PlantUncertainty FitUncertainty(const IdentifySummary& s) {
  PlantUncertainty u;
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < s.estimates.size(); ++i) {
    const ParameterEstimate& e = s.estimates[i];
    const ParamSpec& spec = Spec(e.param);
    if (!std::isfinite(e.std)) {
      u.notes.push_back(std::string(spec.key) +
                        " is not determined by the data: kept at its "
                        "estimate");
      continue;
    }
    UncertainParameter p;
    p.param = e.param;
    p.log_scale = spec.log_scale;
    p.estimate = e.estimate;
    p.theta_std = spec.log_scale ? e.std / e.estimate : e.std;
    p.lower = e.lower_bound;
    p.upper = e.upper_bound;
    u.parameters.push_back(p);
    kept.push_back(i);
  }
  if (s.correlation.size() == s.estimates.size()) {
    for (const std::size_t a : kept) {
      std::vector<double> row;
      for (const std::size_t b : kept) row.push_back(s.correlation[a][b]);
      u.correlation.push_back(row);
    }
  }
  return u;
}

}  // namespace

void Calibration::StageIdentify() {
  IdentifyOptions o = identify_options_;
  if (!c_.quiet) {
    o.progress = [](std::string_view line) {
      PrintToStderr("hsd calibrate: identify: " + std::string(line) + "\n");
    };
  }
  const std::string unresolved = UnresolvedDynamicsWarning(nominal_, train_);
  if (!unresolved.empty()) PrintWarning(kCmd, unresolved);
  identify_ = IdentifyFitData(nominal_, train_data_, o);
  if (!unresolved.empty()) {
    identify_.warnings.insert(identify_.warnings.begin(), unresolved);
  }
  if (!c_.quiet) PrintToStderr(identify_.BriefReport());
  if (!identify_.ok()) {
    throw StageFailure("the fit failed: " + identify_.message, kExitRunFailed);
  }
  PrintFitNotesAndWarnings(kCmd, identify_, unresolved.empty() ? 0 : 1);
  const IdentifyOutputs out =
      FormatIdentifyOutputs(identify_, identify_options_, train_data_.paths,
                            c_.params, "hsd calibrate");
  WriteFileAtomically(StagedPath("calibrated.toml"), out.toml);
  Wrote("calibrated", "calibrated.toml");
  // Everything downstream uses the file as written, so what is tuned and
  // verified is exactly what a user gets.
  calibrated_ = LoadParameterFile(StagedPath("calibrated.toml"));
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
  co.fit_end_stops = identify_options_.fit_end_stops;
  std::string error;
  if (!co.IsValid(&error)) throw std::invalid_argument(error);
  compare_ = Compare(validate, {nominal_, calibrated_}, co);
  WriteFileAtomically(StagedPath("compare.csv"),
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
        channels.push_back({{"channel", f.name},
                            {"fit_percent", JsonFigure(f.fit_percent)},
                            {"rms", JsonFigure(f.rms)}});
      }
      set[ToString(run.mode)] = {
          {"ok", run.ok}, {"message", run.message}, {"channels", channels}};
      if (run.mode == CompareMode::kSegments && run.ok) {
        set["segments"]["diagnostics"] = DiagnosticsJson(run.diagnostics);
      }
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
  Judge();
}

void Calibration::Judge() {
  structure_ = StructureFindingsOf(identify_.diagnostics, "training fit");
  if (compare_.runs.size() == 2) {
    for (const CompareRun& run : compare_.runs[1]) {
      if (run.mode != CompareMode::kSegments || !run.ok) continue;
      for (StructureFinding& f :
           StructureFindingsOf(run.diagnostics, "validation")) {
        structure_.push_back(std::move(f));
      }
    }
  }
  verdict_ =
      JudgeCalibration(identify_, compare_, structure_, verdict_options_);
  VerdictJson();
}

void Calibration::VerdictJson() {
  report_["verdict"] = app::VerdictJson(verdict_, verdict_options_);
}

void Calibration::StageTune() {
  designs_.clear();
  designs_.push_back(
      {"nominal", nominal_, {}, "gains_nominal.toml", {}, false});
  designs_.push_back({"calibrated", calibrated_, {}, "gains.toml", {}, false});
  json tune = json::object();
  if (c_.tuner.uncertainty > 0) {
    uncertainty_ = FitUncertainty(identify_);
    for (const std::string& p : c_.tuner.perturb) {
      uncertainty_.perturbations.push_back(ParsePerturbation(p));
    }
    for (const std::string& n : uncertainty_.notes) PrintWarning(kCmd, n);
  }
  // The calibrated design first: it is the one the user came for.
  for (int k : {1, 0}) {
    Design& d = designs_[k];
    TunerOptions o = tuner_options_;
    // Robust on the calibrated model's uncertainty; the nominal design is
    // what tuning without a calibration gives.
    if (k == 1) DrawTuningPlants(c_.tuner, d.model, uncertainty_, true, &o);
    if (!c_.quiet) {
      const std::string label = d.label;
      o.progress = [label](const TuneProgress& p) {
        PrintToStderr(
            TuneProgressLine("hsd calibrate: tune (" + label + " model)", p));
      };
    }
    d.tune = Tune(d.model, requirements_, o);
    if (!c_.quiet) PrintToStderr(d.tune.BriefReport() + "\n");
    if (!d.tune.ok()) {
      throw StageFailure(
          "tuning on the " + d.label + " model: " + d.tune.message,
          kExitRunFailed);
    }
    d.gains = LinearizingGains::FromGainSet(d.tune.best.gains);
    GainsRecord record;
    record.model_file = k == 1 ? OutPath("calibrated.toml")
                               : (c_.params.empty() ? "" : c_.params);
    // The path the file has once the run ends, the hash of its bytes now.
    record.model_sha256 =
        k == 1
            ? Sha256File(StagedPath("calibrated.toml"))
            : (record.model_file.empty() ? "" : Sha256File(record.model_file));
    record.requirements = requirements_;
    record.references = ReferenceSet(requirements_, d.model);
    record.options = o;
    record.summary = d.tune;
    SaveGainsFile(StagedPath(d.gains_file), d.gains, &record);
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
            WriteFileAtomically(StagedPath(name),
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
        if (requirements_.BoundsMargins()) {
          AddMargins(p, d.model, d.gains.ToGainSet(), &cell.per_mass.back());
        }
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
        w.hold_peak_to_peak =
            std::max(w.hold_peak_to_peak, f.hold_peak_to_peak);
        w.hold_sign_changes =
            std::max(w.hold_sign_changes, f.hold_sign_changes);
        if (f.limit_cycle && !w.limit_cycle)
          w.cycle_frequency = f.cycle_frequency;
        w.limit_cycle = w.limit_cycle || f.limit_cycle;
        // The smallest margin; NaN (not computed) wins, so it is not lost.
        for (auto field :
             {&DesignFigures::delay_margin, &DesignFigures::gain_margin}) {
          if (std::isnan(f.*field) || f.*field < w.*field) w.*field = f.*field;
        }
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
  // A design that cycles on the rig (or on its own model) is no
  // calibration to use, whatever the fit said.
  std::vector<ClosedLoopHold> holds;
  for (const VerifyCell& cell : cells_) {
    if (cell.design != "calibrated" || cell.plant == "nominal") continue;
    for (const DesignFigures& f : cell.per_mass) {
      holds.push_back({cell.plant, cell.plant == "truth", f.mass,
                       f.hold_peak_to_peak, requirements_.max_hold_peak_to_peak,
                       f.hold_sign_changes, requirements_.max_hold_sign_changes,
                       f.limit_cycle, f.cycle_frequency});
    }
  }
  JudgeClosedLoop(holds, &verdict_);
  VerdictJson();
  VerifyOnDraws();
}

void Calibration::VerifyOnDraws() {
  draw_cells_.clear();
  if (uncertainty_.empty() || c_.tuner.uncertainty == 0) return;
  // Fresh draws: another seed than the tuning's.
  TunerCliOptions fresh = c_.tuner;
  fresh.seed = c_.tuner.seed + 1;
  if (c_.tuner.verify_draws > 0) fresh.uncertainty = c_.tuner.verify_draws;
  TunerOptions o = tuner_options_;
  DrawTuningPlants(fresh, calibrated_, uncertainty_, false, &o);
  o.include_model = false;
  o.cvar_level = 1.0;
  json cells = json::array();
  for (const Design& d : designs_) {
    DrawCell cell;
    cell.design = d.label;
    cell.evaluation =
        EvaluateDesign(d.model, requirements_, d.gains.ToGainSet(), o);
    const DesignEvaluation& e = cell.evaluation;
    cell.lower_bound = WilsonLowerBound(e.plants_meeting, e.plants, 0.95);
    cell.worst = UncertainValuesText(uncertainty_, o.plants[e.worst_plant]);
    cells.push_back({{"design", d.label},
                     {"draws", e.plants},
                     {"meeting", e.plants_meeting},
                     {"lower_bound_95", cell.lower_bound},
                     {"worst_draw", cell.worst}});
    draw_cells_.push_back(std::move(cell));
  }
  report_["verify"]["uncertainty"] = {{"seed", fresh.seed},
                                      {"confidence", c_.tuner.confidence},
                                      {"bound", "Wilson score, one-sided"},
                                      {"designs", cells}};
}

}  // namespace hsd::app::calibrate
