// The shooting problem with its continuity defects as exact constraints
// (docs/model.md section 5.6: the model's trajectory is continuous): the
// measurements' information about theta along the constraint, the
// constrained Gauss-Newton step, and the refinement that takes the fit of
// the weighted problem to the constrained optimum, where neither the
// estimate nor its covariance depends on the continuity weight. Internal
// to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_CONSTRAINED_H_
#define HSD_IDENTIFY_SRC_CONSTRAINED_H_

#include <Eigen/Dense>
#include <vector>

#include "covariance.h"
#include "hsd/identify/identify.h"
#include "shooting_problem.h"

namespace hsd::internal {

// Whether theta lies on f's bound (within 1e-6 of the range on the
// internal scale): such a parameter takes no step and is reported at_bound.
bool AtBound(const FreeParameter& f, double theta);

// The measurements' information about theta with the continuity defects
// as constraints, linearised at the blocks: the states and the joints'
// multipliers are eliminated from the KKT system of the constrained
// Gauss-Newton step (a sparse LU of the banded KKT matrix, which stays well
// conditioned on long runs of joined segments, where products of segment
// sensitivities do not).
struct ConstrainedSystem {
  bool ok = false;           // the KKT matrix could be factorised
  Eigen::MatrixXd info;      // nt square, the fit's weights
  Eigen::VectorXd gradient;  // nt, the reduced gradient of the cost
  // nt square: L B L^T for B the measurements' information with each
  // channel's rows scaled by its variance factor and L the elimination of
  // the states: the covariance is info^-1 meat info^-1.
  Eigen::MatrixXd meat;
  Eigen::VectorXd norm;  // column norms of the measurements' J_theta
  // The step of the scaled states: dz = -(state_g + state_k dtheta).
  Eigen::MatrixXd state_k;
  Eigen::VectorXd state_g;
};

// variance[j][c]: the variance factor of segment j's channel c (1 keeps
// the fit's weights).
ConstrainedSystem ReduceConstrained(
    const std::vector<SegmentInformation>& blocks, int nt,
    const std::vector<std::vector<double>>& variance);

// The Gauss-Newton step of the constrained problem from sys: the change of
// theta (zero in the entries of `held`, which stay where they are) and of
// the scaled segment states (4 per segment). Directions whose normalised
// information is below tolerance of the largest take no step. Returns
// the step's length: the largest move of a parameter in its standard
// deviations (of info^-1).
double ConstrainedStep(const ConstrainedSystem& sys,
                       const std::vector<bool>& held, double tolerance,
                       Eigen::VectorXd* dtheta, std::vector<double>* dz);

// The blocks of problem at (th, z) (SegmentInformations with the options'
// weight, loss and threads); false when a segment fails.
bool EvaluateBlocks(const ShootingProblem& problem, std::vector<double>* th,
                    std::vector<double>* z, const IdentifyOptions& options,
                    std::vector<SegmentInformation>* blocks);

struct RefineSummary {
  bool converged = false;
  int steps = 0;  // steps taken, each one more Jacobian pass
  // The length of the last step computed (sqrt of ConstrainedStep's) and
  // of the first, in standard deviations.
  double last_length = 0, first_length = 0;
  // The first step was longer than kRefineReach, so none was taken.
  bool beyond_reach = false;
  // When converged: the change of the measurements' cost 1/2 |r|^2 [-]
  // that the step left (not taken) predicts.
  double cost_change = 0;
};

// A refinement ends when the next step is below this length (the largest
// move of a parameter in its standard deviations): well inside what the
// intervals resolve, and above the integration error of a short log's
// steps (0.03-0.07 at rtol 1e-7 on a 1 s worn-rig log).
inline constexpr double kRefineConverged = 0.1;
// Steps of the refinement: from a weighted fit, one step closes the joints
// to first order and carries the estimate to within the second-order
// error (the 1-2 s test logs converge after one or two). On a long log
// exact continuity makes long runs of joined segments one single-shooting
// problem, too nonlinear for the steps to converge (on
// datasets/rig_a/train.csv they wander at 0.3-1.7 std for as many steps
// as are taken, at rtol 1e-9 as at 1e-7), and its estimate is biased
// there: over five noise seeds of that log friction.stribeck_velocity
// lies 4-6 of its constrained std from the truth, always above, where the
// weighted fit's errors are those of its std. A third step would only
// cost another pass over the log before the weighted fit is kept.
inline constexpr int kRefineSteps = 2;
// A first step longer than this (in the constrained standard deviations)
// is not taken: exact continuity then lies beyond the reach of the steps.
// On the test logs that converge (0.5-8 s) the first step is 0.01-8.6
// long and each step shrinks it by a factor of 10-100; on logs of 15-39 s
// it is 50-105 long, and whether two steps get below kRefineConverged is
// decided by where the weighted fit stopped (on a 18 s log: 50 -> 0.69 ->
// 0.099 from one end point, 50 -> 0.41 -> 0.71 from another, 0.05 std
// away), with an estimate biased in its own std where they do (above).
inline constexpr double kRefineReach = 20;

// Takes (th, z), the optimum of the weighted problem with *blocks
// evaluated there, to the optimum of the constrained one (the limit of an
// infinite continuity weight) by Gauss-Newton steps, each evaluated anew;
// parameters on a bound stay there. It converges at a step below
// kRefineConverged within kRefineSteps, each step taken shorter than half
// the one before and the first within kRefineReach, and leaves (th, z)
// and *blocks at the point before that step, with cost_change what the
// step adds to the cost: closing the joints that are left still raises it
// by up to a few tenths, which a comparison of costs (the profile's) would
// see. Otherwise (th, z) and *blocks are left as they were.
RefineSummary RefineConstrained(const ShootingProblem& problem,
                                const IdentifyOptions& options,
                                std::vector<double>* th, std::vector<double>* z,
                                std::vector<SegmentInformation>* blocks);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_CONSTRAINED_H_
