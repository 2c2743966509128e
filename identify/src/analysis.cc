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

std::string Key(Param p) { return std::string(Spec(p).key); }

// What one segment's residual block says, over its parameter blocks theta
// and z_j: per measured channel the Gauss-Newton information J_c^T J_c and
// the sum of squared residuals, and (unless it is the last of its run) the
// continuity rows divided by the weight, whose z_{j+1} part is -I
// (segment_cost.cc), with the state defect they measure.
struct SegmentInformation {
  std::vector<Eigen::MatrixXd> h;  // per channel, (nt + 4) square
  std::vector<double> ssr;         // per channel, sum r^2 [-]
  Eigen::MatrixXd continuity;      // 4 x (nt + 4); empty for the last
  Eigen::Vector4d defect = Eigen::Vector4d::Zero();  // [state scales]
  double cost = 0;  // 1/2 |r|^2, as Ceres sums it
  bool ok = false;
};

// Evaluates every residual block of *cp with its Jacobian, one segment at
// a time on `threads` threads, keeping only each block's information: the
// Jacobian of the whole log (its rows grow with the samples) is never
// held. Blocks are summed in segment order, so the result does not depend
// on the thread count. Rows are sample-major with `channels` rows per
// sample, the 4 continuity rows last.
std::vector<SegmentInformation> SegmentInformations(const ceres::Problem& cp,
                                                    int channels, double weight,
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
      for (std::size_t i = 0; i < sizes.size(); ++i) {
        jac[i].resize(static_cast<std::size_t>(rows) * sizes[i]);
        jp[i] = jac[i].data();
      }
      SegmentInformation& info = out[b];
      if (!cost->Evaluate(blocks.data(), residuals.data(), jp.data())) continue;
      using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                     Eigen::RowMajor>;
      const int nt = sizes[0];
      Eigen::MatrixXd j(rows, nt + 4);
      j.leftCols(nt) = Eigen::Map<const RowMajor>(jac[0].data(), rows, nt);
      j.rightCols(4) = Eigen::Map<const RowMajor>(jac[1].data(), rows, 4);
      const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), rows);
      const bool last = sizes.size() == 2;
      const int measured = last ? rows : rows - 4;
      info.h.assign(static_cast<std::size_t>(channels),
                    Eigen::MatrixXd::Zero(nt + 4, nt + 4));
      info.ssr.assign(static_cast<std::size_t>(channels), 0.0);
      bool finite = true;
      for (int c = 0; c < channels; ++c) {
        Eigen::MatrixXd jc(measured / channels, nt + 4);
        for (int k = c, i = 0; k < measured; k += channels, ++i) {
          jc.row(i) = j.row(k);
          info.ssr[c] += r[k] * r[k];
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
    }
  };
  const int workers =
      std::max(1, std::min<int>(threads, static_cast<int>(ids.size())));
  internal::RunOnWorkers(workers, work);
  return out;
}

// The information about theta left after the segment states are
// eliminated (Schur complement of J^T J), each channel's measurement rows
// divided by channel_scale (the ratio of its residual variance to its
// sigma^2) and the continuity rows at their weight. *norm receives the
// column norms of J_theta; *eliminated whether the states' block could be
// factorised.
Eigen::MatrixXd PenaltyInformation(
    const std::vector<SegmentInformation>& blocks, int nt, double weight,
    const std::vector<double>& channel_scale, Eigen::VectorXd* norm,
    bool* eliminated) {
  const int m = static_cast<int>(blocks.size());
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(nt, nt);
  Eigen::MatrixXd h_zt = Eigen::MatrixXd::Zero(4 * m, nt);
  std::vector<Eigen::Triplet<double>> h_zz_entries;
  for (int j = 0; j < m; ++j) {
    const SegmentInformation& b = blocks[static_cast<std::size_t>(j)];
    const bool last = b.continuity.rows() == 0;
    const int state_blocks = last ? 1 : 2;
    const int n = nt + 4 * state_blocks;
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t c = 0; c < b.h.size(); ++c) {
      h.topLeftCorner(nt + 4, nt + 4) += b.h[c] / channel_scale[c];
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
  *norm = info.diagonal().cwiseSqrt();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(h_zz);
  *eliminated = ldlt.info() == Eigen::Success;
  if (*eliminated) info -= h_zt.transpose() * ldlt.solve(h_zt);
  return info;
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

// Per channel, the noise level the residuals at the estimate give
// (sigma_optimum of summary->channels: sigma times the square root of the
// ratio of its residual variance to sigma^2, the degrees of freedom shared
// in proportion to the samples). The covariance divides every channel's
// information by max(1, reduced chi-square): a fit worse than the noise
// explains widens the intervals, a better one keeps them.
std::vector<double> ChannelVarianceRatios(
    const ShootingProblem& problem,
    const std::vector<SegmentInformation>& blocks, int dof,
    IdentifySummary* summary) {
  const std::size_t nc = problem.channels().size();
  const double inflate = std::isfinite(summary->reduced_chi2)
                             ? std::max(1.0, summary->reduced_chi2)
                             : 1.0;
  std::vector<double> ratio(nc, inflate);
  if (summary->channels.size() != nc || dof <= 0) return ratio;
  double measured = 0;
  for (const ChannelResidualStats& c : summary->channels) {
    measured += static_cast<double>(c.samples);
  }
  for (std::size_t c = 0; c < nc; ++c) {
    double ssr = 0;
    for (const SegmentInformation& b : blocks) ssr += b.ssr[c];
    ChannelResidualStats& stats = summary->channels[c];
    if (stats.samples <= 0) continue;
    const double r = ssr / static_cast<double>(stats.samples) * measured / dof;
    if (r > 0 && std::isfinite(r))
      stats.sigma_optimum = stats.sigma * std::sqrt(r);
  }
  return ratio;
}

// A joint whose state defect exceeds this many state scales (about noise
// levels) is open: the weight lets a joint of a model that fits open by
// about one, so ten is the model failing to run through the joint.
constexpr double kOpenJoint = 10;

// Warns, per log, of the joints where the fitted trajectory does not
// connect.
void ReportOpenJoints(const ShootingProblem& problem,
                      const std::vector<SegmentInformation>& blocks,
                      IdentifySummary* summary) {
  summary->open_joints = 0;
  for (const LogSpan& span : LogSpans(problem, *summary)) {
    int open = 0, joints = 0;
    double worst = 0;
    int worst_segment = -1;
    for (int j = span.first_segment; j < span.end_segment; ++j) {
      const SegmentInformation& b = blocks[static_cast<std::size_t>(j)];
      if (b.continuity.rows() == 0) continue;
      ++joints;
      const double d = b.defect.cwiseAbs().maxCoeff();
      if (!(d > kOpenJoint)) continue;
      ++open;
      if (d > worst) {
        worst = d;
        worst_segment = j;
      }
    }
    summary->open_joints += open;
    if (open == 0) continue;
    char t[32];
    std::snprintf(t, sizeof t, "%.6g",
                  problem.time(problem.segment(worst_segment).second));
    summary->warnings.push_back(
        span.prefix + std::to_string(open) + " of " + std::to_string(joints) +
        " segment joints are open (a state defect above " +
        FixedDigits(kOpenJoint, 0) + " noise levels; the largest " +
        FixedDigits(worst, 1) + " at t = " + t +
        " s): the model cannot follow the log there; check the start values "
        "or the model");
  }
}

}  // namespace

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
  const int nc = static_cast<int>(problem.channels().size());
  const std::vector<SegmentInformation> blocks = SegmentInformations(
      cp, nc, options.continuity_weight, options.num_threads);
  double cost = 0;
  bool evaluated = !blocks.empty();
  for (const SegmentInformation& b : blocks) {
    evaluated = evaluated && b.ok;
    cost += b.cost;
  }

  // Residual statistics and the reduced chi-square, with the noise levels
  // the fit used (the chi-square test needs levels that do not come from
  // these residuals).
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
  CheckChiSquare(summary);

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
  const std::vector<double> scale =
      ChannelVarianceRatios(problem, blocks, dof, summary);
  ReportOpenJoints(problem, blocks, summary);

  // The information about theta after the segment states are eliminated,
  // normalised by the column norms of J_theta so that its eigenvalues
  // compare across units.
  Eigen::VectorXd norm;
  bool eliminated = false;
  Eigen::MatrixXd info = PenaltyInformation(
      blocks, nt, options.continuity_weight, scale, &norm, &eliminated);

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
        if (std::abs(v[a]) >= kDirectionMember * vmax &&
            !undetermined[active[a]]) {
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
  // The noise levels are in the information (ChannelVarianceRatios).
  std::vector<double> std_theta(static_cast<std::size_t>(nt), kInf);
  for (int i = 0; i < nt; ++i) {
    if (undetermined[i] || !(cov(i, i) >= 0)) continue;
    std_theta[i] = std::sqrt(cov(i, i));
  }
  for (int a = 0; a < nt; ++a) {
    for (int b = 0; b < nt; ++b) {
      if (std::isfinite(std_theta[a]) && std::isfinite(std_theta[b]) &&
          std_theta[a] > 0 && std_theta[b] > 0) {
        summary->correlation[a][b] =
            a == b ? 1.0 : cov(a, b) / (std_theta[a] * std_theta[b]);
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
      e.interval_kind = IntervalKind::kLogWald;
    } else {
      e.std = f.ref * s;
      e.lower95 = e.estimate - kZ95 * e.std;
      e.upper95 = e.estimate + kZ95 * e.std;
      // A value outside the table range is no model (a negative friction
      // force): the interval ends at the range.
      const ParamSpec& spec = Spec(f.param);
      e.interval_kind = IntervalKind::kWald;
      if (spec.min_kind != Bound::kNone && e.lower95 < spec.min) {
        e.lower95 = spec.min;
        e.interval_kind = IntervalKind::kClippedWald;
      }
      if (spec.max_kind != Bound::kNone && e.upper95 > spec.max) {
        e.upper95 = spec.max;
        e.interval_kind = IntervalKind::kClippedWald;
      }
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
            " cannot be told apart by this log (correlation " +
            FixedDigits(r, 3) + ", |r| above " +
            FixedDigits(options.max_correlation, 2) + "); " +
            Key(free[a].param) + " needs " + ExcitationHint(free[a].param) +
            ", " + Key(free[b].param) + " needs " +
            ExcitationHint(free[b].param));
      }
    }
  }
  // Collinearity among three or more parameters, which no pair's
  // correlation shows (pairs are the check above).
  if (summary->covariance_ok && kept.size() >= 3) {
    const int nk = static_cast<int>(kept.size());
    Eigen::MatrixXd block(nk, nk);
    for (int a = 0; a < nk; ++a) {
      for (int b = 0; b < nk; ++b) block(a, b) = info(kept[a], kept[b]);
    }
    WarnCollinear(block, kept, free, options.max_correlation, summary);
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
