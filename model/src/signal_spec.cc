#include "hsd/model/signal_spec.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "hsd/model/input_error.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/parameters.h"  // Bound

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr Bound kNo = Bound::kNone;
constexpr Bound kIn = Bound::kInclusive;
constexpr Bound kEx = Bound::kExclusive;

// FunctionSignal keeps its breakpoints in a vector, so a fast square wave
// over a long run would take unbounded memory; 10^7 breakpoints are 80 MB.
constexpr double kMaxBreaks = 1e7;
// The multisine peak search costs count * (n + 1) sine evaluations; 2^27
// of them take about a second.
constexpr double kMaxPeakEvaluations = 134217728.0;
// The peak grid has at least this many intervals, and at least this many
// points per period of f_max: a sine sampled 64 times a period shows its
// peak to within 1 - cos(pi / 64) = 0.12 %.
constexpr double kMinPeakIntervals = 4096;
constexpr double kPeakPointsPerPeriod = 64;
// The most keys a signal has (the length of SignalDoc::keys).
constexpr std::size_t kMaxKeys = 8;
// The longest list a list key takes ("steps:times=..."); more would be a
// file, not a spec.
constexpr std::size_t kMaxListItems = 10000;
// A sequence may not have more segments than this.
constexpr std::size_t kMaxSegments = 1000;
// How often the multisine draws new random phases to meet its crest factor.
constexpr double kMaxCrestTries = 100;

// What a key's value is.
enum ValueKind {
  kReal,  // a number
  kInt,   // a whole number
  kList,  // numbers separated by ';', each within the range
};

struct KeyDoc {
  std::string_view key;   // "" ends a signal's key list
  std::string_view unit;  // "V|m" is the unit of the signal itself
  double default_value;   // a list key's default is this one item
  double min;
  Bound min_kind;
  double max;
  Bound max_kind;
  ValueKind kind;
  std::string_view meaning;  // one short line
};

// What one spec may cost, shared by all segments of a sequence so that a
// long sequence cannot multiply the limits above.
struct Budget {
  double evaluations = kMaxPeakEvaluations;  // multisine sine evaluations
  double breaks = kMaxBreaks;                // breakpoints
};

class BuildInput;
using Builder = std::unique_ptr<SpecSignal> (*)(const BuildInput&);

struct SignalDoc {
  std::string_view name;
  std::string_view summary;  // the shape, for the help text
  Builder build;
  std::array<KeyDoc, kMaxKeys> keys;
};

// Shortest text that reads back as the same double; whole numbers in full
// ("10000000", not "1e+07"), as people write counts and limits.
std::string FormatNumber(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(static_cast<std::int64_t>(v));
  }
  std::array<char, 32> buf;
  const auto result = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), result.ptr);
}

std::string Prefix(std::string_view spec) {
  return "signal spec '" + std::string(spec) + "': ";
}

// The parsed keys of one spec, with the context, handed to a builder.
class BuildInput {
 public:
  BuildInput(std::string_view spec, const SignalDoc& doc,
             const SignalContext& context, Budget* budget)
      : spec_(spec), doc_(doc), context_(context), budget_(budget) {
    for (std::size_t i = 0; i < kMaxKeys; ++i) {
      values_[i] = doc.keys[i].default_value;
      lists_[i] = {doc.keys[i].default_value};
    }
  }

  // The value of a key (given or default).
  double operator[](std::string_view key) const { return values_[At(key)]; }
  // The items of a list key (given or default).
  const std::vector<double>& List(std::string_view key) const {
    return lists_[At(key)];
  }
  // Was the key given in the spec?
  bool given(std::string_view key) const { return given_[At(key)]; }
  void Set(std::size_t index, double value) {
    values_[index] = value;
    lists_[index] = {value};
    given_[index] = true;
  }
  void SetList(std::size_t index, std::vector<double> items) {
    values_[index] = items.front();
    lists_[index] = std::move(items);
    given_[index] = true;
  }
  std::string name() const { return std::string(doc_.name); }
  double duration() const { return context_.duration; }
  // What the spec may still cost; builders take their share.
  Budget& budget() const { return *budget_; }
  // The value the signal continues from, NaN when none (SignalContext).
  double previous_value() const { return context_.previous_value; }
  // The key's value when given, else the previous value when there is one,
  // else the key's default.
  double OrPrevious(std::string_view key) const {
    if (!given(key) && !std::isnan(previous_value())) return previous_value();
    return (*this)[key];
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(Prefix(spec_) + what);
  }

 private:
  // A builder asking for a key its table row lacks is a bug here, not a
  // user error.
  std::size_t At(std::string_view key) const {
    for (std::size_t i = 0; i < kMaxKeys && !doc_.keys[i].key.empty(); ++i) {
      if (doc_.keys[i].key == key) return i;
    }
    throw std::logic_error("signal table: signal '" + std::string(doc_.name) +
                           "' has no key '" + std::string(key) + "'");
  }

  std::string_view spec_;
  const SignalDoc& doc_;
  const SignalContext& context_;
  Budget* budget_;
  std::array<double, kMaxKeys> values_;
  std::array<std::vector<double>, kMaxKeys> lists_;
  std::array<bool, kMaxKeys> given_{};
};

// Times At(k) = origin + (phase + k) * spacing, k = 0, 1, ...: the edges of
// a square wave, the jumps of a sawtooth. The value functions find edges
// through Index() and the break list is made of At(k), with the very same
// arithmetic, so a signal's value changes exactly at its breakpoints.
struct Lattice {
  double origin;
  double phase;
  double spacing;

  double At(double k) const { return origin + (phase + k) * spacing; }

  // The largest k >= 0 with At(k) <= t, or -1 when t < At(0).
  double Index(double t) const {
    double k = std::floor((t - origin) / spacing - phase);
    if (!std::isfinite(k)) return k;
    k = std::max(k, -1.0);
    // The estimate is off by at most one or two; the loops are bounded
    // because k + 1 == k for huge k.
    for (int i = 0; i < 4 && At(k + 1) <= t; ++i) k += 1;
    for (int i = 0; i < 4 && k >= 0 && At(k) > t; ++i) k -= 1;
    return k;
  }

  // Appends At(k) for every k with At(k) <= duration.
  void AppendBreaks(const BuildInput& in, std::vector<double>* breaks) const {
    const double last = Index(in.duration());
    if (last < 0) return;
    const double total = static_cast<double>(breaks->size()) + last + 1;
    if (total > in.budget().breaks) {
      in.Fail("signal '" + in.name() + "' would have " + FormatNumber(total) +
              " breakpoints up to the run duration of " +
              FormatNumber(in.duration()) + " s (at most " +
              FormatNumber(in.budget().breaks) + ")");
    }
    for (double k = 0; k <= last; k += 1) breaks->push_back(At(k));
  }
};

// --- Builders, one per signal of the table below. ---

std::unique_ptr<SpecSignal> BuildConstant(const BuildInput& in) {
  const double value = in["value"];
  return std::make_unique<SpecSignal>(
      in.name(), FunctionSignal([value](double) { return value; }), value,
      value);
}

std::unique_ptr<SpecSignal> BuildStep(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double start = in["start"];
  const double offset = in["offset"];
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) { return t >= start ? offset + amplitude : offset; },
          {start}),
      std::min(offset, offset + amplitude),
      std::max(offset, offset + amplitude));
}

std::unique_ptr<SpecSignal> BuildSine(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double omega = kTwoPi * in["frequency"];
  const double phase = in["phase"];
  const double offset = in["offset"];
  const double start = in["start"];
  // The value jumps at start unless sin(phase) = 0, and the slope always
  // does: the integrator must restart there.
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            if (t < start) return offset;
            return offset + amplitude * std::sin(omega * (t - start) + phase);
          },
          {start}),
      offset - std::abs(amplitude), offset + std::abs(amplitude));
}

std::unique_ptr<SpecSignal> BuildSquare(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double offset = in["offset"];
  const Lattice edges{in["start"], 0.0, 0.5 / in["frequency"]};
  std::vector<double> breaks;
  edges.AppendBreaks(in, &breaks);
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            const double k = edges.Index(t);
            if (k < 0) return offset;
            return std::fmod(k, 2.0) == 0 ? offset + amplitude
                                          : offset - amplitude;
          },
          std::move(breaks)),
      offset - std::abs(amplitude), offset + std::abs(amplitude));
}

std::unique_ptr<SpecSignal> BuildChirp(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double f0 = in["f0"];
  const double f1 = in["f1"];
  const double offset = in["offset"];
  const double start = in["start"];
  const double sweep = in.duration() - start;
  if (!(sweep > 0)) {
    in.Fail("signal 'chirp' needs start < duration, got start = " +
            FormatNumber(start) +
            " s and duration = " + FormatNumber(in.duration()) + " s");
  }
  // The frequency f0 + (f1 - f0) tau / sweep integrates to the phase below;
  // after the sweep the frequency stays at f1 so that a run longer than
  // the context says does not sweep on past f1.
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            const double tau = t - start;
            if (tau < 0) return offset;
            const double cycles =
                tau <= sweep ? f0 * tau + 0.5 * (f1 - f0) * tau * tau / sweep
                             : 0.5 * (f0 + f1) * sweep + f1 * (tau - sweep);
            return offset + amplitude * std::sin(kTwoPi * cycles);
          },
          {start}),
      offset - std::abs(amplitude), offset + std::abs(amplitude));
}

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
  return std::make_unique<SpecSignal>(
      in.name(), FunctionSignal([fast, offset, scale](double t) {
        return offset + scale * (*fast)(t);
      }),
      offset - amplitude, offset + amplitude);
}

std::unique_ptr<SpecSignal> BuildRamp(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double period = in["period"];
  const double offset = in["offset"];
  // Each At(k) is a jump back to offset (At(0) = start only a kink).
  const Lattice jumps{in["start"], 0.0, period};
  std::vector<double> breaks;
  jumps.AppendBreaks(in, &breaks);
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            const double k = jumps.Index(t);
            if (k < 0) return offset;
            // Rounding may put (t - At(k)) / period a hair above 1.
            const double fraction =
                std::clamp((t - jumps.At(k)) / period, 0.0, 1.0);
            return offset + amplitude * fraction;
          },
          std::move(breaks)),
      std::min(offset, offset + amplitude),
      std::max(offset, offset + amplitude));
}

std::unique_ptr<SpecSignal> BuildTriangle(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double period = in["period"];
  const double offset = in["offset"];
  const double start = in["start"];
  // The slope jumps at start and at every extreme, start + (k + 1/2) T/2;
  // the integrator restarts there rather than step across the kink.
  std::vector<double> breaks = {start};
  Lattice{start, 0.5, 0.5 * period}.AppendBreaks(in, &breaks);
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            if (t < start) return offset;
            const double cycles = (t - start) / period;
            const double p = cycles - std::floor(cycles);  // in [0, 1)
            const double shape =
                p < 0.25 ? 4 * p : (p < 0.75 ? 2 - 4 * p : 4 * p - 4);
            return offset + amplitude * shape;
          },
          std::move(breaks)),
      offset - std::abs(amplitude), offset + std::abs(amplitude));
}

std::unique_ptr<SpecSignal> BuildHold(const BuildInput& in) {
  const double value = in.OrPrevious("value");
  return std::make_unique<SpecSignal>(
      in.name(), FunctionSignal([value](double) { return value; }), value,
      value, std::vector<TimeInterval>{{-kInf, kInf}});
}

// The rest-to-rest polynomial s(tau) of the given odd order on [0, 1]:
// s(0) = 0, s(1) = 1, and the first (order - 1) / 2 derivatives vanish at
// both ends (velocity for 3, also acceleration for 5, also jerk for 7).
double RestToRest(int order, double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau;
  switch (order) {
    case 3:
      return t2 * (3 - 2 * tau);
    case 5:
      return t2 * tau * (10 + tau * (-15 + 6 * tau));
    default:
      return t2 * t2 * (35 + tau * (-84 + tau * (70 - 20 * tau)));
  }
}

std::unique_ptr<SpecSignal> BuildP2p(const BuildInput& in) {
  const double from = in.OrPrevious("from");
  const double to = in["to"];
  const double start = in["start"];
  const double move = in["move_time"];
  const double order_value = in["order"];
  if (order_value != 3 && order_value != 5 && order_value != 7) {
    in.Fail("signal 'p2p' needs order 3, 5 or 7, got " +
            FormatNumber(order_value));
  }
  const int order = static_cast<int>(order_value);
  // The highest continuous derivative jumps at both ends of the move.
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            if (t <= start) return from;
            if (t >= start + move) return to;
            return from + (to - from) * RestToRest(order, (t - start) / move);
          },
          {start, start + move}),
      std::min(from, to), std::max(from, to));
}

// Uniform in [0, 1) from the top 53 bits of one engine output: the engine
// is fixed by the standard, std::uniform_real_distribution is not.
double Uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1p-53;
}

std::unique_ptr<SpecSignal> BuildAprbs(const BuildInput& in) {
  const double low = in["low"];
  const double high = in["high"];
  const double hold_min = in["hold_min"];
  const double hold_max = in["hold_max"];
  const double rise = in["rise"];
  const double seed = in["seed"];
  if (!(low < high)) {
    in.Fail("signal 'aprbs' needs low < high, got low = " + FormatNumber(low) +
            " and high = " + FormatNumber(high));
  }
  if (!std::isfinite(high - low)) {
    in.Fail("signal 'aprbs' has low and high too far apart for a double");
  }
  if (!(hold_min <= hold_max)) {
    in.Fail("signal 'aprbs' needs hold_min <= hold_max, got hold_min = " +
            FormatNumber(hold_min) +
            " s and hold_max = " + FormatNumber(hold_max) + " s");
  }
  if (!(rise <= hold_min)) {
    in.Fail("signal 'aprbs' needs rise <= hold_min, got rise = " +
            FormatNumber(rise) + " s and hold_min = " + FormatNumber(hold_min) +
            " s");
  }
  const double levels_needed = std::floor(in.duration() / hold_min) + 1;
  if (levels_needed * (rise > 0 ? 2 : 1) > in.budget().breaks) {
    in.Fail("signal 'aprbs' would have up to " +
            FormatNumber(levels_needed * (rise > 0 ? 2 : 1)) +
            " breakpoints up to the run duration of " +
            FormatNumber(in.duration()) + " s (at most " +
            FormatNumber(in.budget().breaks) + "); raise hold_min");
  }
  const double initial = std::isnan(in.previous_value()) ? 0.5 * (low + high)
                                                         : in.previous_value();
  // Switch k at times[k] moves from level k - 1 (initial for k = 0) to
  // level k; each level is drawn before its hold time.
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
  std::vector<double> times;
  std::vector<double> levels;
  for (double t = 0; t <= in.duration();) {
    times.push_back(t);
    levels.push_back(low + (high - low) * Uniform(rng));
    t += hold_min + (hold_max - hold_min) * Uniform(rng);
  }
  std::vector<double> breaks = times;
  if (rise > 0) {
    for (double t : times) breaks.push_back(t + rise);
  }
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            const auto k = static_cast<std::size_t>(
                std::upper_bound(times.begin(), times.end(), t) -
                times.begin());
            if (k == 0) return initial;
            const double to = levels[k - 1];
            const double tau = t - times[k - 1];
            if (!(rise > 0) || tau >= rise) return to;
            const double from = k == 1 ? initial : levels[k - 2];
            return from + (to - from) * RestToRest(5, tau / rise);
          },
          std::move(breaks)),
      std::min(low, initial), std::max(high, initial));
}

std::unique_ptr<SpecSignal> BuildSteps(const BuildInput& in) {
  const std::vector<double>& times = in.List("times");
  const std::vector<double>& levels = in.List("levels");
  const double initial = in.OrPrevious("initial");
  if (times.size() != levels.size()) {
    in.Fail("signal 'steps' needs as many levels as times, got " +
            std::to_string(levels.size()) + " levels and " +
            std::to_string(times.size()) + " times");
  }
  for (std::size_t k = 1; k < times.size(); ++k) {
    if (!(times[k] > times[k - 1])) {
      in.Fail("signal 'steps' needs increasing times, got " +
              FormatNumber(times[k]) + " s after " +
              FormatNumber(times[k - 1]) + " s");
    }
  }
  double lo = *std::min_element(levels.begin(), levels.end());
  double hi = *std::max_element(levels.begin(), levels.end());
  if (times.front() > 0) {
    lo = std::min(lo, initial);
    hi = std::max(hi, initial);
  }
  return std::make_unique<SpecSignal>(
      in.name(),
      FunctionSignal(
          [=](double t) {
            const auto k = static_cast<std::size_t>(
                std::upper_bound(times.begin(), times.end(), t) -
                times.begin());
            return k == 0 ? initial : levels[k - 1];
          },
          times),
      lo, hi);
}

// The one table of test signals: name, shape, builder, and per key its
// unit, default, allowed range (min, min kind, max, max kind), whether it
// must be an integer, and its meaning. "V|m" is the unit of the signal
// itself: V for a coil voltage, m for a position reference. Parsing, range
// checks and the help text all read this table.
const std::array<SignalDoc, 12> kSignalTable = {{
    {"constant",
     "value at every t",
     &BuildConstant,
     {{
         {"value", "V|m", 0, -kInf, kNo, kInf, kNo, kReal, "the value"},
     }}},
    {"step",
     "offset before start, offset + amplitude from start on",
     &BuildStep,
     {{
         {"amplitude", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "height of the step (< 0 steps down)"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal,
          "time of the step (a breakpoint)"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal,
          "value before the step"},
     }}},
    {"sine",
     "offset + amplitude sin(2 pi frequency (t - start) + phase) from start "
     "on, offset before",
     &BuildSine,
     {{
         {"amplitude", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "peak deviation from offset"},
         {"frequency", "Hz", 1, 0, kIn, kInf, kNo, kReal, "frequency"},
         {"phase", "rad", 0, -kInf, kNo, kInf, kNo, kReal, "phase at start"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal, "mean value"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal,
          "time the sine starts (a breakpoint)"},
     }}},
    {"square",
     "from start on offset + amplitude in the first half of each period and "
     "offset - amplitude in the second, offset before; every edge is a "
     "breakpoint",
     &BuildSquare,
     {{
         {"amplitude", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "deviation from offset"},
         {"frequency", "Hz", 1, 0, kEx, kInf, kNo, kReal, "frequency"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal, "mean value"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal,
          "time of the first (rising) edge"},
     }}},
    {"chirp",
     "offset + amplitude sin(phi(t)) from start on, offset before; the "
     "frequency phi'(t) / (2 pi) sweeps linearly from f0 at start to f1 at "
     "the end of the run",
     &BuildChirp,
     {{
         {"amplitude", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "peak deviation from offset"},
         {"f0", "Hz", 0.5, 0, kIn, kInf, kNo, kReal, "frequency at start"},
         {"f1", "Hz", 20, 0, kIn, kInf, kNo, kReal,
          "frequency at the end of the run"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal, "mean value"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal,
          "time the sweep starts (before the end of the run)"},
     }}},
    {"multisine",
     "offset + the sum of count equal sines from f_min to f_max, scaled so "
     "that the peak of |value - offset| over the run is amplitude",
     &BuildMultisine,
     {{
         {"amplitude", "V|m", 1, 0, kIn, kInf, kNo, kReal,
          "peak deviation from offset"},
         {"f_min", "Hz", 0.2, 0, kEx, kInf, kNo, kReal, "lowest frequency"},
         {"f_max", "Hz", 20, 0, kEx, kInf, kNo, kReal,
          "highest frequency (above f_min)"},
         {"count", "-", 12, 1, kIn, 1000, kIn, kInt, "number of sines"},
         {"log", "-", 1, 0, kIn, 1, kIn, kInt,
          "1: log-spaced frequencies, 0: linear"},
         {"seed", "-", 0, 0, kIn, 4294967295.0, kIn, kInt,
          "0: Schroeder phases, n: random phases seeded with n"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal, "mean value"},
         {"crest", "-", kInf, 1, kEx, kInf, kNo, kReal,
          "largest crest factor (peak / rms over the run): random phases are "
          "drawn again, up to 100 times, until it is met"},
     }}},
    {"ramp",
     "sawtooth: from start on rises linearly from offset to offset + "
     "amplitude over each period, then jumps back to offset (a breakpoint); "
     "offset before start",
     &BuildRamp,
     {{
         {"amplitude", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "rise over each period"},
         {"period", "s", 1, 0, kEx, kInf, kNo, kReal, "length of each ramp"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal,
          "value at the start of each ramp"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal,
          "time the first ramp starts"},
     }}},
    {"triangle",
     "from start on, like a sine: offset, up to offset + amplitude after a "
     "quarter period, down to offset - amplitude, back to offset at the end "
     "of the period; offset before start",
     &BuildTriangle,
     {{
         {"amplitude", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "peak deviation from offset"},
         {"period", "s", 1, 0, kEx, kInf, kNo, kReal, "period"},
         {"offset", "V|m", 0, -kInf, kNo, kInf, kNo, kReal, "mean value"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal,
          "time the triangle starts"},
     }}},
    {"steps",
     "levels[k] from times[k] until the next time, initial before the "
     "first; every time is a breakpoint",
     &BuildSteps,
     {{
         {"times", "s", 0, 0, kIn, kInf, kNo, kList,
          "step times, increasing, e.g. 0;1.5;3"},
         {"levels", "V|m", 0, -kInf, kNo, kInf, kNo, kList,
          "value from each time on, as many as times"},
         {"initial", "V|m", 0, -kInf, kNo, kInf, kNo, kReal,
          "value before the first time (in a sequence: where the previous "
          "segment ended)"},
     }}},
    {"p2p",
     "point-to-point move: from until start, then a rest-to-rest "
     "polynomial to to over move_time, then to; start and the end of the "
     "move are breakpoints",
     &BuildP2p,
     {{
         {"from", "V|m", 0, -kInf, kNo, kInf, kNo, kReal,
          "start value (in a sequence: where the previous segment ended)"},
         {"to", "V|m", 1, -kInf, kNo, kInf, kNo, kReal, "end value"},
         {"start", "s", 0, 0, kIn, kInf, kNo, kReal, "time the move starts"},
         {"move_time", "s", 1, 0, kEx, kInf, kNo, kReal, "length of the move"},
         {"order", "-", 5, 3, kIn, 7, kIn, kInt,
          "3, 5 or 7: velocity, also acceleration, also jerk continuous"},
     }}},
    {"aprbs",
     "amplitude-modulated random steps: from t = 0 a new level, uniform in "
     "[low, high], every hold time, uniform in [hold_min, hold_max]; each "
     "change takes rise seconds (a quintic blend, 0: a jump); before the "
     "first level midway between low and high (in a sequence: where the "
     "previous segment ended)",
     &BuildAprbs,
     {{
         {"low", "V|m", -1, -kInf, kNo, kInf, kNo, kReal, "lowest level"},
         {"high", "V|m", 1, -kInf, kNo, kInf, kNo, kReal,
          "highest level (above low)"},
         {"hold_min", "s", 0.2, 0, kEx, kInf, kNo, kReal, "shortest hold"},
         {"hold_max", "s", 1, 0, kEx, kInf, kNo, kReal,
          "longest hold (at least hold_min)"},
         {"rise", "s", 0, 0, kIn, kInf, kNo, kReal,
          "length of each change (at most hold_min)"},
         {"seed", "-", 1, 0, kIn, 4294967295.0, kIn, kInt,
          "seed of the levels and hold times"},
     }}},
    {"hold",
     "value at every t, and the whole signal is a hold: a closed loop "
     "closes the valve (u = 0) and stops controlling, so the oil alone "
     "holds the piston and leakage shows",
     &BuildHold,
     {{
         {"value", "V|m", 0, -kInf, kNo, kInf, kNo, kReal,
          "the held value (in a sequence: where the previous segment "
          "ended)"},
     }}},
}};

std::size_t KeyCount(const SignalDoc& doc) {
  std::size_t n = 0;
  while (n < kMaxKeys && !doc.keys[n].key.empty()) ++n;
  return n;
}

std::string_view Trim(std::string_view s) {
  constexpr std::string_view kSpace = " \t\n\r\f\v";
  const std::size_t first = s.find_first_not_of(kSpace);
  if (first == std::string_view::npos) return {};
  const std::size_t last = s.find_last_not_of(kSpace);
  return s.substr(first, last - first + 1);
}

// A whole finite number in C locale syntax; std::from_chars does not
// depend on the locale, which would otherwise turn "1.5" into an error
// under a decimal-comma locale.
bool ParseNumber(std::string_view text, double* value) {
  // from_chars rejects a leading '+', which people write.
  if (text.size() > 1 && text[0] == '+' && text[1] != '+' && text[1] != '-') {
    text.remove_prefix(1);
  }
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
}

// The known name the user probably meant, or "" when none is close: the
// only name that starts with what was given (an abbreviation), else the
// nearest name within max(2, length / 3) edits. Case is ignored.
std::string Suggest(std::string_view given,
                    const std::vector<std::string_view>& known) {
  std::string lower(given);
  for (char& c : lower) {
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  std::vector<std::string_view> prefixed;
  for (std::string_view name : known) {
    if (!lower.empty() && name.starts_with(lower)) prefixed.push_back(name);
  }
  if (prefixed.size() == 1) return std::string(prefixed.front());
  return internal::ClosestName(lower, known);
}

std::string Join(const std::vector<std::string_view>& names) {
  std::string out;
  for (std::string_view name : names) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

std::vector<std::string_view> SignalNames() {
  std::vector<std::string_view> names;
  for (const SignalDoc& doc : kSignalTable) names.push_back(doc.name);
  return names;
}

std::vector<std::string_view> KeyNames(const SignalDoc& doc) {
  std::vector<std::string_view> names;
  for (std::size_t i = 0; i < KeyCount(doc); ++i) {
    names.push_back(doc.keys[i].key);
  }
  return names;
}

std::string RangeText(const KeyDoc& k) {
  if (k.min_kind == kNo && k.max_kind == kNo) return "any";
  return std::string(k.min_kind == kIn ? "[" : "(") +
         FormatNumber(k.min_kind == kNo ? -kInf : k.min) + ", " +
         FormatNumber(k.max_kind == kNo ? kInf : k.max) +
         (k.max_kind == kIn ? "]" : ")");
}

bool InRange(const KeyDoc& k, double v) {
  if (k.min_kind == kIn && v < k.min) return false;
  if (k.min_kind == kEx && v <= k.min) return false;
  if (k.max_kind == kIn && v > k.max) return false;
  if (k.max_kind == kEx && v >= k.max) return false;
  return true;
}

// Greedy word wrap of text into lines of at most width characters, each
// starting with indent.
std::string Wrap(std::string_view text, std::size_t width,
                 std::string_view indent) {
  std::string out;
  std::string line(indent);
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find(' ', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view word = text.substr(pos, end - pos);
    if (line.size() > indent.size() && line.size() + 1 + word.size() > width) {
      out += line + "\n";
      line = std::string(indent);
    }
    if (line.size() > indent.size()) line += ' ';
    line += word;
    pos = end + 1;
  }
  if (line.size() > indent.size()) out += line + "\n";
  return out;
}

std::string Pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

}  // namespace

double SpecSignal::Peak() const {
  return std::max(std::abs(min_), std::abs(max_));
}

namespace {

// The items of a list value "1;2.5;3", each a finite number in the key's
// range.
std::vector<double> ParseList(const BuildInput& in, const KeyDoc& k,
                              const std::string& what, std::string_view text) {
  std::vector<double> items;
  std::string_view rest = text;
  while (true) {
    const std::size_t semicolon = rest.find(';');
    const std::string_view item = Trim(rest.substr(0, semicolon));
    if (item.empty()) {
      in.Fail(what + " has an empty item in '" + std::string(text) +
              "' (items are separated by ';')");
    }
    double value = 0;
    if (!ParseNumber(item, &value)) {
      in.Fail(what + " has item '" + std::string(item) +
              "', not a finite number");
    }
    if (!InRange(k, value)) {
      in.Fail(what + " has item " + std::string(item) +
              ", outside its allowed range " + RangeText(k) + " [" +
              std::string(k.unit) + "]");
    }
    if (items.size() == kMaxListItems) {
      in.Fail(what + " has more than " + std::to_string(kMaxListItems) +
              " items");
    }
    items.push_back(value);
    if (semicolon == std::string_view::npos) break;
    rest = rest.substr(semicolon + 1);
  }
  return items;
}

std::unique_ptr<SpecSignal> ParseOne(std::string_view spec,
                                     const SignalContext& context,
                                     Budget* budget) {
  spec = Trim(spec);
  const std::size_t colon = spec.find(':');
  const std::string_view name = Trim(spec.substr(0, colon));
  if (name.empty()) {
    throw InputError(Prefix(spec) +
                     "no signal name; known signals: " + Join(SignalNames()));
  }
  const SignalDoc* doc = nullptr;
  for (const SignalDoc& d : kSignalTable) {
    if (d.name == name) doc = &d;
  }
  if (doc == nullptr) {
    std::string msg =
        Prefix(spec) + "unknown signal '" + std::string(name) + "'";
    const std::string hint = Suggest(name, SignalNames());
    if (!hint.empty()) msg += " (did you mean '" + hint + "'?)";
    throw InputError(msg + "; known signals: " + Join(SignalNames()));
  }
  const std::string signal = "signal '" + std::string(doc->name) + "'";

  BuildInput in(spec, *doc, context, budget);
  if (!(context.duration > 0) || !std::isfinite(context.duration)) {
    in.Fail("the run duration must be positive and finite, got " +
            FormatNumber(context.duration) + " s");
  }
  if (colon != std::string_view::npos) {
    std::array<bool, kMaxKeys> given{};
    std::string_view rest = spec.substr(colon + 1);
    while (true) {
      const std::size_t comma = rest.find(',');
      const std::string_view item = Trim(rest.substr(0, comma));
      if (item.empty()) {
        in.Fail(signal + " has an empty item (a stray ',' or ':')");
      }
      const std::size_t equals = item.find('=');
      const std::string_view key =
          Trim(item.substr(0, std::min(equals, item.size())));
      if (equals == std::string_view::npos || key.empty()) {
        in.Fail("item '" + std::string(item) + "' of " + signal +
                " is not key=value");
      }
      std::size_t index = 0;
      while (index < KeyCount(*doc) && doc->keys[index].key != key) ++index;
      if (index == KeyCount(*doc)) {
        std::string msg = signal + " has no key '" + std::string(key) + "'";
        const std::string hint = Suggest(key, KeyNames(*doc));
        if (!hint.empty()) msg += " (did you mean '" + hint + "'?)";
        in.Fail(msg + "; its keys: " + Join(KeyNames(*doc)));
      }
      const KeyDoc& k = doc->keys[index];
      const std::string what = "key '" + std::string(key) + "' of " + signal;
      if (given[index]) in.Fail(what + " is given twice");
      given[index] = true;
      const std::string_view text = Trim(item.substr(equals + 1));
      if (k.kind == kList) {
        in.SetList(index, ParseList(in, k, what, text));
      } else {
        double value = 0;
        if (!ParseNumber(text, &value)) {
          in.Fail(what + " is '" + std::string(text) +
                  "', not a finite number");
        }
        if (!InRange(k, value)) {
          in.Fail(what + " is " + std::string(text) +
                  ", outside its allowed range " + RangeText(k) + " [" +
                  std::string(k.unit) + "]");
        }
        if (k.kind == kInt && value != std::floor(value)) {
          in.Fail(what + " is " + std::string(text) + ", not an integer");
        }
        in.Set(index, value);
      }
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
  }
  return doc->build(in);
}

// Offsets of the whole-word occurrences of word in s (bounded by
// whitespace or the ends of s). No signal name, key or number can be such
// a word, so "then" and "for" are unambiguous.
std::vector<std::size_t> FindWord(std::string_view s, std::string_view word) {
  const auto space = [](char c) {
    return std::isspace(static_cast<unsigned char>(c)) != 0;
  };
  std::vector<std::size_t> found;
  for (std::size_t pos = s.find(word); pos != std::string_view::npos;
       pos = s.find(word, pos + 1)) {
    const std::size_t end = pos + word.size();
    if ((pos == 0 || space(s[pos - 1])) && (end == s.size() || space(s[end]))) {
      found.push_back(pos);
    }
  }
  return found;
}

bool IsSequence(std::string_view spec) {
  return !FindWord(spec, "then").empty() || !FindWord(spec, "for").empty();
}

struct Segment {
  std::string_view text;  // the segment's own spec
  double length = 0;      // [s], when has_length
  bool has_length = false;
};

// Splits "SPEC for T then SPEC ..." into its segments; every segment but
// the last must have a length.
std::vector<Segment> SplitSequence(std::string_view spec) {
  const auto fail = [spec](const std::string& what) {
    throw InputError(Prefix(spec) + what);
  };
  std::vector<std::string_view> parts;
  std::size_t from = 0;
  for (std::size_t pos : FindWord(spec, "then")) {
    parts.push_back(spec.substr(from, pos - from));
    from = pos + 4;
  }
  parts.push_back(spec.substr(from));
  if (parts.size() > kMaxSegments) {
    fail("more than " + std::to_string(kMaxSegments) + " segments");
  }
  std::vector<Segment> segments;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const std::string name = "segment " + std::to_string(k + 1);
    const std::string_view part = Trim(parts[k]);
    if (part.empty()) fail(name + " is empty (a stray 'then')");
    const std::vector<std::size_t> fors = FindWord(part, "for");
    Segment seg;
    seg.text = part;
    if (fors.size() > 1) {
      fail(name + " '" + std::string(part) + "' has more than one 'for'");
    }
    if (fors.size() == 1) {
      seg.text = Trim(part.substr(0, fors[0]));
      const std::string_view length = Trim(part.substr(fors[0] + 3));
      if (seg.text.empty()) fail(name + " has no signal before 'for'");
      if (!ParseNumber(length, &seg.length) || !(seg.length > 0)) {
        fail(name + " '" + std::string(part) + "': the length after 'for' " +
             "is '" + std::string(length) + "', not a positive number of s");
      }
      seg.has_length = true;
    } else if (k + 1 < parts.size()) {
      fail(name + " '" + std::string(part) +
           "' needs 'for SECONDS' (only the last segment may run to the end "
           "of the run)");
    }
    segments.push_back(seg);
  }
  return segments;
}

std::unique_ptr<SpecSignal> ParseSequence(std::string_view spec,
                                          const SignalContext& context) {
  const auto fail = [spec](const std::string& what) {
    throw InputError(Prefix(spec) + what);
  };
  const double duration = context.duration;
  if (!(duration > 0) || !std::isfinite(duration)) {
    fail("the run duration must be positive and finite, got " +
         FormatNumber(duration) + " s");
  }
  const std::vector<Segment> segments = SplitSequence(spec);
  const std::size_t n = segments.size();
  std::vector<double> starts(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) {
    starts[k] = starts[k - 1] + segments[k - 1].length;
  }
  const double last_start = starts[n - 1];
  if (!(last_start < duration)) {
    fail("the segments before the last end at " + FormatNumber(last_start) +
         " s, not before the end of the run at " + FormatNumber(duration) +
         " s");
  }
  if (segments[n - 1].has_length) {
    const double total = last_start + segments[n - 1].length;
    if (std::abs(total - duration) > 1e-9 * duration) {
      fail("the segments last " + FormatNumber(total) +
           " s but the run lasts " + FormatNumber(duration) +
           " s (leave out the last 'for' to let the last segment run to the "
           "end)");
    }
  }

  // Each segment is parsed on its own clock and its breakpoints, bounds
  // and holds taken over at once, so that the budget of breakpoints and
  // work a spec has is shared by its segments and an over-long sequence
  // fails at the segment that exceeds it. local[k] are segment k's breaks
  // on its own clock (the last one's up to the end of the run, as a single
  // signal lists them), global[k] the same shifted by its start, with the
  // very arithmetic Value() uses.
  Budget budget;
  std::vector<std::shared_ptr<const SpecSignal>> parts;
  std::vector<std::vector<double>> local(n), global(n);
  std::vector<double> breaks;
  double min = kInf, max = -kInf;
  std::vector<TimeInterval> holds;
  double previous = context.previous_value;
  for (std::size_t k = 0; k < n; ++k) {
    const bool last = k + 1 == n;
    const double length = last ? duration - last_start : segments[k].length;
    SignalContext clock;
    clock.duration = length;
    clock.previous_value = previous;
    try {
      parts.push_back(ParseOne(segments[k].text, clock, &budget));
    } catch (const std::invalid_argument& e) {
      fail("segment " + std::to_string(k + 1) + ": " + e.what());
    }
    const SpecSignal& part = *parts.back();
    previous = part.LeftValue(length);
    for (double b = part.NextBreak(-kInf);
         std::isfinite(b) && (last ? b <= length : b < length);
         b = part.NextBreak(b)) {
      local[k].push_back(b);
      global[k].push_back(starts[k] + b);
    }
    if (k > 0) breaks.push_back(starts[k]);
    breaks.insert(breaks.end(), global[k].begin(), global[k].end());
    budget.breaks = kMaxBreaks - static_cast<double>(breaks.size());
    if (budget.breaks < 0) {
      fail("the segments would have more than " + FormatNumber(kMaxBreaks) +
           " breakpoints");
    }
    min = std::min(min, part.Min());
    max = std::max(max, part.Max());
    const double end = last ? kInf : starts[k + 1];
    for (const TimeInterval& h : part.holds()) {
      const double begin = std::max(starts[k], starts[k] + h.begin);
      const double finish = std::min(end, starts[k] + h.end);
      if (!(begin < finish)) continue;
      if (!holds.empty() && holds.back().end == begin) {
        holds.back().end = finish;
      } else {
        holds.push_back({begin, finish});
      }
    }
  }
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
  auto value = [parts = std::move(parts), starts = std::move(starts),
                local = std::move(local),
                global = std::move(global)](double t) {
    const auto after = std::upper_bound(starts.begin(), starts.end(), t);
    const std::size_t k =
        after == starts.begin()
            ? 0
            : static_cast<std::size_t>(after - starts.begin()) - 1;
    // t - starts[k] may round across one of the segment's breaks; clamping
    // it between the neighbouring breaks makes the value change exactly at
    // the global breakpoints.
    double tau = t - starts[k];
    const std::vector<double>& g = global[k];
    const auto i = static_cast<std::size_t>(
        std::upper_bound(g.begin(), g.end(), t) - g.begin());
    if (i > 0) tau = std::max(tau, local[k][i - 1]);
    if (i < g.size()) tau = std::min(tau, std::nextafter(local[k][i], -kInf));
    return parts[k]->Value(tau);
  };
  return std::make_unique<SpecSignal>(
      "sequence", FunctionSignal(std::move(value), std::move(breaks)), min, max,
      std::move(holds));
}

}  // namespace

std::unique_ptr<SpecSignal> ParseSignalSpec(std::string_view spec,
                                            const SignalContext& context) {
  spec = Trim(spec);
  if (IsSequence(spec)) return ParseSequence(spec, context);
  Budget budget;
  return ParseOne(spec, context, &budget);
}

std::optional<double> SignalSpecLength(std::string_view spec) {
  spec = Trim(spec);
  if (!IsSequence(spec)) return std::nullopt;
  const std::vector<Segment> segments = SplitSequence(spec);
  if (!segments.back().has_length) return std::nullopt;
  double total = 0;
  for (const Segment& s : segments) total += s.length;
  return total;
}

bool SpecSignal::InHold(double t) const {
  const auto it = std::upper_bound(
      holds_.begin(), holds_.end(), t,
      [](double v, const TimeInterval& h) { return v < h.end; });
  return it != holds_.end() && it->begin <= t;
}

std::string SignalSpecHelp() {
  constexpr std::size_t kWidth = 79;
  std::string out = Wrap(
      "Test signals: NAME or NAME:key=value,key=value,... for example "
      "sine:amplitude=1.5,frequency=2. Values are plain numbers in SI units; "
      "V|m is the unit of the signal itself (V for a coil voltage, m for a "
      "position reference, N for a load force) and a..b an integer from a "
      "to b. Keys not given take their defaults; times count from the start "
      "of the run, whose duration the chirp and the multisine use.",
      kWidth, "");
  out += "\n" + Wrap(
                    "Sequences: SPEC for SECONDS then SPEC for SECONDS then "
                    "SPEC, for example \"p2p:from=0.05,to=0.1 for 2 then "
                    "hold for 3 then aprbs:low=0.06,high=0.14\". Each segment "
                    "runs on its own clock from 0 over its own length; only "
                    "the last may leave out 'for' and then runs to the end of "
                    "the run. Keys that say 'in a sequence' default to the "
                    "value the previous segment ended with.",
                    kWidth, "");
  // Integer keys are shown as a..b, which is shorter than "[a, b], integer"
  // and leaves room for the meaning.
  const auto range = [](const KeyDoc& k) {
    return k.kind == kInt ? FormatNumber(k.min) + ".." + FormatNumber(k.max)
                          : RangeText(k);
  };
  // One column layout for all signals, so the blocks line up.
  std::size_t key_w = 3, default_w = 7, unit_w = 4, range_w = 5;
  for (const SignalDoc& doc : kSignalTable) {
    for (std::size_t i = 0; i < KeyCount(doc); ++i) {
      const KeyDoc& k = doc.keys[i];
      key_w = std::max(key_w, k.key.size());
      default_w = std::max(default_w, FormatNumber(k.default_value).size());
      unit_w = std::max(unit_w, k.unit.size());
      range_w = std::max(range_w, range(k).size());
    }
  }
  const auto row = [&](const std::string& key, const std::string& def,
                       const std::string& unit, const std::string& rng) {
    return "  " + Pad(key, key_w) + "  " + Pad(def, default_w) + "  " +
           Pad(unit, unit_w) + "  " + Pad(rng, range_w) + "  ";
  };
  const std::string hanging(row("", "", "", "").size(), ' ');
  for (const SignalDoc& doc : kSignalTable) {
    out += "\n" + Wrap(std::string(doc.name) + ": " + std::string(doc.summary),
                       kWidth, "");
    out += row("key", "default", "unit", "range") + "meaning\n";
    for (std::size_t i = 0; i < KeyCount(doc); ++i) {
      const KeyDoc& k = doc.keys[i];
      // The meaning wraps under itself; the first line replaces the
      // indent by the columns.
      const std::string meaning = Wrap(k.meaning, kWidth, hanging);
      out += row(std::string(k.key), FormatNumber(k.default_value),
                 std::string(k.unit), range(k)) +
             (meaning.empty() ? "\n" : meaning.substr(hanging.size()));
    }
  }
  return out;
}

}  // namespace hsd
