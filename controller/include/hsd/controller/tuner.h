// Tuning of a controller family (TunerOptions::controller) on the nonlinear
// closed loop with NLopt: a global stage, then a local stage from its best
// point.
//
// Decision variables: the family's kTuned gains and, when
// Requirements::tune_k_i, its kIntegral gain, each on its row's scale
// within SearchBounds (for the linearising family a0 on a linear scale, it
// is signed and fixed at 0 by default, and log a1, log a2, log k_s, log
// k_i); a gain whose bounds are equal is fixed. kFixed gains (the sample
// time, g_min, u_max) keep their start values.
//
// Cost of a candidate (smaller is better):
//  - not stable by the family's check (IsHurwitz for the linearising
//    one): kUnstableCost, without simulating;
//  - otherwise every (plant, mass, reference) triple is simulated on the
//    nonlinear model (spool dynamics, saturation, friction) with load.mass
//    set to the mass; the plants are the model and TunerOptions::plants.
//    The controller always uses the model file as it is (it knows neither
//    the load nor the drawn plant). Per (plant, mass) the cost is
//    DesignCost (tuning_cost.h); per plant the worst over the masses; the
//    candidate's cost is the worst over the plants, or their CVaR
//    (TunerOptions::cvar_level).
#ifndef HSD_CONTROLLER_TUNER_H_
#define HSD_CONTROLLER_TUNER_H_

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/controller/controller.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/tuning_cost.h"
#include "hsd/controller/verification.h"
#include "hsd/model/parameters.h"
#include "hsd/model/simulator.h"

namespace hsd {

enum class GlobalAlgorithm {
  kNone,     // skip the global stage
  kDirectL,  // NLOPT_GN_DIRECT_L: deterministic, locally biased DIRECT
  kCrs2Lm,   // NLOPT_GN_CRS2_LM: controlled random search (seeded)
};
enum class LocalAlgorithm {
  kNone,    // skip the local stage
  kBobyqa,  // NLOPT_LN_BOBYQA: bound-constrained quadratic models
  kCobyla,  // NLOPT_LN_COBYLA: linear approximations
};

// "GN_DIRECT_L", "GN_CRS2_LM", "LN_BOBYQA", "LN_COBYLA", "none".
std::string ToString(GlobalAlgorithm a);
std::string ToString(LocalAlgorithm a);
// The inverse of ToString; false for an unknown name.
bool ParseGlobalAlgorithm(std::string_view name, GlobalAlgorithm* a);
bool ParseLocalAlgorithm(std::string_view name, LocalAlgorithm* a);

struct TuneProgress {
  std::string stage;     // "start", "global" or "local"
  int evaluations = 0;   // cost evaluations so far, all stages [-]
  double best_cost = 0;  // lowest cost so far [-]
  double elapsed = 0;    // since Tune started [s]
};

struct TunerOptions {
  // Global stage algorithm.
  GlobalAlgorithm global_algorithm = GlobalAlgorithm::kDirectL;
  // Most cost evaluations of the global stage [-].
  int global_max_evaluations = 1000;
  // Wall-time limit of the global stage [s].
  double global_max_time = 35.0;
  // Local stage algorithm, started from the global stage's best point.
  LocalAlgorithm local_algorithm = LocalAlgorithm::kBobyqa;
  // Most cost evaluations of the local stage [-].
  int local_max_evaluations = 300;
  // Wall-time limit of the local stage [s].
  double local_max_time = 15.0;
  // The local stage stops when a step changes every decision variable by
  // less than this (log gains: a relative change of the gain) [-].
  double local_xtol = 1e-3;
  // First step of the local stage on a log gain (a relative change; a0
  // moves by this times half its range) [-].
  double local_initial_step = 0.1;
  // Seed of GN_CRS2_LM's random numbers [-].
  unsigned seed = 1;
  // Threads that simulate the (mass, reference) runs of a candidate in
  // parallel, one Simulator each; 0: one per hardware thread [-].
  int num_threads = 0;
  // Options of the plant integration.
  SimulatorOptions simulator;
  // Plants the design must hold on besides the model, each at every design
  // mass (their load.mass is replaced): hsd tune --uncertainty draws them
  // from the identified uncertainty (uncertainty.h). Empty: the model.
  std::vector<Parameters> plants;
  // Whether the model is a plant too (the first); false evaluates a design
  // on the plants alone (hsd verify --uncertainty).
  bool include_model = true;
  // 1: the cost over the plants is the worst one; below 1 it is the
  // conditional value at risk at this level, the mean of the worst
  // ceil((1 - cvar_level) n) of the n plant costs [-], in (0, 1].
  double cvar_level = 1.0;
  // The controller family tuned (ControllerFamilies()).
  std::string controller = std::string(LinearizingFamily().name);
  // Least time between two progress calls [s].
  double progress_interval = 1.0;
  // Called from the tuning thread after an evaluation at most every
  // progress_interval, and at the end of each stage; may be empty.
  std::function<void(const TuneProgress&)> progress;

  bool IsValid(std::string* error) const;
};

// One candidate, scored.
struct DesignEvaluation {
  GainSet gains;
  bool hurwitz = true;          // passed the family's stability check
  std::string unstable_reason;  // its explanation when not
  double cost = 0;
  // One per design mass on the first plant (the model), when simulated.
  std::vector<DesignFigures> figures;
  // Every plant at every mass meets every requirement.
  bool meets_requirements = false;
  // The plants simulated (the model and TunerOptions::plants) and how
  // many meet every requirement at every mass [-].
  int plants = 0;
  int plants_meeting = 0;
  // Index of the plant with the highest cost (0: the first, the model
  // unless TunerOptions::include_model is false) and its
  // figures per mass, when simulated.
  int worst_plant = 0;
  std::vector<DesignFigures> worst_figures;
};

// The cost over plants of the costs per plant: the largest when cvar_level
// is 1, else the mean of the largest ceil((1 - cvar_level) n) of the n
// (at least one); 0 for none.
double RiskOf(std::vector<double> costs, double cvar_level);

// The cost above for one gain set on model, over DesignMasses and
// ReferenceSet of the requirements, with the controller family of gains.
// Throws std::invalid_argument for invalid options, requirements, model or
// gains (out of range).
DesignEvaluation EvaluateDesign(const Parameters& model,
                                const Requirements& requirements,
                                const GainSet& gains,
                                const TunerOptions& options);

enum class TuneTermination {
  kConverged,         // the last stage met its tolerance
  kEvaluationLimit,   // the last stage used its evaluations
  kTimeLimit,         // the last stage used its time
  kNoStableDesign,    // no candidate was Hurwitz and simulated cleanly
  kOptimizerFailure,  // NLopt returned an error code (see the stages)
};

std::string ToString(TuneTermination t);

struct TuneStage {
  std::string algorithm;  // "GN_DIRECT_L", ...; "none" when skipped
  int result_code = 0;    // nlopt_result of the stage (0 when skipped)
  std::string result;     // its name, "NLOPT_MAXEVAL_REACHED", ...
  int evaluations = 0;    // cost evaluations in the stage [-]
  double best_cost = 0;   // lowest cost after the stage [-]
  double wall_time = 0;   // [s]
};

struct TuneSummary {
  TuneTermination termination = TuneTermination::kConverged;
  std::string message;
  // The start point (the family's start gains, for the linearising one
  // the model's [controller] values, clamped into the bounds) and the
  // best candidate found, each with its figures.
  DesignEvaluation initial;
  DesignEvaluation best;
  TuneStage global;
  TuneStage local;
  int evaluations = 0;         // all stages, the start point included [-]
  int rejected_unstable = 0;   // candidates not simulated [-]
  int failed_simulations = 0;  // candidates whose closed loop failed [-]
  double wall_time = 0;        // [s]

  // The best candidate is usable: simulated, and the stages did not fail.
  bool ok() const;
  // One line for humans.
  std::string BriefReport() const;
};

// Tunes the family's gains on model for the requirements: first
// the start point, then the global stage over the bounds, then the local
// stage from the best point so far. Failures (NLopt errors, simulations
// that fail) are statuses in the summary; throws std::invalid_argument
// only for invalid options, requirements or model.
TuneSummary Tune(const Parameters& model, const Requirements& requirements,
                 const TunerOptions& options);

}  // namespace hsd

#endif  // HSD_CONTROLLER_TUNER_H_
