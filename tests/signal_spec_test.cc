#include "hsd/model/signal_spec.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace hsd {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

std::unique_ptr<SpecSignal> Parse(const std::string& spec,
                                  double duration = 1.0) {
  SignalContext context;
  context.duration = duration;
  return ParseSignalSpec(spec, context);
}

// All breakpoints of a signal, walking NextBreak from before t = 0.
std::vector<double> Breaks(const Signal& s) {
  std::vector<double> breaks;
  for (double t = s.NextBreak(-1.0); std::isfinite(t); t = s.NextBreak(t)) {
    breaks.push_back(t);
  }
  return breaks;
}

// The what() of the std::invalid_argument that parsing spec throws, or
// "(no error)".
std::string Error(const std::string& spec, double duration = 1.0) {
  try {
    Parse(spec, duration);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

// The largest |value - offset| on the peak grid of signal_spec.h.
double GridPeak(const Signal& s, double offset, double duration, int n) {
  double peak = 0;
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * duration / static_cast<double>(n);
    peak = std::max(peak, std::abs(s.Value(t) - offset));
  }
  return peak;
}

TEST(SignalSpecTest, ConstantHasItsValueAndDefaultsToZero) {
  auto s = Parse("constant:value=2.5");
  EXPECT_EQ(s->name(), "constant");
  EXPECT_EQ(s->Value(0.0), 2.5);
  EXPECT_EQ(s->Value(7.0), 2.5);
  EXPECT_EQ(s->Peak(), 2.5);
  EXPECT_TRUE(Breaks(*s).empty());
  EXPECT_EQ(Parse("constant")->Value(0.3), 0.0);
}

TEST(SignalSpecTest, StepJumpsAtItsBreakpoint) {
  auto s = Parse("step:amplitude=2,start=0.1,offset=-0.5");
  EXPECT_EQ(s->Value(0.0), -0.5);
  EXPECT_EQ(s->Value(0.099), -0.5);
  EXPECT_EQ(s->Value(0.1), 1.5);
  EXPECT_EQ(s->LeftValue(0.1), -0.5);
  EXPECT_EQ(s->Value(5.0), 1.5);
  EXPECT_EQ(s->NextBreak(0.0), 0.1);
  EXPECT_EQ(s->NextBreak(0.1), kInf);
  EXPECT_EQ(s->Min(), -0.5);
  EXPECT_EQ(s->Max(), 1.5);
  EXPECT_EQ(s->Peak(), 1.5);
}

TEST(SignalSpecTest, StepDefaultsAndDownwardStep) {
  auto s = Parse("step");
  EXPECT_EQ(s->Value(0.0), 1.0);
  EXPECT_EQ(s->LeftValue(0.0), 0.0);
  auto down = Parse("step:amplitude=-3,offset=1");
  EXPECT_EQ(down->Value(1.0), -2.0);
  EXPECT_EQ(down->Min(), -2.0);
  EXPECT_EQ(down->Max(), 1.0);
  EXPECT_EQ(down->Peak(), 2.0);
}

TEST(SignalSpecTest, SineValues) {
  auto s = Parse(
      "sine:amplitude=1.5,frequency=2,phase=0.5,offset=0.25,"
      "start=0.1");
  EXPECT_EQ(s->Value(0.05), 0.25);
  EXPECT_NEAR(s->Value(0.1), 0.25 + 1.5 * std::sin(0.5), 1e-12);
  // A quarter period after start: sin(pi / 2 + phase) = cos(phase).
  EXPECT_NEAR(s->Value(0.225), 0.25 + 1.5 * std::cos(0.5), 1e-12);
  // Half a period after start.
  EXPECT_NEAR(s->Value(0.35), 0.25 - 1.5 * std::sin(0.5), 1e-12);
  // The value jumps at start since sin(phase) != 0.
  EXPECT_EQ(s->LeftValue(0.1), 0.25);
  EXPECT_EQ(Breaks(*s), std::vector<double>{0.1});
  EXPECT_EQ(s->Min(), -1.25);
  EXPECT_EQ(s->Max(), 1.75);
  EXPECT_EQ(s->Peak(), 1.75);
}

TEST(SignalSpecTest, SquareValuesAndEdgesAsBreakpoints) {
  auto s = Parse("square:amplitude=2,frequency=5,offset=1");
  EXPECT_EQ(s->Value(-0.01), 1.0);
  EXPECT_EQ(s->Value(0.05), 3.0);
  EXPECT_EQ(s->Value(0.15), -1.0);
  EXPECT_EQ(s->Value(0.25), 3.0);
  EXPECT_EQ(s->Value(0.95), -1.0);
  // Edges every half period, 0 to 1 s inclusive.
  const std::vector<double> breaks = Breaks(*s);
  ASSERT_EQ(breaks.size(), 11u);
  EXPECT_EQ(breaks.front(), 0.0);
  EXPECT_NEAR(breaks[3], 0.3, 1e-15);
  EXPECT_EQ(breaks.back(), 1.0);
  for (std::size_t k = 0; k < breaks.size(); ++k) {
    const double after = k % 2 == 0 ? 3.0 : -1.0;
    const double before = k == 0 ? 1.0 : (k % 2 == 0 ? -1.0 : 3.0);
    EXPECT_EQ(s->Value(breaks[k]), after) << "edge " << k;
    EXPECT_EQ(s->LeftValue(breaks[k]), before) << "edge " << k;
  }
  EXPECT_EQ(s->Peak(), 3.0);
}

TEST(SignalSpecTest, ChirpValues) {
  auto s = Parse("chirp:amplitude=2,f0=1,f1=3");
  EXPECT_EQ(s->Value(0.0), 0.0);
  // phase / (2 pi) = f0 t + (f1 - f0) t^2 / (2 T) = 0.25 + 0.0625.
  EXPECT_NEAR(s->Value(0.25), 2 * std::sin(2 * kPi * 0.3125), 1e-12);
  EXPECT_NEAR(s->Value(0.5), -2.0, 1e-12);  // 0.75 cycles
  // After the run the frequency stays at f1: 2 + 3 * 0.25 cycles.
  EXPECT_NEAR(s->Value(1.25), -2.0, 1e-12);

  auto late = Parse("chirp:f0=1,f1=3,start=0.5", 1.5);
  EXPECT_EQ(late->Value(0.4), 0.0);
  EXPECT_NEAR(late->Value(0.75), std::sin(2 * kPi * 0.3125), 1e-12);
  EXPECT_NEAR(late->Value(1.75), -1.0, 1e-12);
  EXPECT_EQ(Breaks(*late), std::vector<double>{0.5});
}

TEST(SignalSpecTest, ChirpInstantaneousFrequencyAtStartAndEnd) {
  // With a = 2, f0 = 1, f1 = 3, T = 1 the phase is 0 at t = 0 and 4 pi at
  // t = T, so there v = 0 and dv/dt = a * 2 pi f.
  auto s = Parse("chirp:amplitude=2,f0=1,f1=3");
  const double a = 2;
  const double h = 1e-7;
  const double f_start = (s->Value(h) - s->Value(0.0)) / (2 * kPi * a * h);
  const double f_end =
      (s->Value(1.0 + h) - s->Value(1.0 - h)) / (2 * kPi * a * 2 * h);
  EXPECT_NEAR(f_start, 1.0, 1e-5);
  EXPECT_NEAR(f_end, 3.0, 1e-5);
}

TEST(SignalSpecTest, RampIsASawtoothWithJumpsAsBreakpoints) {
  auto s = Parse("ramp:amplitude=2,period=0.5,offset=1,start=0.25");
  EXPECT_EQ(s->Value(0.1), 1.0);
  EXPECT_NEAR(s->Value(0.375), 1.5, 1e-12);
  EXPECT_EQ(s->Value(0.75), 1.0);
  EXPECT_NEAR(s->LeftValue(0.75), 3.0, 1e-12);
  EXPECT_NEAR(s->Value(0.875), 1.5, 1e-12);
  EXPECT_EQ(Breaks(*s), (std::vector<double>{0.25, 0.75}));
  EXPECT_EQ(s->Min(), 1.0);
  EXPECT_EQ(s->Max(), 3.0);
}

TEST(SignalSpecTest, TriangleValues) {
  auto s = Parse("triangle:amplitude=2,period=1,offset=0.5");
  EXPECT_EQ(s->Value(-0.5), 0.5);
  EXPECT_NEAR(s->Value(0.125), 1.5, 1e-12);
  EXPECT_NEAR(s->Value(0.25), 2.5, 1e-12);
  EXPECT_NEAR(s->Value(0.5), 0.5, 1e-12);
  EXPECT_NEAR(s->Value(0.75), -1.5, 1e-12);
  EXPECT_NEAR(s->Value(1.125), 1.5, 1e-12);
  // Kinks: start and the extremes within the run.
  EXPECT_EQ(Breaks(*s), (std::vector<double>{0.0, 0.25, 0.75}));
  EXPECT_EQ(s->Peak(), 2.5);
}

TEST(SignalSpecTest, MultisinePeakEqualsAmplitudeOnTheGrid) {
  // duration 1 s, f_max 20 Hz: ceil(64 * 20 * 1) < 4096, so n = 4096.
  for (const std::string spec :
       {"multisine:amplitude=2,f_min=0.2,f_max=20,count=12,seed=1",
        "multisine:amplitude=2,f_min=0.2,f_max=20,count=12",
        "multisine:amplitude=2,f_min=0.2,f_max=20,count=12,log=0,seed=3",
        "multisine:amplitude=2,f_min=1,f_max=20,count=1"}) {
    auto s = Parse(spec);
    EXPECT_NEAR(GridPeak(*s, 0.0, 1.0, 4096), 2.0, 2.0 * 1e-9) << spec;
    // The grid is fine enough that the true peak is barely above it.
    EXPECT_LT(GridPeak(*s, 0.0, 1.0, 40960), 2.0 * 1.002) << spec;
    EXPECT_EQ(s->Peak(), 2.0) << spec;
  }
}

TEST(SignalSpecTest, MultisineWithOffsetAndLongRun) {
  // duration 10 s: n = ceil(64 * 20 * 10) = 12800.
  auto s = Parse("multisine:amplitude=0.01,offset=0.1,seed=5", 10.0);
  EXPECT_NEAR(GridPeak(*s, 0.1, 10.0, 12800), 0.01, 0.01 * 1e-9);
  EXPECT_DOUBLE_EQ(s->Min(), 0.09);
  EXPECT_DOUBLE_EQ(s->Max(), 0.11);
  EXPECT_DOUBLE_EQ(s->Peak(), 0.11);  // amplitude + |offset|
}

TEST(SignalSpecTest, MultisineIsDeterministicForASeed) {
  const std::string spec = "multisine:f_min=0.5,f_max=10,count=8,seed=7";
  auto a = Parse(spec);
  auto b = Parse(spec);
  auto other = Parse("multisine:f_min=0.5,f_max=10,count=8,seed=8");
  int differing = 0;
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.01 * k;
    EXPECT_EQ(a->Value(t), b->Value(t)) << "t = " << t;
    if (a->Value(t) != other->Value(t)) ++differing;
  }
  EXPECT_GT(differing, 90);
  // Pins the phase derivation (the top 53 bits of each mt19937_64 output
  // times 2^-53 * 2 pi): a change there would change every seeded signal of
  // earlier runs. The values come from an independent Python
  // implementation of mt19937_64 and the peak grid.
  EXPECT_NEAR(a->Value(0.0), -0.44892570260353054, 1e-12);
  EXPECT_NEAR(a->Value(0.123), 0.1782981021162518, 1e-12);
}

// The multisine's defining formula, written out here independently of
// signal_spec.cc (which evaluates it from a table between grid points):
// offset + scale sum_k sin(omega_k t + phi_k), frequencies log- or
// linearly spaced, phases drawn from mt19937_64 (top 53 bits times 2^-53
// 2 pi) or Schroeder's, and scale = amplitude / the peak of the sum on the
// grid t_m = m T / n, n = max(4096, ceil(64 f_max T)).
struct ReferenceMultisine {
  std::vector<double> omega;
  std::vector<double> phase;
  double scale = 1;
  double offset = 0;

  double Sum(double t) const {
    double s = 0;
    for (std::size_t k = 0; k < omega.size(); ++k) {
      s += std::sin(omega[k] * t + phase[k]);
    }
    return s;
  }
  double operator()(double t) const { return offset + scale * Sum(t); }
};

ReferenceMultisine MakeReferenceMultisine(double amplitude, double offset,
                                          double f_min, double f_max, int count,
                                          bool log_spaced, std::uint64_t seed,
                                          double duration) {
  ReferenceMultisine r;
  r.offset = offset;
  std::mt19937_64 rng(seed);
  for (int k = 0; k < count; ++k) {
    const double x = count == 1 ? 0.0 : static_cast<double>(k) / (count - 1);
    r.omega.push_back(2 * kPi *
                      (log_spaced ? f_min * std::pow(f_max / f_min, x)
                                  : f_min + (f_max - f_min) * x));
    const int j = (k * (k + 1) / 2) % count;
    r.phase.push_back(seed != 0
                          ? static_cast<double>(rng() >> 11) * 0x1p-53 * 2 * kPi
                      : j == 0 ? 0.0
                               : 2 * kPi * (count - j) / count);
  }
  const double n = std::max(4096.0, std::ceil(64 * f_max * duration));
  double peak = 0;
  for (double m = 0; m <= n; m += 1) {
    peak = std::max(peak, std::abs(r.Sum(m * duration / n)));
  }
  r.scale = amplitude / peak;
  return r;
}

TEST(SignalSpecTest, MultisineMatchesItsDefiningFormula) {
  struct Case {
    std::string spec;
    double amplitude, offset, f_min, f_max;
    int count;
    bool log_spaced;
    std::uint64_t seed;
    double duration;
  };
  const std::vector<Case> cases = {
      // The open-loop benchmark's input.
      {"multisine:amplitude=1,f_min=0.5,f_max=10,count=10,seed=1", 1, 0, 0.5,
       10, 10, true, 1, 10},
      {"multisine:amplitude=2,f_min=0.2,f_max=20,count=12,log=0,seed=3", 2, 0,
       0.2, 20, 12, false, 3, 1},
      {"multisine:amplitude=0.5,offset=0.1,f_min=1,f_max=20,count=7", 0.5, 0.1,
       1, 20, 7, true, 0, 3},
      {"multisine:amplitude=1,f_min=1,f_max=20,count=1", 1, 0, 1, 20, 1, true,
       0, 1},
      // Long: arguments of thousands of radians.
      {"multisine:amplitude=1,f_min=0.1,f_max=2,count=4,seed=9", 1, 0, 0.1, 2,
       4, true, 9, 1000},
      // Too large a table (100 * 25601 pairs): the direct sum.
      {"multisine:amplitude=1,f_min=0.5,f_max=20,count=100,seed=2", 1, 0, 0.5,
       20, 100, true, 2, 20},
  };
  std::mt19937_64 rng(42);
  for (const Case& c : cases) {
    auto s = Parse(c.spec, c.duration);
    const ReferenceMultisine ref =
        MakeReferenceMultisine(c.amplitude, c.offset, c.f_min, c.f_max, c.count,
                               c.log_spaced, c.seed, c.duration);
    std::vector<double> times = {0.0, c.duration, -0.3, c.duration + 0.7,
                                 c.duration * (1 + 1e-9)};
    std::uniform_real_distribution<double> in_run(0.0, c.duration);
    for (int i = 0; i < 3000; ++i) times.push_back(in_run(rng));
    // Grid points (exactly the direct sum there) and midpoints between
    // them (farthest from the tabulated values).
    const double n = std::max(4096.0, std::ceil(64 * c.f_max * c.duration));
    for (double m : {0.0, 1.0, 17.0, n / 2, n - 1}) {
      times.push_back(m * c.duration / n);
      times.push_back((m + 0.5) * c.duration / n);
    }
    double worst = 0;
    for (const double t : times) {
      worst = std::max(worst, std::abs(s->Value(t) - ref(t)) / c.amplitude);
    }
    EXPECT_LT(worst, 1e-12) << c.spec;
  }
}

TEST(SignalSpecTest, WhitespaceAndSignsAreAllowed) {
  auto s = Parse("  sine : amplitude = +1.5 ,\tfrequency= 2 , offset =-1e-1 ");
  EXPECT_NEAR(s->Value(0.125), 1.5 - 0.1, 1e-12);
  EXPECT_EQ(Parse(" step ")->Value(0.0), 1.0);
}

TEST(SignalSpecTest, HelpListsEverySignalAndKey) {
  const std::string help = SignalSpecHelp();
  for (const char* word :
       {"constant:",  "step:",   "sine:",      "square:",   "chirp:",
        "multisine:", "ramp:",   "triangle:",  "amplitude", "frequency",
        "phase",      "offset",  "start",      "f0",        "f1",
        "f_min",      "f_max",   "count",      "log",       "seed",
        "period",     "value",   "Hz",         "rad",       "V|m",
        "steps:",     "p2p:",    "aprbs:",     "hold:",     "times",
        "levels",     "initial", "from",       "to",        "move_time",
        "order",      "low",     "high",       "hold_min",  "hold_max",
        "rise",       "crest",   "Sequences:", " for ",     " then "}) {
    EXPECT_NE(help.find(word), std::string::npos) << word;
  }
  EXPECT_NE(help.find("\n  count      12       -     1..1000        number "
                      "of sines\n"),
            std::string::npos)
      << help;
  // Fits an 80-column terminal.
  std::size_t line_start = 0;
  while (line_start < help.size()) {
    const std::size_t end = help.find('\n', line_start);
    ASSERT_NE(end, std::string::npos) << "help does not end in a newline";
    EXPECT_LE(end - line_start, 79u) << help.substr(line_start, end);
    line_start = end + 1;
  }
}

TEST(SignalSpecErrorTest, UnknownSignal) {
  const std::string known =
      "; known signals: constant, step, sine, square, chirp, multisine, "
      "ramp, triangle, steps, p2p, aprbs, hold";
  EXPECT_EQ(Error("sin:amplitude=1"),
            "signal spec 'sin:amplitude=1': unknown signal 'sin' (did you "
            "mean 'sine'?)" +
                known);
  EXPECT_EQ(Error("stpe"),
            "signal spec 'stpe': unknown signal 'stpe' (did you mean "
            "'step'?)" +
                known);
  EXPECT_EQ(Error("Sine"),
            "signal spec 'Sine': unknown signal 'Sine' (did you mean "
            "'sine'?)" +
                known);
  EXPECT_EQ(Error("wobble"),
            "signal spec 'wobble': unknown signal 'wobble'" + known);
  EXPECT_EQ(Error(":amplitude=1"),
            "signal spec ':amplitude=1': no signal name" + known);
  EXPECT_EQ(Error(""), "signal spec '': no signal name" + known);
}

TEST(SignalSpecErrorTest, UnknownKey) {
  EXPECT_EQ(Error("sine:amp=1"),
            "signal spec 'sine:amp=1': signal 'sine' has no key 'amp' (did "
            "you mean 'amplitude'?); its keys: amplitude, frequency, phase, "
            "offset, start");
  EXPECT_EQ(Error("multisine:fmax=10"),
            "signal spec 'multisine:fmax=10': signal 'multisine' has no key "
            "'fmax' (did you mean 'f_max'?); its keys: amplitude, f_min, "
            "f_max, count, log, seed, offset, crest");
  EXPECT_EQ(Error("step:colour=1"),
            "signal spec 'step:colour=1': signal 'step' has no key 'colour'; "
            "its keys: amplitude, start, offset");
  EXPECT_EQ(Error("constant:frequency=1"),
            "signal spec 'constant:frequency=1': signal 'constant' has no key "
            "'frequency'; its keys: value");
}

TEST(SignalSpecErrorTest, MalformedItems) {
  EXPECT_EQ(Error("sine:amplitude"),
            "signal spec 'sine:amplitude': item 'amplitude' of signal 'sine' "
            "is not key=value");
  EXPECT_EQ(Error("sine:=1"),
            "signal spec 'sine:=1': item '=1' of signal 'sine' is not "
            "key=value");
  EXPECT_EQ(Error("sine:amplitude=1,"),
            "signal spec 'sine:amplitude=1,': signal 'sine' has an empty item "
            "(a stray ',' or ':')");
  EXPECT_EQ(Error("sine:"),
            "signal spec 'sine:': signal 'sine' has an empty item (a stray ',' "
            "or ':')");
}

TEST(SignalSpecErrorTest, KeyGivenTwice) {
  EXPECT_EQ(Error("sine:amplitude=1, amplitude=2"),
            "signal spec 'sine:amplitude=1, amplitude=2': key 'amplitude' of "
            "signal 'sine' is given twice");
}

TEST(SignalSpecErrorTest, ValueNotAFiniteNumber) {
  EXPECT_EQ(Error("sine:frequency=fast"),
            "signal spec 'sine:frequency=fast': key 'frequency' of signal "
            "'sine' is 'fast', not a finite number");
  EXPECT_EQ(Error("sine:frequency="),
            "signal spec 'sine:frequency=': key 'frequency' of signal 'sine' "
            "is '', not a finite number");
  for (const std::string value :
       {"inf", "nan", "1e999", "1.5.2", "2Hz", "0x10", "++1", "1,5"}) {
    const std::string spec = "step:amplitude=" + value;
    const std::string error = Error(spec);
    // "1,5" splits into "amplitude=1" and the item "5".
    if (value == "1,5") {
      EXPECT_EQ(error, "signal spec '" + spec +
                           "': item '5' of signal 'step' is not key=value");
    } else {
      EXPECT_EQ(error, "signal spec '" + spec +
                           "': key 'amplitude' of signal 'step' is '" + value +
                           "', not a finite number");
    }
  }
}

TEST(SignalSpecErrorTest, ValueOutsideItsRange) {
  EXPECT_EQ(Error("sine:frequency=-1"),
            "signal spec 'sine:frequency=-1': key 'frequency' of signal "
            "'sine' is -1, outside its allowed range [0, inf) [Hz]");
  EXPECT_EQ(Error("square:frequency=0"),
            "signal spec 'square:frequency=0': key 'frequency' of signal "
            "'square' is 0, outside its allowed range (0, inf) [Hz]");
  EXPECT_EQ(Error("multisine:count=0"),
            "signal spec 'multisine:count=0': key 'count' of signal "
            "'multisine' is 0, outside its allowed range [1, 1000] [-]");
  EXPECT_EQ(Error("multisine:amplitude=-1"),
            "signal spec 'multisine:amplitude=-1': key 'amplitude' of signal "
            "'multisine' is -1, outside its allowed range [0, inf) [V|m]");
  EXPECT_EQ(Error("step:start=-0.5"),
            "signal spec 'step:start=-0.5': key 'start' of signal 'step' is "
            "-0.5, outside its allowed range [0, inf) [s]");
  EXPECT_EQ(Error("ramp:period=0"),
            "signal spec 'ramp:period=0': key 'period' of signal 'ramp' is 0, "
            "outside its allowed range (0, inf) [s]");
  EXPECT_EQ(Error("multisine:count=2.5"),
            "signal spec 'multisine:count=2.5': key 'count' of signal "
            "'multisine' is 2.5, not an integer");
  EXPECT_EQ(Error("multisine:log=2"),
            "signal spec 'multisine:log=2': key 'log' of signal 'multisine' "
            "is 2, outside its allowed range [0, 1] [-]");
}

TEST(SignalSpecErrorTest, InconsistentKeys) {
  EXPECT_EQ(Error("multisine:f_min=20,f_max=10"),
            "signal spec 'multisine:f_min=20,f_max=10': signal 'multisine' "
            "needs f_min < f_max, got f_min = 20 Hz and f_max = 10 Hz");
  EXPECT_EQ(Error("multisine:f_min=20"),
            "signal spec 'multisine:f_min=20': signal 'multisine' needs "
            "f_min < f_max, got f_min = 20 Hz and f_max = 20 Hz");
  EXPECT_EQ(Error("chirp:start=1"),
            "signal spec 'chirp:start=1': signal 'chirp' needs start < "
            "duration, got start = 1 s and duration = 1 s");
}

TEST(SignalSpecErrorTest, BadContextAndTooMuchWork) {
  EXPECT_EQ(Error("sine", 0.0),
            "signal spec 'sine': the run duration must be positive and "
            "finite, got 0 s");
  EXPECT_EQ(Error("sine", kInf),
            "signal spec 'sine': the run duration must be positive and "
            "finite, got inf s");
  // 2^23 Hz: edges every 2^-24 s, exactly 2^24 + 1 of them in [0, 1].
  EXPECT_EQ(Error("square:frequency=8388608"),
            "signal spec 'square:frequency=8388608': signal 'square' would "
            "have 16777217 breakpoints up to the run duration of 1 s (at "
            "most 10000000)");
  EXPECT_EQ(Error("multisine:count=1000,f_max=1000", 10.0),
            "signal spec 'multisine:count=1000,f_max=1000': signal "
            "'multisine' needs 640001000 sine evaluations to find its peak "
            "over the run duration of 10 s (at most 134217728); lower count, "
            "f_max or the duration");
}

// peak / rms of a signal on the grid t_k = k duration / n, k = 0..n.
double GridCrest(const Signal& s, double duration, int n) {
  double peak = 0, square_sum = 0;
  for (int k = 0; k <= n; ++k) {
    const double v =
        s.Value(static_cast<double>(k) * duration / static_cast<double>(n));
    peak = std::max(peak, std::abs(v));
    square_sum += v * v;
  }
  return peak / std::sqrt(square_sum / (n + 1));
}

TEST(SignalSpecTest, MultisineRedrawsPhasesForItsCrestFactor) {
  // duration 1 s, f_max 10 Hz: the grid has n = 4096 intervals.
  const std::string spec = "multisine:f_min=0.5,f_max=10,count=16,seed=7";
  auto first = Parse(spec);
  auto limited = Parse(spec + ",crest=2.6");
  // The first draw misses the limit, so the limited signal is a redraw.
  EXPECT_GT(GridCrest(*first, 1.0, 4096), 2.6);
  EXPECT_LE(GridCrest(*limited, 1.0, 4096), 2.6 * (1 + 1e-12));
  EXPECT_NEAR(GridPeak(*limited, 0.0, 1.0, 4096), 1.0, 1e-9);
  // A limit the first draw meets keeps the signal of the spec without it.
  auto loose = Parse(spec + ",crest=100");
  for (double t : {0.0, 0.123, 0.77}) {
    EXPECT_EQ(loose->Value(t), first->Value(t)) << t;
  }
}

TEST(SignalSpecTest, StepsHoldEachLevelFromItsTime) {
  auto s = Parse("steps:times=0.5;1;2,levels=0.05;0.1;0.08,initial=0.02", 3.0);
  EXPECT_EQ(s->name(), "steps");
  EXPECT_EQ(s->Value(0.0), 0.02);
  EXPECT_EQ(s->Value(0.4999), 0.02);
  EXPECT_EQ(s->Value(0.5), 0.05);
  EXPECT_EQ(s->LeftValue(1.0), 0.05);
  EXPECT_EQ(s->Value(1.0), 0.1);
  EXPECT_EQ(s->Value(2.5), 0.08);
  EXPECT_EQ(s->Value(100.0), 0.08);
  EXPECT_EQ(Breaks(*s), (std::vector<double>{0.5, 1.0, 2.0}));
  EXPECT_EQ(s->Min(), 0.02);
  EXPECT_EQ(s->Max(), 0.1);
  // From t = 0 on, the initial value never shows and does not widen the
  // bounds.
  auto from_zero = Parse("steps:times=0;1,levels=0.05;0.1");
  EXPECT_EQ(from_zero->Min(), 0.05);
  EXPECT_EQ(from_zero->Value(0.0), 0.05);
  EXPECT_TRUE(s->holds().empty());
}

TEST(SignalSpecTest, P2pIsARestToRestPolynomial) {
  // At a quarter of the move, s(1/4) = 3/16 - 2/64 = 0.15625 (cubic),
  // 10/64 - 15/256 + 6/1024 = 0.103515625 (quintic) and 35/256 - 84/1024 +
  // 70/4096 - 20/16384 = 0.070556640625 (7th order); s'(1/2) = 1.5, 1.875
  // and 2.1875.
  struct Case {
    int order;
    double quarter;
    double mid_slope;
  };
  for (const Case c : {Case{3, 0.15625, 1.5}, Case{5, 0.103515625, 1.875},
                       Case{7, 0.070556640625, 2.1875}}) {
    auto s = Parse("p2p:from=0.05,to=0.15,start=1,move_time=2,order=" +
                       std::to_string(c.order),
                   4.0);
    SCOPED_TRACE(c.order);
    EXPECT_EQ(s->Value(0.5), 0.05);
    EXPECT_EQ(s->Value(1.0), 0.05);
    EXPECT_NEAR(s->Value(1.5), 0.05 + 0.1 * c.quarter, 1e-15);
    EXPECT_NEAR(s->Value(2.0), 0.10, 1e-15);
    EXPECT_NEAR(s->Value(2.5), 0.15 - 0.1 * c.quarter, 1e-15);
    EXPECT_EQ(s->Value(3.0), 0.15);
    EXPECT_EQ(s->Value(9.0), 0.15);
    // At rest at both ends (the cubic's slope 6 tau (1 - tau) is 3e-8 m/s
    // a micro-step in), full speed in the middle: central differences with
    // h = 1e-6 s are good to about 1e-9 m/s here.
    const double h = 1e-6;
    EXPECT_LT((s->Value(1.0 + h) - s->Value(1.0)) / h, 1e-7);
    EXPECT_LT((s->Value(3.0) - s->Value(3.0 - h)) / h, 1e-7);
    EXPECT_NEAR((s->Value(2.0 + h) - s->Value(2.0 - h)) / (2 * h),
                c.mid_slope * 0.1 / 2, 1e-8);
    EXPECT_EQ(Breaks(*s), (std::vector<double>{1.0, 3.0}));
    EXPECT_EQ(s->Min(), 0.05);
    EXPECT_EQ(s->Max(), 0.15);
  }
  auto down = Parse("p2p:from=0.15,to=0.05");
  EXPECT_EQ(down->Min(), 0.05);
  EXPECT_EQ(down->Max(), 0.15);
  EXPECT_NEAR(down->Value(0.5), 0.1, 1e-15);
}

TEST(SignalSpecTest, AprbsLevelsAndHoldTimesStayInTheirRanges) {
  auto s =
      Parse("aprbs:low=0.05,high=0.15,hold_min=0.2,hold_max=0.6,seed=3", 30.0);
  const std::vector<double> b = Breaks(*s);
  // At least 30 s / 0.6 s switches, each at a breakpoint.
  ASSERT_GE(b.size(), 50u);
  EXPECT_EQ(b.front(), 0.0);
  EXPECT_EQ(s->LeftValue(0.0), 0.1);  // midway before the first level
  double lowest = 1, highest = 0;
  for (std::size_t k = 0; k + 1 < b.size(); ++k) {
    const double level = s->Value(b[k]);
    EXPECT_GE(level, 0.05);
    EXPECT_LT(level, 0.15);
    EXPECT_EQ(s->Value(0.5 * (b[k] + b[k + 1])), level);
    EXPECT_EQ(s->LeftValue(b[k + 1]), level);
    const double hold = b[k + 1] - b[k];
    EXPECT_GE(hold, 0.2 - 1e-12);
    EXPECT_LE(hold, 0.6 + 1e-12);
    lowest = std::min(lowest, level);
    highest = std::max(highest, level);
  }
  // Over 50 uniform levels the extremes come within 5 % of the range of
  // the ends, failing with probability 2 * 0.95^50 = 15 %... for an
  // unlucky seed; seed 3 is fixed, so this pins that the levels spread.
  EXPECT_LT(lowest, 0.06);
  EXPECT_GT(highest, 0.14);
  EXPECT_EQ(s->Min(), 0.05);
  EXPECT_EQ(s->Max(), 0.15);
  // The first level and hold time are the engine's first two outputs,
  // mapped by their top 53 bits.
  std::mt19937_64 rng(3);
  const double u0 = static_cast<double>(rng() >> 11) * 0x1p-53;
  const double u1 = static_cast<double>(rng() >> 11) * 0x1p-53;
  EXPECT_EQ(s->Value(0.0), 0.05 + (0.15 - 0.05) * u0);
  EXPECT_EQ(b[1], 0.0 + (0.2 + (0.6 - 0.2) * u1));
  // Another seed, other levels; the same seed, the same signal.
  auto again =
      Parse("aprbs:low=0.05,high=0.15,hold_min=0.2,hold_max=0.6,seed=3", 30.0);
  auto other =
      Parse("aprbs:low=0.05,high=0.15,hold_min=0.2,hold_max=0.6,seed=4", 30.0);
  EXPECT_EQ(Breaks(*again), b);
  EXPECT_NE(other->Value(0.0), s->Value(0.0));
}

TEST(SignalSpecTest, AprbsRiseBlendsWithoutJumps) {
  auto s =
      Parse("aprbs:low=0,high=1,hold_min=0.5,hold_max=1,rise=0.2,seed=4", 10.0);
  const std::vector<double> b = Breaks(*s);
  ASSERT_GE(b.size(), 20u);
  EXPECT_EQ(b[0], 0.0);
  EXPECT_EQ(b[1], 0.2);
  for (double t : b) {
    EXPECT_NEAR(s->Value(t), s->LeftValue(t), 1e-12) << t;
  }
  // Halfway through the first change, halfway from the midpoint 0.5 to
  // the first level (the quintic blend is 1/2 at 1/2).
  const double level0 = s->Value(0.3);
  EXPECT_NEAR(s->Value(0.1), 0.5 + 0.5 * (level0 - 0.5), 1e-15);
}

TEST(SignalSpecTest, HoldIsAHoldEverywhere) {
  auto s = Parse("hold:value=0.07");
  EXPECT_EQ(s->Value(0.3), 0.07);
  EXPECT_TRUE(s->InHold(0.0));
  EXPECT_TRUE(s->InHold(1e6));
  EXPECT_EQ(s->holds().size(), 1u);
  EXPECT_FALSE(Parse("constant:value=0.07")->InHold(0.0));
}

TEST(SignalSequenceTest, SegmentsRunOnTheirOwnClocks) {
  auto s = Parse(
      "step:amplitude=1,start=0.5 for 1 then sine:amplitude=2,frequency=1 "
      "for 2 then constant:value=7",
      4.0);
  EXPECT_EQ(s->name(), "sequence");
  EXPECT_EQ(s->Value(0.25), 0.0);
  EXPECT_EQ(s->Value(0.75), 1.0);
  EXPECT_EQ(s->LeftValue(1.0), 1.0);
  EXPECT_EQ(s->Value(1.0), 0.0);
  EXPECT_NEAR(s->Value(1.25), 2.0, 1e-12);  // a quarter period in
  EXPECT_NEAR(s->Value(2.75), -2.0, 1e-12);
  EXPECT_EQ(s->Value(3.0), 7.0);
  EXPECT_EQ(s->Value(100.0), 7.0);
  // The step, the boundaries (the sine's start is its boundary).
  EXPECT_EQ(Breaks(*s), (std::vector<double>{0.5, 1.0, 3.0}));
  EXPECT_EQ(s->Min(), -2.0);
  EXPECT_EQ(s->Max(), 7.0);
  EXPECT_TRUE(s->holds().empty());
  // A chirp sweeps over its own segment: 1 s here, as in ChirpValues.
  auto chirp = Parse("constant for 1 then chirp:f0=1,f1=3", 2.0);
  EXPECT_NEAR(chirp->Value(1.25), std::sin(2 * kPi * 0.3125), 1e-12);
}

TEST(SignalSequenceTest, HoldsAndContinuingSegments) {
  auto s = Parse(
      "p2p:from=0.05,to=0.1,move_time=0.5 for 1 then hold for 2 then "
      "hold:value=0.09 for 1 then p2p:to=0.05 for 1 then "
      "aprbs:low=0.06,high=0.08",
      6.0);
  EXPECT_EQ(s->Value(1.5), 0.1);   // held where the move ended
  EXPECT_EQ(s->Value(3.5), 0.09);  // given
  EXPECT_EQ(s->Value(4.0), 0.09);  // the second move starts there
  EXPECT_NEAR(s->Value(4.5), 0.07, 1e-15);
  ASSERT_EQ(s->holds().size(), 1u);  // the two holds merge
  EXPECT_EQ(s->holds()[0].begin, 1.0);
  EXPECT_EQ(s->holds()[0].end, 4.0);
  EXPECT_FALSE(s->InHold(0.999));
  EXPECT_TRUE(s->InHold(1.0));
  EXPECT_TRUE(s->InHold(3.999));
  EXPECT_FALSE(s->InHold(4.0));
  // The aprbs starts from the left limit of the move's end, 0.05 to
  // rounding.
  EXPECT_NEAR(s->Min(), 0.05, 1e-15);
  EXPECT_EQ(s->Max(), 0.1);
}

TEST(SignalSequenceTest, ValuesChangeExactlyAtShiftedBreakpoints) {
  // Boundaries at 0.1 and 0.1 + 0.2 = 0.30000000000000004: the steps'
  // breaks 0.3 and 0.7 land on sums that do not subtract back exactly.
  auto s = Parse(
      "constant:value=0 for 0.1 then constant:value=1 for 0.2 then "
      "steps:times=0.3;0.7,levels=2;3,initial=1.5",
      1.3);
  const std::vector<double> b = Breaks(*s);
  ASSERT_EQ(b.size(), 4u);
  for (double t : b) {
    EXPECT_NE(s->Value(t), s->LeftValue(t)) << t;
    EXPECT_EQ(s->Value(t), s->Value(std::nextafter(t, kInf))) << t;
    EXPECT_EQ(s->LeftValue(t), s->Value(std::nextafter(t, -kInf))) << t;
  }
  EXPECT_EQ(s->Value(b[2]), 2.0);
  EXPECT_EQ(s->Value(b[3]), 3.0);
}

TEST(SignalSequenceTest, SegmentsShareOneBudget) {
  // The first square has 2000 edges in its second, leaving 9998000 of the
  // 10^7 breakpoints a spec may have.
  EXPECT_EQ(
      Error("square:frequency=1000 for 1 then square:frequency=8388608", 2.0),
      "signal spec 'square:frequency=1000 for 1 then "
      "square:frequency=8388608': segment 2: signal spec "
      "'square:frequency=8388608': signal 'square' would have 16777217 "
      "breakpoints up to the run duration of 1 s (at most 9998000)");
  // The first multisine's peak search took 12 * 4097 of the 2^27 sine
  // evaluations.
  EXPECT_EQ(
      Error("multisine for 1 then multisine:count=1000,f_max=2097.1", 2.0),
      "signal spec 'multisine for 1 then "
      "multisine:count=1000,f_max=2097.1': segment 2: signal spec "
      "'multisine:count=1000,f_max=2097.1': signal 'multisine' needs "
      "134216000 sine evaluations to find its peak over the run "
      "duration of 1 s (at most 134168564); lower count, f_max or the "
      "duration");
}

TEST(SignalSequenceTest, Length) {
  EXPECT_FALSE(SignalSpecLength("sine").has_value());
  EXPECT_EQ(SignalSpecLength("sine for 2"), 2.0);
  EXPECT_EQ(SignalSpecLength("sine for 1 then hold for 2.5"), 3.5);
  EXPECT_FALSE(SignalSpecLength("sine for 1 then step").has_value());
  EXPECT_THROW(SignalSpecLength("sine then step"), std::invalid_argument);
}

TEST(SignalSpecErrorTest, NewSignalsCheckTheirKeys) {
  EXPECT_EQ(Error("steps:times=0;1,levels=1"),
            "signal spec 'steps:times=0;1,levels=1': signal 'steps' needs as "
            "many levels as times, got 1 levels and 2 times");
  EXPECT_EQ(Error("steps:times=1;0.5,levels=1;2"),
            "signal spec 'steps:times=1;0.5,levels=1;2': signal 'steps' needs "
            "increasing times, got 0.5 s after 1 s");
  EXPECT_EQ(Error("steps:times=0;x"),
            "signal spec 'steps:times=0;x': key 'times' of signal 'steps' has "
            "item 'x', not a finite number");
  EXPECT_EQ(Error("steps:times=0;-1"),
            "signal spec 'steps:times=0;-1': key 'times' of signal 'steps' has "
            "item -1, outside its allowed range [0, inf) [s]");
  EXPECT_EQ(Error("steps:times=0;;1"),
            "signal spec 'steps:times=0;;1': key 'times' of signal 'steps' has "
            "an empty item in '0;;1' (items are separated by ';')");
  EXPECT_EQ(Error("p2p:order=4"),
            "signal spec 'p2p:order=4': signal 'p2p' needs order 3, 5 or 7, "
            "got 4");
  EXPECT_EQ(Error("p2p:move_time=0"),
            "signal spec 'p2p:move_time=0': key 'move_time' of signal 'p2p' "
            "is 0, outside its allowed range (0, inf) [s]");
  EXPECT_EQ(Error("aprbs:low=1,high=1"),
            "signal spec 'aprbs:low=1,high=1': signal 'aprbs' needs low < "
            "high, got low = 1 and high = 1");
  EXPECT_EQ(Error("aprbs:hold_min=2,hold_max=1"),
            "signal spec 'aprbs:hold_min=2,hold_max=1': signal 'aprbs' needs "
            "hold_min <= hold_max, got hold_min = 2 s and hold_max = 1 s");
  EXPECT_EQ(Error("aprbs:hold_min=0.5,rise=0.6"),
            "signal spec 'aprbs:hold_min=0.5,rise=0.6': signal 'aprbs' needs "
            "rise <= hold_min, got rise = 0.6 s and hold_min = 0.5 s");
  EXPECT_EQ(Error("aprbs:hold_min=1e-7,hold_max=1e-7", 2.0),
            "signal spec 'aprbs:hold_min=1e-7,hold_max=1e-7': signal 'aprbs' "
            "would have up to 20000001 breakpoints up to the run duration of "
            "2 s (at most 10000000); raise hold_min");
  EXPECT_EQ(Error("multisine:crest=1"),
            "signal spec 'multisine:crest=1': key 'crest' of signal "
            "'multisine' is 1, outside its allowed range (1, inf) [-]");
  // The crest factors in the next two messages pin the phase derivation
  // (Schroeder's formula; the engine stream of seed 1 and its redraws).
  EXPECT_EQ(Error("multisine:crest=1.2"),
            "signal spec 'multisine:crest=1.2': signal 'multisine' has crest "
            "factor 2.519 with Schroeder phases (seed = 0), above crest = "
            "1.2; give a seed to draw random phases");
  EXPECT_EQ(Error("multisine:seed=1,crest=1.5"),
            "signal spec 'multisine:seed=1,crest=1.5': signal 'multisine' "
            "found no phases with crest factor <= 1.5 in 100 draws (the "
            "lowest was 1.892); raise crest, or change count, the band or "
            "the seed");
}

TEST(SignalSpecErrorTest, SequenceErrorsNameTheSegment) {
  EXPECT_EQ(Error("sine then step"),
            "signal spec 'sine then step': segment 1 'sine' needs 'for "
            "SECONDS' (only the last segment may run to the end of the run)");
  EXPECT_EQ(Error("sine for 0.5 then then step"),
            "signal spec 'sine for 0.5 then then step': segment 2 is empty (a "
            "stray 'then')");
  EXPECT_EQ(Error("sine for x then step"),
            "signal spec 'sine for x then step': segment 1 'sine for x': the "
            "length after 'for' is 'x', not a positive number of s");
  EXPECT_EQ(Error("sine for -1 then step"),
            "signal spec 'sine for -1 then step': segment 1 'sine for -1': the "
            "length after 'for' is '-1', not a positive number of s");
  EXPECT_EQ(Error("for 2"),
            "signal spec 'for 2': segment 1 has no signal before 'for'");
  EXPECT_EQ(Error("sine for 1 for 2"),
            "signal spec 'sine for 1 for 2': segment 1 'sine for 1 for 2' has "
            "more than one 'for'");
  EXPECT_EQ(Error("sine for 0.5 then stpe for 0.5"),
            "signal spec 'sine for 0.5 then stpe for 0.5': segment 2: signal "
            "spec 'stpe': unknown signal 'stpe' (did you mean 'step'?); known "
            "signals: constant, step, sine, square, chirp, multisine, ramp, "
            "triangle, steps, p2p, aprbs, hold");
  EXPECT_EQ(Error("sine for 1 then step for 2", 4.0),
            "signal spec 'sine for 1 then step for 2': the segments last 3 s "
            "but the run lasts 4 s (leave out the last 'for' to let the last "
            "segment run to the end)");
  EXPECT_EQ(Error("sine for 2 then step", 1.5),
            "signal spec 'sine for 2 then step': the segments before the last "
            "end at 2 s, not before the end of the run at 1.5 s");
  EXPECT_EQ(Error("sine for 1 then step", 0.0),
            "signal spec 'sine for 1 then step': the run duration must be "
            "positive and finite, got 0 s");
}

}  // namespace
}  // namespace hsd
