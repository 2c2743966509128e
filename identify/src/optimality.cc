// The Gauss-Newton predicted decrease of a shooting fit (optimality.h).
#include "optimality.h"

#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "block_jacobians.h"

namespace hsd::internal {
namespace {

// One residual block's share of J^T J and J^T r over the columns of its
// parameter blocks, in the order Ceres lists them.
struct BlockNormal {
  std::vector<int> columns;  // first column of each parameter block
  std::vector<int> sizes;    // size of each parameter block
  Eigen::MatrixXd h;         // J_b^T J_b
  Eigen::VectorXd g;         // J_b^T r_b
  double cost = 0;           // 0.5 |r_b|^2
  bool ok = false;
};

// The normal equations of every residual block of *problem, evaluated one
// block at a time on `threads` threads: only each block's (small, square)
// share is kept, never the Jacobian of the whole log, whose rows grow with
// the samples. column_of maps a parameter block to its first column.
template <typename ColumnOf>
std::vector<BlockNormal> BlockNormals(const ceres::Problem& problem,
                                      const ColumnOf& column_of, int threads) {
  std::vector<BlockNormal> out(
      static_cast<std::size_t>(problem.NumResidualBlocks()));
  ForEachBlockJacobian(
      problem, threads,
      [&](std::size_t b, const std::vector<double*>& blocks,
          const std::vector<int32_t>& sizes, const Eigen::MatrixXd& j,
          const Eigen::Map<const Eigen::VectorXd>& r) {
        BlockNormal& bn = out[b];
        for (std::size_t i = 0; i < sizes.size(); ++i) {
          bn.columns.push_back(column_of(blocks[i]));
          bn.sizes.push_back(sizes[i]);
        }
        bn.h = j.transpose() * j;
        bn.g = j.transpose() * r;
        bn.cost = 0.5 * r.squaredNorm();
        bn.ok = bn.h.allFinite() && bn.g.allFinite();
      });
  return out;
}

}  // namespace

bool HoldParametersLeavingTheBox(const std::vector<FreeParameter>& free,
                                 const double* theta, const double* step,
                                 std::vector<bool>* held) {
  bool changed = false;
  for (std::size_t i = 0; i < free.size(); ++i) {
    const double lo = free[i].theta_lower(), hi = free[i].theta_upper();
    const double tol = 1e-9 * (1 + std::max(std::abs(lo), std::abs(hi)));
    const bool out = (theta[i] <= lo + tol && step[i] < 0) ||
                     (theta[i] >= hi - tol && step[i] > 0);
    if (out && !(*held)[i]) {
      (*held)[i] = true;
      changed = true;
    }
  }
  return changed;
}

double PredictedDecrease(const ShootingProblem& shooting,
                         ceres::Problem* problem, double* theta, double* states,
                         int num_threads, double* theta_part) {
  const GaussNewtonCheck check =
      CheckGaussNewton(shooting, problem, theta, states, num_threads);
  if (theta_part != nullptr) *theta_part = check.theta_part;
  return check.total;
}

GaussNewtonCheck CheckGaussNewton(const ShootingProblem& shooting,
                                  ceres::Problem* problem, double* theta,
                                  double* states, int num_threads) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  GaussNewtonCheck out;
  const int nt = shooting.num_theta();
  const int m = shooting.num_segments();
  const int n = nt + 4 * m;
  // Columns: theta, then the segment states in order.
  auto column_of = [&](const double* block) {
    return block == theta ? 0 : nt + static_cast<int>(block - states);
  };
  const std::vector<BlockNormal> normals =
      BlockNormals(*problem, column_of, num_threads);
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  double cost = 0;
  for (const BlockNormal& bn : normals) {
    if (!bn.ok) return out;
    cost += bn.cost;
    for (std::size_t a = 0, ra = 0; a < bn.sizes.size();
         ra += bn.sizes[a], ++a) {
      for (int p = 0; p < bn.sizes[a]; ++p) {
        const auto row = static_cast<Eigen::Index>(ra) + p;
        g[bn.columns[a] + p] += bn.g[row];
        for (std::size_t b = 0, rb = 0; b < bn.sizes.size();
             rb += bn.sizes[b], ++b) {
          for (int q = 0; q < bn.sizes[b]; ++q) {
            triplets.emplace_back(bn.columns[a] + p, bn.columns[b] + q,
                                  bn.h(row, static_cast<Eigen::Index>(rb) + q));
          }
        }
      }
    }
  }
  Eigen::SparseMatrix<double> h0(n, n);
  h0.setFromTriplets(triplets.begin(), triplets.end());
  triplets = {};
  out.cost = cost;

  // A parameter on its bound whose step would leave the box is held there
  // (the projected step Ceres takes), and the step re-solved without it.
  std::vector<bool> held(static_cast<std::size_t>(n), false);
  const std::vector<FreeParameter>& free = shooting.free();
  // Round nt + 1 holds every free parameter: the states' own share.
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
    if (ldlt.info() != Eigen::Success) return out;
    const Eigen::VectorXd step = ldlt.solve(-gr);
    const bool changed =
        HoldParametersLeavingTheBox(free, theta, step.data(), &held);
    if (round == nt + 1 || !changed) {
      const double d = -0.5 * gr.dot(step);
      const double decrease = std::isfinite(d) ? std::max(d, 0.0) : kNaN;
      if (round <= nt) {
        out.total = decrease;
        if (std::isfinite(decrease)) out.step.assign(step.begin(), step.end());
        round = nt;
      } else {
        out.theta_part = std::max(out.total - decrease, 0.0);
      }
    }
  }
  return out;
}

}  // namespace hsd::internal
