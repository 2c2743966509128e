#include "analysis.h"

#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

#include "hsd/model/param_file.h"
#include "hsd/model/state_checks.h"
#include "workers.h"

namespace hsd::internal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Two-sided 95 % quantile of the normal distribution.
constexpr double kZ95 = 1.959963984540054;
// Eigenvalues of the normalised reduced information below this fraction of
// the largest are taken as zero: the Jacobian is rank deficient.
constexpr double kRankTolerance = 1e-12;

std::string Percent(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f %%", 100 * v);
  return buf;
}

std::string Fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string Key(Param p) { return std::string(Spec(p).key); }

std::string JoinKeys(const std::vector<Param>& ps) {
  std::string out;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    out += (i == 0 ? "" : ", ") + Key(ps[i]);
  }
  return out;
}

using SparseMatrix = Eigen::SparseMatrix<double>;

// What one segment's residual block adds to the Gauss-Newton information
// J^T J, over its parameter blocks theta, z_j and (unless it is the last
// of its run) z_{j+1}, and to the cost.
struct SegmentInformation {
  Eigen::MatrixXd h;  // (nt + 4 blocks) square, blocks in that order
  double cost = 0;    // 1/2 |r|^2, as Ceres sums it
  bool ok = false;
};

// Evaluates every residual block of *cp with its Jacobian, one segment at
// a time on `threads` threads, keeping only each block's J^T J: the
// Jacobian of the whole log (its rows grow with the samples) is never
// held. Blocks are summed in segment order, so the result does not depend
// on the thread count.
std::vector<SegmentInformation> SegmentInformations(const ceres::Problem& cp,
                                                    int threads) {
  std::vector<ceres::ResidualBlockId> ids;
  cp.GetResidualBlocks(&ids);
  std::vector<SegmentInformation> out(ids.size());
  std::atomic<std::size_t> next{0};
  auto work = [&]() {
    std::vector<double> residuals;
    std::vector<std::vector<double>> jac;
    for (std::size_t b = next++; b < ids.size(); b = next++) {
      const ceres::CostFunction* cost =
          cp.GetCostFunctionForResidualBlock(ids[b]);
      std::vector<double*> blocks;
      cp.GetParameterBlocksForResidualBlock(ids[b], &blocks);
      const int rows = cost->num_residuals();
      const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
      residuals.resize(static_cast<std::size_t>(rows));
      jac.resize(sizes.size());
      std::vector<double*> jp(sizes.size());
      int cols = 0;
      for (std::size_t i = 0; i < sizes.size(); ++i) {
        jac[i].resize(static_cast<std::size_t>(rows) * sizes[i]);
        jp[i] = jac[i].data();
        cols += sizes[i];
      }
      SegmentInformation& info = out[b];
      if (!cost->Evaluate(blocks.data(), residuals.data(), jp.data())) continue;
      using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                     Eigen::RowMajor>;
      Eigen::MatrixXd j(rows, cols);
      for (std::size_t i = 0, c0 = 0; i < sizes.size(); c0 += sizes[i], ++i) {
        j.middleCols(static_cast<Eigen::Index>(c0), sizes[i]) =
            Eigen::Map<const RowMajor>(jac[i].data(), rows, sizes[i]);
      }
      info.h = j.transpose() * j;
      info.cost =
          0.5 * Eigen::Map<const Eigen::VectorXd>(residuals.data(), rows)
                    .squaredNorm();
      info.ok = info.h.allFinite() && std::isfinite(info.cost);
    }
  };
  const int workers =
      std::max(1, std::min<int>(threads, static_cast<int>(ids.size())));
  internal::RunOnWorkers(workers, work);
  return out;
}

// Counts the segments whose states at the estimate are physically
// impossible and warns with the first finding.
void CheckStates(const ShootingProblem& problem, const std::vector<double>& th,
                 const std::vector<double>& z, IdentifySummary* summary) {
  std::vector<ModelOutput> x;
  std::string error;
  summary->impossible_segments = 0;
  summary->impossible_state.clear();
  if (!problem.Simulate(th.data(), z.data(), &x, &error)) return;
  const Parameters p = problem.ParametersAt(th.data());
  for (int j = 0; j < problem.num_segments(); ++j) {
    const auto [k0, k1] = problem.segment(j);
    for (int k = k0; k <= k1; ++k) {
      const ModelOutput& s = x[static_cast<std::size_t>(k)];
      const double state[4] = {s[0], s[1], s[2], s[3]};
      const std::string why = ImpossibleState(p, state);
      if (why.empty()) continue;
      if (summary->impossible_segments++ == 0) {
        char t[32];
        std::snprintf(t, sizeof t, "%.6g", problem.time(k));
        summary->impossible_state = "at t = " + std::string(t) + " s: " + why;
      }
      break;
    }
  }
  if (summary->impossible_segments > 0) {
    summary->warnings.push_back(
        std::to_string(summary->impossible_segments) + " of " +
        std::to_string(problem.num_segments()) +
        " segments reach a physically impossible state at the estimate "
        "(first " +
        summary->impossible_state +
        "): the fit is not a description of the rig there; check the start "
        "values and bounds");
  }
}

// The eigen decomposition of the block of info on the rows and columns
// idx, each scaled by its norm so that no parameter's unit sets the scale.
Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> NormalisedEigen(
    const Eigen::MatrixXd& info, const Eigen::VectorXd& norm,
    const std::vector<int>& idx) {
  const int n = static_cast<int>(idx.size());
  Eigen::MatrixXd normalised(n, n);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      normalised(a, b) = info(idx[a], idx[b]) / (norm[idx[a]] * norm[idx[b]]);
    }
  }
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(normalised);
}

}  // namespace

std::string ExcitationHint(Param p) {
  switch (p) {
    case Param::kBulkModulus:
      return "fast pressure transients: steps or a multisine that reach the "
             "hydraulic natural frequency (about 25 Hz at nominal values)";
    case Param::kInternalLeakage:
      return "holds with a pressure difference across the piston and the "
             "valve nearly closed, so that the leakage is a visible part of "
             "the chamber flows";
    case Param::kExternalLeakage:
      return "long holds at a high rod-side pressure p2 with the valve nearly "
             "closed";
    case Param::kViscousFriction:
      return "motion at several different speeds in both directions";
    case Param::kCoulombFriction:
      return "slow motion in both directions with velocity reversals";
    case Param::kStictionFriction:
      return "starts from rest and velocity reversals, at speeds below the "
             "Stribeck velocity";
    case Param::kStribeckVelocity:
      return "motion at speeds around the Stribeck velocity (about 0.01 m/s) "
             "including starts from rest";
    case Param::kSealCoefficient:
      return "motion at different chamber pressure levels p1 + p2 (different "
             "loads or supply pressures)";
    case Param::kLoadMass:
      return "strong accelerations: steps or a multisine above a few hertz";
    case Param::kDischargeCoefficient:
      return "large valve openings at several pressure drops";
    default:
      return "a richer excitation of u (steps, sweeps and holds)";
  }
}

void Analyze(const ShootingProblem& problem, const std::vector<double>& theta,
             const std::vector<double>& states, const IdentifyOptions& options,
             IdentifySummary* summary) {
  const int nt = problem.num_theta();
  const int m = problem.num_segments();
  const std::vector<FreeParameter>& free = problem.free();
  std::vector<double> th = theta;
  std::vector<double> z = states;

  ceres::Problem cp;
  problem.AddResidualBlocks(&cp, th.data(), z.data(), options.jacobian,
                            nullptr);
  const std::vector<SegmentInformation> blocks =
      SegmentInformations(cp, options.num_threads);
  double cost = 0;
  bool evaluated = !blocks.empty();
  for (const SegmentInformation& b : blocks) {
    evaluated = evaluated && b.ok;
    cost += b.cost;
  }

  // Residual statistics and the reduced chi-square.
  const int unknowns = nt + 4 * m;
  summary->num_unknowns = unknowns;
  const int dof = problem.num_finite_residuals() - unknowns;
  summary->reduced_chi2 = evaluated && dof > 0 ? 2 * cost / dof : kNaN;
  std::string error;
  summary->channels.clear();
  if (!problem.ResidualStatistics(th.data(), z.data(), &summary->channels,
                                  &error)) {
    summary->warnings.push_back("the residual statistics failed: " + error);
  }

  CheckStates(problem, th, z, summary);

  summary->estimates.clear();
  for (int i = 0; i < nt; ++i) {
    ParameterEstimate e;
    e.param = free[i].param;
    e.start = free[i].start;
    e.estimate =
        std::clamp(free[i].FromTheta(th[i]), free[i].lower, free[i].upper);
    e.lower_bound = free[i].lower;
    e.upper_bound = free[i].upper;
    const double width = free[i].theta_upper() - free[i].theta_lower();
    e.at_bound = th[i] - free[i].theta_lower() < 1e-6 * width ||
                 free[i].theta_upper() - th[i] < 1e-6 * width;
    e.std = kInf;
    e.lower95 = -kInf;
    e.upper95 = kInf;
    e.identifiable = false;
    summary->estimates.push_back(e);
  }
  summary->correlation.assign(static_cast<std::size_t>(nt),
                              std::vector<double>(nt, kNaN));
  if (!evaluated) {
    summary->warnings.push_back(
        "the Jacobian could not be evaluated at the estimate (a CVODES "
        "failure): no uncertainty can be given");
    return;
  }

  // The information about theta left after the segment states are
  // eliminated (Schur complement of J^T J), normalised by the column norms
  // of J_theta so that its eigenvalues compare across units. Each block's
  // state columns are z_j, then z_{j+1} unless it ends its run.
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(nt, nt);
  Eigen::MatrixXd h_zt = Eigen::MatrixXd::Zero(4 * m, nt);
  std::vector<Eigen::Triplet<double>> h_zz_entries;
  for (int j = 0; j < m; ++j) {
    const Eigen::MatrixXd& h = blocks[static_cast<std::size_t>(j)].h;
    const int state_blocks = (static_cast<int>(h.rows()) - nt) / 4;
    info += h.topLeftCorner(nt, nt);
    for (int a = 0; a < state_blocks; ++a) {
      h_zt.middleRows(4 * (j + a), 4) += h.block(nt + 4 * a, 0, 4, nt);
      for (int b = 0; b < state_blocks; ++b) {
        for (int r = 0; r < 4; ++r) {
          for (int c = 0; c < 4; ++c) {
            h_zz_entries.emplace_back(4 * (j + a) + r, 4 * (j + b) + c,
                                      h(nt + 4 * a + r, nt + 4 * b + c));
          }
        }
      }
    }
  }
  SparseMatrix h_zz(4 * m, 4 * m);
  h_zz.setFromTriplets(h_zz_entries.begin(), h_zz_entries.end());
  Eigen::VectorXd norm = info.diagonal().cwiseSqrt();
  Eigen::SimplicialLDLT<SparseMatrix> ldlt(h_zz);
  const bool eliminated = ldlt.info() == Eigen::Success;
  if (eliminated) info -= h_zt.transpose() * ldlt.solve(h_zt);

  std::vector<bool> undetermined(static_cast<std::size_t>(nt), false);
  std::vector<Param> no_effect;
  std::vector<int> active;
  for (int i = 0; i < nt; ++i) {
    if (norm[i] > 0 && std::isfinite(norm[i])) {
      active.push_back(i);
    } else {
      undetermined[i] = true;
      no_effect.push_back(free[i].param);
    }
  }
  if (!no_effect.empty()) {
    for (const Param p : no_effect) {
      summary->warnings.push_back(
          Key(p) +
          " has no effect on the measured outputs of this log; it "
          "needs " +
          ExcitationHint(p));
    }
  }
  const int na = static_cast<int>(active.size());
  summary->jacobian_rank = 0;
  if (na > 0) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig =
        NormalisedEigen(info, norm, active);
    const Eigen::VectorXd lambda = eig.eigenvalues();
    const double lambda_max = std::max(lambda.maxCoeff(), 0.0);
    std::vector<Param> in_null;
    for (int k = 0; k < na; ++k) {
      if (lambda[k] > kRankTolerance * lambda_max) {
        ++summary->jacobian_rank;
        continue;
      }
      // Name the parameters that make up the null direction.
      const Eigen::VectorXd v = eig.eigenvectors().col(k);
      const double vmax = v.cwiseAbs().maxCoeff();
      for (int a = 0; a < na; ++a) {
        if (std::abs(v[a]) >= 0.3 * vmax && !undetermined[active[a]]) {
          undetermined[active[a]] = true;
          in_null.push_back(free[active[a]].param);
        }
      }
    }
    if (!in_null.empty()) {
      std::string hints;
      for (const Param p : in_null) {
        hints += "; " + Key(p) + " needs " + ExcitationHint(p);
      }
      summary->warnings.push_back(
          "the Jacobian is rank deficient (rank " +
          std::to_string(summary->jacobian_rank) + " of " + std::to_string(nt) +
          "): this log does not determine " + JoinKeys(in_null) +
          " (reported with infinite std; the others' std take them as "
          "fixed)" +
          hints);
    }
  }

  // The covariance of the determined parameters, the others held at their
  // estimates: the inverse of their block of the reduced information
  // (equal to their block of (J^T J)^-1), inverted in the normalised form.
  // It fails, as a rank test, when that block's smallest eigenvalue is at
  // or below kRankTolerance of its largest.
  std::vector<int> kept;
  for (int i = 0; i < nt; ++i) {
    if (!undetermined[i]) kept.push_back(i);
  }
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(nt, nt);
  summary->covariance_ok = false;
  if (!kept.empty()) {
    const int nk = static_cast<int>(kept.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig =
        NormalisedEigen(info, norm, kept);
    const Eigen::VectorXd lambda = eig.eigenvalues();
    if (eliminated && eig.info() == Eigen::Success && lambda.allFinite() &&
        lambda.minCoeff() > kRankTolerance * lambda.maxCoeff()) {
      const Eigen::MatrixXd inverse = eig.eigenvectors() *
                                      lambda.cwiseInverse().asDiagonal() *
                                      eig.eigenvectors().transpose();
      for (int a = 0; a < nk; ++a) {
        for (int b = 0; b < nk; ++b) {
          cov(kept[a], kept[b]) =
              inverse(a, b) / (norm[kept[a]] * norm[kept[b]]);
        }
      }
      summary->covariance_ok = true;
    }
    if (!summary->covariance_ok) {
      summary->warnings.push_back(
          "the information about the parameters is rank deficient at the "
          "estimate: no parameter's uncertainty can be given; fix some "
          "parameters (--fix) or excite the drive more");
      for (int i = 0; i < nt; ++i) undetermined[i] = true;
    }
  }
  // A fit worse than the noise explains widens the intervals; a better one
  // keeps them (the noise levels are taken as right).
  const double inflate = std::isfinite(summary->reduced_chi2)
                             ? std::max(1.0, summary->reduced_chi2)
                             : 1.0;

  std::vector<double> std_theta(static_cast<std::size_t>(nt), kInf);
  for (int i = 0; i < nt; ++i) {
    if (undetermined[i] || !(cov(i, i) >= 0)) continue;
    std_theta[i] = std::sqrt(cov(i, i) * inflate);
  }
  for (int a = 0; a < nt; ++a) {
    for (int b = 0; b < nt; ++b) {
      if (std::isfinite(std_theta[a]) && std::isfinite(std_theta[b]) &&
          std_theta[a] > 0 && std_theta[b] > 0) {
        summary->correlation[a][b] =
            a == b ? 1.0 : cov(a, b) * inflate / (std_theta[a] * std_theta[b]);
      }
    }
  }
  for (int i = 0; i < nt; ++i) {
    ParameterEstimate& e = summary->estimates[i];
    const FreeParameter& f = free[i];
    const double s = std_theta[i];
    if (!std::isfinite(s)) continue;
    if (f.log_scale) {
      e.std = e.estimate * s;
      e.lower95 = e.estimate * std::exp(-kZ95 * s);
      e.upper95 = e.estimate * std::exp(kZ95 * s);
    } else {
      e.std = f.ref * s;
      e.lower95 = e.estimate - kZ95 * e.std;
      e.upper95 = e.estimate + kZ95 * e.std;
    }
    e.identifiable = true;
    // An entry whose table default is 0 (a sensor offset) is often near 0
    // when determined: its std counts against its scale ref instead.
    const bool zero_default = !f.log_scale && Spec(f.param).nominal == 0;
    const double relative =
        f.log_scale ? s
        : zero_default
            ? e.std / f.ref
            : (e.estimate != 0 ? e.std / std::abs(e.estimate) : kInf);
    if (relative > options.max_relative_std) {
      e.identifiable = false;
      summary->warnings.push_back(
          Key(f.param) + " is not determined by this log (relative std " +
          (std::isfinite(relative) ? Percent(relative) : std::string("inf")) +
          ", above " + Percent(options.max_relative_std) + "); it needs " +
          ExcitationHint(f.param));
    }
  }
  for (int a = 0; a < nt; ++a) {
    for (int b = a + 1; b < nt; ++b) {
      const double r = summary->correlation[a][b];
      if (std::isfinite(r) && std::abs(r) > options.max_correlation) {
        summary->estimates[a].identifiable = false;
        summary->estimates[b].identifiable = false;
        summary->warnings.push_back(
            Key(free[a].param) + " and " + Key(free[b].param) +
            " cannot be told apart by this log (correlation " + Fixed(r, 3) +
            ", |r| above " + Fixed(options.max_correlation, 2) + "); " +
            Key(free[a].param) + " needs " + ExcitationHint(free[a].param) +
            ", " + Key(free[b].param) + " needs " +
            ExcitationHint(free[b].param));
      }
    }
  }
  for (const ParameterEstimate& e : summary->estimates) {
    if (e.at_bound) {
      summary->warnings.push_back(
          Key(e.param) + " ended on a bound (" + FormatNumber(e.estimate) +
          " in [" + FormatNumber(e.lower_bound) + ", " +
          FormatNumber(e.upper_bound) +
          "]): widen the bound (--bound) or check the model; its interval "
          "ignores the bound");
    }
  }
}

}  // namespace hsd::internal
