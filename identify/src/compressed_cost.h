// A residual block reduced to its Gauss-Newton content. At each Jacobian
// evaluation the block's Jacobian J (rows x n, n the total size of its
// parameter blocks) is factorised J = Q R (Householder), and the block
// reports
//   r' = [ (Q^T r)_1..n ; |(Q^T r)_n+1..rows| ],   J' = [ R ; 0 ],
// n + 1 rows instead of rows. Since Q is orthogonal,
//   |r'| = |r|,  J'^T J' = J^T J,  J'^T r' = J^T r,
//   |r' + J' d| = |r + J d| for every step d,
// so Levenberg-Marquardt sees the same cost, gradient, normal equations,
// Jacobi scaling (column norms) and model decrease as with the full block,
// and takes the same steps; what shrinks is the Jacobian Ceres stores,
// zeroes, scales and multiplies on one thread between the parallel
// evaluations. A residual-only evaluation (a trial point) applies the Q of
// the last Jacobian evaluation: its norm, the cost Ceres judges the trial
// by, is exact at any point (before any Jacobian evaluation the block
// reports that norm alone, in its last row). Constant parameter blocks (a null
// Jacobian) are factorised with the others, which keeps J = Q R column by
// column. Each block keeps its last result, so that a pass run ahead of Ceres'
// (ParallelPass) leaves Ceres' own pass only copies to make. Internal to
// hsd_identify.
#ifndef HSD_IDENTIFY_SRC_COMPRESSED_COST_H_
#define HSD_IDENTIFY_SRC_COMPRESSED_COST_H_

#include <ceres/cost_function.h>
#include <ceres/evaluation_callback.h>

#include <Eigen/Dense>
#include <memory>
#include <vector>

namespace hsd::internal {

class CompressedCost final : public ceres::CostFunction {
 public:
  // inner must have more rows than its parameters' total size plus one
  // (Compress checks).
  explicit CompressedCost(std::unique_ptr<ceres::CostFunction> inner);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  // Computes the result at parameters (with R when jacobian) unless it is
  // the one kept; false when inner fails.
  bool Prepare(double const* const* parameters, bool jacobian) const;

 private:
  // Evaluates inner with its Jacobian into the thread's scratch and
  // factorises it; false when inner fails (the factors are then unset).
  bool Factorise(double const* const* parameters) const;
  bool Cached(double const* const* parameters, bool jacobian) const;

  std::unique_ptr<ceres::CostFunction> inner_;
  int columns_ = 0;  // n
  // The factors of the last successful Jacobian evaluation. Ceres
  // evaluates a block from one thread at a time, as do
  // ForEachBlockJacobian and ParallelPass.
  mutable Eigen::HouseholderQR<Eigen::MatrixXd> qr_;
  mutable bool factorised_ = false;
  // The last result: the parameters' values (the blocks one after the
  // other), r' and, when has_r_, R (n square, upper).
  mutable bool cached_ = false, has_r_ = false;
  mutable std::vector<double> at_, residuals_;
  mutable Eigen::MatrixXd r_;
};

// Ceres 2.1 splits each pass over its threads statically (block j on
// thread j mod threads), so a thread with the slower segments holds the
// other up. This callback evaluates every compressed block before Ceres
// does, on `threads` threads that take the next block as they finish one;
// Ceres' own pass then copies the blocks' results (CompressedCost keeps
// them) and the continuity blocks take their segment's integration.
class ParallelPass final : public ceres::EvaluationCallback {
 public:
  explicit ParallelPass(int threads) : threads_(threads) {}
  // A block of the problem and its parameter blocks, in Ceres' order.
  void Add(const CompressedCost* cost, std::vector<double*> parameters);
  void PrepareForEvaluation(bool evaluate_jacobians,
                            bool new_evaluation_point) override;

 private:
  int threads_;
  std::vector<const CompressedCost*> costs_;
  std::vector<std::vector<double*>> parameters_;
};

// inner wrapped in a CompressedCost when that has fewer rows, else inner.
std::unique_ptr<ceres::CostFunction> Compress(
    std::unique_ptr<ceres::CostFunction> inner);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_COMPRESSED_COST_H_
