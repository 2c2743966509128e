// How far a shooting fit is from its optimum, in the cost's own statistical
// units: the decrease of the cost that a full Gauss-Newton step from the
// current point predicts, the free parameters on a bound held there when
// the step would leave the box. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_OPTIMALITY_H_
#define HSD_IDENTIFY_SRC_OPTIMALITY_H_

#include <limits>
#include <vector>

#include "shooting_problem.h"

namespace ceres {
class Problem;
}

namespace hsd::internal {

// Where a Gauss-Newton step from a point of a shooting fit leads.
struct GaussNewtonCheck {
  // The predicted decrease 0.5 g^T H^-1 g of the cost 0.5 |r|^2 [-] over
  // the unknowns not held on a bound; NaN when the Jacobian cannot be
  // evaluated.
  double total = std::numeric_limits<double>::quiet_NaN();
  // The part of it the free parameters make: the total less what a step
  // of the segment states alone predicts. It bounds every estimate's
  // distance from the Gauss-Newton optimum to sqrt(2 theta_part) standard
  // deviations.
  double theta_part = std::numeric_limits<double>::quiet_NaN();
  // The cost 0.5 |r|^2 at the point, from the same (Jacobian) evaluation.
  double cost = std::numeric_limits<double>::quiet_NaN();
  // The step of total: theta's entries, then the scaled segment states'
  // (empty when total is NaN).
  std::vector<double> step;
};

// The Gauss-Newton step at the point (theta, states) of *problem (built by
// ShootingProblem::AddResidualBlocks on those arrays), H = J^T J, the free
// parameters on a bound held there when the step would leave the box. A
// shift of the estimate by one standard deviation changes the cost by
// 0.5, so a decrease far below 0.5 means the fit is at its optimum within
// a small part of its uncertainty.
GaussNewtonCheck CheckGaussNewton(const ShootingProblem& shooting,
                                  ceres::Problem* problem, double* theta,
                                  double* states, int num_threads);

// CheckGaussNewton's total, and its theta_part in *theta_part (when not
// nullptr).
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
