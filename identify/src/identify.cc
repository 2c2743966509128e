// Identify: the free set and the shooting problem, the starts on a worker
// pool (each one internal::SolveStart), the best of them analysed and
// diagnosed, and the summary's warnings; the options' checks and texts.
#include "hsd/identify/identify.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "analysis.h"
#include "channel_eval.h"
#include "diagnostics_internal.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"
#include "identify_internal.h"
#include "joint_repair.h"
#include "shooting_problem.h"
#include "solve_start.h"
#include "workers.h"

namespace hsd {
namespace {
// A predicted decrease above this is a fit short of its optimum by more
// than one standard deviation of its estimates (a cost change of 0.5).
// Below it and above decrease_tolerance, the integration error of the
// Jacobian, not the distance to the optimum, limits what a step can gain.
constexpr double kMaxPredictedDecrease = 0.5;
}  // namespace
namespace {

using internal::ShootingCounters;
using internal::ShootingProblem;
using internal::StartRun;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

// Latin hypercube in the theta box: each coordinate takes each of the n
// strata once, at a uniform point inside it.
std::vector<std::vector<double>> LatinHypercube(
    const std::vector<FreeParameter>& free, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<std::vector<double>> points(static_cast<std::size_t>(n),
                                          std::vector<double>(free.size()));
  for (std::size_t d = 0; d < free.size(); ++d) {
    std::vector<int> strata(static_cast<std::size_t>(n));
    std::iota(strata.begin(), strata.end(), 0);
    std::shuffle(strata.begin(), strata.end(), rng);
    const double lo = free[d].theta_lower();
    const double hi = free[d].theta_upper();
    for (int i = 0; i < n; ++i) {
      const double u = (strata[i] + unit(rng)) / n;
      points[i][d] = lo + u * (hi - lo);
    }
  }
  return points;
}

// A fitted extension that the data cannot tell from its off value is
// named, so that a user does not read a small estimate as an effect of the
// rig.
void NoteNegligibleExtensions(IdentifySummary* summary) {
  for (ParameterEstimate& e : summary->estimates) {
    double off = 0;
    if (!IsExtension(e.param, &off) || !std::isfinite(e.std)) continue;
    if (!(e.lower95 <= off && off <= e.upper95)) continue;
    e.negligible = true;
    const ParamSpec& spec = Spec(e.param);
    const std::string unit =
        spec.unit == "-" ? std::string() : " " + std::string(spec.unit);
    summary->notes.push_back(
        std::string(spec.key) + " = " + Num(e.estimate) + unit + " +- " +
        Num(0.5 * (e.upper95 - e.lower95)) + unit +
        " (95 %): negligible, its interval contains its off value " +
        FormatNumber(off));
  }
}

}  // namespace

std::string ToString(JacobianMode mode) {
  return mode == JacobianMode::kSensitivity ? "sensitivity" : "numeric";
}

std::string ToString(RobustLoss loss) {
  static constexpr std::array<std::string_view, 3> kNames = {"none", "huber",
                                                             "cauchy"};
  return std::string(internal::EnumName(loss, kNames, "none"));
}

std::string ToString(StepSolver solver) {
  static constexpr std::array<std::string_view, 3> kNames = {
      "dense_schur", "sparse_normal_cholesky", "dense_qr"};
  return std::string(
      internal::EnumName(solver, kNames, "sparse_normal_cholesky"));
}

std::string ToString(IdentifyTermination termination) {
  static constexpr std::array<std::string_view, 3> kNames = {
      "converged", "iteration limit", "failure"};
  return std::string(internal::EnumName(termination, kNames, "failure"));
}

std::string ToString(IntervalKind kind) {
  static constexpr std::array<std::string_view, 4> kNames = {
      "none", "log-wald", "wald", "clipped-wald"};
  return std::string(internal::EnumName(kind, kNames, "none"));
}

bool IdentifyOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (!positive(segment_length)) {
    return fail("segment_length = " + Num(segment_length) +
                " s must be positive");
  }
  if (!positive(continuity_weight)) {
    return fail("continuity_weight = " + Num(continuity_weight) +
                " must be positive");
  }
  for (const OutputChannel& c : channels) {
    if (!(c.noise_sigma >= 0) || !std::isfinite(c.noise_sigma)) {
      return fail("noise_sigma of " + c.name + " = " + Num(c.noise_sigma) +
                  " must be >= 0 (0: estimate)");
    }
  }
  if (std::string why; !internal::ValidChannels(channels, &why)) {
    return fail(why);
  }
  if (velocity_window < 3) {
    return fail("velocity_window = " + std::to_string(velocity_window) +
                " must be at least 3 samples");
  }
  if (!(end_stop_distance >= 0) || !std::isfinite(end_stop_distance)) {
    return fail("end_stop_distance = " + Num(end_stop_distance) +
                " m must be >= 0");
  }
  if (!positive(numeric_relative_step) || numeric_relative_step >= 1) {
    return fail("numeric_relative_step = " + Num(numeric_relative_step) +
                " must lie in (0, 1)");
  }
  if (!positive(loss_scale)) {
    return fail("loss_scale = " + Num(loss_scale) + " must be positive");
  }
  if (starts < 1) {
    return fail("starts = " + std::to_string(starts) + " must be at least 1");
  }
  if (num_threads < 1) {
    return fail("num_threads = " + std::to_string(num_threads) +
                " must be at least 1");
  }
  if (staged_iterations < 0) {
    return fail("staged_iterations = " + std::to_string(staged_iterations) +
                " must be >= 0");
  }
  if (staged_segment_stride < 1) {
    return fail("staged_segment_stride = " +
                std::to_string(staged_segment_stride) + " must be at least 1");
  }
  if (staged_min_segments < 1) {
    return fail("staged_min_segments = " + std::to_string(staged_min_segments) +
                " must be at least 1");
  }
  if (!(decrease_tolerance >= 0) || !std::isfinite(decrease_tolerance)) {
    return fail("decrease_tolerance = " + Num(decrease_tolerance) +
                " must be >= 0 and finite");
  }
  if (max_restarts < 0) {
    return fail("max_restarts = " + std::to_string(max_restarts) +
                " must be >= 0");
  }
  if (max_iterations < 0) {
    return fail("max_iterations = " + std::to_string(max_iterations) +
                " must be >= 0");
  }
  for (const double tol :
       {function_tolerance, gradient_tolerance, parameter_tolerance}) {
    if (!(tol >= 0) || !std::isfinite(tol)) {
      return fail("Ceres tolerances must be >= 0 and finite");
    }
  }
  if (!positive(initial_trust_region_radius)) {
    return fail("initial_trust_region_radius = " +
                Num(initial_trust_region_radius) + " must be positive");
  }
  if (!(rtol > 0 && rtol < 1)) {
    return fail("rtol = " + Num(rtol) + " must lie in (0, 1)");
  }
  if (!positive(atol_fraction)) {
    return fail("atol_fraction = " + Num(atol_fraction) + " must be positive");
  }
  if (max_steps < 1) {
    return fail("max_steps = " + std::to_string(max_steps) +
                " must be at least 1");
  }
  if (!positive(max_relative_std)) {
    return fail("max_relative_std = " + Num(max_relative_std) +
                " must be positive");
  }
  if (!(max_memory >= 0) || !std::isfinite(max_memory)) {
    return fail("max_memory = " + Num(max_memory) +
                " bytes must be >= 0 (0: no limit)");
  }
  if (!(max_correlation > 0 && max_correlation <= 1)) {
    return fail("max_correlation = " + Num(max_correlation) +
                " must lie in (0, 1]");
  }
  return true;
}

std::string IdentifySummary::BriefReport() const {
  std::ostringstream os;
  os << "identify: " << ToString(termination) << " (" << ceres_termination
     << ") after " << iterations << " iterations, cost " << Num(initial_cost)
     << " -> " << Num(final_cost) << ", " << num_samples << " samples in "
     << num_segments << " segments, " << jacobian_evaluations
     << " jacobian evaluations, " << Num(wall_time) << " s wall";
  if (starts.size() > 1) {
    os << "; best of " << starts.size() << " starts: " << best_start << " ("
       << starts_near_best << " within 1 % of its cost)";
  }
  if (!ok()) os << "; " << message;
  // So that a run with warnings never reads as a plain success.
  if (!warnings.empty()) os << "; see the warnings below";
  os << "\n";
  // Six significant digits: the file written keeps every digit, and none
  // beyond the third of the std means anything to a reader.
  for (const ParameterEstimate& e : estimates) {
    os << "  " << internal::EstimateLine(e) << "\n";
  }
  if (!logs.empty()) os << internal::LogsReport(*this);
  return os.str();
}

namespace internal {

std::string EstimateLine(const ParameterEstimate& e) {
  std::ostringstream os;
  const ParamSpec& spec = Spec(e.param);
  const std::string unit =
      spec.unit == "-" ? std::string() : " " + std::string(spec.unit);
  os << spec.key << " = " << Num(e.estimate) << unit;
  if (std::isfinite(e.std)) {
    os << "  (std " << Num(e.std) << unit << ", 95 % [" << Num(e.lower95)
       << ", " << Num(e.upper95) << "]" << unit
       << (e.interval_kind == IntervalKind::kClippedWald
               ? ", cut at the physical range)"
               : ")");
  } else {
    os << "  (not determined)";
  }
  if (!e.identifiable) os << "  [see warnings]";
  if (e.negligible) os << "  [negligible]";
  return os.str();
}

}  // namespace internal

double EstimateIdentifyMemory(long samples, long segments, int channels,
                              int free, int parallel_starts) {
  const double per_sample_and_start =
      channels * (2.0 * 8 * (free + 8) + 4.0 * 8);
  return static_cast<double>(samples) *
             (parallel_starts * per_sample_and_start + 200.0) +
         4096.0 * static_cast<double>(segments) + 16e6;
}

namespace {

// "1.07 GB", "512 MB": memory figures for humans (decimal units).
std::string Bytes(double b) {
  char buf[32];
  if (b >= 1e9) {
    std::snprintf(buf, sizeof buf, "%.3g GB", b / 1e9);
  } else {
    std::snprintf(buf, sizeof buf, "%.3g MB", b / 1e6);
  }
  return buf;
}

}  // namespace

namespace internal {

IdentifySummary SolveProblem(const ShootingProblem& problem,
                             const std::vector<FreeParameter>& free,
                             const IdentifyOptions& options,
                             IdentifySummary summary, Clock::time_point t0,
                             const DiagnoseAt& diagnose) {
  const int parallel = std::min(options.starts, options.num_threads);
  const double need =
      EstimateIdentifyMemory(problem.num_samples(), problem.num_segments(),
                             static_cast<int>(problem.channels().size()),
                             problem.num_theta(), parallel);
  if (options.max_memory > 0 && need > options.max_memory) {
    throw std::invalid_argument(
        "the fit would need about " + Bytes(need) + " of memory (" +
        std::to_string(problem.num_samples()) + " samples in " +
        std::to_string(problem.num_segments()) + " segments, " +
        std::to_string(problem.num_theta()) + " free parameters, " +
        std::to_string(parallel) + " start(s) at once), above the limit of " +
        Bytes(options.max_memory) +
        " (--max-memory); fit a shorter log, decimate it (fewer samples per "
        "second), fit fewer parameters or run fewer starts at once "
        "(--threads)");
  }
  summary.num_samples = problem.num_samples();
  summary.num_segments = problem.num_segments();
  summary.num_residuals = problem.num_residuals();
  summary.num_unknowns = problem.num_theta() + 4 * problem.num_segments();
  summary.end_stop_samples = problem.end_stops().count;
  if (problem.end_stops().count > 0) {
    summary.notes.push_back(problem.end_stops().Note());
  }

  internal::TakeCeresLog();
  std::vector<std::vector<double>> thetas = {problem.StartTheta()};
  if (options.starts > 1) {
    for (auto& p : LatinHypercube(free, options.starts - 1, options.seed)) {
      thetas.push_back(std::move(p));
    }
  }
  const std::vector<double> states0 = problem.StartStates();
  const int n = options.starts;
  const int workers = std::min(n, options.num_threads);
  const int ceres_threads = n == 1 ? options.num_threads : 1;
  ShootingCounters counters;
  std::mutex progress_mutex;
  std::vector<StartRun> runs(static_cast<std::size_t>(n));
  std::atomic<int> next{0};
  auto work = [&]() {
    for (int i = next++; i < n; i = next++) {
      runs[i] =
          internal::SolveStart(problem, thetas[i], states0, options, i,
                               ceres_threads, &counters, &progress_mutex, t0);
      internal::RepairOpenJoints(problem, options, i, ceres_threads, &counters,
                                 &progress_mutex, t0, &runs[i]);
    }
  };
  internal::RunOnWorkers(workers, work);
  for (const StartRun& r : runs) {
    summary.jacobian_evaluations += r.jacobian_evaluations;
    summary.residual_evaluations += r.residual_evaluations;
  }
  summary.segment_integrations = counters.integrations;
  for (std::string& line : internal::TakeCeresLog()) {
    summary.warnings.push_back(std::move(line));
  }

  int best = -1;
  for (int i = 0; i < n; ++i) {
    summary.starts.push_back(runs[i].result);
    if (runs[i].result.termination == IdentifyTermination::kFailure) continue;
    if (best < 0 || runs[i].result.final_cost < runs[best].result.final_cost) {
      best = i;
    }
  }
  auto finish = [&]() {
    summary.wall_time = Seconds(t0);
    return summary;
  };
  if (best < 0) {
    summary.termination = IdentifyTermination::kFailure;
    summary.ceres_termination = runs[0].ceres_termination;
    summary.initial_cost = runs[0].result.initial_cost;
    summary.message =
        n == 1 ? runs[0].result.message
               : "none of the " + std::to_string(n) +
                     " starts succeeded; the first: " + runs[0].result.message;
    return finish();
  }
  const StartRun& b = runs[best];
  summary.best_start = best;
  summary.termination = b.result.termination;
  summary.ceres_termination = b.ceres_termination;
  summary.message = b.result.message;
  summary.initial_cost = b.result.initial_cost;
  summary.final_cost = b.result.final_cost;
  summary.iterations = b.result.iterations;
  summary.predicted_decrease = b.result.predicted_decrease;
  summary.restarts = b.result.restarts;
  summary.calibrated = problem.ParametersAt(b.theta.data());

  // The spread over the starts that reached (nearly) the best cost.
  const int nt = problem.num_theta();
  summary.spread_min = b.result.estimates;
  summary.spread_max = b.result.estimates;
  for (const StartRun& r : runs) {
    if (r.result.termination == IdentifyTermination::kFailure ||
        r.result.final_cost > 1.01 * b.result.final_cost) {
      continue;
    }
    ++summary.starts_near_best;
    for (int i = 0; i < nt; ++i) {
      summary.spread_min[i] =
          std::min(summary.spread_min[i], r.result.estimates[i]);
      summary.spread_max[i] =
          std::max(summary.spread_max[i], r.result.estimates[i]);
    }
  }

  // Analyze moves the estimate to exact continuity (analysis.h).
  std::vector<double> theta = b.theta, states = b.states;
  internal::Analyze(problem, &theta, &states, options, &summary);
  summary.calibrated = problem.ParametersAt(theta.data());
  // The mismatch diagnostics read the weighted fit, whose joints let the
  // trajectory follow the log: at exact continuity a missing effect spreads
  // over each run of joined segments.
  summary.diagnostics = diagnose(b.theta, b.states);
  NoteNegligibleExtensions(&summary);
  if (summary.termination == IdentifyTermination::kConverged &&
      summary.predicted_decrease > kMaxPredictedDecrease) {
    summary.warnings.push_back(
        "the fit stopped where a further Gauss-Newton step still predicts a "
        "cost decrease of " +
        Num(summary.predicted_decrease) +
        ", more than one standard deviation of the estimates gives (0.5): "
        "it has not reached its optimum; try more starts (--starts)");
  }
  if (summary.termination == IdentifyTermination::kMaxIterations) {
    summary.warnings.push_back(
        "the fit stopped at the iteration limit (" +
        std::to_string(options.max_iterations) +
        ") before converging; the estimates are the last iterate");
  }
  if (n > 1) internal::WarnSpreadOutsideIntervals(&summary);
  return finish();
}

}  // namespace internal

IdentifySummary Identify(const Parameters& start, const Log& log,
                         const IdentifyOptions& options) {
  const Clock::time_point t0 = Clock::now();
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid identify options: " + error);
  }
  if (!start.IsValid(&error)) throw std::invalid_argument(error);
  IdentifySummary summary;
  summary.calibrated = start;
  std::vector<FreeParameter> free = MakeFreeParameters(
      start, options.free.empty() ? DefaultFreeParameters() : options.free,
      options.bounds, &summary.notes);
  const ShootingProblem problem(start, log, free, options);
  return internal::SolveProblem(
      problem, free, options, std::move(summary), t0,
      [&](const std::vector<double>& theta, const std::vector<double>& states) {
        return internal::DiagnoseShooting(problem, theta.data(), states.data(),
                                          log, options.diagnostics);
      });
}

}  // namespace hsd
