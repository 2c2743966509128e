// The Gauss-Newton predicted decrease of a shooting fit (optimality.h).
#include "optimality.h"

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>

namespace hsd::internal {

double PredictedDecrease(const ShootingProblem& shooting,
                         ceres::Problem* problem, double* theta, double* states,
                         int num_threads, double* theta_part) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const int nt = shooting.num_theta();
  const int m = shooting.num_segments();
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(theta);
  for (int j = 0; j < m; ++j) eo.parameter_blocks.push_back(states + 4 * j);
  eo.num_threads = num_threads;
  double cost = 0;
  std::vector<double> gradient;
  ceres::CRSMatrix crs;
  if (!problem->Evaluate(eo, &cost, nullptr, &gradient, &crs)) return kNaN;
  const int n = crs.num_cols;
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(crs.values.size());
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) {
      triplets.emplace_back(r, crs.cols[i], crs.values[i]);
    }
  }
  Eigen::SparseMatrix<double> j(crs.num_rows, n);
  j.setFromTriplets(triplets.begin(), triplets.end());
  const Eigen::SparseMatrix<double> h0 =
      Eigen::SparseMatrix<double>(j.transpose()) * j;
  Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(gradient.data(), n);

  // A parameter on its bound whose step would leave the box is held there
  // (the projected step Ceres takes), and the step re-solved without it.
  std::vector<bool> held(static_cast<std::size_t>(n), false);
  const std::vector<FreeParameter>& free = shooting.free();
  // Round nt + 1 holds every free parameter: the states' own share.
  double total = kNaN;
  for (int round = 0; round <= nt + 1; ++round) {
    if (round == nt + 1) std::fill(held.begin(), held.begin() + nt, true);
    std::vector<Eigen::Triplet<double>> ht;
    for (int c = 0; c < h0.outerSize(); ++c) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(h0, c); it; ++it) {
        const auto r = static_cast<std::size_t>(it.row());
        if (!held[r] && !held[static_cast<std::size_t>(c)]) {
          ht.emplace_back(it.row(), c, it.value());
        }
      }
    }
    Eigen::VectorXd gr = g;
    for (int i = 0; i < n; ++i) {
      const double d = h0.coeff(i, i);
      // Unknowns without effect (a zero column) and held ones get a unit
      // diagonal and no gradient: no step. The tiny relative ridge keeps a
      // rank-deficient information factorable without moving the rest.
      if (held[static_cast<std::size_t>(i)] || !(d > 0)) {
        ht.emplace_back(i, i, 1.0);
        gr[i] = 0;
      } else {
        ht.emplace_back(i, i, 1e-12 * d);
      }
    }
    Eigen::SparseMatrix<double> h(n, n);
    h.setFromTriplets(ht.begin(), ht.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(h);
    if (ldlt.info() != Eigen::Success) return kNaN;
    const Eigen::VectorXd step = ldlt.solve(-gr);
    bool changed = false;
    for (int i = 0; i < nt; ++i) {
      const FreeParameter& f = free[static_cast<std::size_t>(i)];
      const double lo = f.theta_lower(), hi = f.theta_upper();
      const double tol = 1e-9 * (1 + std::max(std::abs(lo), std::abs(hi)));
      const bool out = (theta[i] <= lo + tol && step[i] < 0) ||
                       (theta[i] >= hi - tol && step[i] > 0);
      if (out && !held[static_cast<std::size_t>(i)]) {
        held[static_cast<std::size_t>(i)] = true;
        changed = true;
      }
    }
    if (round == nt + 1 || !changed) {
      const double d = -0.5 * gr.dot(step);
      const double decrease = std::isfinite(d) ? std::max(d, 0.0) : kNaN;
      if (round <= nt) total = decrease;
      if (theta_part == nullptr) return total;
      if (round == nt + 1) {
        *theta_part = std::max(total - decrease, 0.0);
        return total;
      }
      round = nt;
    }
  }
  if (theta_part != nullptr) *theta_part = kNaN;
  return total;
}

}  // namespace hsd::internal
