// hsd tune: NLopt tunes the linearising controller on the nonlinear closed
// loop of a parameter file, worst case over a mass range, and writes
// gains.toml.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/tuner.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "tune";

struct TuneOptions {
  std::string params;
  std::vector<std::string> overrides;
  std::string requirements;
  std::string out;
  bool tune_k_i = false;
  std::vector<double> masses;
  std::string global = ToString(TunerOptions().global_algorithm);
  int global_evals = TunerOptions().global_max_evaluations;
  double global_time = TunerOptions().global_max_time;
  std::string local = ToString(TunerOptions().local_algorithm);
  int local_evals = TunerOptions().local_max_evaluations;
  double local_time = TunerOptions().local_max_time;
  int threads = 0;
  double rtol = SimulatorOptions().rtol;
  bool quiet = false;
};

std::string Num(double v) {
  if (std::isnan(v)) return "n/a";
  if (std::isinf(v)) return v > 0 ? "not settled" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

int RunTune(const TuneOptions& o) {
  Parameters model;
  Requirements requirements;
  TunerOptions options;
  GainsRecord record;
  try {
    model = LoadParameters(o.params, o.overrides);
    if (!o.requirements.empty()) {
      requirements = LoadRequirementsFile(o.requirements);
    }
    if (o.tune_k_i) requirements.tune_k_i = true;
    if (!o.masses.empty()) requirements.masses = o.masses;
    if (!ParseGlobalAlgorithm(o.global, &options.global_algorithm)) {
      throw std::invalid_argument("--global '" + o.global +
                                  "' is not GN_DIRECT_L, GN_CRS2_LM or none");
    }
    if (!ParseLocalAlgorithm(o.local, &options.local_algorithm)) {
      throw std::invalid_argument("--local '" + o.local +
                                  "' is not LN_BOBYQA, LN_COBYLA or none");
    }
    options.global_max_evaluations = o.global_evals;
    options.global_max_time = o.global_time;
    options.local_max_evaluations = o.local_evals;
    options.local_max_time = o.local_time;
    options.num_threads = o.threads;
    options.simulator.rtol = o.rtol;
    std::string error;
    if (!options.IsValid(&error)) throw std::invalid_argument(error);
    if (!requirements.IsValid(&error)) throw std::invalid_argument(error);
    record.model_file = o.params;
    record.model_sha256 = o.params.empty() ? "" : Sha256File(o.params);
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitBadInput;
  }
  if (!o.quiet) {
    options.progress = [](const TuneProgress& p) {
      std::fprintf(stderr,
                   "hsd tune: %s: %d evaluations, best cost %.6g, %.1f s\n",
                   p.stage.c_str(), p.evaluations, p.best_cost, p.elapsed);
    };
  }
  TuneSummary summary;
  try {
    summary = Tune(model, requirements, options);
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitBadInput;
  }
  std::cerr << summary.BriefReport() << "\n";
  if (!summary.ok()) {
    PrintError(kCmd, summary.message);
    return kExitRunFailed;
  }
  record.requirements = requirements;
  record.references = ReferenceSet(requirements, model);
  record.options = options;
  record.summary = summary;
  try {
    SaveGainsFile(o.out, summary.best.gains, &record);
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitRunFailed;
  }

  const LinearizingGains& g = summary.best.gains;
  std::cout << "gains: a0 " << Num(g.a0) << ", a1 " << Num(g.a1) << ", a2 "
            << Num(g.a2) << ", k_s " << Num(g.k_s) << ", k_i " << Num(g.k_i)
            << "\n";
  bool missed = false;
  for (const DesignFigures& f : summary.best.figures) {
    const auto v = Violations(requirements, f);
    std::cout << "mass " << FormatNumber(f.mass) << " kg: ITAE " << Num(f.itae)
              << " m s^2, overshoot " << Num(f.overshoot) << " %, settling "
              << Num(f.settling_time) << " s, steady-state error "
              << Num(f.steady_state_error) << " m, saturated "
              << Num(f.saturated_fraction) << ": "
              << (v.empty() ? "meets the requirements" : "MISSES");
    for (std::size_t i = 0; i < v.size(); ++i) {
      std::cout << (i > 0 ? ";" : "") << " " << v[i];
    }
    std::cout << "\n";
    if (!v.empty()) missed = true;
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

void AddTuneCommand(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<TuneOptions>();
  CLI::App* sub = app.add_subcommand(
      "tune",
      "Tune a0, a1, a2, k_s (and k_i) of the linearising controller with "
      "NLopt on the nonlinear closed loop of --params (spool dynamics, "
      "friction, saturation): a global stage, then a local one from its "
      "best point. The cost is the worst case over the masses of the ITAE "
      "on the reference set, with penalties for missed requirements; gains "
      "whose linear closed loop is not Hurwitz are rejected without "
      "simulating. Progress goes to stderr.");
  sub->add_option("--params", o->params,
                  "Model parameter file (TOML); default: the nominal set")
      ->check(CLI::ExistingFile);
  sub->add_option("--set", o->overrides,
                  "Override one parameter, KEY=VALUE in SI units (repeatable)");
  sub->add_option("--out", o->out, "Gains file to write (gains.toml)")
      ->required();
  const Requirements d;
  sub->add_option(
         "--requirements", o->requirements,
         "Requirements file (req.toml, keys below); default: "
         "overshoot <= " +
             FormatNumber(d.max_overshoot) +
             " %, settling time <= " + FormatNumber(d.settling_time) +
             " s, steady-state error <= " + FormatNumber(d.steady_state_error) +
             " m, saturated fraction <= " +
             FormatNumber(d.saturation_fraction) +
             ", the file's mass and the masses below, the default "
             "reference over " +
             FormatNumber(d.duration) + " s")
      ->check(CLI::ExistingFile);
  sub->add_flag("--tune-ki", o->tune_k_i,
                "Tune k_i too (as tune_k_i = true in req.toml)");
  sub->add_option("--mass", o->masses,
                  "Design mass [kg] besides the file's load.mass "
                  "(repeatable; replaces the requirements' masses)");
  sub->add_option("--global", o->global,
                  "Global algorithm: GN_DIRECT_L, GN_CRS2_LM or none")
      ->capture_default_str();
  sub->add_option("--global-evals", o->global_evals,
                  "Evaluation limit of the global stage")
      ->capture_default_str();
  sub->add_option("--global-time", o->global_time,
                  "Time limit of the global stage [s]")
      ->capture_default_str();
  sub->add_option("--local", o->local,
                  "Local algorithm: LN_BOBYQA, LN_COBYLA or none")
      ->capture_default_str();
  sub->add_option("--local-evals", o->local_evals,
                  "Evaluation limit of the local stage")
      ->capture_default_str();
  sub->add_option("--local-time", o->local_time,
                  "Time limit of the local stage [s]")
      ->capture_default_str();
  sub->add_option("--threads", o->threads,
                  "Threads simulating the masses of a candidate in parallel; "
                  "0: one per hardware thread")
      ->capture_default_str();
  sub->add_option("--rtol", o->rtol, "Relative tolerance of CVODES")
      ->capture_default_str();
  sub->add_flag("--quiet", o->quiet, "No progress lines on stderr");
  std::string bounds;
  for (int i = 0; i < kNumTunedGains; ++i) {
    const auto g = static_cast<TunedGain>(i);
    bounds += "  " + std::string(GainName(g)) + " = [" +
              FormatNumber(d.bounds[i].lower) + ", " +
              FormatNumber(d.bounds[i].upper) + "]" +
              (TunedOnLogScale(g) ? "  # log scale" : "  # linear scale") +
              "\n";
  }
  std::string masses;
  for (const double m : d.masses) {
    masses += (masses.empty() ? "" : ", ") + FormatNumber(m);
  }
  sub->footer(
      "\nRequirements file (every key optional, the defaults shown; inf "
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
      "  # W in cost = max over masses ITAE (1 + W sum v_i)\n"
      "  [bounds]  # [lower, upper]; equal bounds fix a gain (a0 by "
      "default)\n" +
      bounds +
      "\nExit codes: 0 ok, 1 no usable design or the best misses the "
      "requirements (the file is written then), 2 bad input.\n");
  commands->entries.emplace_back(sub, [o] { return RunTune(*o); });
}

}  // namespace hsd::app
