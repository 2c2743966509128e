// The builders of the simple test signals: constant, step, sine, square,
// chirp, ramp, triangle, hold, p2p, aprbs and steps (the multisine is in
// signal_multisine.cc). Each turns the parsed keys of one spec into a
// SpecSignal with its breakpoints and bounds.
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

// Uniform in [0, 1) from the top 53 bits of one engine output: the engine
// is fixed by the standard, std::uniform_real_distribution is not.
double Uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1p-53;
}

}  // namespace

std::unique_ptr<SpecSignal> BuildConstant(const BuildInput& in) {
  const double value = in["value"];
  return MakeSignal(
      in, [value](double) { return value; }, {}, value, value);
}

std::unique_ptr<SpecSignal> BuildStep(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double start = in["start"];
  const double offset = in["offset"];
  return MakeSignal(
      in, [=](double t) { return t >= start ? offset + amplitude : offset; },
      {start}, std::min(offset, offset + amplitude),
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
  return MakeSignal(
      in,
      [=](double t) {
        if (t < start) return offset;
        return offset + amplitude * std::sin(omega * (t - start) + phase);
      },
      {start}, offset - std::abs(amplitude), offset + std::abs(amplitude));
}

std::unique_ptr<SpecSignal> BuildSquare(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double offset = in["offset"];
  const Lattice edges{in["start"], 0.0, 0.5 / in["frequency"]};
  return MakeSignal(
      in,
      [=](double t) {
        const double k = edges.Index(t);
        if (k < 0) return offset;
        return std::fmod(k, 2.0) == 0 ? offset + amplitude : offset - amplitude;
      },
      edges.Breaks(in), offset - std::abs(amplitude),
      offset + std::abs(amplitude));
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
  return MakeSignal(
      in,
      [=](double t) {
        const double tau = t - start;
        if (tau < 0) return offset;
        const double cycles =
            tau <= sweep ? f0 * tau + 0.5 * (f1 - f0) * tau * tau / sweep
                         : 0.5 * (f0 + f1) * sweep + f1 * (tau - sweep);
        return offset + amplitude * std::sin(kTwoPi * cycles);
      },
      {start}, offset - std::abs(amplitude), offset + std::abs(amplitude));
}

std::unique_ptr<SpecSignal> BuildRamp(const BuildInput& in) {
  const double amplitude = in["amplitude"];
  const double period = in["period"];
  const double offset = in["offset"];
  // Each At(k) is a jump back to offset (At(0) = start only a kink).
  const Lattice jumps{in["start"], 0.0, period};
  return MakeSignal(
      in,
      [=](double t) {
        const double k = jumps.Index(t);
        if (k < 0) return offset;
        // Rounding may put (t - At(k)) / period a hair above 1.
        const double fraction =
            std::clamp((t - jumps.At(k)) / period, 0.0, 1.0);
        return offset + amplitude * fraction;
      },
      jumps.Breaks(in), std::min(offset, offset + amplitude),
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
  return MakeSignal(
      in,
      [=](double t) {
        if (t < start) return offset;
        const double cycles = (t - start) / period;
        const double p = cycles - std::floor(cycles);  // in [0, 1)
        const double shape =
            p < 0.25 ? 4 * p : (p < 0.75 ? 2 - 4 * p : 4 * p - 4);
        return offset + amplitude * shape;
      },
      std::move(breaks), offset - std::abs(amplitude),
      offset + std::abs(amplitude));
}

std::unique_ptr<SpecSignal> BuildHold(const BuildInput& in) {
  const double value = in.OrPrevious("value");
  return MakeSignal(in, [value](double) { return value; }, {}, value, value,
                    {{-kInf, kInf}});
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
  return MakeSignal(
      in,
      [=](double t) {
        if (t <= start) return from;
        if (t >= start + move) return to;
        return from + (to - from) * RestToRest(order, (t - start) / move);
      },
      {start, start + move}, std::min(from, to), std::max(from, to));
}

std::unique_ptr<SpecSignal> BuildAprbs(const BuildInput& in) {
  const double low = in["low"];
  const double high = in["high"];
  const double hold_min = in["hold_min"];
  const double hold_max = in["hold_max"];
  const double rise = in["rise"];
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
  std::mt19937_64 rng(static_cast<std::uint64_t>(in["seed"]));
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
  return MakeSignal(
      in,
      [=](double t) {
        const auto k = static_cast<std::size_t>(
            std::upper_bound(times.begin(), times.end(), t) - times.begin());
        if (k == 0) return initial;
        const double to = levels[k - 1];
        const double tau = t - times[k - 1];
        if (!(rise > 0) || tau >= rise) return to;
        const double from = k == 1 ? initial : levels[k - 2];
        return from + (to - from) * RestToRest(5, tau / rise);
      },
      std::move(breaks), std::min(low, initial), std::max(high, initial));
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
  return MakeSignal(
      in,
      [=](double t) {
        const auto k = static_cast<std::size_t>(
            std::upper_bound(times.begin(), times.end(), t) - times.begin());
        return k == 0 ? initial : levels[k - 1];
      },
      times, lo, hi);
}

}  // namespace hsd::internal::spec
