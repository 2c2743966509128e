// The tuning options shared by hsd tune and hsd calibrate: one definition
// of the flags, their help text and their translation into Requirements
// and TunerOptions.
#ifndef HSD_APP_TUNE_CLI_H_
#define HSD_APP_TUNE_CLI_H_

#include <CLI/CLI.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/controller/requirements.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/uncertainty.h"

namespace hsd::app {

// One stage of the search: --STAGE ALGORITHM, --STAGE-evals, --STAGE-time.
struct TunerStageCli {
  std::string algorithm;
  int evals = 0;
  double time = 0;  // [s]
};

struct TunerCliOptions {
  std::string requirements;
  bool tune_k_i = false;
  std::vector<double> masses;
  TunerStageCli global{ToString(TunerOptions().global_algorithm),
                       TunerOptions().global_max_evaluations,
                       TunerOptions().global_max_time};
  TunerStageCli local{ToString(TunerOptions().local_algorithm),
                      TunerOptions().local_max_evaluations,
                      TunerOptions().local_max_time};
  int threads = 0;
  double rtol = SimulatorOptions().rtol;
  // The controller family (--controller of hsd tune; calibrate tunes the
  // default).
  std::string controller = std::string(LinearizingFamily().name);
  // Robust tuning: plants drawn from the identified uncertainty (0: the
  // model only), the confidence region they are truncated to, the seed,
  // the CVaR level (1: worst case) and the named perturbations.
  int uncertainty = 0;
  double confidence = DrawOptions().confidence;
  unsigned long long seed = DrawOptions().seed;
  double cvar = 1.0;
  std::vector<std::string> perturb;
  // Fresh draws hsd calibrate verifies both designs on (0: --uncertainty
  // of them).
  int verify_draws = 0;
};

// --uncertainty, --confidence, --seed (--uncertainty-seed when sub has a
// --seed), --cvar and --perturb (hsd tune and hsd calibrate;
// AddTunerOptions adds them).
void AddUncertaintyOptions(CLI::App* sub, TunerCliOptions* o);

// --verify-draws M (hsd calibrate): the count of fresh draws both designs
// are verified on, apart from the --uncertainty N the tuning draws.
void AddVerifyDrawsOption(CLI::App* sub, TunerCliOptions* o);

// The uncertainty of --params file params_file (its [identification]
// tables, when it has them) with the --perturb perturbations; empty when
// --uncertainty is 0. Throws std::invalid_argument for --perturb without
// --uncertainty, or --uncertainty on a file without [identification]
// tables and no --perturb.
PlantUncertainty LoadTuningUncertainty(const TunerCliOptions& c,
                                       const std::string& params_file);

// The drawn plants of c for model into options->plants (and its CVaR
// level), after the corners of the --perturb box when corners (tuning;
// verification takes random draws only); nothing when u is empty.
void DrawTuningPlants(const TunerCliOptions& c, const Parameters& model,
                      const PlantUncertainty& u, bool corners,
                      TunerOptions* options);

// "PREFIX: STAGE: N evaluations, best cost C, T s\n": a search's progress
// line (hsd tune; hsd calibrate's tuning stages).
std::string TuneProgressLine(std::string_view prefix, const TuneProgress& p);

// "fluid.bulk_modulus 1.1e9, friction.viscous 950": the uncertain
// parameters' values in plant.
std::string UncertainValuesText(const PlantUncertainty& u,
                                const Parameters& plant);

// Adds --requirements, --tune-ki, --mass, --global..., --local...,
// the uncertainty options, --threads (as thread_flag) and --rtol (as
// rtol_flag) to sub; an empty
// flag name leaves that option out (the caller sets the field itself).
void AddTunerOptions(CLI::App* sub, TunerCliOptions* o,
                     const std::string& thread_flag = "--threads",
                     const std::string& rtol_flag = "--rtol");

// The requirements (the file's, or the defaults; [bounds] names the gains
// of c.controller) and tuner options of the flags (progress unset). Throws
// std::invalid_argument for bad values.
void MakeTunerSetup(const TunerCliOptions& c, Requirements* requirements,
                    TunerOptions* options);

// "a0, a1, a2, k_s (and k_i)": the gains hsd tune searches, the integral
// one in parentheses.
std::string TunedGainsText(const ControllerFamily& family);

// --controller NAME on sub, one of ControllerFamilies().
void AddControllerOption(CLI::App* sub, std::string* controller);

// The help footer: the requirements file's keys with their defaults, the
// bounds those of family.
std::string RequirementsHelp(
    const ControllerFamily& family = LinearizingFamily());

// "mass 100 kg: ITAE ..., overshoot ... %: meets the requirements" per
// design mass of the best design; *missed tells whether one missed.
std::string FormatDesignLines(const TuneSummary& summary,
                              const Requirements& requirements, bool* missed);

}  // namespace hsd::app

#endif  // HSD_APP_TUNE_CLI_H_
