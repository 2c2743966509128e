#include "hsd/controller/step_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace hsd {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRiseLow = 0.1;
constexpr double kRiseHigh = 0.9;
constexpr double kBand = 0.02;

// The time between samples a and b where the linear interpolant of v
// reaches level (v[a] and v[b] on either side of it).
double Crossing(std::span<const double> t, std::span<const double> v,
                std::size_t a, std::size_t b, double level) {
  const double dv = v[b] - v[a];
  if (dv == 0) return t[b];
  return t[a] + (level - v[a]) / dv * (t[b] - t[a]);
}

}  // namespace

bool StepMetrics::settled() const { return std::isfinite(settling_time); }

double StepMetrics::normalized_itae() const {
  return still_itae > 0 ? itae / still_itae : 0.0;
}

bool HoldOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  if (!(tail_fraction > 0 && tail_fraction <= 1)) {
    return fail("hold tail_fraction must be in (0, 1]");
  }
  if (!(u_dead_band >= 0) || !std::isfinite(u_dead_band)) {
    return fail("hold u_dead_band must be a non-negative number of V");
  }
  if (min_cycle_sign_changes < 3) {
    return fail("hold min_cycle_sign_changes must be >= 3");
  }
  if (!(max_period_spread >= 0) || !std::isfinite(max_period_spread)) {
    return fail("hold max_period_spread must be >= 0");
  }
  return true;
}

HoldMetrics ComputeHoldMetrics(std::span<const double> t,
                               std::span<const double> y,
                               std::span<const double> u,
                               const ReferenceStep& step,
                               const HoldOptions& options) {
  if (t.size() != y.size() || t.size() != u.size()) {
    throw std::invalid_argument("hold metrics: t, y and u differ in length");
  }
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  HoldMetrics h;
  h.end = step.end;
  h.start = step.end - options.tail_fraction * (step.end - step.time);
  // The same slack as the step window's: samples at k * T_s land a
  // rounding error off the window's ends.
  const double slack = 1e-9 * std::max(1.0, std::abs(step.end));
  const auto first = static_cast<std::size_t>(
      std::lower_bound(t.begin(), t.end(), h.start - slack) - t.begin());
  const auto end = static_cast<std::size_t>(
      std::lower_bound(t.begin(), t.end(), h.end - slack) - t.begin());
  if (first >= end) {
    h.peak_to_peak = kNaN;
    return h;
  }
  const auto [lo, hi] = std::minmax_element(y.begin() + first, y.begin() + end);
  h.peak_to_peak = *hi - *lo;

  int sign = 0;
  std::vector<double> reversals;
  for (std::size_t k = first; k < end; ++k) {
    int s = sign;
    if (u[k] > options.u_dead_band) s = 1;
    if (u[k] < -options.u_dead_band) s = -1;
    if (sign != 0 && s != sign) reversals.push_back(t[k]);
    sign = s;
  }
  h.sign_changes = static_cast<int>(reversals.size());
  if (h.sign_changes < options.min_cycle_sign_changes) return h;
  // Full periods: every other reversal is in the same direction, so an
  // asymmetric cycle (longer up than down) is as regular as a symmetric
  // one.
  double shortest = kInf, longest = 0;
  for (std::size_t k = 0; k + 2 < reversals.size(); ++k) {
    const double period = reversals[k + 2] - reversals[k];
    shortest = std::min(shortest, period);
    longest = std::max(longest, period);
  }
  const double mean = 2.0 * (reversals.back() - reversals.front()) /
                      static_cast<double>(reversals.size() - 1);
  if (mean > 0 && longest - shortest <= options.max_period_spread * mean) {
    h.limit_cycle = true;
    h.frequency = 1.0 / mean;
  }
  return h;
}

std::vector<ReferenceStep> FindReferenceSteps(const Signal& x_ref, double y0,
                                              double duration,
                                              double min_jump) {
  std::vector<ReferenceStep> steps;
  const double r0 = x_ref.Value(0.0);
  if (std::abs(r0 - y0) > min_jump) steps.push_back({0.0, y0, r0, duration});
  // NextBreak must move forward; stopping when it does not keeps a faulty
  // signal from looping forever.
  for (double t = x_ref.NextBreak(0.0), last = 0.0; t < duration && t > last;
       last = t, t = x_ref.NextBreak(t)) {
    const double before = x_ref.LeftValue(t);
    const double after = x_ref.Value(t);
    if (std::abs(after - before) > min_jump) {
      steps.push_back({t, before, after, duration});
    }
  }
  for (std::size_t i = 0; i + 1 < steps.size(); ++i) {
    steps[i].end = steps[i + 1].time;
  }
  return steps;
}

StepMetrics ComputeStepMetrics(std::span<const double> t,
                               std::span<const double> y,
                               const ReferenceStep& step) {
  if (t.size() != y.size()) {
    throw std::invalid_argument("step metrics: t and y differ in length");
  }
  const double amplitude = step.amplitude();
  if (amplitude == 0 || !std::isfinite(amplitude)) {
    throw std::invalid_argument("step metrics: the step has no amplitude");
  }
  StepMetrics m;
  m.step = step;
  // The window's samples; a tiny slack keeps samples computed as k * T_s
  // that land a rounding error off the step or window end.
  const double slack = 1e-9 * std::max(1.0, std::abs(step.end));
  const auto first = static_cast<std::size_t>(
      std::lower_bound(t.begin(), t.end(), step.time - slack) - t.begin());
  const auto last_end = static_cast<std::size_t>(
      std::upper_bound(t.begin(), t.end(), step.end + slack) - t.begin());
  if (first >= last_end) {
    m.rise_time = kNaN;
    m.settling_time = kInf;
    m.overshoot = kNaN;
    m.steady_state_error = kNaN;
    return m;
  }
  const std::size_t last = last_end - 1;

  // Normalised response z = (y - from) / (to - from): 0 before, 1 at the
  // target, whatever the direction of the step.
  std::vector<double> z(t.size(), 0.0);
  for (std::size_t k = first; k <= last; ++k) {
    z[k] = (y[k] - step.from) / amplitude;
  }
  auto first_reaching = [&](double level, std::size_t from) {
    for (std::size_t k = from; k <= last; ++k) {
      if (z[k] >= level) return k;
    }
    return last + 1;
  };
  const std::size_t k_lo = first_reaching(kRiseLow, first);
  const std::size_t k_hi =
      k_lo > last ? last + 1 : first_reaching(kRiseHigh, k_lo);
  if (k_hi > last) {
    m.rise_time = kNaN;
  } else {
    const double t_lo =
        k_lo == first ? t[k_lo] : Crossing(t, z, k_lo - 1, k_lo, kRiseLow);
    const double t_hi =
        k_hi == first ? t[k_hi] : Crossing(t, z, k_hi - 1, k_hi, kRiseHigh);
    m.rise_time = t_hi - t_lo;
  }

  double z_max = -kInf;
  for (std::size_t k = first; k <= last; ++k) z_max = std::max(z_max, z[k]);
  m.overshoot = std::max(0.0, z_max - 1.0) * 100.0;

  // Settling: the last sample outside the band, then the interpolated
  // time the error crosses the band edge on that side.
  const double band = kBand * std::abs(amplitude);
  std::size_t k_out = last + 1;
  for (std::size_t k = last + 1; k-- > first;) {
    if (std::abs(y[k] - step.to) > band) {
      k_out = k;
      break;
    }
  }
  if (k_out > last) {
    m.settling_time = 0;
  } else if (k_out == last) {
    m.settling_time = kInf;
  } else {
    const double e0 = y[k_out] - step.to;
    const double e1 = y[k_out + 1] - step.to;
    const double edge = e0 > 0 ? band : -band;
    const double tc =
        t[k_out] + (edge - e0) / (e1 - e0) * (t[k_out + 1] - t[k_out]);
    m.settling_time = tc - step.time;
  }
  m.steady_state_error = step.to - y[last];
  return m;
}

RunMetrics ComputeRunMetrics(const ClosedLoopTrajectory& tr,
                             const Signal& x_ref) {
  const std::vector<double>& t = tr.plant.t;
  const std::size_t n = t.size();
  if (n < 2 || tr.plant.x.size() != n || tr.plant.u.size() != n) {
    throw std::invalid_argument(
        "run metrics: need at least two samples of t, x and u");
  }
  RunMetrics m;
  m.duration = t.back() - t.front();
  double itae = 0;
  double still = 0;
  double ise = 0;
  const double y_first = tr.plant.x.front()[kXp];
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double ta = t[k];
    const double tb = t[k + 1];
    const double ya = tr.plant.x[k][kXp];
    const double yb = tr.plant.x[k + 1][kXp];
    auto y_at = [&](double s) { return ya + (yb - ya) * (s - ta) / (tb - ta); };
    // Sub-intervals between the reference's jumps inside (ta, tb]; on each
    // the error is continuous, so the trapezoid uses its one-sided values.
    double a = ta;
    while (a < tb) {
      double b = std::min(x_ref.NextBreak(a), tb);
      if (!(b > a)) b = tb;  // a signal must list breaks after a, not at it
      const double ea = std::abs(x_ref.Value(a) - y_at(a));
      const double eb = std::abs(x_ref.LeftValue(b) - y_at(b));
      itae += 0.5 * (b - a) * (a * ea + b * eb);
      still += 0.5 * (b - a) *
               (a * std::abs(x_ref.Value(a) - y_first) +
                b * std::abs(x_ref.LeftValue(b) - y_first));
      ise += 0.5 * (b - a) * (ea * ea + eb * eb);
      a = b;
    }
  }
  m.itae = itae;
  m.still_itae = still;
  m.rms_error = m.duration > 0 ? std::sqrt(ise / m.duration) : 0.0;
  for (const double u : tr.plant.u) m.peak_u = std::max(m.peak_u, std::abs(u));
  std::size_t clamped = 0;
  for (std::size_t k = 0; k + 1 < n && k < tr.saturated.size(); ++k) {
    if (tr.saturated[k]) ++clamped;
  }
  m.saturated_fraction =
      static_cast<double>(clamped) / static_cast<double>(n - 1);
  return m;
}

void ComputeStepItae(const ClosedLoopTrajectory& tr, const Signal& x_ref,
                     const ReferenceStep& step, double* itae,
                     double* still_itae) {
  const std::vector<double>& t = tr.plant.t;
  const std::size_t n = t.size();
  if (n < 2 || tr.plant.x.size() != n) {
    throw std::invalid_argument("step ITAE: need at least two samples");
  }
  // Not moving at all: staying at the level the reference jumps from.
  const double y_still = step.from;
  double sum = 0, still = 0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double ta = std::max(t[k], step.time);
    const double tb = std::min(t[k + 1], step.end);
    if (!(tb > ta)) continue;
    const double t0 = t[k], t1 = t[k + 1];
    const double y0 = tr.plant.x[k][kXp], y1 = tr.plant.x[k + 1][kXp];
    auto y_at = [&](double s) { return y0 + (y1 - y0) * (s - t0) / (t1 - t0); };
    // As ComputeRunMetrics: split at the reference's jumps, one-sided
    // values on either side.
    double a = ta;
    while (a < tb) {
      double b = std::min(x_ref.NextBreak(a), tb);
      if (!(b > a)) b = tb;
      const double ra = x_ref.Value(a), rb = x_ref.LeftValue(b);
      const double wa = a - step.time, wb = b - step.time;
      sum += 0.5 * (b - a) *
             (wa * std::abs(ra - y_at(a)) + wb * std::abs(rb - y_at(b)));
      still += 0.5 * (b - a) *
               (wa * std::abs(ra - y_still) + wb * std::abs(rb - y_still));
      a = b;
    }
  }
  *itae = sum;
  *still_itae = still;
}

ClosedLoopFigures MeasureClosedLoop(const ClosedLoopTrajectory& tr,
                                    const Signal& x_ref,
                                    const HoldOptions& hold) {
  ClosedLoopFigures f;
  f.run = ComputeRunMetrics(tr, x_ref);
  const std::vector<double>& t = tr.plant.t;
  std::vector<double> y(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) y[k] = tr.plant.x[k][kXp];
  for (const ReferenceStep& s :
       FindReferenceSteps(x_ref, y.front(), t.back())) {
    f.steps.push_back(ComputeStepMetrics(t, y, s));
    f.steps.back().hold = ComputeHoldMetrics(t, y, tr.plant.u, s, hold);
    ComputeStepItae(tr, x_ref, s, &f.steps.back().itae,
                    &f.steps.back().still_itae);
  }
  return f;
}

}  // namespace hsd
