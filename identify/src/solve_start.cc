// One start of the fit (internal::SolveStart): the Ceres options and the
// solve loop with the Gauss-Newton stopping rule and final step, the
// per-iteration progress and the collection of Ceres' own log lines.
#include "solve_start.h"

#include <ceres/iteration_callback.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <glog/logging.h>
#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "compressed_cost.h"
#include "noise_scale_stop.h"
#include "optimality.h"
#include "segment_integrator.h"

namespace hsd::internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Ceres logs through glog, which would write its own lines ("E1216
// 06:40:00.123 trust_region_minimizer.cc:118] ...") to stderr: they are
// collected here instead and become warnings of the summary. Set up once
// per process; a program that set up glog itself keeps its settings and
// gets the lines too.
class CeresLogSink final : public google::LogSink {
 public:
  static CeresLogSink& Get() {
    static CeresLogSink* sink = [] {
      auto* s = new CeresLogSink;
      if (!google::IsGoogleLoggingInitialized()) {
        google::InitGoogleLogging("hsd");
        FLAGS_logtostderr = false;
        FLAGS_alsologtostderr = false;
        FLAGS_stderrthreshold = google::GLOG_FATAL;
        for (int severity = 0; severity < google::NUM_SEVERITIES; ++severity) {
          google::SetLogDestination(severity, "");
        }
      }
      google::AddLogSink(s);
      return s;
    }();
    return *sink;
  }

  void send(google::LogSeverity /*severity*/, const char* /*full_filename*/,
            const char* base_filename, int line,
            const google::LogMessageTime& /*time*/, const char* message,
            size_t message_len) override {
    const std::lock_guard<std::mutex> lock(mutex_);
    lines_.push_back("Ceres (" + std::string(base_filename) + ":" +
                     std::to_string(line) +
                     "): " + std::string(message, message_len));
  }

  // The lines since the last call.
  std::vector<std::string> Take() {
    const std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(lines_, {});
  }

 private:
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

// One line per iteration to options.progress, serialised across the
// threads of a multistart.
class ProgressCallback final : public ceres::IterationCallback {
 public:
  ProgressCallback(const std::function<void(std::string_view)>& sink,
                   std::mutex* mutex, std::string prefix, Clock::time_point t0)
      : sink_(sink), mutex_(mutex), prefix_(std::move(prefix)), t0_(t0) {}

  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& s) override {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%siter %3d  cost %.6e  |gradient| %.3e  |step| %.3e  "
                  "elapsed %.2f s",
                  prefix_.c_str(), s.iteration, s.cost, s.gradient_norm,
                  s.step_norm, Seconds(t0_));
    std::lock_guard<std::mutex> lock(*mutex_);
    sink_(buf);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<void(std::string_view)>& sink_;
  std::mutex* mutex_;
  std::string prefix_;
  Clock::time_point t0_;
};

// Hands the compressed blocks of *cp to *pass, in Ceres' order.
void RegisterCompressed(ceres::Problem* cp, ParallelPass* pass) {
  std::vector<ceres::ResidualBlockId> ids;
  cp->GetResidualBlocks(&ids);
  for (const ceres::ResidualBlockId id : ids) {
    const auto* cost = dynamic_cast<const CompressedCost*>(
        cp->GetCostFunctionForResidualBlock(id));
    // A continuity block, or one too short to gain from compression.
    if (cost == nullptr) continue;
    std::vector<double*> blocks;
    cp->GetParameterBlocksForResidualBlock(id, &blocks);
    pass->Add(cost, std::move(blocks));
  }
}

std::string Ordinal(int k) {
  const char* suffix = k % 10 == 1 && k % 100 != 11   ? "st"
                       : k % 10 == 2 && k % 100 != 12 ? "nd"
                       : k % 10 == 3 && k % 100 != 13 ? "rd"
                                                      : "th";
  return std::to_string(k) + suffix;
}

bool Converged(const ceres::Solver::Summary& cs) {
  return cs.termination_type == ceres::CONVERGENCE ||
         cs.termination_type == ceres::USER_SUCCESS;
}

ceres::LinearSolverType ToCeres(StepSolver s) {
  switch (s) {
    case StepSolver::kDenseSchur:
      return ceres::DENSE_SCHUR;
    case StepSolver::kSparseNormalCholesky:
      return ceres::SPARSE_NORMAL_CHOLESKY;
    case StepSolver::kDenseQr:
      return ceres::DENSE_QR;
  }
  return ceres::SPARSE_NORMAL_CHOLESKY;
}

// Where Ceres stopped, the free parameters are within sqrt(2 theta_part)
// standard deviations of the Gauss-Newton optimum, but where in that
// ball depends on the rounding (thread count, linear solver): its steps
// are judged by residual-only integrations, whose cost differs from the
// Jacobian integration's at the same point by about one unit (the
// sensitivities take part in the step-size control), so it rejects the
// last steps along the valley of the sensor offsets and the segment
// states. The Gauss-Newton step of check, which the Jacobian gives with
// no such bias, lands on the optimum from anywhere in that ball (its
// theta_part falls to about 1e-4, 0.014 std): it is kept, with the check and
// the cost at the new point, unless the new point cannot be evaluated or its
// cost is higher by more than a shift of one standard deviation gives.
void TakeGaussNewtonStep(const ShootingProblem& problem, ceres::Problem* cp,
                         int threads, const GaussNewtonCheck& check,
                         StartRun* run, double* cost) {
  constexpr double kOneStd = 0.5;
  const int nt = problem.num_theta();
  if (check.step.size() != static_cast<std::size_t>(nt) + run->states.size() ||
      !std::isfinite(check.cost)) {
    return;
  }
  const std::vector<double> theta0 = run->theta, states0 = run->states;
  for (int i = 0; i < nt; ++i) {
    const FreeParameter& f = problem.free()[static_cast<std::size_t>(i)];
    run->theta[i] = std::clamp(run->theta[i] + check.step[i], f.theta_lower(),
                               f.theta_upper());
  }
  for (std::size_t i = 0; i < run->states.size(); ++i) {
    run->states[i] += check.step[static_cast<std::size_t>(nt) + i];
  }
  const GaussNewtonCheck after = CheckGaussNewton(
      problem, cp, run->theta.data(), run->states.data(), threads);
  if (!std::isfinite(after.cost) || !std::isfinite(after.theta_part) ||
      after.cost > check.cost + kOneStd) {
    run->theta = theta0;
    run->states = states0;
    return;
  }
  *cost = after.cost;
  run->result.predicted_decrease = after.theta_part;
}

}  // namespace

std::vector<std::string> TakeCeresLog() { return CeresLogSink::Get().Take(); }

int WarmUpStride(int segments, const IdentifyOptions& options) {
  // A numeric Jacobian's blocks carry their continuity rows.
  if (options.jacobian != JacobianMode::kSensitivity) return 1;
  return std::clamp(segments / options.staged_min_segments, 1,
                    options.staged_segment_stride);
}

std::unique_ptr<ceres::Problem> WarmUpProblem(const ShootingProblem& problem,
                                              double* theta, double* states,
                                              const IdentifyOptions& options,
                                              ShootingCounters* counters,
                                              int stride, ParallelPass* pass) {
  ceres::Problem::Options po;
  po.enable_fast_removal = true;
  if (pass != nullptr) po.evaluation_callback = pass;
  auto sub = std::make_unique<ceres::Problem>(po);
  problem.AddResidualBlocks(sub.get(), theta, states, options.jacobian,
                            counters, /*separate_continuity=*/true,
                            pass != nullptr);
  const int m = problem.num_segments();
  std::vector<bool> kept(static_cast<std::size_t>(m), false);
  std::vector<ceres::ResidualBlockId> ids;
  sub->GetResidualBlocks(&ids);
  for (const ceres::ResidualBlockId id : ids) {
    std::vector<double*> blocks;
    sub->GetParameterBlocksForResidualBlock(id, &blocks);
    // Measurement blocks are on (theta, z_j), continuity blocks on
    // (theta, z_j, z_j+1); a block on theta alone would stay.
    bool keep = blocks.size() <= 2;
    for (std::size_t b = 1; b < blocks.size(); ++b) {
      const auto j = static_cast<int>((blocks[b] - states) / kNumHydraulic);
      keep = keep && j % stride == 0;
      if (keep) kept[static_cast<std::size_t>(j)] = true;
    }
    if (!keep) sub->RemoveResidualBlock(id);
  }
  for (int j = 0; j < m; ++j) {
    if (!kept[static_cast<std::size_t>(j)]) {
      sub->RemoveParameterBlock(states + kNumHydraulic * j);
    }
  }
  if (pass != nullptr) RegisterCompressed(sub.get(), pass);
  return sub;
}

StartRun SolveStart(const ShootingProblem& problem,
                    const std::vector<double>& theta0,
                    const std::vector<double>& states0,
                    const IdentifyOptions& options, int index, int threads,
                    ShootingCounters* counters, std::mutex* progress_mutex,
                    Clock::time_point t0) {
  StartRun run;
  run.theta = theta0;
  run.states = states0;
  run.result.index = index;
  for (int i = 0; i < problem.num_theta(); ++i) {
    run.result.start.push_back(problem.free()[i].FromTheta(theta0[i]));
  }
  ParallelPass pass(threads);
  ceres::Problem::Options po;
  const bool compress = options.compress_segments &&
                        options.jacobian == JacobianMode::kSensitivity;
  if (compress) po.evaluation_callback = &pass;
  ceres::Problem cp(po);
  // The continuity rows in blocks of their own: a joined segment's block
  // would carry the 4 columns of z_{j+1} on every row, a fifth of the
  // Jacobian that Ceres zeroes, multiplies and scales at every iteration.
  // Not for the Schur solver, which reorders the residual blocks by their
  // states, so that a continuity block would rarely find its segment's
  // integration and integrate it again.
  problem.AddResidualBlocks(
      &cp, run.theta.data(), run.states.data(), options.jacobian, counters,
      /*separate_continuity=*/options.step_solver != StepSolver::kDenseSchur,
      compress);
  if (compress) RegisterCompressed(&cp, &pass);
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ToCeres(options.step_solver);
  so.num_threads = threads;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.initial_trust_region_radius = options.initial_trust_region_radius;
  // With bounds, Ceres line-searches along each projected step; bisection
  // needs no gradient (a cubic fit would evaluate the Jacobian at every
  // trial point), and two halvings are enough before the trust region
  // takes over again. Without the search (0 step-size iterations) a fit
  // takes less than half the residual passes but stalls short of its
  // optimum: on datasets/rig_a/train.csv a Gauss-Newton step still
  // predicts a decrease of 1.5 (above kMaxPredictedDecrease) and the
  // sensor offsets end 0.3 std away.
  so.line_search_interpolation_type = ceres::BISECTION;
  so.max_num_line_search_step_size_iterations = 2;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  std::unique_ptr<ProgressCallback> callback;
  if (options.progress) {
    callback = std::make_unique<ProgressCallback>(
        options.progress, progress_mutex,
        options.starts > 1 ? "start " + std::to_string(index) + ": "
                           : std::string(),
        t0);
    so.callbacks.push_back(callback.get());
  }
  // Stage 1 holds the parameters that act only near zero velocity: from a
  // far start, Levenberg-Marquardt otherwise drives them onto their bounds
  // (stiction to 0, or a Stribeck velocity so large that stiction acts as
  // Coulomb friction) before the rest is near, and stays in that valley.
  std::vector<int> held;
  if (options.staged_start) {
    for (int i = 0; i < problem.num_theta(); ++i) {
      const Param p = problem.free()[i].param;
      if (p == Param::kStictionFriction || p == Param::kStribeckVelocity) {
        held.push_back(i);
      }
    }
    if (static_cast<int>(held.size()) == problem.num_theta()) held.clear();
  }
  ceres::Solver::Summary cs;
  double initial_cost = -1;
  int iterations = 0;
  if (!held.empty()) {
    const int stride = WarmUpStride(problem.num_segments(), options);
    ParallelPass sub_pass(threads);
    std::unique_ptr<ceres::Problem> sub;
    if (stride > 1) {
      // The cost at the start is the whole problem's, not the warm-up's.
      ceres::Problem::EvaluateOptions eo;
      eo.num_threads = threads;
      double cost = 0;
      if (cp.Evaluate(eo, &cost, nullptr, nullptr, nullptr)) {
        initial_cost = cost;
      }
      sub = WarmUpProblem(problem, run.theta.data(), run.states.data(), options,
                          counters, stride, compress ? &sub_pass : nullptr);
    }
    ceres::Problem& warm = sub ? *sub : cp;
    warm.SetManifold(run.theta.data(),
                     new ceres::SubsetManifold(problem.num_theta(), held));
    // Only a warm-up: with the held parameters off, it cannot converge to
    // the noise level.
    ceres::Solver::Options stage1 = so;
    stage1.max_num_iterations =
        std::min(options.max_iterations, options.staged_iterations);
    std::unique_ptr<ProgressCallback> stage1_callback;
    if (options.progress) {
      stage1_callback = std::make_unique<ProgressCallback>(
          options.progress, progress_mutex,
          (options.starts > 1 ? "start " + std::to_string(index) + ": "
                              : std::string()) +
              (stride > 1 ? "stage 1 (every " + Ordinal(stride) + " segment): "
                          : std::string("stage 1: ")),
          t0);
      stage1.callbacks = {stage1_callback.get()};
    }
    ceres::Solve(stage1, &warm, &cs);
    iterations += static_cast<int>(cs.iterations.size()) - 1;
    run.jacobian_evaluations += cs.num_jacobian_evaluations;
    run.residual_evaluations += cs.num_residual_evaluations;
    if (sub) {
      // The warm-up's blocks were allocated by the pass's threads, in their
      // own malloc arenas, where freed memory stays resident unless
      // trimmed: without this the fit's peak resident set grew by the
      // warm-up's factors (about 40 bytes a sample) above its heap peak.
      sub.reset();
      malloc_trim(0);
    } else {
      initial_cost = cs.initial_cost;
      cp.SetManifold(run.theta.data(), nullptr);
    }
  }
  // Ceres' parameter tolerance is relative to the norm of all unknowns,
  // which the scaled segment states dominate (x_p / sigma_x ~ 5e4 each): on
  // a long log a step of 1e-2 in theta counts as "converged" while the cost
  // is still far above its optimum. So a run stops only when a full
  // Gauss-Newton step predicts less than decrease_tolerance from the free
  // parameters (what is left to the segment states alone does not move
  // them); otherwise it restarts from where it stopped, with a fresh trust
  // region after Ceres' own convergence and with the last one after
  // NoiseScaleStop's. A run that stops at the tolerance ends with the
  // check's Gauss-Newton step (TakeGaussNewtonStep).
  run.result.predicted_decrease = kNaN;
  NoiseScaleStop noise_stop(problem.num_theta());
  if (options.decrease_tolerance > 0) so.callbacks.push_back(&noise_stop);
  const int budget = options.max_iterations;
  GaussNewtonCheck check;
  bool at_tolerance = false;
  for (int round = 0;; ++round) {
    so.max_num_iterations = std::max(0, budget - iterations);
    ceres::Solve(so, &cp, &cs);
    if (initial_cost < 0) initial_cost = cs.initial_cost;
    iterations += static_cast<int>(cs.iterations.size()) - 1;
    run.jacobian_evaluations += cs.num_jacobian_evaluations;
    run.residual_evaluations += cs.num_residual_evaluations;
    const bool failed = !cs.IsSolutionUsable() ||
                        cs.termination_type == ceres::FAILURE ||
                        cs.termination_type == ceres::USER_FAILURE;
    if (failed || !(options.decrease_tolerance > 0)) break;
    check = CheckGaussNewton(problem, &cp, run.theta.data(), run.states.data(),
                             threads);
    const double decrease = check.theta_part;
    run.result.predicted_decrease = decrease;
    at_tolerance = Converged(cs) && !(decrease > options.decrease_tolerance);
    if (!(decrease > options.decrease_tolerance)) break;
    // A restart that gained less than the tolerance would gain nothing
    // more: the step the model predicts is not there (a kink, a bound).
    const bool stalled = round > 0 && cs.initial_cost - cs.final_cost <
                                          options.decrease_tolerance;
    if (stalled || round >= options.max_restarts || iterations >= budget ||
        !Converged(cs)) {
      break;
    }
    so.initial_trust_region_radius =
        cs.termination_type == ceres::USER_SUCCESS
            ? cs.iterations.back().trust_region_radius
            : options.initial_trust_region_radius;
    ++run.result.restarts;
  }
  // A step that would move no estimate by more than 0.02 std
  // (sqrt(2 theta_part)) is left: the Jacobian integration's own noise is of
  // that order (theta_part 1e-5 to 3e-4 after a step, cost changes of 0.01
  // to 0.04 on short logs), and skipping it saves a Jacobian pass.
  constexpr double kNegligibleThetaPart = 2e-4;
  double final_cost = cs.final_cost;
  if (at_tolerance && check.theta_part > kNegligibleThetaPart) {
    TakeGaussNewtonStep(problem, &cp, threads, check, &run, &final_cost);
  }
  run.ceres_termination = ceres::TerminationTypeToString(cs.termination_type);
  run.result.message = cs.message;
  run.result.initial_cost = initial_cost;
  run.result.final_cost = final_cost;
  run.result.iterations = iterations;
  if (!cs.IsSolutionUsable() || cs.termination_type == ceres::FAILURE ||
      cs.termination_type == ceres::USER_FAILURE) {
    run.result.termination = IdentifyTermination::kFailure;
  } else if (Converged(cs)) {
    run.result.termination = IdentifyTermination::kConverged;
  } else {
    run.result.termination = IdentifyTermination::kMaxIterations;
  }
  for (int i = 0; i < problem.num_theta(); ++i) {
    run.result.estimates.push_back(problem.free()[i].FromTheta(run.theta[i]));
  }
  return run;
}

}  // namespace hsd::internal
