#include "hsd/model/signal_spec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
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

TEST(SignalSpecTest, WhitespaceAndSignsAreAllowed) {
  auto s = Parse("  sine : amplitude = +1.5 ,\tfrequency= 2 , offset =-1e-1 ");
  EXPECT_NEAR(s->Value(0.125), 1.5 - 0.1, 1e-12);
  EXPECT_EQ(Parse(" step ")->Value(0.0), 1.0);
}

TEST(SignalSpecTest, HelpListsEverySignalAndKey) {
  const std::string help = SignalSpecHelp();
  for (const char* word :
       {"constant:",  "step:",  "sine:",     "square:",   "chirp:",
        "multisine:", "ramp:",  "triangle:", "amplitude", "frequency",
        "phase",      "offset", "start",     "f0",        "f1",
        "f_min",      "f_max",  "count",     "log",       "seed",
        "period",     "value",  "Hz",        "rad",       "V|m"}) {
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
      "ramp, triangle";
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
            "f_max, count, log, seed, offset");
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

}  // namespace
}  // namespace hsd
