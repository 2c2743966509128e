// hsd verify: a controller (the linearising one by default, or --controller
// pid), built on a model parameter set, in closed loop with a plant
// parameter set; step-response and whole-run figures, one column per gains
// file (side by side).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "figures_json.h"
#include "hsd/controller/closed_loop.h"
#include "hsd/controller/controller.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/margins.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/verification.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"
#include "tune_cli.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "verify";

struct VerifyOptions {
  std::string controller = std::string(LinearizingFamily().name);
  std::string plant;
  std::vector<std::string> models;
  std::vector<std::string> gains;
  std::vector<std::string> references;
  std::vector<double> masses;
  std::string requirements;
  double duration = 0;  // 0: the requirements' duration, or 1 s
  double rtol = SimulatorOptions().rtol;
  std::string out;
  std::string report;
  bool allow_unstable = false;
  bool margins = false;
  bool quiet = false;
  // Verification with a probability: fresh draws of the plant file's
  // identified uncertainty (tune_cli.h; its seed differs from hsd tune's).
  TunerCliOptions draws = [] {
    TunerCliOptions c;
    c.seed = 2;
    return c;
  }();
};

// One column's design on the draws.
struct DrawResult {
  DesignEvaluation evaluation;
  double lower_bound = 0;  // Wilson, one-sided
};

// One controller: a gains file (or the family's start gains, for the
// linearising family the model's own [controller] values) and the model it
// is built on.
struct Column {
  std::string label;       // "[1]"
  std::string gains_file;  // "" for the start gains
  std::string model_file;  // "" for the plant file
  Parameters model;
  GainSet gains;
};

// Everything the runs need, checked.
struct VerifySetup {
  Parameters plant;
  const ControllerFamily* family = nullptr;
  std::vector<Column> columns;
  Requirements requirements;
  bool have_requirements = false;
  std::vector<std::string> references;
  std::vector<std::unique_ptr<SpecSignal>> signals;
  std::vector<double> masses;
  double duration = 1.0;
  SimulatorOptions sim;
  PlantUncertainty uncertainty;
  std::vector<Parameters> draws;
};

// The confidence of the bound on the fraction of draws that meet the
// requirements [-].
constexpr double kBoundConfidence = 0.95;

// Every (column, mass, reference) run, in that order.
struct RunGrid {
  std::size_t nc = 0, nm = 0, nr = 0;
  std::vector<VerificationRun> runs;
  VerificationRun& at(std::size_t c, std::size_t m, std::size_t r) {
    return runs[(c * nm + m) * nr + r];
  }
};

std::string Row(const std::string& label,
                const std::vector<std::string>& cells) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "  %-30s", label.c_str());
  std::string line = buf;
  for (const std::string& c : cells) {
    std::snprintf(buf, sizeof buf, " %16s", c.c_str());
    line += buf;
  }
  return line + "\n";
}

// traces.csv -> traces.g1.m20.r1.csv, naming only the dimensions that vary.
std::string TracePath(const std::string& out, std::size_t gi, std::size_t ng,
                      double mass, std::size_t nm, std::size_t ri,
                      std::size_t nr) {
  if (ng == 1 && nm == 1 && nr == 1) return out;
  std::filesystem::path p(out);
  std::string tag;
  if (ng > 1) tag += ".g" + std::to_string(gi + 1);
  if (nm > 1) tag += ".m" + FormatNumber(mass);
  if (nr > 1) tag += ".r" + std::to_string(ri + 1);
  return (p.parent_path() / (p.stem().string() + tag + p.extension().string()))
      .string();
}

// Column i: its model and gains; gains the family's stability check
// rejects are an error unless --allow-unstable.
Column LoadColumn(const VerifyOptions& o, const VerifySetup& s, std::size_t i) {
  Column c;
  c.label = "[" + std::to_string(i + 1) + "]";
  c.model_file = o.models.empty()       ? ""
                 : o.models.size() == 1 ? o.models[0]
                                        : o.models[i];
  c.model = c.model_file.empty() ? s.plant : LoadParameters(c.model_file, {});
  if (o.gains.empty()) {
    c.gains = s.family->start(c.model);
  } else {
    c.gains_file = o.gains[i];
    GainsFileInfo info;
    c.gains = LoadGainsFile(c.gains_file, *s.family, &info);
    const std::string model_path =
        c.model_file.empty() ? o.plant : c.model_file;
    if (!info.model_sha256.empty() && !model_path.empty() &&
        Sha256File(model_path) != info.model_sha256) {
      PrintWarning(kCmd, c.gains_file +
                             " was tuned on a model file with "
                             "another SHA-256 than " +
                             model_path);
    }
  }
  std::string why;
  if (s.family->stable != nullptr && !s.family->stable(c.gains, &why)) {
    const std::string what =
        (c.gains_file.empty() ? "the model's controller gains"
                              : "gains file '" + c.gains_file + "'") +
        ": the linear closed loop is not Hurwitz (" + why + ")";
    if (!o.allow_unstable) {
      throw std::invalid_argument(
          what + "; pass --allow-unstable to simulate it anyway");
    }
    PrintWarning(kCmd, what + "; simulating it anyway");
  }
  return c;
}

// The reference signals: parsed, without holds, inside the plant's stroke.
void LoadReferences(const VerifyOptions& o, VerifySetup* s) {
  s->references = o.references;
  if (s->references.empty()) {
    s->references = s->have_requirements
                        ? ReferenceSet(s->requirements, s->plant)
                        : DefaultReferences(s->plant, s->duration);
  }
  SignalContext context;
  context.duration = s->duration;
  for (const std::string& r : s->references) {
    s->signals.push_back(ParseSignalSpec(r, context));
    if (!s->signals.back()->holds().empty()) {
      throw std::invalid_argument(
          "--reference '" + r +
          "' has a hold segment; holds close the valve for rig logs "
          "(hsd generate), the controller under test tracks every "
          "reference");
    }
    const double lo = s->signals.back()->Min(), hi = s->signals.back()->Max();
    if (lo < 0 || hi > s->plant[Param::kStroke]) {
      throw std::invalid_argument(
          "--reference '" + r + "' leaves the stroke [0, " +
          FormatNumber(s->plant[Param::kStroke]) + "] m of the plant");
    }
  }
}

// The setup of the flags; throws for bad input.
VerifySetup LoadSetup(const VerifyOptions& o) {
  OutputPlan plan;
  plan.Input("--plant", o.plant);
  for (const std::string& m : o.models) plan.Input("--model", m);
  for (const std::string& g : o.gains) plan.Input("--gains", g);
  plan.Input("--requirements", o.requirements);
  plan.Output("--out", o.out);
  plan.Output("--report", o.report);
  plan.Check();
  VerifySetup s;
  s.family = &FindControllerFamily(o.controller);
  s.sim.rtol = o.rtol;
  s.plant = LoadParameters(o.plant, {});
  if (!o.requirements.empty()) {
    s.requirements = LoadRequirementsFile(o.requirements, *s.family);
    s.have_requirements = true;
    s.duration = s.requirements.duration;
  }
  if (o.duration > 0) s.duration = o.duration;
  if (!(s.duration > 0) || !std::isfinite(s.duration)) {
    throw std::invalid_argument("--duration must be a positive number of s");
  }
  if (o.models.size() > 1 && o.models.size() != o.gains.size()) {
    throw std::invalid_argument("give --model once or once per --gains (" +
                                std::to_string(o.gains.size()) + " --gains, " +
                                std::to_string(o.models.size()) + " --model)");
  }
  const std::size_t n = std::max<std::size_t>(1, o.gains.size());
  for (std::size_t i = 0; i < n; ++i) s.columns.push_back(LoadColumn(o, s, i));
  for (const Column& c : s.columns) {
    ClosedLoopOptions loop;
    loop.sample_time = c.gains.sample_time();
    loop.duration = s.duration;
    std::string why;
    if (!loop.IsValid(&why)) {
      throw InputError((c.gains_file.empty()
                            ? std::string("the start gains")
                            : "--gains '" + c.gains_file + "'") +
                       ": " + why);
    }
  }
  s.masses = o.masses;
  if (s.masses.empty()) {
    s.masses = s.have_requirements
                   ? DesignMasses(s.requirements, s.plant)
                   : std::vector<double>{s.plant[Param::kLoadMass]};
  }
  for (const double m : s.masses) {
    if (!(m > 0) || !std::isfinite(m)) {
      throw std::invalid_argument("--mass must be a positive number of kg");
    }
  }
  LoadReferences(o, &s);
  std::string error;
  if (!s.sim.IsValid(&error)) throw std::invalid_argument(error);
  s.uncertainty = LoadTuningUncertainty(o.draws, o.plant);
  TunerOptions drawn;
  DrawTuningPlants(o.draws, s.plant, s.uncertainty, false, &drawn);
  s.draws = std::move(drawn.plants);
  return s;
}

// Every column's design on the draws, at the requirement masses (the
// defaults without --requirements) plus the column model's, as hsd tune
// scores it.
std::vector<DrawResult> RunDraws(const VerifySetup& s) {
  std::vector<DrawResult> out;
  if (s.draws.empty()) return out;
  Requirements r = s.requirements;
  r.masses = s.masses;
  r.references = s.references;
  r.duration = s.duration;
  TunerOptions options;
  options.simulator = s.sim;
  options.plants = s.draws;
  options.include_model = false;
  for (const Column& c : s.columns) {
    options.controller = std::string(c.gains.family().name);
    DrawResult d;
    d.evaluation = EvaluateDesign(c.model, r, c.gains, options);
    d.lower_bound = WilsonLowerBound(d.evaluation.plants_meeting,
                                     d.evaluation.plants, kBoundConfidence);
    out.push_back(std::move(d));
  }
  return out;
}

// The fraction of draws each column meets the requirements on, its bound
// and the costliest draw.
std::string DrawLines(const VerifyOptions& o, const VerifySetup& s,
                      const std::vector<DrawResult>& results) {
  if (results.empty()) return "";
  std::ostringstream os;
  os << "\nuncertainty: " << s.draws.size() << " draws of " << o.plant
     << " (seed " << o.draws.seed << ", confidence "
     << FormatNumber(o.draws.confidence) << "), requirements of "
     << (o.requirements.empty() ? std::string("(defaults)") : o.requirements)
     << "\n";
  for (std::size_t c = 0; c < results.size(); ++c) {
    const DesignEvaluation& e = results[c].evaluation;
    os << "  " << s.columns[c].label << " " << e.plants_meeting << " of "
       << e.plants << " draws meet every requirement ("
       << Figure(100.0 * e.plants_meeting / e.plants) << " %); "
       << FormatNumber(100 * kBoundConfidence) << " % lower confidence bound "
       << Figure(100.0 * results[c].lower_bound)
       << " % (Wilson score, one-sided)\n";
    os << "      costliest draw " << e.worst_plant + 1 << ": "
       << UncertainValuesText(s.uncertainty, s.draws[e.worst_plant]);
    const std::vector<DesignFigures>& w = e.worst_figures;
    std::vector<std::string> v;
    for (const DesignFigures& f : w) {
      for (const std::string& x : Violations(s.requirements, f)) {
        v.push_back(FormatNumber(f.mass) + " kg: " + x);
      }
    }
    os << (v.empty() ? "; meets the requirements" : "; MISSES");
    for (std::size_t i = 0; i < v.size(); ++i) {
      os << (i > 0 ? ";" : "") << " " << v[i];
    }
    os << "\n";
  }
  return os.str();
}

// Runs every (column, mass, reference); a run that fails or touches an end
// stop is reported on stderr. Returns kExitRunFailed when one failed, else
// kExitOk; throws when a run could not start.
int RunAll(const VerifySetup& s, RunGrid* grid) {
  grid->nc = s.columns.size();
  grid->nm = s.masses.size();
  grid->nr = s.references.size();
  grid->runs.assign(grid->nc * grid->nm * grid->nr, {});
  int code = kExitOk;
  VerificationOptions vo;
  vo.duration = s.duration;
  vo.simulator = s.sim;
  for (std::size_t c = 0; c < grid->nc; ++c) {
    const Column& col = s.columns[c];
    for (std::size_t m = 0; m < grid->nm; ++m) {
      Parameters p = s.plant;
      p.Set(Param::kLoadMass, s.masses[m]);
      const std::string where =
          col.label + " mass " + FormatNumber(s.masses[m]) + " kg";
      for (std::size_t r = 0; r < grid->nr; ++r) {
        VerificationRun& run = grid->at(c, m, r);
        run = RunVerification(p, col.model, col.gains, *s.signals[r], vo);
        if (!run.simulation.ok()) {
          code = kExitRunFailed;
          PrintError(kCmd, where + ", reference " + std::to_string(r + 1) +
                               ": " + run.simulation.message);
        } else if (run.simulation.end_stop_contact) {
          PrintWarning(kCmd,
                       where + ": the piston reached an end stop at t = " +
                           Figure(run.simulation.first_contact_time) + " s");
        }
      }
    }
  }
  return code;
}

// "[1] gains FILE, model FILE: a0 0, a1 ..., T_s 0.001 s".
std::string GainsLine(const Column& c) {
  const GainSet& g = c.gains;
  const std::string start =
      "(" + std::string(g.family().start_description) + ")";
  return c.label + " gains " + (c.gains_file.empty() ? start : c.gains_file) +
         ", model " +
         (c.model_file.empty() ? "(the plant file)" : c.model_file) + ": " +
         SearchableGainsText(g, &Figure) + ", " +
         std::string(g.specs()[g.family().sample_time_gain].symbol) + " " +
         Figure(g.sample_time()) + " s\n";
}

// One table row: a figure of each column's run, "n/a" where it has none.
template <typename Cell>
std::string FigureRow(const std::string& label, std::size_t nc, Cell cell) {
  std::vector<std::string> cells;
  for (std::size_t c = 0; c < nc; ++c) cells.push_back(cell(c));
  return Row(label, cells);
}

// The rows of one reference step: label and cell.
struct StepRow {
  const char* label;
  std::string (*cell)(const StepMetrics&);
};

std::string LimitCycleCell(const StepMetrics& x) {
  return x.hold.limit_cycle ? Figure(x.hold.frequency) : "none";
}

// The step and whole-run rows of one (mass, reference), one cell per
// column.
std::string FigureTable(const VerifySetup& s, RunGrid& grid, std::size_t m,
                        std::size_t r) {
  static const StepRow kStepRows[] = {
      {"  rise time 10-90 % [s]",
       [](const StepMetrics& x) { return Figure(x.rise_time); }},
      {"  settling time 2 % [s]",
       [](const StepMetrics& x) { return Figure(x.settling_time); }},
      {"  overshoot [%]",
       [](const StepMetrics& x) { return Figure(x.overshoot); }},
      {"  steady-state error [m]",
       [](const StepMetrics& x) { return Figure(x.steady_state_error); }},
  };
  static const StepRow kHoldRows[] = {
      {"  peak-to-peak x_p [m]",
       [](const StepMetrics& x) { return Figure(x.hold.peak_to_peak); }},
      {"  sign changes of u",
       [](const StepMetrics& x) {
         return std::to_string(x.hold.sign_changes);
       }},
      {"  limit cycle [Hz]", &LimitCycleCell},
  };
  struct RunRow {
    const char* label;
    double RunMetrics::*field;
  };
  static const RunRow kRunRows[] = {
      {"  ITAE [m s^2]", &RunMetrics::itae},
      {"  RMS tracking error [m]", &RunMetrics::rms_error},
      {"  peak |u| [V]", &RunMetrics::peak_u},
      {"  saturated fraction [-]", &RunMetrics::saturated_fraction},
  };
  std::ostringstream os;
  std::vector<std::string> header;
  for (const Column& c : s.columns) header.push_back(c.label);
  os << "\nmass " << FormatNumber(s.masses[m]) << " kg, reference "
     << s.references[r] << " over " << FormatNumber(s.duration) << " s\n";
  os << Row("", header);
  const auto& steps0 = grid.at(0, m, r).figures.steps;
  for (std::size_t k = 0; k < steps0.size(); ++k) {
    const ReferenceStep& st = steps0[k].step;
    const HoldMetrics& h = steps0[k].hold;
    os << "  step " << k + 1 << " at " << FormatNumber(st.time)
       << " s: " << FormatNumber(st.from) << " -> " << FormatNumber(st.to)
       << " m\n";
    auto rows = [&](const auto& table) {
      for (const StepRow& row : table) {
        os << FigureRow(row.label, grid.nc, [&](std::size_t c) -> std::string {
          const auto& steps = grid.at(c, m, r).figures.steps;
          return k < steps.size() ? row.cell(steps[k]) : "n/a";
        });
      }
    };
    rows(kStepRows);
    os << "    end of the hold, " << Figure(h.start) << "-" << Figure(h.end)
       << " s\n";
    rows(kHoldRows);
  }
  os << "  whole run\n";
  for (const RunRow& row : kRunRows) {
    os << FigureRow(row.label, grid.nc, [&](std::size_t c) {
      return Figure(grid.at(c, m, r).figures.run.*row.field);
    });
  }
  return os.str();
}

// "  [1] met" or "  [1] MISSED: ..." per column at mass m; *missed is set
// when one is missed.
std::string RequirementLines(const VerifyOptions& o, const VerifySetup& s,
                             RunGrid& grid, std::size_t m, bool* missed) {
  std::ostringstream os;
  os << "\nmass " << FormatNumber(s.masses[m]) << " kg: requirements of "
     << o.requirements << "\n";
  for (std::size_t c = 0; c < grid.nc; ++c) {
    const std::span<const VerificationRun> mine(&grid.at(c, m, 0), grid.nr);
    const auto v = Violations(s.requirements, SummarizeRuns(s.masses[m], mine));
    os << "  " << s.columns[c].label << " ";
    if (v.empty()) {
      os << "met\n";
    } else {
      *missed = true;
      os << "MISSED:";
      for (std::size_t i = 0; i < v.size(); ++i) {
        os << (i > 0 ? ";" : "") << " " << v[i];
      }
      os << "\n";
    }
  }
  return os.str();
}

// --margins: per mass, each column's loop linearised at rest at the
// plant's initial.position.
std::string MarginLines(const VerifySetup& s) {
  std::ostringstream os;
  os << "\nmargins, the loop linearised at rest at "
     << FormatNumber(s.plant[Param::kInitialPosition])
     << " m (delay margin at the valve input, gain margin of the outer "
        "loop):\n";
  for (const double m : s.masses) {
    Parameters p = s.plant;
    p.Set(Param::kLoadMass, m);
    for (const Column& c : s.columns) {
      const LoopMargins g = ComputeMargins(p, c.model, c.gains);
      os << "  mass " << FormatNumber(m) << " kg " << c.label << ": ";
      if (!g.ok) {
        os << g.message << "\n";
        continue;
      }
      os << "delay margin " << Figure(g.delay_margin) << " s";
      if (std::isfinite(g.crossover)) {
        os << " (crossover " << Figure(g.crossover) << " rad/s, phase margin "
           << Figure(g.phase_margin) << " deg)";
      }
      os << ", gain margin " << Figure(g.gain_margin) << "\n";
    }
  }
  return os.str();
}

// The whole printed report; *missed tells whether a requirement was missed.
std::string FormatReport(const VerifyOptions& o, const VerifySetup& s,
                         RunGrid& grid, bool* missed) {
  std::string out = "plant: " + (o.plant.empty() ? "nominal" : o.plant) + "\n";
  for (const Column& c : s.columns) out += GainsLine(c);
  *missed = false;
  for (std::size_t m = 0; m < grid.nm; ++m) {
    for (std::size_t r = 0; r < grid.nr; ++r) out += FigureTable(s, grid, m, r);
    if (s.have_requirements) out += RequirementLines(o, s, grid, m, missed);
  }
  return out;
}

void WriteTraces(const VerifyOptions& o, const VerifySetup& s, RunGrid& grid) {
  for (std::size_t c = 0; c < grid.nc; ++c) {
    for (std::size_t m = 0; m < grid.nm; ++m) {
      for (std::size_t r = 0; r < grid.nr; ++r) {
        const std::string path =
            TracePath(o.out, c, grid.nc, s.masses[m], grid.nm, r, grid.nr);
        WriteFileAtomically(path,
                            FormatClosedLoopCsv(grid.at(c, m, r).trajectory));
        if (!o.quiet) std::cerr << "hsd verify: wrote " << path << "\n";
      }
    }
  }
}

void WriteJsonReport(const VerifyOptions& o, const VerifySetup& s,
                     RunGrid& grid, const std::vector<DrawResult>& draws) {
  nlohmann::json j;
  j["plant"] = o.plant;
  j["duration"] = s.duration;
  j["references"] = s.references;
  j["masses"] = s.masses;
  j["columns"] = nlohmann::json::array();
  for (std::size_t c = 0; c < grid.nc; ++c) {
    nlohmann::json col;
    col["gains_file"] = s.columns[c].gains_file;
    col["model_file"] = s.columns[c].model_file;
    col["gains"] = GainsJson(s.columns[c].gains);
    col["runs"] = nlohmann::json::array();
    for (std::size_t m = 0; m < grid.nm; ++m) {
      for (std::size_t r = 0; r < grid.nr; ++r) {
        nlohmann::json run = ClosedLoopFiguresJson(grid.at(c, m, r).figures);
        run["mass"] = s.masses[m];
        run["reference"] = s.references[r];
        run["simulated"] = grid.at(c, m, r).simulation.ok();
        col["runs"].push_back(run);
      }
    }
    if (c < draws.size()) {
      const DesignEvaluation& e = draws[c].evaluation;
      col["uncertainty"] = {
          {"draws", e.plants},
          {"meeting", e.plants_meeting},
          {"fraction", static_cast<double>(e.plants_meeting) / e.plants},
          {"lower_bound", draws[c].lower_bound},
          {"bound", "Wilson score, one-sided"},
          {"bound_confidence", kBoundConfidence},
          {"worst_draw", e.worst_plant + 1},
          {"worst_draw_parameters",
           UncertainValuesText(s.uncertainty, s.draws[e.worst_plant])}};
    }
    j["columns"].push_back(col);
  }
  if (!draws.empty()) {
    j["uncertainty"] = {{"seed", o.draws.seed},
                        {"confidence", o.draws.confidence}};
  }
  WriteFileAtomically(o.report, j.dump(2) + "\n");
}

int RunVerify(const VerifyOptions& o) {
  VerifySetup setup;
  RunGrid grid;
  std::vector<DrawResult> draws;
  int run_code = kExitOk;
  int code = RunStage(kCmd, kExitForException, [&] {
    setup = LoadSetup(o);
    run_code = RunAll(setup, &grid);
    draws = RunDraws(setup);
  });
  if (code != kExitOk) return code;
  for (const std::string& note : setup.uncertainty.notes) {
    PrintWarning(kCmd, note);
  }
  bool missed = false;
  std::cout << FormatReport(o, setup, grid, &missed);
  std::cout << DrawLines(o, setup, draws);
  if (o.margins) {
    code = RunStage(kCmd, kExitForException,
                    [&] { std::cout << MarginLines(setup); });
    if (code != kExitOk) return code;
  }
  code = RunStage(kCmd, kExitRunFailed, [&] {
    if (!o.out.empty()) WriteTraces(o, setup, grid);
    if (!o.report.empty()) WriteJsonReport(o, setup, grid, draws);
  });
  if (code != kExitOk) return code;
  if (run_code != kExitOk) return run_code;
  return missed ? kExitRunFailed : kExitOk;
}

}  // namespace

void AddVerifyCommand(CLI::App& app, Commands* commands) {
  const auto [sub, o] = AddCommand<VerifyOptions>(
      app, commands, kCmd, RunVerify,
      "Run the linearising controller (docs/model.md section 4), or the one of "
      "--controller, built on --model, in closed loop with --plant, and report "
      "per reference step the rise "
      "time (10-90 %), settling time (2 % band), overshoot and steady-state "
      "error, at the end of its hold (the last half of the step's window) the "
      "peak-to-peak position, the sign changes of u (1 mV dead band) and, "
      "when they are regular, the limit cycle's frequency, and over the run "
      "ITAE, RMS tracking error, peak |u| and the saturated fraction. Repeat "
      "--gains (and --model) for side-by-side "
      "columns.");
  AddControllerOption(sub, &o->controller);
  AddInputFileOption(sub, "--plant", &o->plant, "Plant parameter file (TOML)")
      ->required();
  AddInputFileOption(sub, "--model", &o->models,
                     "Parameter file the controller linearises with: once for "
                     "every --gains, or once per --gains in the same order; "
                     "default: the plant file");
  AddInputFileOption(sub, "--gains", &o->gains,
                     "Gains file (hsd tune --out) of the --controller family, "
                     "repeatable: one column each; default: the controller.* "
                     "keys of the model file (linearizing), the family's "
                     "defaults (others)");
  sub->add_option("--reference", o->references,
                  "Position reference x_ref [m], NAME[:key=value,...] "
                  "(repeatable); default: the --requirements reference set, "
                  "else a 50 mm step up from initial.position at t = 0 and "
                  "back down at half the run");
  sub->add_option("--mass", o->masses,
                  "Plant load.mass [kg] (repeatable); the controller keeps "
                  "its model's mass; default: the --requirements masses plus "
                  "the plant's, else the plant's");
  AddInputFileOption(sub, "--requirements", &o->requirements,
                     "Requirements file (req.toml, see hsd tune): check every "
                     "column against it; exit code 1 when one is missed");
  sub->add_option("--duration", o->duration,
                  "Run length [s]; default: the requirements' duration, or "
                  "1 s")
      ->check(NonNegativeNumber());
  AddRtolOption(sub, &o->rtol, "the closed loops",
                "the tolerance hsd tune scores designs at, so the figures "
                "verify what was tuned");
  sub->add_option("--out", o->out,
                  "Closed-loop traces (CSV: t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,"
                  "v_s,force, SI); with several runs one file each, named "
                  "FILE.g<k>.m<mass>.r<k>.csv for the dimensions that vary");
  sub->add_option("--report", o->report,
                  "All figures as JSON (inf and NaN written as null)");
  sub->add_flag("--allow-unstable", o->allow_unstable,
                "Simulate gains whose linear closed loop is not Hurwitz "
                "(otherwise an error, exit code 2) with a warning");
  sub->add_flag("--margins", o->margins,
                "Also report per mass and column the delay margin (the "
                "largest extra delay at the valve input before instability) "
                "and the gain margin of the outer (position-error) loop, the "
                "closed loop linearised at rest at initial.position");
  sub->add_option("--uncertainty", o->draws.uncertainty,
                  "Also run every design on N fresh draws of the --plant "
                  "file's identified uncertainty (as hsd tune --uncertainty, "
                  "at the requirement masses) and report the fraction that "
                  "meets every requirement, its 95 % lower confidence bound "
                  "(Wilson score, one-sided) and the costliest draw")
      ->check(CLI::NonNegativeNumber);
  AddDefaultedOption(sub, "--seed", &o->draws.seed,
                     "Seed of the draws (hsd tune's default is 1, so that "
                     "the default draws here are fresh ones)");
  AddDefaultedOption(sub, "--confidence", &o->draws.confidence,
                     "Region the draws are truncated to (as hsd tune)");
  sub->add_option("--perturb", o->draws.perturb,
                  "KEY=LOWER%:UPPER% in every draw (as hsd tune)");
  AddQuietOption(sub, &o->quiet, "No file list on stderr");
  sub->footer(
      ExitCodesHelp("a run failed or a requirement was missed; gains that "
                    "are not Hurwitz without --allow-unstable are bad input "
                    "(2)") +
      "\n"
      "Identified against nominal gains on the true plant (one column each):\n"
      "  hsd tune --params datasets/nominal.toml --out nominal_gains.toml\n"
      "  hsd tune --params identified.toml --out identified_gains.toml\n"
      "  hsd verify --plant datasets/rig_a/truth.toml \\\n"
      "      --model identified.toml --gains identified_gains.toml \\\n"
      "      --model datasets/nominal.toml --gains nominal_gains.toml \\\n"
      "      --mass 20 --mass 100 --mass 125\n"
      "\nBuilt-in reference signals (--reference):\n" +
      SignalSpecHelp());
}

}  // namespace hsd::app
