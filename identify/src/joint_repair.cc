// Open segment joints after a fit (see joint_repair.h): the defects from
// each joined segment's continuity residuals, the re-seeded states, and
// the second fit from them.
#include "joint_repair.h"

#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <utility>

#include "workers.h"

namespace hsd::internal {
namespace {

constexpr int kStates = 4;  // segment states: x_p, v_p, p1, p2

struct Joint {
  const ceres::CostFunction* cost = nullptr;
  std::vector<double*> blocks;           // theta, z_j, z_{j+1}
  int segment = 0;                       // j
  int next = 0;                          // j + 1
  std::array<double, kStates> defect{};  // end of j - z_{j+1} [state scales]
  bool evaluated = false;
};

// The defect of joint: its last kStates residuals are w (x_end / scale -
// z_next). false when the segment cannot be integrated.
bool Evaluate(double continuity_weight, Joint* joint) {
  std::vector<double> residuals(
      static_cast<std::size_t>(joint->cost->num_residuals()));
  if (!joint->cost->Evaluate(joint->blocks.data(), residuals.data(), nullptr)) {
    return false;
  }
  for (int s = 0; s < kStates; ++s) {
    joint->defect[static_cast<std::size_t>(s)] =
        residuals[residuals.size() - kStates + static_cast<std::size_t>(s)] /
        continuity_weight;
  }
  return true;
}

double Largest(const std::array<double, kStates>& d) {
  double m = 0;
  for (const double v : d) m = std::max(m, std::abs(v));
  return m;
}

}  // namespace

int ReseedOpenJoints(const ShootingProblem& problem, const double* theta,
                     double continuity_weight, int threads,
                     std::vector<double>* states) {
  std::vector<double> th(theta, theta + problem.num_theta());
  ceres::Problem cp;
  problem.AddResidualBlocks(&cp, th.data(), states->data(),
                            JacobianMode::kSensitivity, nullptr);
  std::vector<ceres::ResidualBlockId> ids;
  cp.GetResidualBlocks(&ids);
  std::vector<Joint> joints;
  for (const ceres::ResidualBlockId id : ids) {
    Joint j;
    cp.GetParameterBlocksForResidualBlock(id, &j.blocks);
    if (j.blocks.size() != 3) continue;  // the last segment of a run
    j.cost = cp.GetCostFunctionForResidualBlock(id);
    j.segment = static_cast<int>((j.blocks[1] - states->data()) / kStates);
    j.next = static_cast<int>((j.blocks[2] - states->data()) / kStates);
    joints.push_back(std::move(j));
  }
  std::sort(joints.begin(), joints.end(), [](const Joint& a, const Joint& b) {
    return a.segment < b.segment;
  });
  std::atomic<std::size_t> next{0};
  RunOnWorkers(threads, [&] {
    for (std::size_t i = next++; i < joints.size(); i = next++) {
      joints[i].evaluated = Evaluate(continuity_weight, &joints[i]);
    }
  });
  // In order, so that a segment re-seeded from its predecessor's end is
  // the start its own joint is judged from.
  std::vector<char> moved(static_cast<std::size_t>(problem.num_segments()), 0);
  int count = 0;
  for (Joint& j : joints) {
    if (moved[static_cast<std::size_t>(j.segment)]) {
      j.evaluated = Evaluate(continuity_weight, &j);
    }
    if (!j.evaluated || !(Largest(j.defect) > kOpenJointDefect)) continue;
    for (int s = 0; s < kStates; ++s) {
      j.blocks[2][s] += j.defect[static_cast<std::size_t>(s)];
    }
    moved[static_cast<std::size_t>(j.next)] = 1;
    ++count;
  }
  return count;
}

void RepairOpenJoints(const ShootingProblem& problem,
                      const IdentifyOptions& options, int index, int threads,
                      ShootingCounters* counters, std::mutex* progress_mutex,
                      Clock::time_point t0, StartRun* run) {
  StartResult& first = run->result;
  const int left = options.max_iterations - first.iterations;
  if (first.termination == IdentifyTermination::kFailure || left <= 0) return;
  std::vector<double> states = run->states;
  if (ReseedOpenJoints(problem, run->theta.data(), options.continuity_weight,
                       threads, &states) == 0) {
    return;
  }
  // From the estimate: the parameters need no warm-up.
  IdentifyOptions o = options;
  o.staged_start = false;
  o.max_iterations = left;
  StartRun again = SolveStart(problem, run->theta, states, o, index, threads,
                              counters, progress_mutex, t0);
  const long jacobians = run->jacobian_evaluations + again.jacobian_evaluations;
  const long residuals = run->residual_evaluations + again.residual_evaluations;
  const int iterations = first.iterations + again.result.iterations;
  // A lower cost at the iteration limit does not replace a converged fit:
  // on a model that misses part of the signal, joints open everywhere and
  // re-seeding them only spends the budget.
  const bool converged =
      again.result.termination == IdentifyTermination::kConverged ||
      first.termination != IdentifyTermination::kConverged;
  if (again.result.termination != IdentifyTermination::kFailure && converged &&
      again.result.final_cost < first.final_cost) {
    again.result.start = first.start;
    again.result.initial_cost = first.initial_cost;
    again.result.restarts += first.restarts;
    *run = std::move(again);
  }
  run->jacobian_evaluations = jacobians;
  run->residual_evaluations = residuals;
  run->result.iterations = iterations;
}

}  // namespace hsd::internal
