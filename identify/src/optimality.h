// How far a shooting fit is from its optimum, in the cost's own statistical
// units: the decrease of the cost that a full Gauss-Newton step from the
// current point predicts, the free parameters on a bound held there when
// the step would leave the box. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_OPTIMALITY_H_
#define HSD_IDENTIFY_SRC_OPTIMALITY_H_

#include <vector>

#include "shooting_problem.h"

namespace ceres {
class Problem;
}

namespace hsd::internal {

// The predicted decrease 0.5 g^T H^-1 g of the cost 0.5 |r|^2 [-] at the
// point (theta, states) of *problem (built by ShootingProblem::
// AddResidualBlocks on those arrays), H = J^T J, over the unknowns not held
// on a bound. A shift of the estimate by one standard deviation changes
// the cost by 0.5, so a decrease far below 0.5 means the fit is at its
// optimum within a small part of its uncertainty. NaN when the Jacobian
// cannot be evaluated. *theta_part (when not nullptr): the part of it the
// free parameters make, the total less what a step of the segment states
// alone predicts, which bounds every estimate's distance from the
// Gauss-Newton optimum to sqrt(2 theta_part) standard deviations.
double PredictedDecrease(const ShootingProblem& shooting,
                         ceres::Problem* problem, double* theta, double* states,
                         int num_threads, double* theta_part = nullptr);

// Marks held each free parameter (entry i of theta, step and *held, in the
// fitting scale) that sits on a bound of free[i] with the step leaving the
// box there; true when it marked one not held before.
bool HoldParametersLeavingTheBox(const std::vector<FreeParameter>& free,
                                 const double* theta, const double* step,
                                 std::vector<bool>* held);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_OPTIMALITY_H_
