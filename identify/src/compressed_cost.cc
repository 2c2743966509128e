// A residual block reduced to its Gauss-Newton content (compressed_cost.h).
#include "compressed_cost.h"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "workers.h"

namespace hsd::internal {
namespace {

using RowMajor =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The full block's residuals and Jacobian, per thread: a block's rows are
// needed only during its evaluation, so their memory does not grow with the
// number of blocks.
struct Scratch {
  std::vector<double> residuals;
  std::vector<std::vector<double>> jacobians;
  std::vector<double*> pointers;
  Eigen::MatrixXd jacobian;
};

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

int TotalSize(const ceres::CostFunction& cost) {
  int n = 0;
  for (const std::int32_t s : cost.parameter_block_sizes()) n += s;
  return n;
}

}  // namespace

CompressedCost::CompressedCost(std::unique_ptr<ceres::CostFunction> inner)
    : inner_(std::move(inner)), columns_(TotalSize(*inner_)) {
  set_num_residuals(columns_ + 1);
  *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
}

bool CompressedCost::Factorise(double const* const* parameters) const {
  Scratch& s = ThreadScratch();
  const int rows = inner_->num_residuals();
  const std::vector<std::int32_t>& sizes = inner_->parameter_block_sizes();
  s.residuals.resize(static_cast<std::size_t>(rows));
  s.jacobians.resize(sizes.size());
  s.pointers.resize(sizes.size());
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    s.jacobians[i].resize(static_cast<std::size_t>(rows) *
                          static_cast<std::size_t>(sizes[i]));
    s.pointers[i] = s.jacobians[i].data();
  }
  factorised_ = false;
  if (!inner_->Evaluate(parameters, s.residuals.data(), s.pointers.data())) {
    return false;
  }
  s.jacobian.resize(rows, columns_);
  for (std::size_t i = 0, c = 0; i < sizes.size(); c += sizes[i], ++i) {
    s.jacobian.middleCols(static_cast<Eigen::Index>(c), sizes[i]) =
        Eigen::Map<const RowMajor>(s.jacobians[i].data(), rows, sizes[i]);
  }
  qr_.compute(s.jacobian);
  factorised_ = true;
  return true;
}

bool CompressedCost::Cached(double const* const* parameters,
                            bool jacobian) const {
  if (!cached_ || (jacobian && !has_r_)) return false;
  const std::vector<std::int32_t>& sizes = parameter_block_sizes();
  auto at = at_.begin();
  for (std::size_t i = 0; i < sizes.size(); at += sizes[i], ++i) {
    if (!std::equal(parameters[i], parameters[i] + sizes[i], at)) return false;
  }
  return true;
}

bool CompressedCost::Prepare(double const* const* parameters,
                             bool jacobian) const {
  if (Cached(parameters, jacobian)) return true;
  cached_ = false;
  Scratch& s = ThreadScratch();
  const int rows = inner_->num_residuals();
  const int n = columns_;
  has_r_ = jacobian;
  if (has_r_) {
    if (!Factorise(parameters)) return false;
  } else {
    s.residuals.resize(static_cast<std::size_t>(rows));
    if (!inner_->Evaluate(parameters, s.residuals.data(), nullptr)) {
      return false;
    }
  }
  residuals_.resize(static_cast<std::size_t>(n) + 1);
  const Eigen::Map<const Eigen::VectorXd> r(s.residuals.data(), rows);
  if (factorised_) {
    const Eigen::VectorXd qtr = qr_.householderQ().adjoint() * r;
    Eigen::Map<Eigen::VectorXd>(residuals_.data(), n) = qtr.head(n);
    residuals_[static_cast<std::size_t>(n)] = qtr.tail(rows - n).norm();
  } else {
    // No Q yet (a cost before any Jacobian evaluation): the norm alone,
    // in the last row, which is all that a residual-only evaluation is
    // read for.
    std::fill_n(residuals_.begin(), n, 0.0);
    residuals_[static_cast<std::size_t>(n)] = r.norm();
  }
  // R is the upper triangle of the packed factors; below it are the
  // Householder vectors.
  if (has_r_) {
    r_ = qr_.matrixQR().topRows(n).triangularView<Eigen::Upper>();
  }
  const std::vector<std::int32_t>& sizes = parameter_block_sizes();
  at_.clear();
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    at_.insert(at_.end(), parameters[i], parameters[i] + sizes[i]);
  }
  cached_ = true;
  return true;
}

bool CompressedCost::Evaluate(double const* const* parameters,
                              double* residuals, double** jacobians) const {
  if (!Prepare(parameters, jacobians != nullptr)) return false;
  std::copy(residuals_.begin(), residuals_.end(), residuals);
  if (jacobians == nullptr) return true;
  const int n = columns_;
  const std::vector<std::int32_t>& sizes = parameter_block_sizes();
  for (std::size_t i = 0, c = 0; i < sizes.size(); c += sizes[i], ++i) {
    if (jacobians[i] == nullptr) continue;
    Eigen::Map<RowMajor> out(jacobians[i], n + 1, sizes[i]);
    out.topRows(n) = r_.middleCols(static_cast<Eigen::Index>(c), sizes[i]);
    out.row(n).setZero();
  }
  return true;
}

void ParallelPass::Add(const CompressedCost* cost,
                       std::vector<double*> parameters) {
  costs_.push_back(cost);
  parameters_.push_back(std::move(parameters));
}

void ParallelPass::PrepareForEvaluation(bool evaluate_jacobians,
                                        bool /*new_evaluation_point*/) {
  // A block that fails here fails again in Ceres' own call, which reports
  // it; the others' results are kept.
  std::atomic<std::size_t> next{0};
  RunOnWorkers(
      std::max(1, std::min<int>(threads_, static_cast<int>(costs_.size()))),
      [&] {
        for (std::size_t i = next++; i < costs_.size(); i = next++) {
          costs_[i]->Prepare(parameters_[i].data(), evaluate_jacobians);
        }
      });
}

std::unique_ptr<ceres::CostFunction> Compress(
    std::unique_ptr<ceres::CostFunction> inner) {
  if (inner->num_residuals() <= TotalSize(*inner) + 1) return inner;
  return std::make_unique<CompressedCost>(std::move(inner));
}

}  // namespace hsd::internal
