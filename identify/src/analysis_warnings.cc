// The identifiability warnings of an estimate (analysis.h): physically
// impossible states, the reduced chi-square against its sampling spread,
// collinear parameter directions, multistart spreads outside the
// intervals, and what excitation determines each parameter.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "analysis.h"
#include "hsd/identify/verdict.h"
#include "hsd/model/param_file.h"
#include "hsd/model/state_checks.h"
#include "multi_log_problem.h"

namespace hsd::internal {
namespace {

std::string Key(Param p) { return std::string(Spec(p).key); }

}  // namespace

std::string FixedDigits(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string JoinKeys(const std::vector<Param>& ps) {
  std::string out;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    out += (i == 0 ? "" : ", ") + Key(ps[i]);
  }
  return out;
}

std::vector<LogSpan> LogSpans(const ShootingProblem& problem,
                              const IdentifySummary& summary) {
  const auto* multi = dynamic_cast<const MultiLogProblem*>(&problem);
  if (multi == nullptr || multi->num_logs() < 2) {
    return {{"", 0, problem.num_segments()}};
  }
  std::vector<LogSpan> spans;
  int first = 0;
  for (int i = 0; i < multi->num_logs(); ++i) {
    const std::string number = "log " + std::to_string(i + 1);
    const std::size_t li = static_cast<std::size_t>(i);
    const std::string name =
        li < summary.logs.size() ? summary.logs[li].name : std::string();
    LogSpan& s = spans.emplace_back();
    s.prefix = number +
               (name.empty() || name == number ? "" : " (" + name + ")") + ": ";
    s.first_segment = first;
    first += multi->log(i).num_segments();
    s.end_segment = first;
  }
  return spans;
}

// Counts the segments whose states at the estimate are physically
// impossible and warns, per log, with the first finding.
void CheckStates(const ShootingProblem& problem, const std::vector<double>& th,
                 const std::vector<double>& z, IdentifySummary* summary) {
  std::vector<ModelOutput> x;
  std::string error;
  summary->impossible_segments = 0;
  summary->impossible_state.clear();
  if (!problem.Simulate(th.data(), z.data(), &x, &error)) return;
  const Parameters p = problem.ParametersAt(th.data());
  for (const LogSpan& span : LogSpans(problem, *summary)) {
    int impossible = 0;
    std::string first;
    for (int j = span.first_segment; j < span.end_segment; ++j) {
      const auto [k0, k1] = problem.segment(j);
      for (int k = k0; k <= k1; ++k) {
        const ModelOutput& s = x[static_cast<std::size_t>(k)];
        const double state[4] = {s[0], s[1], s[2], s[3]};
        const std::string why = ImpossibleState(p, state);
        if (why.empty()) continue;
        if (impossible++ == 0) {
          char t[32];
          std::snprintf(t, sizeof t, "%.6g", problem.time(k));
          first = "at t = " + std::string(t) + " s: " + why;
        }
        break;
      }
    }
    if (impossible == 0) continue;
    if (summary->impossible_segments == 0) {
      summary->impossible_state = span.prefix + first;
    }
    summary->impossible_segments += impossible;
    summary->warnings.push_back(
        span.prefix + std::to_string(impossible) + " of " +
        std::to_string(span.end_segment - span.first_segment) +
        " segments reach a physically impossible state at the estimate "
        "(first " +
        first +
        "): the fit is not a description of the rig there; check the start "
        "values and bounds");
  }
}

// Warns when the reduced chi-square is above its sampling spread.
void CheckChiSquare(IdentifySummary* summary) {
  // The chi-square against its sampling spread for this many residuals
  // and noise levels estimated from these samples (ReducedChi2Spread,
  // hsd/identify/verdict.h): a fixed threshold such as 1.5 is tens of
  // spreads above 1 on a long log, where a local minimum 28 % above a
  // feasible cost passed unwarned. The warning takes the verdict's band
  // (3 spreads: a model that fits exceeds it with probability 0.13 %), so
  // that identify warns exactly when calibrate's verdict notes the fit.
  const VerdictOptions verdict;
  const double spread =
      ReducedChi2Spread(*summary, verdict.noise_estimate_relative_std);
  summary->chi2_spreads = (summary->reduced_chi2 - 1) / spread;
  if (summary->chi2_spreads > verdict.chi2_sigmas) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.3g (%.1f spreads of %.2g above 1)",
                  summary->reduced_chi2, summary->chi2_spreads, spread);
    summary->warnings.push_back(
        std::string("the reduced chi-square is ") + buf +
        ": the residuals are larger than the noise explains: a local "
        "minimum, wrong noise levels or a model that does not fit this rig; "
        "try more starts (--starts) or check --noise; the intervals are "
        "widened by that factor's square root");
  }
}

std::vector<CollinearDirection> CollinearDirections(const Eigen::MatrixXd& info,
                                                    double max_correlation) {
  const Eigen::Index n = info.rows();
  std::vector<CollinearDirection> out;
  const Eigen::VectorXd d = info.diagonal().cwiseSqrt();
  if (n == 0 || !(d.minCoeff() > 0) || !d.allFinite()) return out;
  const Eigen::MatrixXd r =
      d.cwiseInverse().asDiagonal() * info * d.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(r);
  if (eig.info() != Eigen::Success) return out;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double lambda = eig.eigenvalues()[k];
    if (!(lambda < 1 - max_correlation)) continue;
    const Eigen::VectorXd v = eig.eigenvectors().col(k);
    const double vmax = v.cwiseAbs().maxCoeff();
    // The sign that makes the largest component positive, for a stable text.
    Eigen::Index top = 0;
    v.cwiseAbs().maxCoeff(&top);
    const double sign = v[top] < 0 ? -1.0 : 1.0;
    CollinearDirection c;
    c.eigenvalue = lambda;
    for (Eigen::Index a = 0; a < n; ++a) {
      if (std::abs(v[a]) >= kDirectionMember * vmax) {
        c.members.push_back(static_cast<int>(a));
        c.weights.push_back(sign * v[a]);
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}

void WarnCollinear(const Eigen::MatrixXd& info, const std::vector<int>& index,
                   const std::vector<FreeParameter>& free,
                   double max_correlation, IdentifySummary* summary) {
  for (const CollinearDirection& d :
       CollinearDirections(info, max_correlation)) {
    if (d.members.size() < 3) continue;
    std::vector<Param> ps;
    std::string direction;
    for (std::size_t a = 0; a < d.members.size(); ++a) {
      const int i = index[static_cast<std::size_t>(d.members[a])];
      ps.push_back(free[i].param);
      summary->estimates[i].identifiable = false;
      direction += (a == 0 ? "" : ", ") + FixedDigits(d.weights[a], 2) + " " +
                   Key(free[i].param);
    }
    summary->warnings.push_back(
        JoinKeys(ps) +
        " cannot be told apart by this log: their normalised information "
        "has the eigenvalue " +
        FixedDigits(d.eigenvalue, 4) + ", below 1 - " +
        FixedDigits(max_correlation, 2) + ", along (" + direction +
        "): only a combination of them is determined, which no pair's "
        "correlation shows; excite the drive more or fix one of them (--fix)");
  }
}

void WarnSpreadOutsideIntervals(IdentifySummary* summary) {
  const std::size_t n = summary->estimates.size();
  if (summary->spread_min.size() != n || summary->spread_max.size() != n) {
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const ParameterEstimate& e = summary->estimates[i];
    if (summary->spread_min[i] < e.lower95 ||
        summary->spread_max[i] > e.upper95) {
      summary->warnings.push_back(
          std::string(Spec(e.param).key) +
          ": starts within 1 % of the best cost reach " +
          FormatNumber(summary->spread_min[i]) + " .. " +
          FormatNumber(summary->spread_max[i]) +
          ", outside its 95 % interval: the cost is flat or has several "
          "minima there");
    }
  }
}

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

}  // namespace hsd::internal
