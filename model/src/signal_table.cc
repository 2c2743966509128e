// The one table of test signals: their names, shapes, builders and keys,
// and the lookups over it.
#include <string>
#include <string_view>
#include <vector>

#include "signal_spec_internal.h"

namespace hsd::internal::spec {

// The shapes of key the table repeats, so that a row says only what is
// its own.

// Any value of the signal itself [V|m].
constexpr KeyDoc Level(std::string_view key, double default_value,
                       std::string_view meaning) {
  return {key, "V|m", default_value, -kInf, kNo, kInf, kNo, kReal, meaning};
}
// A number >= 0.
constexpr KeyDoc NonNegative(std::string_view key, std::string_view unit,
                             double default_value, std::string_view meaning) {
  return {key, unit, default_value, 0, kIn, kInf, kNo, kReal, meaning};
}
// A number > 0.
constexpr KeyDoc Positive(std::string_view key, std::string_view unit,
                          double default_value, std::string_view meaning) {
  return {key, unit, default_value, 0, kEx, kInf, kNo, kReal, meaning};
}
// A whole number in [min, max], without unit.
constexpr KeyDoc Integer(std::string_view key, double default_value, double min,
                         double max, std::string_view meaning) {
  return {key, "-", default_value, min, kIn, max, kIn, kInt, meaning};
}
// Keys several signals share word for word.
constexpr KeyDoc kPeakAmplitude =
    Level("amplitude", 1, "peak deviation from offset");
constexpr KeyDoc kMeanOffset = Level("offset", 0, "mean value");

// The one table of test signals: name, shape, builder, and per key its
// unit, default, allowed range (min, min kind, max, max kind), whether it
// must be an integer, and its meaning. "V|m" is the unit of the signal
// itself: V for a coil voltage, m for a position reference. Parsing, range
// checks and the help text all read this table.
const std::array<SignalDoc, 12> kSignalTable = {{
    {"constant",
     "value at every t",
     &BuildConstant,
     {{Level("value", 0, "the value")}}},
    {"step",
     "offset before start, offset + amplitude from start on",
     &BuildStep,
     {{Level("amplitude", 1, "height of the step (< 0 steps down)"),
       NonNegative("start", "s", 0, "time of the step (a breakpoint)"),
       Level("offset", 0, "value before the step")}}},
    {"sine",
     "offset + amplitude sin(2 pi frequency (t - start) + phase) from start "
     "on, offset before",
     &BuildSine,
     {{kPeakAmplitude,
       NonNegative("frequency", "Hz", 1, "frequency"),
       {"phase", "rad", 0, -kInf, kNo, kInf, kNo, kReal, "phase at start"},
       kMeanOffset,
       NonNegative("start", "s", 0, "time the sine starts (a breakpoint)")}}},
    {"square",
     "from start on offset + amplitude in the first half of each period and "
     "offset - amplitude in the second, offset before; every edge is a "
     "breakpoint",
     &BuildSquare,
     {{Level("amplitude", 1, "deviation from offset"),
       Positive("frequency", "Hz", 1, "frequency"), kMeanOffset,
       NonNegative("start", "s", 0, "time of the first (rising) edge")}}},
    {"chirp",
     "offset + amplitude sin(phi(t)) from start on, offset before; the "
     "frequency phi'(t) / (2 pi) sweeps linearly from f0 at start to f1 at "
     "the end of the run",
     &BuildChirp,
     {{kPeakAmplitude, NonNegative("f0", "Hz", 0.5, "frequency at start"),
       NonNegative("f1", "Hz", 20, "frequency at the end of the run"),
       kMeanOffset,
       NonNegative("start", "s", 0,
                   "time the sweep starts (before the end of the run)")}}},
    {"multisine",
     "offset + the sum of count equal sines from f_min to f_max, scaled so "
     "that the peak of |value - offset| over the run is amplitude",
     &BuildMultisine,
     {{NonNegative("amplitude", "V|m", 1, "peak deviation from offset"),
       Positive("f_min", "Hz", 0.2, "lowest frequency"),
       Positive("f_max", "Hz", 20, "highest frequency (above f_min)"),
       Integer("count", 12, 1, 1000, "number of sines"),
       Integer("log", 1, 0, 1, "1: log-spaced frequencies, 0: linear"),
       Integer("seed", 0, 0, 4294967295.0,
               "0: Schroeder phases, n: random phases seeded with n"),
       kMeanOffset,
       {"crest", "-", kInf, 1, kEx, kInf, kNo, kReal,
        "largest crest factor (peak / rms over the run): random phases are "
        "drawn again, up to 100 times, until it is met"}}}},
    {"ramp",
     "sawtooth: from start on rises linearly from offset to offset + "
     "amplitude over each period, then jumps back to offset (a breakpoint); "
     "offset before start",
     &BuildRamp,
     {{Level("amplitude", 1, "rise over each period"),
       Positive("period", "s", 1, "length of each ramp"),
       Level("offset", 0, "value at the start of each ramp"),
       NonNegative("start", "s", 0, "time the first ramp starts")}}},
    {"triangle",
     "from start on, like a sine: offset, up to offset + amplitude after a "
     "quarter period, down to offset - amplitude, back to offset at the end "
     "of the period; offset before start",
     &BuildTriangle,
     {{kPeakAmplitude, Positive("period", "s", 1, "period"), kMeanOffset,
       NonNegative("start", "s", 0, "time the triangle starts")}}},
    {"steps",
     "levels[k] from times[k] until the next time, initial before the "
     "first; every time is a breakpoint",
     &BuildSteps,
     {{{"times", "s", 0, 0, kIn, kInf, kNo, kList,
        "step times, increasing, e.g. 0;1.5;3"},
       {"levels", "V|m", 0, -kInf, kNo, kInf, kNo, kList,
        "value from each time on, as many as times"},
       Level("initial", 0,
             "value before the first time (in a sequence: where the previous "
             "segment ended)")}}},
    {"p2p",
     "point-to-point move: from until start, then a rest-to-rest "
     "polynomial to to over move_time, then to; start and the end of the "
     "move are breakpoints",
     &BuildP2p,
     {{Level("from", 0,
             "start value (in a sequence: where the previous segment ended)"),
       Level("to", 1, "end value"),
       NonNegative("start", "s", 0, "time the move starts"),
       Positive("move_time", "s", 1, "length of the move"),
       Integer(
           "order", 5, 3, 7,
           "3, 5 or 7: velocity, also acceleration, also jerk continuous")}}},
    {"aprbs",
     "amplitude-modulated random steps: from t = 0 a new level, uniform in "
     "[low, high], every hold time, uniform in [hold_min, hold_max]; each "
     "change takes rise seconds (a quintic blend, 0: a jump); before the "
     "first level midway between low and high (in a sequence: where the "
     "previous segment ended)",
     &BuildAprbs,
     {{Level("low", -1, "lowest level"),
       Level("high", 1, "highest level (above low)"),
       Positive("hold_min", "s", 0.2, "shortest hold"),
       Positive("hold_max", "s", 1, "longest hold (at least hold_min)"),
       NonNegative("rise", "s", 0, "length of each change (at most hold_min)"),
       Integer("seed", 1, 0, 4294967295.0,
               "seed of the levels and hold times")}}},
    {"hold",
     "value at every t, and the whole signal is a hold: a closed loop "
     "closes the valve (u = 0) and stops controlling, so the oil alone "
     "holds the piston and leakage shows",
     &BuildHold,
     {{Level("value", 0,
             "the held value (in a sequence: where the previous segment "
             "ended)")}}},
}};

std::size_t KeyCount(const SignalDoc& doc) {
  std::size_t n = 0;
  while (n < kMaxKeys && !doc.keys[n].key.empty()) ++n;
  return n;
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

}  // namespace hsd::internal::spec
