// Every residual block's Jacobian of a ceres::Problem, evaluated one block
// at a time on worker threads, so that the callers (the predicted-decrease
// check, the covariance) keep only each block's small products and never
// the Jacobian of the whole log, whose rows grow with the samples.
// Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_BLOCK_JACOBIANS_H_
#define HSD_IDENTIFY_SRC_BLOCK_JACOBIANS_H_

#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "workers.h"

namespace hsd::internal {

// Calls visit(b, blocks, sizes, j, r) for residual block b (in the order
// Problem::GetResidualBlocks lists them) with its parameter blocks, their
// sizes, its Jacobian over them (their columns side by side, in that
// order) and its residuals; not for a block whose evaluation fails. visit
// runs on up to `threads` threads at once, each block on one of them.
template <typename Visit>
void ForEachBlockJacobian(const ceres::Problem& problem, int threads,
                          const Visit& visit) {
  std::vector<ceres::ResidualBlockId> ids;
  problem.GetResidualBlocks(&ids);
  std::atomic<std::size_t> next{0};
  auto work = [&]() {
    std::vector<double> residuals;
    std::vector<std::vector<double>> jac;
    std::vector<double*> blocks;
    for (std::size_t b = next++; b < ids.size(); b = next++) {
      const ceres::CostFunction* cost =
          problem.GetCostFunctionForResidualBlock(ids[b]);
      problem.GetParameterBlocksForResidualBlock(ids[b], &blocks);
      const int rows = cost->num_residuals();
      const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
      residuals.resize(static_cast<std::size_t>(rows));
      jac.resize(sizes.size());
      std::vector<double*> jp(sizes.size());
      int width = 0;
      for (std::size_t i = 0; i < sizes.size(); ++i) {
        jac[i].resize(static_cast<std::size_t>(rows) * sizes[i]);
        jp[i] = jac[i].data();
        width += sizes[i];
      }
      if (!cost->Evaluate(blocks.data(), residuals.data(), jp.data())) continue;
      using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                     Eigen::RowMajor>;
      Eigen::MatrixXd j(rows, width);
      for (std::size_t i = 0, c = 0; i < sizes.size(); c += sizes[i], ++i) {
        j.middleCols(static_cast<Eigen::Index>(c), sizes[i]) =
            Eigen::Map<const RowMajor>(jac[i].data(), rows, sizes[i]);
      }
      const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), rows);
      visit(b, blocks, sizes, j, r);
    }
  };
  RunOnWorkers(
      std::max(1, std::min<int>(threads, static_cast<int>(ids.size()))), work);
}

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_BLOCK_JACOBIANS_H_
