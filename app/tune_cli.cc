#include "tune_cli.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "cli_common.h"
#include "hsd/controller/verification.h"
#include "hsd/model/param_file.h"
#include "hsd/model/parameters.h"

namespace hsd::app {
namespace {

constexpr const char* kGlobalAlgorithms = "GN_DIRECT_L, GN_CRS2_LM or none";
constexpr const char* kLocalAlgorithms = "LN_BOBYQA, LN_COBYLA or none";

// --STAGE, --STAGE-evals and --STAGE-time of one stage of the search.
void AddStageOptions(CLI::App* sub, const std::string& stage,
                     const std::string& algorithms, TunerStageCli* o) {
  const std::string title =
      static_cast<char>(std::toupper(stage[0])) + stage.substr(1);
  AddDefaultedOption(sub, "--" + stage, &o->algorithm,
                     title + " algorithm: " + algorithms);
  AddDefaultedOption(sub, "--" + stage + "-evals", &o->evals,
                     "Evaluation limit of the " + stage + " stage");
  AddDefaultedOption(sub, "--" + stage + "-time", &o->time,
                     "Time limit of the " + stage + " stage [s]");
}

// The algorithm of a stage's --STAGE flag, as parse reads it.
template <typename Algorithm>
void ParseStageAlgorithm(const std::string& stage,
                         const std::string& algorithms, const std::string& name,
                         bool (*parse)(std::string_view, Algorithm*),
                         Algorithm* algorithm) {
  if (!parse(name, algorithm)) {
    throw std::invalid_argument("--" + stage + " '" + name + "' is not " +
                                algorithms);
  }
}

}  // namespace

void AddTunerOptions(CLI::App* sub, TunerCliOptions* o,
                     const std::string& thread_flag,
                     const std::string& rtol_flag) {
  const Requirements d;
  AddInputFileOption(
      sub, "--requirements", &o->requirements,
      "Requirements file (req.toml, keys below); default: "
      "overshoot <= " +
          FormatNumber(d.max_overshoot) +
          " %, settling time <= " + FormatNumber(d.settling_time) +
          " s, steady-state error <= " + FormatNumber(d.steady_state_error) +
          " m, saturated fraction <= " + FormatNumber(d.saturation_fraction) +
          ", hold peak-to-peak <= " + FormatNumber(d.max_hold_peak_to_peak) +
          " m, the file's mass and the masses below, the default "
          "reference over " +
          FormatNumber(d.duration) + " s");
  sub->add_flag("--tune-ki", o->tune_k_i,
                "Tune k_i too (as tune_k_i = true in req.toml)");
  sub->add_option("--mass", o->masses,
                  "Design mass [kg] besides the file's load.mass "
                  "(repeatable; replaces the requirements' masses)");
  AddStageOptions(sub, "global", kGlobalAlgorithms, &o->global);
  AddStageOptions(sub, "local", kLocalAlgorithms, &o->local);
  AddUncertaintyOptions(sub, o);
  if (!thread_flag.empty()) {
    AddThreadsOption(sub, &o->threads,
                     "simulating the masses of a candidate in parallel");
  }
  if (!rtol_flag.empty()) {
    AddRtolOption(sub, &o->rtol, "the closed loops",
                  "the tuner simulates thousands of candidates, so each "
                  "closed loop must stay cheap");
  }
}

void MakeTunerSetup(const TunerCliOptions& c, Requirements* requirements,
                    TunerOptions* options) {
  const ControllerFamily& family = FindControllerFamily(c.controller);
  *requirements = c.requirements.empty()
                      ? Requirements()
                      : LoadRequirementsFile(c.requirements, family);
  if (c.tune_k_i) requirements->tune_k_i = true;
  if (!c.masses.empty()) requirements->masses = c.masses;
  *options = TunerOptions();
  ParseStageAlgorithm("global", kGlobalAlgorithms, c.global.algorithm,
                      &ParseGlobalAlgorithm, &options->global_algorithm);
  ParseStageAlgorithm("local", kLocalAlgorithms, c.local.algorithm,
                      &ParseLocalAlgorithm, &options->local_algorithm);
  options->global_max_evaluations = c.global.evals;
  options->global_max_time = c.global.time;
  options->local_max_evaluations = c.local.evals;
  options->local_max_time = c.local.time;
  options->num_threads = c.threads;
  options->simulator.rtol = c.rtol;
  options->controller = std::string(family.name);
  options->cvar_level = c.cvar;
  if (!c.perturb.empty() && c.uncertainty == 0) {
    throw std::invalid_argument("--perturb needs --uncertainty N");
  }
  if (c.verify_draws > 0 && c.uncertainty == 0) {
    throw std::invalid_argument("--verify-draws needs --uncertainty N");
  }
  for (const std::string& p : c.perturb) ParsePerturbation(p);
  std::string error;
  if (!options->IsValid(&error)) throw std::invalid_argument(error);
  if (!requirements->IsValid(&error, family)) {
    throw std::invalid_argument(error);
  }
}

void AddUncertaintyOptions(CLI::App* sub, TunerCliOptions* o) {
  sub->add_option("--uncertainty", o->uncertainty,
                  "Robust tuning: draw N plants from the identified estimates "
                  "and covariance of the --params file's [identification] "
                  "tables (fitting scale: ln p for log-scale keys), each at "
                  "every design mass, and minimise the worst case over them "
                  "and the model; the controller keeps the model")
      ->check(CLI::NonNegativeNumber);
  AddDefaultedOption(sub, "--confidence", &o->confidence,
                     "Draws are truncated to the region of the normal "
                     "distribution with this probability (and to the "
                     "parameters' ranges); 1: no truncation");
  // hsd calibrate has identify's --seed already.
  const bool taken = sub->get_option_no_throw("--seed") != nullptr;
  AddDefaultedOption(sub, taken ? "--uncertainty-seed" : "--seed", &o->seed,
                     "Seed of the draws");
  AddDefaultedOption(sub, "--cvar", &o->cvar,
                     "Minimise the CVaR at this level, the mean of the worst "
                     "(1 - ALPHA) fraction of the plants, instead of the "
                     "worst case (1)");
  sub->add_option("--perturb", o->perturb,
                  "KEY=LOWER%:UPPER% (repeatable): a uniform relative "
                  "change of KEY in every draw, for what identification "
                  "cannot see (fluid.bulk_modulus=-20%:+10%); needs "
                  "--uncertainty");
}

void AddVerifyDrawsOption(CLI::App* sub, TunerCliOptions* o) {
  sub->add_option("--verify-draws", o->verify_draws,
                  "Fresh draws (seed + 1) both designs are verified on; a "
                  "check is cheaper than a tune, and more draws tighten the "
                  "confidence bound on the fraction that meets the "
                  "requirements; default: as many as --uncertainty")
      ->check(CLI::NonNegativeNumber);
}

PlantUncertainty LoadTuningUncertainty(const TunerCliOptions& c,
                                       const std::string& params_file) {
  PlantUncertainty u;
  if (c.uncertainty == 0) {
    if (!c.perturb.empty()) {
      throw std::invalid_argument("--perturb needs --uncertainty N");
    }
    return u;
  }
  std::vector<Perturbation> perturbations;
  for (const std::string& p : c.perturb) {
    perturbations.push_back(ParsePerturbation(p));
  }
  if (params_file.empty()) {
    if (perturbations.empty()) {
      throw std::invalid_argument(
          "--uncertainty needs a calibrated --params file (with "
          "[identification] tables) or --perturb");
    }
  } else {
    try {
      u = ReadIdentifiedUncertainty(params_file);
    } catch (const ParamFileError&) {
      throw;
    } catch (const std::invalid_argument&) {
      if (perturbations.empty()) throw;
    }
  }
  u.perturbations = perturbations;
  return u;
}

void DrawTuningPlants(const TunerCliOptions& c, const Parameters& model,
                      const PlantUncertainty& u, bool corners,
                      TunerOptions* options) {
  options->cvar_level = c.cvar;
  if (u.empty() || c.uncertainty == 0) return;
  DrawOptions d;
  d.draws = c.uncertainty;
  d.confidence = c.confidence;
  d.seed = c.seed;
  d.corners = corners;
  std::string error;
  if (!d.IsValid(&error)) throw std::invalid_argument(error);
  options->plants = DrawPlants(model, u, d);
}

std::string UncertainValuesText(const PlantUncertainty& u,
                                const Parameters& plant) {
  std::string out;
  std::vector<Param> seen;
  auto add = [&](Param p) {
    if (std::find(seen.begin(), seen.end(), p) != seen.end()) return;
    seen.push_back(p);
    out += (out.empty() ? "" : ", ") + std::string(Spec(p).key) + " " +
           Figure(plant[p]);
  };
  for (const UncertainParameter& q : u.parameters) add(q.param);
  for (const Perturbation& q : u.perturbations) add(q.param);
  return out;
}

std::string TunedGainsText(const ControllerFamily& family) {
  std::string tuned, integral;
  for (const GainSpec& g : family.gains) {
    if (g.tuning == GainSpec::Tuning::kTuned) {
      tuned += (tuned.empty() ? "" : ", ") + std::string(g.name);
    } else if (g.tuning == GainSpec::Tuning::kIntegral) {
      integral += (integral.empty() ? "" : ", ") + std::string(g.name);
    }
  }
  return integral.empty() ? tuned : tuned + " (and " + integral + ")";
}

void AddControllerOption(CLI::App* sub, std::string* controller) {
  std::string help = "Controller family: ";
  for (const ControllerFamily* f : ControllerFamilies()) {
    std::string gains;
    for (const GainSpec& g : f->gains) {
      gains += (gains.empty() ? "" : ", ") + std::string(g.name);
    }
    help += std::string(f->name) + " (" + std::string(f->title) + "; gains " +
            gains + "), ";
  }
  help.resize(help.size() - 2);
  AddDefaultedOption(sub, "--controller", &*controller, help);
}

std::string RequirementsHelp(const ControllerFamily& family) {
  const Requirements d;
  std::string bounds;
  for (const GainSpec& g : family.gains) {
    if (g.tuning == GainSpec::Tuning::kFixed) continue;
    const GainRange b = SearchBounds(d, g);
    bounds += "  " + std::string(g.name) + " = [" + FormatNumber(b.lower) +
              ", " + FormatNumber(b.upper) + "]" +
              (g.log_scale ? "  # log scale" : "  # linear scale") + "\n";
  }
  std::string masses;
  for (const double m : d.masses) {
    masses += (masses.empty() ? "" : ", ") + FormatNumber(m);
  }
  return "\nRequirements file (every key optional, the defaults shown; inf "
         "switches a limit off):\n"
         "  max_overshoot = " +
         FormatNumber(d.max_overshoot) +
         "  # [%]\n"
         "  settling_time = " +
         FormatNumber(d.settling_time) +
         "  # [s], 2 % band\n"
         "  steady_state_error = " +
         FormatNumber(d.steady_state_error) +
         "  # [m]\n"
         "  saturation_fraction = " +
         FormatNumber(d.saturation_fraction) +
         "  # [-]\n"
         "  max_hold_peak_to_peak = " +
         FormatNumber(d.max_hold_peak_to_peak) + "  # [m], x_p over the last " +
         FormatNumber(100 * HoldOptions().tail_fraction) +
         " % of each hold\n"
         "  max_hold_sign_changes = " +
         FormatNumber(d.max_hold_sign_changes) +
         "  # [-], reversals of u there\n"
         "  min_delay_margin = " +
         FormatNumber(d.min_delay_margin) +
         "  # [s], least delay margin at every mass (0: no bound)\n"
         "  min_gain_margin = " +
         FormatNumber(d.min_gain_margin) +
         "  # [-], least gain margin of the outer loop (0: no bound, else "
         ">= 1)\n"
         "  masses = [" +
         masses +
         "]  # [kg], the file's load.mass is added\n"
         "  references = [\"SPEC\", ...]  # default: " +
         DefaultReferences(Parameters(), d.duration).front() +
         " (from initial.position)\n"
         "  duration = " +
         FormatNumber(d.duration) +
         "  # [s] per reference run\n"
         "  tune_k_i = false\n"
         "  penalty_weight = " +
         FormatNumber(d.penalty_weight) +
         "  # W in cost = S (1 + W sum v_i) + hard penalties, worst over "
         "masses\n"
         "  # (S: each step's ITAE, time from the step, over that of "
         "standing still,\n"
         "  #  summed; +" +
         FormatNumber(kHardPenalty) + " for a limit cycle in a hold, +" +
         FormatNumber(kHardPenalty) +
         " for missed\n"
         "  #  requirements, more than any moving design per step that "
         "never reaches 90 %)\n"
         "  [bounds]  # [lower, upper]; equal bounds fix a gain (a0 by "
         "default)\n" +
         bounds;
}

std::string FormatDesignLines(const TuneSummary& summary,
                              const Requirements& requirements, bool* missed) {
  std::string out;
  *missed = false;
  for (const DesignFigures& f : summary.best.figures) {
    const auto v = Violations(requirements, f);
    const std::string settling = std::isinf(f.settling_time)
                                     ? "not settled"
                                     : Figure(f.settling_time) + " s";
    out += "mass " + FormatNumber(f.mass) + " kg: ITAE " + Figure(f.itae) +
           " m s^2, overshoot " + Figure(f.overshoot) + " %, settling " +
           settling + ", steady-state error " + Figure(f.steady_state_error) +
           " m, saturated " + Figure(f.saturated_fraction) +
           (f.limit_cycle ? ", limit cycle " + Figure(f.hold_peak_to_peak) +
                                " m at " + Figure(f.cycle_frequency) + " Hz"
                          : "") +
           (requirements.BoundsMargins()
                ? ", delay margin " + Figure(f.delay_margin) +
                      " s, gain margin " + Figure(f.gain_margin)
                : "") +
           ": " + (v.empty() ? "meets the requirements" : "MISSES");
    for (std::size_t i = 0; i < v.size(); ++i) {
      out += (i > 0 ? ";" : "") + std::string(" ") + v[i];
    }
    out += "\n";
    if (!v.empty()) *missed = true;
  }
  return out;
}

std::string TuneProgressLine(std::string_view prefix, const TuneProgress& p) {
  char figures[100];
  std::snprintf(figures, sizeof figures,
                ": %d evaluations, best cost %.6g, %.1f s\n", p.evaluations,
                p.best_cost, p.elapsed);
  return std::string(prefix) + ": " + p.stage + figures;
}

}  // namespace hsd::app
