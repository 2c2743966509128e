#include "analysis.h"

#include <ceres/problem.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "constrained.h"
#include "covariance.h"
#include "hsd/model/param_file.h"
#include "multi_log_problem.h"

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

// The logs of problem (one unless it is a MultiLogProblem) and the first
// segment of each, with one past the last.
std::vector<const ShootingProblem*> Logs(const ShootingProblem& problem,
                                         std::vector<int>* first_segment) {
  std::vector<const ShootingProblem*> logs;
  const auto* multi = dynamic_cast<const MultiLogProblem*>(&problem);
  if (multi == nullptr) {
    logs.push_back(&problem);
  } else {
    for (int i = 0; i < multi->num_logs(); ++i) logs.push_back(&multi->log(i));
  }
  first_segment->assign(1, 0);
  for (const ShootingProblem* l : logs) {
    first_segment->push_back(first_segment->back() + l->num_segments());
  }
  return logs;
}

// The variance factor of each log's channels, indexed [log][channel]:
// the variance of its residuals at the estimate in units of its sigma^2,
// E[psi^2] / E[psi']^2 of the loss' influence psi (Huber's asymptotic
// variance of an M-estimate): the residual variance without a loss, and a
// robust scale with one, which the outliers the loss bounds do not
// inflate. The residuals' degrees of freedom are shared in proportion to
// the samples. A given sigma is kept unless the residuals are larger; an
// estimated one takes the re-estimate, which does not move in the steps of
// a quantised sensor. Without reestimate every factor is inflate. Fills
// sigma_optimum (unfloored) of summary->channels (pooled over the logs)
// and, with several logs, of summary->logs[i].channels.
std::vector<std::vector<double>> VarianceFactors(
    const ShootingProblem& problem,
    const std::vector<SegmentInformation>& blocks, int dof, bool reestimate,
    double inflate, IdentifySummary* summary) {
  std::vector<int> first;
  const std::vector<const ShootingProblem*> logs = Logs(problem, &first);
  const std::size_t nl = logs.size();
  const std::size_t nc = problem.channels().size();
  struct Sums {
    double psi2 = 0, dpsi = 0;
    long samples = 0;
    void Add(const Sums& o) {
      psi2 += o.psi2;
      dpsi += o.dpsi;
      samples += o.samples;
    }
  };
  std::vector<std::vector<Sums>> sums(nl, std::vector<Sums>(nc));
  double measured = 0;
  for (std::size_t l = 0; l < nl; ++l) {
    for (int j = first[l]; j < first[l + 1]; ++j) {
      const SegmentInformation& b = blocks[static_cast<std::size_t>(j)];
      for (std::size_t c = 0; c < nc && c < b.psi2.size(); ++c) {
        sums[l][c].Add({b.psi2[c], b.dpsi[c], b.samples[c]});
        measured += static_cast<double>(b.samples[c]);
      }
    }
  }
  auto factor = [&](const Sums& s, bool floor) {
    if (s.samples <= 0 || dof <= 0 || !(s.dpsi > 0)) return 1.0;
    const double n = static_cast<double>(s.samples);
    const double mean_dpsi = s.dpsi / n;
    const double v = s.psi2 / (n * dof / measured) / (mean_dpsi * mean_dpsi);
    if (!(v > 0) || !std::isfinite(v)) return 1.0;
    return floor ? std::max(1.0, v) : v;
  };
  std::vector<std::vector<double>> out(nl, std::vector<double>(nc, 1.0));
  for (std::size_t l = 0; l < nl; ++l) {
    for (std::size_t c = 0; c < nc; ++c) {
      out[l][c] = reestimate
                      ? factor(sums[l][c],
                               !logs[l]->sigma_estimated(static_cast<int>(c)))
                      : inflate;
    }
  }
  if (summary->channels.size() == nc) {
    for (std::size_t c = 0; c < nc; ++c) {
      Sums pooled;
      for (std::size_t l = 0; l < nl; ++l) pooled.Add(sums[l][c]);
      ChannelResidualStats& stats = summary->channels[c];
      stats.sigma_optimum = stats.sigma * std::sqrt(factor(pooled, false));
    }
  }
  if (nl > 1) {
    summary->logs.resize(nl);
    for (std::size_t l = 0; l < nl; ++l) {
      summary->logs[l].channels.clear();
      const std::vector<OutputChannel>& channels = logs[l]->channels();
      for (std::size_t c = 0; c < nc && c < channels.size(); ++c) {
        ChannelResidualStats& stats = summary->logs[l].channels.emplace_back();
        stats.name = channels[c].name;
        stats.sigma = channels[c].noise_sigma;
        stats.sigma_optimum =
            stats.sigma * std::sqrt(factor(sums[l][c], false));
      }
    }
  }
  return out;
}
// A joint whose state defect exceeds this many state scales (about noise
// levels) is open: the weight lets a joint of a model that fits open by
// about one, so ten is the model failing to run through the joint.
constexpr double kOpenJoint = 10;

// The warnings, per log, of the joints where the fitted trajectory does
// not connect (into *warnings); returns the number of open joints.
int ReportOpenJoints(const ShootingProblem& problem,
                     const std::vector<SegmentInformation>& blocks,
                     const IdentifySummary& summary,
                     std::vector<std::string>* warnings) {
  int total = 0;
  for (const LogSpan& span : LogSpans(problem, summary)) {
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
    total += open;
    if (open == 0) continue;
    char t[32];
    std::snprintf(t, sizeof t, "%.6g",
                  problem.time(problem.segment(worst_segment).second));
    warnings->push_back(
        span.prefix + std::to_string(open) + " of " + std::to_string(joints) +
        " segment joints are open (a state defect above " +
        FixedDigits(kOpenJoint, 0) + " noise levels; the largest " +
        FixedDigits(worst, 1) + " at t = " + t +
        " s): the model cannot follow the log there; check the start values "
        "or the model");
  }
  return total;
}

}  // namespace

void Analyze(const ShootingProblem& problem, std::vector<double>* theta,
             std::vector<double>* states, const IdentifyOptions& options,
             IdentifySummary* summary) {
  const int nt = problem.num_theta();
  const int m = problem.num_segments();
  const std::vector<FreeParameter>& free = problem.free();
  std::vector<double>& th = *theta;
  std::vector<double>& z = *states;

  std::vector<SegmentInformation> blocks;
  const bool evaluated = EvaluateBlocks(problem, &th, &z, options, &blocks);
  // Joints are judged at the weighted fit, where an open one shows. With
  // none open, the estimate moves to the optimum of exact continuity: the
  // defects carry no noise, so the weighted fit is a less efficient
  // estimate whose value and covariance depend on the weight. Open joints
  // are a model that cannot run through them: they are not forced shut,
  // and the weighted fit, flagged, is kept. A fit stopped short of its
  // optimum (the iteration limit) is reported as its last iterate, as its
  // warning says: steps from there would continue the fit, on another
  // cost, and hide that it did not converge.
  summary->open_joints = 0;
  summary->constrained = false;
  summary->constrained_steps = 0;
  double cost_change = 0;
  std::vector<std::string> joint_warnings;
  if (evaluated) {
    summary->open_joints =
        ReportOpenJoints(problem, blocks, *summary, &joint_warnings);
    // A sagging supply's state (docs/model.md section 8) starts every
    // segment from the measured flow, not from the segment before: the
    // measurement noise enters it as an input, and closing the joints of
    // the other states does not make the model's trajectory continuous.
    // The constrained covariance does not count that noise (its std of
    // supply.sag_resistance came out too narrow: RMS error 1.7 std over
    // five seeds, against 1.0 for the weighted fit's).
    const bool sag_restarts =
        problem.ParametersAt(th.data())[Param::kSagResistance] > 0;
    if (sag_restarts && summary->open_joints == 0) {
      summary->notes.push_back(
          "the estimate and its uncertainty are those of the fit at "
          "continuity weight " +
          FixedDigits(options.continuity_weight, 3) +
          " (--continuity-weight): the sagging supply's state starts each "
          "segment from the measured flow, so closing the joints would not "
          "make the model's trajectory continuous");
    } else if (summary->open_joints == 0 &&
               summary->termination == IdentifyTermination::kConverged) {
      const RefineSummary r =
          RefineConstrained(problem, options, &th, &z, &blocks);
      cost_change = r.cost_change;
      summary->constrained = r.converged;
      summary->constrained_steps = r.steps;
      if (!r.converged) {
        const std::string why =
            r.beyond_reach
                ? "exact continuity lies " + FixedDigits(r.first_length, 1) +
                      " of its standard deviations from this fit, beyond the "
                      "reach of Gauss-Newton steps"
                : std::string(
                      "the Gauss-Newton steps to exact continuity did not "
                      "converge");
        summary->notes.push_back(
            "the estimate and its uncertainty are those of the fit at "
            "continuity weight " +
            FixedDigits(options.continuity_weight, 3) +
            " (--continuity-weight) and depend on that weight: " + why +
            " (on a long log it makes each run of joined segments one "
            "single-shooting problem)");
      }
    } else if (summary->open_joints == 0) {
      summary->notes.push_back(
          "the estimate and its uncertainty are those of the last iterate "
          "at continuity weight " +
          FixedDigits(options.continuity_weight, 3) +
          " (--continuity-weight): a fit that did not converge is not "
          "taken to exact continuity");
    }
  }
  double cost = cost_change;
  for (const SegmentInformation& b : blocks) cost += b.cost;
  summary->estimate_cost = summary->constrained ? cost : summary->final_cost;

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
    e.at_bound = AtBound(free[i], th[i]);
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
  for (std::string& w : joint_warnings) {
    summary->warnings.push_back(std::move(w));
  }
  if (summary->open_joints > 0) {
    summary->notes.push_back(
        "with open joints the estimate and its uncertainty are those of the "
        "fit at continuity weight " +
        FixedDigits(options.continuity_weight, 3) +
        " (--continuity-weight), not of exact continuity, and depend on that "
        "weight");
  }

  // The information about theta after the segment states are eliminated,
  // normalised by the column norms of J_theta so that its eigenvalues
  // compare across units, and the sandwich of the noise levels
  // re-estimated per log and channel.
  std::vector<int> first;
  Logs(problem, &first);
  const std::vector<std::vector<double>> factors =
      VarianceFactors(problem, blocks, dof, options.reestimate_noise,
                      std::isfinite(summary->reduced_chi2)
                          ? std::max(1.0, summary->reduced_chi2)
                          : 1.0,
                      summary);
  std::vector<std::vector<double>> variance(blocks.size());
  for (std::size_t l = 0; l + 1 < first.size(); ++l) {
    for (int j = first[l]; j < first[l + 1]; ++j) variance[j] = factors[l];
  }
  PenaltySystem sys;
  if (summary->constrained) {
    ConstrainedSystem c = ReduceConstrained(blocks, nt, variance);
    sys.info = std::move(c.info);
    sys.meat = std::move(c.meat);
    sys.norm = std::move(c.norm);
    sys.eliminated = c.ok;
  } else {
    sys = PenaltyInformation(blocks, nt, options.continuity_weight, variance);
  }
  const Eigen::MatrixXd& info = sys.info;
  const Eigen::VectorXd& norm = sys.norm;
  const bool eliminated = sys.eliminated;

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
      Eigen::MatrixXd info_inverse(nk, nk), meat(nk, nk);
      for (int a = 0; a < nk; ++a) {
        for (int b = 0; b < nk; ++b) {
          info_inverse(a, b) = inverse(a, b) / (norm[kept[a]] * norm[kept[b]]);
          meat(a, b) = sys.meat(kept[a], kept[b]);
        }
      }
      const Eigen::MatrixXd c = info_inverse * meat * info_inverse;
      for (int a = 0; a < nk; ++a) {
        for (int b = 0; b < nk; ++b) cov(kept[a], kept[b]) = c(a, b);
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
