// The multisine builder: count equal sines with Schroeder or random phases,
// scaled to their peak over a fine grid, with a tabulated fast evaluation.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "signal_spec_internal.h"

namespace hsd::internal::spec {
namespace {

// The peak grid has at least this many intervals, and at least this many
// points per period of f_max: a sine sampled 64 times a period shows its
// peak to within 1 - cos(pi / 64) = 0.12 %.
constexpr double kMinPeakIntervals = 4096;
constexpr double kPeakPointsPerPeriod = 64;
// How often the multisine draws new random phases to meet its crest factor.
constexpr double kMaxCrestTries = 100;

// The multisine before scaling, sum_k sin(omega_k t + phi_k), evaluated
// fast. Summing count sine calls directly was a fifth of all instructions
// of a simulation under a multisine. The peak search evaluates every
// component on the grid t_m = m T / n anyway, so it tabulates sin and cos of
// each argument a_k(t_m) = omega_k t_m + phi_k there. At any other t within
// the grid, with t_m the nearest grid point and d_k = a_k(t) - a_k(t_m)
// formed from the same rounded arguments the direct sum takes the sine of,
//   sin(a_k(t)) = sin(a_k(t_m)) cos(d_k) + cos(a_k(t_m)) sin(d_k),
// with short Taylor series for cos(d_k) and sin(d_k): the grid has at least
// 64 points per period of f_max, so |d_k| <= pi / 64 and the truncation
// error is below 1e-17. The result agrees with the direct sum to a few ulps
// of each term at every t (not only near t = 0, since d_k carries the
// rounding of the direct argument), and exactly at grid points. The table
// is filled once while the signal is built and never changes, so the
// signal stays a pure, thread-safe function of t. Outside the grid, or when
// the table would be large, the direct sum is used.
class MultisineSum {
 public:
  // The table holds 2 count (n + 1) doubles; beyond this many pairs (32 MB)
  // the direct sum is used instead.
  static constexpr double kMaxTablePairs = 2097152;

  MultisineSum(std::vector<double> omega, double duration, std::size_t n_grid)
      : omega_(std::move(omega)),
        phase_(omega_.size(), 0.0),
        duration_(duration),
        n_grid_(n_grid),
        tabulate_(static_cast<double>(omega_.size()) *
                      static_cast<double>(n_grid + 1) <=
                  kMaxTablePairs) {}

  std::vector<double>& phase() { return phase_; }

  // The grid point t_m, computed as the peak search defines it.
  double GridTime(std::size_t m) const {
    return static_cast<double>(m) * duration_ / static_cast<double>(n_grid_);
  }

  // The defining formula.
  double Direct(double t) const {
    double s = 0;
    for (std::size_t k = 0; k < omega_.size(); ++k) {
      s += std::sin(omega_[k] * t + phase_[k]);
    }
    return s;
  }

  // The sums at the grid points for the current phases, filling the table
  // on the way (the values are those of Direct, bit for bit).
  std::vector<double> GridValues() {
    const std::size_t n = omega_.size();
    std::vector<double> values(n_grid_ + 1);
    if (!tabulate_) {
      for (std::size_t m = 0; m <= n_grid_; ++m)
        values[m] = Direct(GridTime(m));
      return values;
    }
    table_.resize(2 * n * (n_grid_ + 1));
    for (std::size_t m = 0; m <= n_grid_; ++m) {
      const double t = GridTime(m);
      double* row = &table_[2 * n * m];
      double s = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const double a = omega_[k] * t + phase_[k];
        row[2 * k] = std::sin(a);
        row[2 * k + 1] = std::cos(a);
        s += row[2 * k];
      }
      values[m] = s;
    }
    return values;
  }

  double operator()(double t) const {
    if (table_.empty()) return Direct(t);
    const double pos = t * static_cast<double>(n_grid_) / duration_;
    // The negated test also sends NaN to the direct sum.
    if (!(pos >= 0.0 && pos <= static_cast<double>(n_grid_))) {
      return Direct(t);
    }
    const auto m = static_cast<std::size_t>(std::lround(pos));
    const double tm = GridTime(m);
    const std::size_t n = omega_.size();
    const double* row = &table_[2 * n * m];
    double s = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double d =
          (omega_[k] * t + phase_[k]) - (omega_[k] * tm + phase_[k]);
      const double d2 = d * d;
      // Truncation: d^9 / 9! and d^10 / 10! at |d| = pi / 64.
      const double sin_d =
          d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 - d2 / 5040.0)));
      const double cos_d =
          1.0 +
          d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 / 40320.0)));
      s += row[2 * k] * cos_d + row[2 * k + 1] * sin_d;
    }
    return s;
  }

 private:
  std::vector<double> omega_;
  std::vector<double> phase_;
  double duration_;
  std::size_t n_grid_;
  bool tabulate_;
  std::vector<double> table_;  // per grid point: sin, cos of each component
};

}  // namespace

std::unique_ptr<SpecSignal> BuildMultisine(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double f_min = in["f_min"];
  const double f_max = in["f_max"];
  const double count = in["count"];
  const bool log_spaced = in["log"] != 0;
  const double seed = in["seed"];
  const double offset = in["offset"];
  const double crest_limit = in["crest"];
  if (!(f_min < f_max)) {
    in.Fail("signal 'multisine' needs f_min < f_max, got f_min = " +
            FormatNumber(f_min) + " Hz and f_max = " + FormatNumber(f_max) +
            " Hz");
  }
  const double duration = in.duration();
  const double intervals = std::max(
      kMinPeakIntervals, std::ceil(kPeakPointsPerPeriod * f_max * duration));
  const double cost = count * (intervals + 1);
  Budget& budget = in.budget();
  if (cost > budget.evaluations) {
    in.Fail("signal 'multisine' needs " + FormatNumber(cost) +
            " sine evaluations to find its peak over the run duration of " +
            FormatNumber(duration) + " s (at most " +
            FormatNumber(budget.evaluations) +
            "); lower count, f_max or the duration");
  }
  budget.evaluations -= cost;

  const auto n = static_cast<std::size_t>(count);
  // The grid t_k = k duration / n of signal_spec.h; the crest factor is
  // the peak over the rms on it.
  const auto n_grid = static_cast<std::size_t>(intervals);
  std::vector<double> omega(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double x = n == 1 ? 0.0 : static_cast<double>(k) / (count - 1);
    const double f = log_spaced ? f_min * std::pow(f_max / f_min, x)
                                : f_min + (f_max - f_min) * x;
    omega[k] = kTwoPi * f;
  }
  auto sum = std::make_shared<MultisineSum>(std::move(omega), duration, n_grid);
  std::vector<double>& phase = sum->phase();
  if (seed == 0) {
    // Schroeder's phases -pi m (m - 1) / n, m = 1..n, keep the crest factor
    // of equal-amplitude sines low. m (m - 1) / 2 is reduced modulo n in
    // integers so that the phase is exact for every m.
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t j = (k * (k + 1) / 2) % n;
      phase[k] =
          j == 0 ? 0.0
                 : kTwoPi * static_cast<double>(n - j) / static_cast<double>(n);
    }
  }
  // The engine's output is fixed by the standard but the distributions
  // are not, so the top 53 bits are mapped to [0, 2 pi) here. Redraws for
  // the crest factor continue the same stream, so the first draw is the
  // one a spec without crest gets.
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
  const auto draw = [&] {
    for (std::size_t k = 0; k < n; ++k) {
      phase[k] = static_cast<double>(rng() >> 11) * 0x1p-53 * kTwoPi;
    }
  };
  if (seed != 0) draw();
  double peak = 0;
  double crest = kInf;
  std::vector<double> measured_phase;  // the phases the table holds
  const auto measure = [&] {
    peak = 0;
    double square_sum = 0;
    for (const double v : sum->GridValues()) {
      peak = std::max(peak, std::abs(v));
      square_sum += v * v;
    }
    measured_phase = phase;
    const double rms = std::sqrt(square_sum / static_cast<double>(n_grid + 1));
    crest = rms > 0 ? peak / rms : kInf;
  };
  measure();
  if (!(peak > 0)) {
    in.Fail("signal 'multisine' vanishes on its peak grid");
  }
  const auto rounded = [](double v) {
    return FormatNumber(std::round(v * 1000) / 1000);
  };
  if (crest > crest_limit) {
    if (seed == 0) {
      in.Fail("signal 'multisine' has crest factor " + rounded(crest) +
              " with Schroeder phases (seed = 0), above crest = " +
              FormatNumber(crest_limit) +
              "; give a seed to draw random phases");
    }
    // Each draw costs one more peak search, taken from the budget.
    const double tries =
        std::min(kMaxCrestTries, 1 + std::floor(budget.evaluations / cost));
    double best = crest;
    double best_peak = peak;
    std::vector<double> best_phase = phase;
    for (double i = 1; i < tries && best > crest_limit; i += 1) {
      draw();
      measure();
      budget.evaluations -= cost;
      if (crest < best) {
        best = crest;
        best_peak = peak;
        best_phase = phase;
      }
    }
    if (best > crest_limit) {
      in.Fail("signal 'multisine' found no phases with crest factor <= " +
              FormatNumber(crest_limit) + " in " + FormatNumber(tries) +
              " draws (the lowest was " + rounded(best) +
              "); raise crest, or change count, the band or the seed");
    }
    phase = best_phase;
    peak = best_peak;
    // The table must hold the chosen phases, not the last draw's.
    if (phase != measured_phase) sum->GridValues();
  }
  const double scale = amplitude / peak;
  std::shared_ptr<const MultisineSum> fast = std::move(sum);
  return MakeSignal(
      in,
      [fast, offset, scale](double t) { return offset + scale * (*fast)(t); },
      {}, offset - amplitude, offset + amplitude);
}

}  // namespace hsd::internal::spec
