// The information of the shooting problem's segment blocks and the
// covariance of theta from it with the continuity defects as weighted
// residuals (the sandwich of the weighted fit's estimate), the
// measurements' residual scales re-estimated at the estimate
// (analysis.h).
#include "covariance.h"

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <memory>

#include "block_jacobians.h"

namespace hsd::internal {
namespace {

// The loss' influence psi(e) = rho'(e^2) e and its slope psi'(e) at the
// residual e [sigma] whose robust residual (segment_cost.cc) is r =
// sign(e) sqrt(rho(e^2)): rho is increasing and concave, so Newton's
// iteration on rho(u) = r^2 from u = r^2 <= e^2 rises to e^2.
void Influence(const ceres::LossFunction* loss, double r, double* psi,
               double* dpsi) {
  if (loss == nullptr) {
    *psi = r;
    *dpsi = 1;
    return;
  }
  const double target = r * r;
  double u = target;
  double rho[3];
  for (int i = 0; i < 60; ++i) {
    loss->Evaluate(u, rho);
    if (!(rho[1] > 0)) break;
    const double next = u + (target - rho[0]) / rho[1];
    if (!(next > u) || next - u <= 1e-14 * next) {
      u = std::max(u, next);
      break;
    }
    u = next;
  }
  loss->Evaluate(u, rho);
  const double e = std::sqrt(u);
  *psi = rho[1] * e;
  *dpsi = rho[1] + 2 * u * rho[2];
}

}  // namespace

std::vector<SegmentInformation> SegmentInformations(const ceres::Problem& cp,
                                                    int channels, double weight,
                                                    RobustLoss loss,
                                                    double loss_scale,
                                                    int threads) {
  std::unique_ptr<ceres::LossFunction> rho;
  if (loss == RobustLoss::kHuber) {
    rho = std::make_unique<ceres::HuberLoss>(loss_scale);
  } else if (loss == RobustLoss::kCauchy) {
    rho = std::make_unique<ceres::CauchyLoss>(loss_scale);
  }
  std::vector<SegmentInformation> out(
      static_cast<std::size_t>(cp.NumResidualBlocks()));
  ForEachBlockJacobian(
      cp, threads,
      [&](std::size_t b, const std::vector<double*>&,
          const std::vector<int32_t>& sizes, const Eigen::MatrixXd& full,
          const Eigen::Map<const Eigen::VectorXd>& r) {
        SegmentInformation& info = out[b];
        const int rows = static_cast<int>(r.size());
        const int nt = sizes[0];
        // Over (theta, z_j), as PenaltyInformation reads it; the columns of
        // the next segment's states are left out.
        const auto j = full.leftCols(nt + 4);
        const bool last = sizes.size() == 2;
        const int measured = last ? rows : rows - 4;
        const auto nc = static_cast<std::size_t>(channels);
        info.h.assign(nc, Eigen::MatrixXd::Zero(nt + 4, nt + 4));
        info.g = j.topRows(measured).transpose() * r.head(measured);
        info.ssr.assign(nc, 0.0);
        info.psi2.assign(nc, 0.0);
        info.dpsi.assign(nc, 0.0);
        info.samples.assign(nc, 0);
        bool finite = true;
        for (int c = 0; c < channels; ++c) {
          Eigen::MatrixXd jc(measured / channels, nt + 4);
          for (int k = c, i = 0; k < measured; k += channels, ++i) {
            jc.row(i) = j.row(k);
            info.ssr[c] += r[k] * r[k];
            // A missing sample's row is zero (segment_cost.cc).
            if (r[k] == 0 && j.row(k).isZero(0)) continue;
            double psi = 0, dpsi = 0;
            Influence(rho.get(), r[k], &psi, &dpsi);
            info.psi2[c] += psi * psi;
            info.dpsi[c] += dpsi;
            ++info.samples[c];
          }
          info.h[c] = jc.transpose() * jc;
          finite = finite && info.h[c].allFinite();
        }
        if (!last) {
          info.continuity = j.bottomRows(4) / weight;
          info.defect = r.tail(4) / weight;
          finite = finite && info.continuity.allFinite();
        }
        info.cost = 0.5 * r.squaredNorm();
        info.ok = finite && std::isfinite(info.cost);
      });
  return out;
}

PenaltySystem PenaltyInformation(
    const std::vector<SegmentInformation>& blocks, int nt, double weight,
    const std::vector<std::vector<double>>& variance) {
  PenaltySystem sys;
  const int m = static_cast<int>(blocks.size());
  Eigen::MatrixXd& info = sys.info;
  info = Eigen::MatrixXd::Zero(nt, nt);
  Eigen::MatrixXd h_zt = Eigen::MatrixXd::Zero(4 * m, nt);
  std::vector<Eigen::Triplet<double>> h_zz_entries;
  // Per segment, its block of the information with the measurement rows
  // scaled by their variance factors, over (theta, z_j[, z_{j+1}]).
  std::vector<Eigen::MatrixXd> weighted(static_cast<std::size_t>(m));
  for (int j = 0; j < m; ++j) {
    const SegmentInformation& b = blocks[static_cast<std::size_t>(j)];
    const bool last = b.continuity.rows() == 0;
    const int state_blocks = last ? 1 : 2;
    const int n = nt + 4 * state_blocks;
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
    Eigen::MatrixXd& hb = weighted[static_cast<std::size_t>(j)];
    hb = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t c = 0; c < b.h.size(); ++c) {
      h.topLeftCorner(nt + 4, nt + 4) += b.h[c];
      hb.topLeftCorner(nt + 4, nt + 4) +=
          variance[static_cast<std::size_t>(j)][c] * b.h[c];
    }
    if (!last) {
      Eigen::MatrixXd jc(4, n);
      jc.leftCols(nt + 4) = weight * b.continuity;
      jc.rightCols(4) = -weight * Eigen::Matrix4d::Identity();
      h += jc.transpose() * jc;
    }
    info += h.topLeftCorner(nt, nt);
    for (int a = 0; a < state_blocks; ++a) {
      h_zt.middleRows(4 * (j + a), 4) += h.block(nt + 4 * a, 0, 4, nt);
      for (int q = 0; q < state_blocks; ++q) {
        for (int r = 0; r < 4; ++r) {
          for (int c = 0; c < 4; ++c) {
            h_zz_entries.emplace_back(4 * (j + a) + r, 4 * (j + q) + c,
                                      h(nt + 4 * a + r, nt + 4 * q + c));
          }
        }
      }
    }
  }
  Eigen::SparseMatrix<double> h_zz(4 * m, 4 * m);
  h_zz.setFromTriplets(h_zz_entries.begin(), h_zz_entries.end());
  sys.norm = info.diagonal().cwiseSqrt();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(h_zz);
  sys.eliminated = ldlt.info() == Eigen::Success;
  sys.meat = info;
  if (!sys.eliminated) return sys;
  const Eigen::MatrixXd w = ldlt.solve(h_zt);  // H_zz^-1 H_zt
  info -= h_zt.transpose() * w;
  // theta responds to the residuals through (I, -W) per segment.
  sys.meat = Eigen::MatrixXd::Zero(nt, nt);
  for (int j = 0; j < m; ++j) {
    const Eigen::MatrixXd& hb = weighted[static_cast<std::size_t>(j)];
    const int states = static_cast<int>(hb.rows()) - nt;
    Eigen::MatrixXd l(nt + states, nt);
    l.topRows(nt).setIdentity();
    l.bottomRows(states) = -w.middleRows(4 * j, states);
    sys.meat += l.transpose() * hb * l;
  }
  sys.meat = 0.5 * (sys.meat + sys.meat.transpose()).eval();
  return sys;
}

}  // namespace hsd::internal
