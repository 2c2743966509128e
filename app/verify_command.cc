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
#include "interrupt.h"
#include "tune_cli.h"
#include "verify_internal.h"

namespace hsd::app {
namespace {

using verify::Column;
using verify::DrawResult;
using verify::kBoundConfidence;
using verify::RunGrid;
using verify::VerifyOptions;
using verify::VerifySetup;

constexpr const char* kCmd = "verify";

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

void WriteTraces(const VerifyOptions& o, const VerifySetup& s, RunGrid& grid) {
  for (std::size_t c = 0; c < grid.nc; ++c) {
    for (std::size_t m = 0; m < grid.nm; ++m) {
      for (std::size_t r = 0; r < grid.nr; ++r) {
        const std::string path =
            TracePath(o.out, c, grid.nc, s.masses[m], grid.nm, r, grid.nr);
        WriteFileAtomically(path,
                            FormatClosedLoopCsv(grid.at(c, m, r).trajectory));
        if (!o.quiet) PrintToStderr("hsd verify: wrote " + path + "\n");
      }
    }
  }
}

int RunVerify(const VerifyOptions& o) {
  VerifySetup setup;
  RunGrid grid;
  std::vector<DrawResult> draws;
  int run_code = kExitOk;
  RunStage(kCmd, kExitForException, [&] {
    setup = LoadSetup(o);
    run_code = RunAll(setup, &grid);
    draws = RunDraws(setup);
  });
  for (const std::string& note : setup.uncertainty.notes) {
    PrintWarning(kCmd, note);
  }
  bool missed = false;
  std::cout << FormatReport(o, setup, grid, &missed);
  std::cout << DrawLines(o, setup, draws);
  if (o.margins) {
    RunStage(kCmd, kExitForException, [&] { std::cout << MarginLines(setup); });
  }
  RunStage(kCmd, kExitRunFailed, [&] {
    if (!o.out.empty()) WriteTraces(o, setup, grid);
    if (!o.report.empty()) WriteJsonReport(o, setup, grid, draws);
  });
  if (run_code != kExitOk) return run_code;
  return missed ? kExitRunFailed : kExitOk;
}

}  // namespace

Command VerifyCommand() {
  return MakeCommand<VerifyOptions>(
      kCmd, RunVerify,
      "Run the linearising controller (docs/model.md section 4), or the one of "
      "--controller, built on --model, in closed loop with --plant, and report "
      "per reference step the rise "
      "time (10-90 %), settling time (2 % band), overshoot and steady-state "
      "error, at the end of its hold (the last half of the step's window) the "
      "peak-to-peak position, the sign changes of u (1 mV dead band) and, "
      "when they are regular, the limit cycle's frequency, and over the run "
      "ITAE, RMS tracking error, peak |u| and the saturated fraction. Repeat "
      "--gains (and --model) for side-by-side "
      "columns.",

      ExitCodesHelp("a run failed or a requirement was missed; gains that "
                    "are not Hurwitz without --allow-unstable are bad input "
                    "(2)") +
          "\n"
          "Identified against nominal gains on the true plant (one column "
          "each):\n"
          "  hsd tune --params datasets/nominal.toml --out nominal_gains.toml\n"
          "  hsd tune --params identified.toml --out identified_gains.toml\n"
          "  hsd verify --plant datasets/rig_a/truth.toml \\\n"
          "      --model identified.toml --gains identified_gains.toml \\\n"
          "      --model datasets/nominal.toml --gains nominal_gains.toml \\\n"
          "      --mass 20 --mass 100 --mass 125\n"
          "\nBuilt-in reference signals (--reference):\n" +
          SignalSpecHelp(),
      [](CLI::App* sub, VerifyOptions* o) {
        AddControllerOption(sub, &o->controller);
        AddInputFileOption(sub, "--plant", &o->plant,
                           "Plant parameter file (TOML)")
            ->required();
        AddInputFileOption(
            sub, "--model", &o->models,
            "Parameter file the controller linearises with: once for "
            "every --gains, or once per --gains in the same order; "
            "default: the plant file");
        AddInputFileOption(
            sub, "--gains", &o->gains,
            "Gains file (hsd tune --out) of the --controller family, "
            "repeatable: one column each; default: the controller.* "
            "keys of the model file (linearizing), the family's "
            "defaults (others)");
        sub->add_option(
            "--reference", o->references,
            "Position reference x_ref [m], NAME[:key=value,...] "
            "(repeatable); default: the --requirements reference set, "
            "else a 50 mm step up from initial.position at t = 0 and "
            "back down at half the run");
        sub->add_option(
            "--mass", o->masses,
            "Plant load.mass [kg] (repeatable); the controller keeps "
            "its model's mass; default: the --requirements masses plus "
            "the plant's, else the plant's");
        AddInputFileOption(
            sub, "--requirements", &o->requirements,
            "Requirements file (req.toml, see hsd tune): check every "
            "column against it; exit code 1 when one is missed");
        sub->add_option(
               "--duration", o->duration,
               "Run length [s]; default: the requirements' duration, or "
               "1 s")
            ->check(NonNegativeNumber());
        AddRtolOption(
            sub, &o->rtol, "the closed loops",
            "the tolerance hsd tune scores designs at, so the figures "
            "verify what was tuned");
        sub->add_option(
            "--out", o->out,
            "Closed-loop traces (CSV: t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,"
            "v_s,force, SI); with several runs one file each, named "
            "FILE.g<k>.m<mass>.r<k>.csv for the dimensions that vary");
        sub->add_option("--report", o->report,
                        "All figures as JSON (inf and NaN written as null)");
        sub->add_flag("--allow-unstable", o->allow_unstable,
                      "Simulate gains whose linear closed loop is not Hurwitz "
                      "(otherwise an error, exit code 2) with a warning");
        sub->add_flag(
            "--margins", o->margins,
            "Also report per mass and column the delay margin (the "
            "largest extra delay at the valve input before instability) "
            "and the gain margin of the outer (position-error) loop, the "
            "closed loop linearised at rest at initial.position");
        sub->add_option(
               "--uncertainty", o->draws.uncertainty,
               "Also run every design on N fresh draws of the --plant "
               "file's identified uncertainty (as hsd tune --uncertainty, "
               "at the requirement masses) and report the fraction that "
               "meets every requirement, its 95 % lower confidence bound "
               "(Wilson score, one-sided) and the costliest draw")
            ->check(CLI::NonNegativeNumber);
        AddDefaultedOption(
            sub, "--seed", &o->draws.seed,
            "Seed of the draws (hsd tune's default is 1, so that "
            "the default draws here are fresh ones)");
        AddDefaultedOption(sub, "--confidence", &o->draws.confidence,
                           "Region the draws are truncated to (as hsd tune)");
        sub->add_option("--perturb", o->draws.perturb,
                        "KEY=LOWER%:UPPER% in every draw (as hsd tune)");
        AddQuietOption(sub, &o->quiet, "No file list on stderr");
      });
}

}  // namespace hsd::app
