// The shooting problem's continuity defects as exact constraints: the
// reduction of the segment blocks' information to theta along the
// constraint, the constrained Gauss-Newton step and the refinement of a
// weighted fit to the constrained optimum.
#include "constrained.h"

#include <ceres/problem.h>

#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <utility>

namespace hsd::internal {
namespace {

// The pseudo-inverse of the symmetric positive semi-definite a, inverted
// in the form normalised by its diagonal; eigenvalues at or below
// tolerance of the largest are taken as zero.
Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& a, double tolerance) {
  const int n = static_cast<int>(a.rows());
  Eigen::VectorXd d = a.diagonal().cwiseSqrt();
  for (int i = 0; i < n; ++i) {
    if (!(d[i] > 0) || !std::isfinite(d[i])) d[i] = 1;
  }
  const Eigen::MatrixXd normalised =
      d.cwiseInverse().asDiagonal() * a * d.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normalised);
  const Eigen::VectorXd lambda = eig.eigenvalues();
  const double top = std::max(lambda.maxCoeff(), 0.0);
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    if (lambda[i] > tolerance * top) inv[i] = 1 / lambda[i];
  }
  return d.cwiseInverse().asDiagonal() * eig.eigenvectors() * inv.asDiagonal() *
         eig.eigenvectors().transpose() * d.cwiseInverse().asDiagonal();
}

// Eigenvalues of the normalised information below this fraction of the
// largest take no step (analysis.cc's rank tolerance).
constexpr double kStepRankTolerance = 1e-12;

// The change of the measurements' cost 1/2 |r|^2 that the step (dtheta,
// dz) predicts from the blocks' linearisation: what closing the joints
// that are left still adds (or a step along the constraint gains).
double PredictedCostChange(const std::vector<SegmentInformation>& blocks,
                           const Eigen::VectorXd& dtheta,
                           const std::vector<double>& dz) {
  const auto nt = dtheta.size();
  double change = 0;
  Eigen::VectorXd d(nt + 4);
  d.head(nt) = dtheta;
  for (std::size_t j = 0; j < blocks.size(); ++j) {
    const SegmentInformation& b = blocks[j];
    for (int s = 0; s < 4; ++s) d[nt + s] = dz[4 * j + s];
    for (const Eigen::MatrixXd& h : b.h) change += 0.5 * d.dot(h * d);
    if (b.g.size() == d.size()) change += b.g.dot(d);
  }
  return change;
}

}  // namespace

bool AtBound(const FreeParameter& f, double theta) {
  const double width = f.theta_upper() - f.theta_lower();
  return theta - f.theta_lower() < 1e-6 * width ||
         f.theta_upper() - theta < 1e-6 * width;
}

ConstrainedSystem ReduceConstrained(
    const std::vector<SegmentInformation>& blocks, int nt,
    const std::vector<std::vector<double>>& variance) {
  ConstrainedSystem sys;
  const int m = static_cast<int>(blocks.size());
  int joints = 0;
  for (const SegmentInformation& b : blocks) joints += b.continuity.rows() > 0;
  // K, the KKT matrix of the states and the multipliers of the joints,
  // G its coupling to theta, q its right-hand side.
  const int nz = 4 * m;
  const int nk = nz + 4 * joints;
  Eigen::MatrixXd h_tt = Eigen::MatrixXd::Zero(nt, nt);
  Eigen::VectorXd g_t = Eigen::VectorXd::Zero(nt);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(nk, nt);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nk);
  std::vector<Eigen::Triplet<double>> k;
  std::vector<Eigen::MatrixXd> weighted(static_cast<std::size_t>(m));
  const int n = nt + 4;
  for (int j = 0, joint = 0; j < m; ++j) {
    const SegmentInformation& b = blocks[static_cast<std::size_t>(j)];
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
    Eigen::MatrixXd& hb = weighted[static_cast<std::size_t>(j)];
    hb = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t c = 0; c < b.h.size(); ++c) {
      h += b.h[c];
      hb += variance[static_cast<std::size_t>(j)][c] * b.h[c];
    }
    const Eigen::VectorXd gj =
        b.g.size() == n ? b.g : Eigen::VectorXd(Eigen::VectorXd::Zero(n));
    h_tt += h.topLeftCorner(nt, nt);
    g_t += gj.head(nt);
    g.middleRows(4 * j, 4) += h.bottomLeftCorner(4, nt);
    q.segment(4 * j, 4) += gj.tail(4);
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) {
        k.emplace_back(4 * j + r, 4 * j + c, h(nt + r, nt + c));
      }
    }
    if (b.continuity.rows() == 0) continue;
    // defect + C (dtheta, dz_j) - dz_{j+1} = 0.
    const int row = nz + 4 * joint++;
    g.middleRows(row, 4) = b.continuity.leftCols(nt);
    q.segment(row, 4) = b.defect;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) {
        const double v = b.continuity(r, nt + c);
        k.emplace_back(row + r, 4 * j + c, v);
        k.emplace_back(4 * j + c, row + r, v);
      }
      k.emplace_back(row + r, 4 * (j + 1) + r, -1.0);
      k.emplace_back(4 * (j + 1) + r, row + r, -1.0);
    }
  }
  Eigen::SparseMatrix<double> kkt(nk, nk);
  kkt.setFromTriplets(k.begin(), k.end());
  kkt.makeCompressed();
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(kkt);
  sys.norm = h_tt.diagonal().cwiseSqrt();
  sys.info = Eigen::MatrixXd::Zero(nt, nt);
  sys.meat = Eigen::MatrixXd::Zero(nt, nt);
  sys.gradient = Eigen::VectorXd::Zero(nt);
  sys.state_k = Eigen::MatrixXd::Zero(nz, nt);
  sys.state_g = Eigen::VectorXd::Zero(nz);
  if (lu.info() != Eigen::Success) return sys;
  const Eigen::MatrixXd w = lu.solve(g);
  const Eigen::VectorXd w0 = lu.solve(q);
  if (lu.info() != Eigen::Success || !w.allFinite() || !w0.allFinite()) {
    return sys;
  }
  sys.info = h_tt - g.transpose() * w;
  sys.info = 0.5 * (sys.info + sys.info.transpose()).eval();
  sys.gradient = g_t - g.transpose() * w0;
  sys.state_k = w.topRows(nz);
  sys.state_g = w0.head(nz);
  // dtheta responds to the measurements through (I, -W_z) per segment;
  // the defects carry no noise, so only the measurements' rows are meat.
  Eigen::MatrixXd l(n, nt);
  l.topRows(nt).setIdentity();
  for (int j = 0; j < m; ++j) {
    l.bottomRows(4) = -sys.state_k.middleRows(4 * j, 4);
    sys.meat += l.transpose() * weighted[static_cast<std::size_t>(j)] * l;
  }
  sys.meat = 0.5 * (sys.meat + sys.meat.transpose()).eval();
  sys.ok = sys.info.allFinite() && sys.meat.allFinite();
  return sys;
}

double ConstrainedStep(const ConstrainedSystem& sys,
                       const std::vector<bool>& held, double tolerance,
                       Eigen::VectorXd* dtheta, std::vector<double>* dz) {
  const int nt = static_cast<int>(sys.info.rows());
  std::vector<int> moving;
  for (int i = 0; i < nt; ++i) {
    if (!held[static_cast<std::size_t>(i)]) moving.push_back(i);
  }
  const int nm = static_cast<int>(moving.size());
  Eigen::MatrixXd a(nm, nm);
  Eigen::VectorXd g(nm);
  for (int p = 0; p < nm; ++p) {
    g[p] = sys.gradient[moving[p]];
    for (int q = 0; q < nm; ++q) a(p, q) = sys.info(moving[p], moving[q]);
  }
  const Eigen::MatrixXd inverse =
      nm > 0 ? PseudoInverse(a, tolerance) : Eigen::MatrixXd();
  const Eigen::VectorXd step =
      nm > 0 ? Eigen::VectorXd(-inverse * g) : Eigen::VectorXd();
  *dtheta = Eigen::VectorXd::Zero(nt);
  double longest = 0;
  if (nm > 0) {
    for (int p = 0; p < nm; ++p) {
      (*dtheta)[moving[p]] = step[p];
      const double sd = std::sqrt(std::max(0.0, inverse(p, p)));
      if (sd > 0) longest = std::max(longest, std::abs(step[p]) / sd);
    }
  }
  const Eigen::VectorXd d = -(sys.state_g + sys.state_k * *dtheta);
  dz->assign(d.data(), d.data() + d.size());
  return longest;
}

bool EvaluateBlocks(const ShootingProblem& problem, std::vector<double>* th,
                    std::vector<double>* z, const IdentifyOptions& options,
                    std::vector<SegmentInformation>* blocks) {
  ceres::Problem cp;
  problem.AddResidualBlocks(&cp, th->data(), z->data(), options.jacobian,
                            nullptr);
  *blocks = SegmentInformations(cp, static_cast<int>(problem.channels().size()),
                                options.continuity_weight, options.loss,
                                options.loss_scale, options.num_threads);
  bool ok = !blocks->empty();
  for (const SegmentInformation& b : *blocks) ok = ok && b.ok;
  return ok;
}

RefineSummary RefineConstrained(const ShootingProblem& problem,
                                const IdentifyOptions& options,
                                std::vector<double>* th, std::vector<double>* z,
                                std::vector<SegmentInformation>* blocks) {
  RefineSummary out;
  const int nt = problem.num_theta();
  const std::vector<FreeParameter>& free = problem.free();
  const std::vector<std::vector<double>> unit(
      blocks->size(), std::vector<double>(problem.channels().size(), 1.0));
  std::vector<double> th1 = *th, z1 = *z;
  std::vector<SegmentInformation> b1;
  const std::vector<SegmentInformation>* at = blocks;
  std::vector<bool> held(static_cast<std::size_t>(nt));
  for (int i = 0; i < nt; ++i) held[i] = AtBound(free[i], th1[i]);
  for (int step = 0;; ++step) {
    const ConstrainedSystem sys = ReduceConstrained(*at, nt, unit);
    if (!sys.ok) return out;
    Eigen::VectorXd dth;
    std::vector<double> dz;
    const double length =
        ConstrainedStep(sys, held, kStepRankTolerance, &dth, &dz);
    if (!std::isfinite(length) || !dth.allFinite()) return out;
    if (step == 0) {
      out.first_length = length;
      out.beyond_reach = !(length <= kRefineReach);
      if (out.beyond_reach) return out;
    }
    const bool shrinking = step == 0 || length < 0.5 * out.last_length;
    out.last_length = length;
    // The first step is always taken: however little it moves theta, it
    // closes the joints, which the weighted fit leaves open by about a
    // noise level. A step left below kRefineConverged ends the refinement
    // whether or not it shrank (at that size it is the integration's own
    // noise, which does not halve from step to step).
    if (step > 0 && length < kRefineConverged) {
      out.converged = true;
      out.cost_change = PredictedCostChange(*at, dth, dz);
      *th = std::move(th1);
      *z = std::move(z1);
      *blocks = std::move(b1);
      return out;
    }
    if (!shrinking || step == kRefineSteps) return out;
    for (int i = 0; i < nt; ++i) {
      th1[i] = std::clamp(th1[i] + dth[i], free[i].theta_lower(),
                          free[i].theta_upper());
    }
    for (std::size_t k = 0; k < z1.size(); ++k) z1[k] += dz[k];
    ++out.steps;
    if (!EvaluateBlocks(problem, &th1, &z1, options, &b1)) return out;
    at = &b1;
  }
}

}  // namespace hsd::internal
