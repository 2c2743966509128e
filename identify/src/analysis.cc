#include "analysis.h"

#include <ceres/covariance.h>
#include <ceres/crs_matrix.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "hsd/model/param_file.h"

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

SparseMatrix ToEigen(const ceres::CRSMatrix& crs) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(crs.values.size());
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) {
      triplets.emplace_back(r, crs.cols[i], crs.values[i]);
    }
  }
  SparseMatrix m(crs.num_rows, crs.num_cols);
  m.setFromTriplets(triplets.begin(), triplets.end());
  return m;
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
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(th.data());
  for (int j = 0; j < m; ++j) eo.parameter_blocks.push_back(z.data() + 4 * j);
  eo.num_threads = options.num_threads;
  double cost = 0;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  const bool evaluated = cp.Evaluate(eo, &cost, &residuals, nullptr, &crs);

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
  // of J_theta so that its eigenvalues compare across units.
  const SparseMatrix j = ToEigen(crs);
  const Eigen::MatrixXd j_theta = Eigen::MatrixXd(j.leftCols(nt));
  const SparseMatrix j_z = j.rightCols(4 * m);
  const SparseMatrix h_zz = SparseMatrix(j_z.transpose() * j_z);
  const Eigen::MatrixXd h_zt = j_z.transpose() * j_theta;
  Eigen::MatrixXd info = j_theta.transpose() * j_theta;
  Eigen::SimplicialLDLT<SparseMatrix> ldlt(h_zz);
  if (ldlt.info() == Eigen::Success) {
    info -= h_zt.transpose() * ldlt.solve(h_zt);
  }
  Eigen::VectorXd norm(nt);
  for (int i = 0; i < nt; ++i) norm[i] = j_theta.col(i).norm();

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
    Eigen::MatrixXd normalised(na, na);
    for (int a = 0; a < na; ++a) {
      for (int b = 0; b < na; ++b) {
        normalised(a, b) =
            info(active[a], active[b]) / (norm[active[a]] * norm[active[b]]);
      }
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normalised);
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

  // The covariance from Ceres, with the undetermined parameters held at
  // their estimates so that the rest stays computable.
  std::vector<int> constant;
  for (int i = 0; i < nt; ++i) {
    if (undetermined[i]) constant.push_back(i);
  }
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(nt, nt, kNaN);
  summary->covariance_ok = false;
  if (static_cast<int>(constant.size()) < nt) {
    if (!constant.empty()) {
      cp.SetManifold(th.data(), new ceres::SubsetManifold(nt, constant));
    }
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = options.num_threads;
    ceres::Covariance covariance(co);
    std::vector<const double*> blocks = {th.data()};
    if (covariance.Compute(blocks, &cp)) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(
          nt, nt);
      if (covariance.GetCovarianceMatrix(blocks, c.data())) {
        cov = c;
        summary->covariance_ok = true;
      }
    }
    if (!summary->covariance_ok) {
      summary->warnings.push_back(
          "ceres::Covariance found the Jacobian rank deficient at the "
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
