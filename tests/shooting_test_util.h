// The whole shooting problem's Jacobian as a dense matrix, for tests that
// compare the sensitivity Jacobian with Ceres' numeric one.
#ifndef HSD_TESTS_SHOOTING_TEST_UTIL_H_
#define HSD_TESTS_SHOOTING_TEST_UTIL_H_

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <vector>

#include "shooting_problem.h"

namespace hsd::testing {

// The Jacobian of every residual of sp with respect to theta and the
// segment states (4 per segment), at (theta, states).
inline Eigen::MatrixXd ProblemJacobian(const internal::ShootingProblem& sp,
                                       JacobianMode mode,
                                       std::vector<double> theta,
                                       std::vector<double> states) {
  ceres::Problem cp;
  sp.AddResidualBlocks(&cp, theta.data(), states.data(), mode, nullptr);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(theta.data());
  for (int j = 0; j < sp.num_segments(); ++j) {
    eo.parameter_blocks.push_back(states.data() + 4 * j);
  }
  double cost = 0;
  ceres::CRSMatrix crs;
  EXPECT_TRUE(cp.Evaluate(eo, &cost, nullptr, nullptr, &crs));
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) {
      j(r, crs.cols[i]) = crs.values[i];
    }
  }
  return j;
}

}  // namespace hsd::testing

#endif  // HSD_TESTS_SHOOTING_TEST_UTIL_H_
