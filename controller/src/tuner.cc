#include "hsd/controller/tuner.h"

#include <nlopt.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <stdexcept>
#include <system_error>
#include <thread>

#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

std::string ResultName(nlopt_result r) {
  switch (r) {
    case NLOPT_FAILURE:
      return "NLOPT_FAILURE";
    case NLOPT_INVALID_ARGS:
      return "NLOPT_INVALID_ARGS";
    case NLOPT_OUT_OF_MEMORY:
      return "NLOPT_OUT_OF_MEMORY";
    case NLOPT_ROUNDOFF_LIMITED:
      return "NLOPT_ROUNDOFF_LIMITED";
    case NLOPT_FORCED_STOP:
      return "NLOPT_FORCED_STOP";
    case NLOPT_SUCCESS:
      return "NLOPT_SUCCESS";
    case NLOPT_STOPVAL_REACHED:
      return "NLOPT_STOPVAL_REACHED";
    case NLOPT_FTOL_REACHED:
      return "NLOPT_FTOL_REACHED";
    case NLOPT_XTOL_REACHED:
      return "NLOPT_XTOL_REACHED";
    case NLOPT_MAXEVAL_REACHED:
      return "NLOPT_MAXEVAL_REACHED";
    case NLOPT_MAXTIME_REACHED:
      return "NLOPT_MAXTIME_REACHED";
    default:
      break;
  }
  return "NLOPT_RESULT_" + std::to_string(static_cast<int>(r));
}

// The simulations of one candidate: every (plant, mass, reference)
// triple, spread over threads that each build their own Simulator
// (RunClosedLoop does).
class Evaluator {
 public:
  Evaluator(const Parameters& model, const Requirements& requirements,
            const TunerOptions& options)
      : model_(model),
        requirements_(requirements),
        masses_(DesignMasses(requirements, model)),
        cvar_level_(options.cvar_level) {
    SignalContext context;
    context.duration = requirements.duration;
    for (const std::string& spec : ReferenceSet(requirements, model)) {
      references_.push_back(ParseSignalSpec(spec, context));
    }
    const std::size_t first = options.include_model ? 1 : 0;
    num_plants_ = first + options.plants.size();
    if (num_plants_ == 0) {
      throw std::invalid_argument("no plant to evaluate the design on");
    }
    for (std::size_t j = 0; j < num_plants_; ++j) {
      for (const double m : masses_) {
        Parameters p = j < first ? model : options.plants[j - first];
        p.Set(Param::kLoadMass, m);
        plants_.push_back(p);
      }
    }
    verification_.duration = requirements.duration;
    verification_.simulator = options.simulator;
    const int jobs = static_cast<int>(plants_.size() * references_.size());
    int threads = options.num_threads;
    if (threads <= 0) {
      threads =
          std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    }
    threads_ = std::clamp(threads, 1, std::max(1, jobs));
  }

  DesignEvaluation Evaluate(const GainSet& gains) {
    DesignEvaluation e;
    e.gains = gains;
    std::string error;
    if (!gains.IsValid(&error)) throw std::invalid_argument(error);
    const auto stable = gains.family().stable;
    if (stable != nullptr && !stable(gains, &e.unstable_reason)) {
      e.hurwitz = false;
      e.cost = kUnstableCost;
      return e;
    }
    const std::size_t nr = references_.size();
    const std::size_t sims = plants_.size() * nr;
    // After the simulations, one linearisation per (plant, mass) when the
    // requirements bound a margin.
    const bool margins = requirements_.BoundsMargins();
    const std::size_t jobs = sims + (margins ? plants_.size() : 0);
    std::vector<VerificationRun> runs(sims);
    std::vector<DesignFigures> margin_figures(margins ? plants_.size() : 0);
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      for (std::size_t k = next++; k < jobs; k = next++) {
        if (k >= sims) {
          try {
            AddMargins(plants_[k - sims], model_, gains,
                       &margin_figures[k - sims]);
          } catch (const std::exception&) {
            // Left NaN: the margin requirement is missed.
          }
          continue;
        }
        try {
          runs[k] = RunVerification(plants_[k / nr], model_, gains,
                                    *references_[k % nr], verification_);
        } catch (const std::exception& ex) {
          runs[k].simulation.status = SimulationStatus::kSolverFailure;
          runs[k].simulation.message = ex.what();
        }
        // Only the figures are kept; a candidate's traces are not needed.
        runs[k].trajectory.Clear();
      }
    };
    std::vector<std::thread> pool;
    try {
      for (int i = 1; i < threads_; ++i) pool.emplace_back(work);
    } catch (const std::system_error&) {
      // Fewer threads than asked for: the ones running share the work.
    }
    work();
    for (std::thread& t : pool) t.join();

    const std::size_t nm = masses_.size();
    std::vector<double> plant_costs(num_plants_, 0.0);
    std::vector<std::vector<DesignFigures>> figures(num_plants_);
    e.plants = static_cast<int>(num_plants_);
    for (std::size_t j = 0; j < num_plants_; ++j) {
      bool meets = true;
      for (std::size_t i = 0; i < nm; ++i) {
        const std::span<const VerificationRun> mine(
            runs.data() + (j * nm + i) * nr, nr);
        figures[j].push_back(SummarizeRuns(masses_[i], mine));
        if (margins) {
          figures[j].back().delay_margin =
              margin_figures[j * nm + i].delay_margin;
          figures[j].back().gain_margin =
              margin_figures[j * nm + i].gain_margin;
        }
        plant_costs[j] = std::max(plant_costs[j],
                                  DesignCost(requirements_, figures[j].back()));
        if (!Violations(requirements_, figures[j].back()).empty()) {
          meets = false;
        }
      }
      if (meets) ++e.plants_meeting;
      if (plant_costs[j] > plant_costs[e.worst_plant]) {
        e.worst_plant = static_cast<int>(j);
      }
    }
    e.meets_requirements = e.plants_meeting == e.plants;
    e.cost = RiskOf(plant_costs, cvar_level_);
    e.worst_figures = figures[e.worst_plant];
    e.figures = std::move(figures[0]);
    return e;
  }

 private:
  const Parameters& model_;
  const Requirements& requirements_;
  std::vector<double> masses_;
  double cvar_level_ = 1.0;
  std::size_t num_plants_ = 1;
  std::vector<Parameters> plants_;  // plant-major, then mass
  std::vector<std::unique_ptr<SpecSignal>> references_;
  VerificationOptions verification_;
  int threads_ = 1;
};

void CheckInputs(const Parameters& model, const Requirements& requirements,
                 const TunerOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid tuner options: " + error);
  }
  if (!requirements.IsValid(&error, FindControllerFamily(options.controller))) {
    throw std::invalid_argument("invalid requirements: " + error);
  }
  if (!model.IsValid(&error)) {
    throw std::invalid_argument("invalid model: " + error);
  }
}

// A decision variable: one gain, on its scale, within its bounds.
struct Variable {
  std::size_t row;  // in the family's gains
  bool log;
  double lower;  // on the variable's scale
  double upper;
};

class Search {
 public:
  Search(const Parameters& model, const Requirements& requirements,
         const TunerOptions& options, TuneSummary* summary)
      : options_(options),
        evaluator_(model, requirements, options),
        summary_(summary),
        start_(Clock::now()) {
    const ControllerFamily& family = FindControllerFamily(options.controller);
    base_ = family.start(model);
    for (std::size_t i = 0; i < family.gains.size(); ++i) {
      const GainSpec& g = family.gains[i];
      if (g.tuning == GainSpec::Tuning::kFixed) continue;
      if (g.tuning == GainSpec::Tuning::kIntegral && !requirements.tune_k_i) {
        continue;
      }
      const GainRange b = SearchBounds(requirements, g);
      // The start point lies in the bounds, and fixed gains at their bound.
      base_.Set(i, std::clamp(base_[i], b.lower, b.upper));
      if (b.lower == b.upper) continue;
      const bool log = g.log_scale;
      variables_.push_back({i, log, log ? std::log(b.lower) : b.lower,
                            log ? std::log(b.upper) : b.upper});
    }
  }

  std::size_t size() const { return variables_.size(); }

  std::vector<double> StartPoint() const {
    std::vector<double> x;
    for (const Variable& v : variables_) {
      const double value = base_[v.row];
      x.push_back(v.log ? std::log(value) : value);
    }
    return x;
  }

  GainSet GainsAt(const double* x) const {
    GainSet g = base_;
    for (std::size_t i = 0; i < variables_.size(); ++i) {
      const Variable& v = variables_[i];
      const double xi = std::clamp(x[i], v.lower, v.upper);
      g.Set(v.row, v.log ? std::exp(xi) : xi);
    }
    return g;
  }

  // Evaluates the start point (every stage's fallback).
  void EvaluateStart() {
    stage_ = "start";
    const std::vector<double> x = StartPoint();
    const GainSet g = GainsAt(x.data());
    summary_->initial = evaluator_.Evaluate(g);
    ++summary_->evaluations;
    if (!summary_->initial.hurwitz) ++summary_->rejected_unstable;
    if (summary_->initial.hurwitz && summary_->initial.cost >= kFailedCost) {
      ++summary_->failed_simulations;
    }
    summary_->best = summary_->initial;
    best_x_ = x;
    Report(true);
  }

  void RunStage(nlopt_algorithm algorithm, const std::string& name,
                int max_evaluations, double max_time, bool local,
                TuneStage* stage) {
    stage->algorithm = name;
    stage_ = local ? "local" : "global";
    stage_evaluations_ = 0;
    const auto t0 = Clock::now();
    const unsigned n = static_cast<unsigned>(variables_.size());
    nlopt_opt opt = nlopt_create(algorithm, n);
    if (opt == nullptr) {
      stage->result_code = NLOPT_OUT_OF_MEMORY;
      stage->result = ResultName(NLOPT_OUT_OF_MEMORY);
      return;
    }
    std::unique_ptr<nlopt_opt_s, void (*)(nlopt_opt)> guard(opt, nlopt_destroy);
    opt_ = opt;
    std::vector<double> lo, hi, xtol;
    for (const Variable& v : variables_) {
      lo.push_back(v.lower);
      hi.push_back(v.upper);
      xtol.push_back(v.log ? options_.local_xtol
                           : options_.local_xtol * (v.upper - v.lower));
    }
    // A setting NLopt refuses is the stage's result, not a crash.
    nlopt_result set = NLOPT_SUCCESS;
    auto apply = [&set](nlopt_result r) {
      if (set >= 0 && r < 0) set = r;
    };
    apply(nlopt_set_lower_bounds(opt, lo.data()));
    apply(nlopt_set_upper_bounds(opt, hi.data()));
    apply(nlopt_set_min_objective(opt, &Search::Objective, this));
    apply(nlopt_set_maxeval(opt, max_evaluations));
    apply(nlopt_set_maxtime(opt, max_time));
    if (local) {
      apply(nlopt_set_xtol_abs(opt, xtol.data()));
      // The local stage refines the best point: first steps of 0.1 in a
      // log gain (about 10 %) and 5 % of a0's range, rather than NLopt's
      // default of a quarter of the box.
      std::vector<double> step;
      for (const Variable& v : variables_) {
        step.push_back(v.log ? options_.local_initial_step
                             : options_.local_initial_step * 0.5 *
                                   (v.upper - v.lower));
      }
      apply(nlopt_set_initial_step(opt, step.data()));
    }
    if (set < 0) {
      opt_ = nullptr;
      stage->result_code = static_cast<int>(set);
      stage->result = ResultName(set);
      stage->best_cost = summary_->best.cost;
      return;
    }
    if (algorithm == NLOPT_GN_CRS2_LM) nlopt_srand(options_.seed);
    std::vector<double> x = best_x_;
    double f = 0;
    const nlopt_result r = nlopt_optimize(opt, x.data(), &f);
    opt_ = nullptr;
    stage->result_code = static_cast<int>(r);
    stage->result = ResultName(r);
    stage->evaluations = stage_evaluations_;
    stage->best_cost = summary_->best.cost;
    stage->wall_time = Seconds(t0);
    Report(true);
  }

  const std::string& error() const { return error_; }

 private:
  static double Objective(unsigned /*n*/, const double* x, double* grad,
                          void* data) {
    (void)grad;  // derivative-free algorithms only
    return static_cast<Search*>(data)->Evaluate(x);
  }

  double Evaluate(const double* x) {
    try {
      DesignEvaluation e = evaluator_.Evaluate(GainsAt(x));
      ++summary_->evaluations;
      ++stage_evaluations_;
      if (!e.hurwitz) ++summary_->rejected_unstable;
      if (e.hurwitz && e.cost >= kFailedCost) ++summary_->failed_simulations;
      const double cost = e.cost;
      if (cost < summary_->best.cost) {
        best_x_.assign(x, x + variables_.size());
        summary_->best = std::move(e);
      }
      Report(false);
      return cost;
    } catch (const std::exception& ex) {
      error_ = ex.what();
      if (opt_ != nullptr) nlopt_force_stop(opt_);
      return kUnstableCost;
    }
  }

  void Report(bool force) {
    if (!options_.progress) return;
    const double now = Seconds(start_);
    if (!force && now - last_report_ < options_.progress_interval) return;
    last_report_ = now;
    TuneProgress p;
    p.stage = stage_;
    p.evaluations = summary_->evaluations;
    p.best_cost = summary_->best.cost;
    p.elapsed = now;
    options_.progress(p);
  }

  const TunerOptions& options_;
  Evaluator evaluator_;
  TuneSummary* summary_;
  Clock::time_point start_;
  GainSet base_;
  std::vector<Variable> variables_;
  std::vector<double> best_x_;
  nlopt_opt opt_ = nullptr;
  std::string stage_;
  int stage_evaluations_ = 0;
  double last_report_ = -1e300;
  std::string error_;
};

}  // namespace

double RiskOf(std::vector<double> costs, double cvar_level) {
  if (costs.empty()) return 0.0;
  std::sort(costs.begin(), costs.end(), std::greater<>());
  const double n = static_cast<double>(costs.size());
  // A tolerance keeps 0.9 of 10 plants at one, not two, by rounding.
  const auto k = static_cast<std::size_t>(
      std::clamp(std::ceil((1.0 - cvar_level) * n - 1e-9), 1.0, n));
  double sum = 0;
  for (std::size_t i = 0; i < k; ++i) sum += costs[i];
  return sum / static_cast<double>(k);
}

DesignEvaluation EvaluateDesign(const Parameters& model,
                                const Requirements& requirements,
                                const GainSet& gains,
                                const TunerOptions& options) {
  TunerOptions checked = options;
  checked.controller = std::string(gains.family().name);
  CheckInputs(model, requirements, checked);
  Evaluator evaluator(model, requirements, options);
  return evaluator.Evaluate(gains);
}

bool TuneSummary::ok() const {
  return termination != TuneTermination::kNoStableDesign &&
         termination != TuneTermination::kOptimizerFailure;
}

std::string TuneSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "tune: %s; cost %.6g (start %.6g), %s requirements; %d "
                "evaluations (%d rejected as not Hurwitz, %d failed), "
                "%s %s, %s %s; %.1f s",
                ToString(termination).c_str(), best.cost, initial.cost,
                best.meets_requirements ? "meets" : "MISSES", evaluations,
                rejected_unstable, failed_simulations, global.algorithm.c_str(),
                global.result.c_str(), local.algorithm.c_str(),
                local.result.c_str(), wall_time);
  std::string s = buf;
  if (!message.empty()) s += "; " + message;
  return s;
}

TuneSummary Tune(const Parameters& model, const Requirements& requirements,
                 const TunerOptions& options) {
  CheckInputs(model, requirements, options);
  const auto t0 = Clock::now();
  TuneSummary summary;
  Search search(model, requirements, options, &summary);
  summary.global.algorithm = ToString(GlobalAlgorithm::kNone);
  summary.local.algorithm = ToString(LocalAlgorithm::kNone);
  search.EvaluateStart();

  int last_code = NLOPT_SUCCESS;
  bool ran = false;
  if (search.size() > 0 && options.global_algorithm != GlobalAlgorithm::kNone) {
    const nlopt_algorithm a =
        options.global_algorithm == GlobalAlgorithm::kDirectL
            ? NLOPT_GN_DIRECT_L
            : NLOPT_GN_CRS2_LM;
    search.RunStage(a, ToString(options.global_algorithm),
                    options.global_max_evaluations, options.global_max_time,
                    false, &summary.global);
    last_code = summary.global.result_code;
    ran = true;
  }
  if (search.size() > 0 && search.error().empty() &&
      options.local_algorithm != LocalAlgorithm::kNone) {
    // BOBYQA needs at least two variables; COBYLA serves a single one.
    LocalAlgorithm local = options.local_algorithm;
    if (local == LocalAlgorithm::kBobyqa && search.size() < 2) {
      local = LocalAlgorithm::kCobyla;
    }
    search.RunStage(
        local == LocalAlgorithm::kBobyqa ? NLOPT_LN_BOBYQA : NLOPT_LN_COBYLA,
        ToString(local), options.local_max_evaluations, options.local_max_time,
        true, &summary.local);
    // A global failure is reported even when the local stage recovers.
    if (last_code >= 0 || last_code == NLOPT_ROUNDOFF_LIMITED) {
      last_code = summary.local.result_code;
    }
    ran = true;
  }

  if (!search.error().empty()) {
    summary.termination = TuneTermination::kOptimizerFailure;
    summary.message = "an evaluation failed: " + search.error();
  } else if (last_code == NLOPT_MAXEVAL_REACHED) {
    summary.termination = TuneTermination::kEvaluationLimit;
  } else if (last_code == NLOPT_MAXTIME_REACHED) {
    summary.termination = TuneTermination::kTimeLimit;
  } else if (last_code > 0 || last_code == NLOPT_ROUNDOFF_LIMITED || !ran) {
    // Round-off-limited means no further progress was possible from the
    // best point, which is as converged as the problem allows.
    summary.termination = TuneTermination::kConverged;
  } else {
    summary.termination = TuneTermination::kOptimizerFailure;
    summary.message =
        "NLopt returned " + ResultName(static_cast<nlopt_result>(last_code));
  }
  if (summary.best.cost >= kFailedCost) {
    summary.termination = TuneTermination::kNoStableDesign;
    // The cause, so that a budget every candidate exceeds is named with
    // its figure rather than as a failed search.
    std::string why;
    for (const DesignFigures& f : summary.best.figures) {
      if (!f.simulated) {
        why = "; the best candidate's: " + f.failure;
        break;
      }
    }
    summary.message = summary.best.hurwitz
                          ? "no candidate simulated without failure" + why
                          : "no candidate passed the Routh-Hurwitz test: " +
                                summary.best.unstable_reason;
  }
  summary.wall_time = Seconds(t0);
  return summary;
}

}  // namespace hsd
