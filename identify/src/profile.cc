// ProfileLikelihood: the profiled parameter fixed at each point, the other
// free parameters re-fitted from the full fit's estimate (one start each,
// the points on a worker pool), and the likelihood-ratio interval where the
// profile crosses its threshold.
#include "hsd/identify/profile.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "hsd/identify/parameter_space.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"
#include "workers.h"

namespace hsd {
namespace {

// chi2_1(0.95) / 2: a cost increase (in noise variances) the 95 %
// likelihood-ratio interval allows.
constexpr double kThreshold95 = 3.841458820694124 / 2;

constexpr auto Num = internal::Sig6;

// The fitting scale of p: the logarithm for log-scale entries.
double Scale(Param p, double v) { return Spec(p).log_scale ? std::log(v) : v; }
double Unscale(Param p, double s) {
  return Spec(p).log_scale ? std::exp(s) : s;
}

}  // namespace

bool ProfileOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (points < 2) {
    return fail("points = " + std::to_string(points) + " must be at least 2");
  }
  if (std::isnan(lower) != std::isnan(upper)) {
    return fail("give both ends of the range or neither");
  }
  if (!std::isnan(lower) &&
      !(lower < upper && std::isfinite(lower) && std::isfinite(upper))) {
    return fail("the range [" + Num(lower) + ", " + Num(upper) +
                "] must be finite with lower < upper");
  }
  if (!(wald_span > 0) || !std::isfinite(wald_span)) {
    return fail("wald_span = " + Num(wald_span) + " must be positive");
  }
  if (num_threads < 1) {
    return fail("num_threads = " + std::to_string(num_threads) +
                " must be at least 1");
  }
  if (!(continuity_weight >= 0) || !std::isfinite(continuity_weight)) {
    return fail("continuity_weight = " + Num(continuity_weight) +
                " must be >= 0 (0: the fit's)");
  }
  return true;
}

std::string ProfileSummary::Brief() const {
  std::ostringstream os;
  const ParamSpec& spec = Spec(parameter);
  const std::string unit =
      spec.unit == "-" ? std::string() : " " + std::string(spec.unit);
  os << spec.key << ": profile 95 % [" << (lower_open ? "open below " : "")
     << Num(lower95) << ", " << (upper_open ? "open above " : "")
     << Num(upper95) << "]" << unit << ", Wald [" << Num(wald_lower) << ", "
     << Num(wald_upper) << "]" << unit;
  if (DisagreesWithWald()) os << " (they disagree)";
  return os.str();
}

bool ProfileSummary::DisagreesWithWald() const {
  if (lower_open || upper_open) return true;
  const double width = wald_upper - wald_lower;
  if (!std::isfinite(width)) return true;
  return std::abs(lower95 - wald_lower) > 0.1 * width ||
         std::abs(upper95 - wald_upper) > 0.1 * width;
}

ProfileSummary ProfileLikelihood(const IdentifySummary& fit, const Log& log,
                                 const IdentifyOptions& options,
                                 const ProfileOptions& po) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  if (!po.IsValid(&error)) {
    throw std::invalid_argument("invalid profile options: " + error);
  }
  const std::string key(Spec(po.parameter).key);
  const ParameterEstimate* est = nullptr;
  ProfileSummary out;
  out.parameter = po.parameter;
  for (const ParameterEstimate& e : fit.estimates) {
    if (e.param == po.parameter) {
      est = &e;
    } else {
      out.others.push_back(e.param);
    }
  }
  if (est == nullptr) {
    throw std::invalid_argument("the profiled parameter " + key +
                                " is not free in the fit");
  }
  if (out.others.empty()) {
    throw std::invalid_argument("profiling " + key +
                                " needs another free parameter to re-fit");
  }
  out.estimate = est->estimate;
  out.wald_lower = est->lower95;
  out.wald_upper = est->upper95;
  out.threshold = kThreshold95;
  // As the covariance's (analysis.cc): inflated by a fit worse than the
  // noise explains, never narrowed by a better one.
  out.chi2_scale = std::isfinite(fit.reduced_chi2) && fit.reduced_chi2 > 1
                       ? fit.reduced_chi2
                       : 1.0;
  double lo = po.lower, hi = po.upper;
  if (std::isnan(lo)) {
    if (!std::isfinite(est->std)) {
      throw std::invalid_argument(
          key +
          " has no finite Wald std in the fit: give the profile's range "
          "(--range LO:HI)");
    }
    if (Spec(po.parameter).log_scale) {
      const double s = est->std / est->estimate;
      lo = est->estimate * std::exp(-po.wald_span * s);
      hi = est->estimate * std::exp(po.wald_span * s);
    } else {
      lo = est->estimate - po.wald_span * est->std;
      hi = est->estimate + po.wald_span * est->std;
    }
    lo = std::max(lo, est->lower_bound);
    hi = std::min(hi, est->upper_bound);
  }
  if (Spec(po.parameter).log_scale && !(lo > 0)) {
    throw std::invalid_argument("the range of the log-scale " + key +
                                " must be positive");
  }

  IdentifyOptions o = options;
  if (po.continuity_weight > 0) o.continuity_weight = po.continuity_weight;
  o.starts = 1;
  o.staged_start = false;  // each fit starts at the full fit's optimum
  o.progress = nullptr;
  o.num_threads = po.num_threads;
  o.free.clear();
  for (const ParameterEstimate& e : fit.estimates) o.free.push_back(e.param);
  IdentifySummary reference = fit;
  if (o.continuity_weight != options.continuity_weight) {
    reference = Identify(fit.calibrated, log, o);
    if (!reference.ok()) {
      throw std::runtime_error(
          "the re-fit of every free parameter at the profile's continuity "
          "weight failed: " +
          reference.message);
    }
  }
  // The cost a fit compares with the full fit's: at exact continuity when
  // the full fit reached it, else the weighted cost (which counts the
  // defects).
  const auto compared_cost = [&reference](const IdentifySummary& s) {
    return reference.constrained ? s.estimate_cost : s.final_cost;
  };
  o.free = out.others;
  o.bounds.clear();
  for (const ParameterBound& b : options.bounds) {
    if (b.param != po.parameter) o.bounds.push_back(b);
  }
  o.num_threads = 1;
  out.points.resize(static_cast<std::size_t>(po.points));
  const double s0 = Scale(po.parameter, lo), s1 = Scale(po.parameter, hi);
  std::atomic<int> next{0};
  auto work = [&]() {
    for (int i = next++; i < po.points; i = next++) {
      ProfilePoint& p = out.points[static_cast<std::size_t>(i)];
      p.value = Unscale(po.parameter, s0 + (s1 - s0) * i / (po.points - 1));
      Parameters start = fit.calibrated;
      start.Set(po.parameter, p.value);
      try {
        const IdentifySummary s = Identify(start, log, o);
        // A point compares with the full fit at the same kind of optimum:
        // both at exact continuity, or both at the weight (the weighted
        // cost, which counts the defects). A point that reached exact
        // continuity where the full fit did not is compared by its
        // weighted fit's cost; the converse cannot be compared.
        p.ok = s.ok() && (s.constrained || !reference.constrained);
        p.cost = compared_cost(s);
        if (s.ok() && !p.ok) {
          p.message =
              "the re-fit did not reach exact continuity, where the full fit "
              "is: their costs do not compare";
        }
        p.iterations = s.iterations;
        if (p.message.empty()) p.message = s.message;
        for (const ParameterEstimate& e : s.estimates) {
          p.others.push_back(e.estimate);
        }
      } catch (const std::exception& e) {
        p.message = e.what();
      }
    }
  };
  internal::RunOnWorkers(std::min(po.num_threads, po.points), work);

  out.best_cost = compared_cost(reference);
  for (const ProfilePoint& p : out.points) {
    if (p.ok) out.best_cost = std::min(out.best_cost, p.cost);
  }
  int best = -1;
  for (int i = 0; i < po.points; ++i) {
    ProfilePoint& p = out.points[static_cast<std::size_t>(i)];
    p.delta = p.ok ? (p.cost - out.best_cost) / out.chi2_scale
                   : std::numeric_limits<double>::quiet_NaN();
    if (p.ok && (best < 0 || p.delta < out.points[best].delta)) best = i;
  }
  if (best < 0) {
    throw std::runtime_error(
        "no profile point of " + key +
        " could be fitted; the first: " + out.points[0].message);
  }
  // Where the profile crosses the threshold, linear between two points in
  // the fitting scale; open where it does not before the range ends.
  auto crossing = [&](int step, bool* open) {
    int inside = best;
    for (int i = best + step; i >= 0 && i < po.points; i += step) {
      const ProfilePoint& p = out.points[static_cast<std::size_t>(i)];
      if (!p.ok) continue;
      if (p.delta >= out.threshold) {
        const ProfilePoint& q = out.points[static_cast<std::size_t>(inside)];
        const double a = Scale(po.parameter, q.value);
        const double b = Scale(po.parameter, p.value);
        const double f = (out.threshold - q.delta) / (p.delta - q.delta);
        *open = false;
        return Unscale(po.parameter, a + f * (b - a));
      }
      inside = i;
    }
    *open = true;
    return out.points[static_cast<std::size_t>(inside)].value;
  };
  out.lower95 = crossing(-1, &out.lower_open);
  out.upper95 = crossing(1, &out.upper_open);
  out.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  return out;
}

std::string ProfileCsv(const ProfileSummary& p) {
  std::ostringstream os;
  os << Spec(p.parameter).key << ",ok,cost,delta,iterations";
  for (const Param q : p.others) os << "," << Spec(q).key;
  os << "\n";
  for (const ProfilePoint& pt : p.points) {
    os << FormatNumber(pt.value) << "," << (pt.ok ? 1 : 0) << ","
       << FormatNumber(pt.cost) << "," << FormatNumber(pt.delta) << ","
       << pt.iterations;
    for (std::size_t i = 0; i < p.others.size(); ++i) {
      os << ","
         << (i < pt.others.size()
                 ? FormatNumber(pt.others[i])
                 : FormatNumber(std::numeric_limits<double>::quiet_NaN()));
    }
    os << "\n";
  }
  return os.str();
}

}  // namespace hsd
