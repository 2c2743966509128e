// The parts of the signal-spec parser that its files share (private to
// hsd_model): the table's row types, the parsed keys handed to a builder,
// the breakpoint lattice, the cost budget and the twelve builders. The
// grammar is in signal_spec.cc, the table in signal_table.cc, the builders
// in signal_builders.cc and signal_multisine.cc, the help text in
// signal_spec_help.cc.
#ifndef HSD_MODEL_SIGNAL_SPEC_INTERNAL_H_
#define HSD_MODEL_SIGNAL_SPEC_INTERNAL_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hsd/model/input_error.h"
#include "hsd/model/parameters.h"  // Bound
#include "hsd/model/signal_spec.h"

namespace hsd::internal::spec {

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
// The most keys a signal has (the length of SignalDoc::keys).
constexpr std::size_t kMaxKeys = 8;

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
std::string FormatNumber(double v);

// "signal spec 'SPEC': ", the start of every message about a spec.
std::string Prefix(std::string_view spec);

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

  // At(k) for every k with At(k) <= duration.
  std::vector<double> Breaks(const BuildInput& in) const {
    std::vector<double> breaks;
    AppendBreaks(in, &breaks);
    return breaks;
  }
};

// The signal a builder returns: the value function f with its breakpoints,
// bounded by min and max, with the holds of a `hold` signal.
inline std::unique_ptr<SpecSignal> MakeSignal(
    const BuildInput& in, std::function<double(double)> f,
    std::vector<double> breaks, double min, double max,
    std::vector<TimeInterval> holds = {}) {
  return std::make_unique<SpecSignal>(
      in.name(), FunctionSignal(std::move(f), std::move(breaks)), min, max,
      std::move(holds));
}

// The builders, one per signal of kSignalTable.
using BuildFunction = std::unique_ptr<SpecSignal>(const BuildInput& in);
BuildFunction BuildConstant, BuildStep, BuildSine, BuildSquare, BuildChirp,
    BuildMultisine, BuildRamp, BuildTriangle, BuildHold, BuildP2p, BuildAprbs,
    BuildSteps;

// The one table of test signals (signal_table.cc).
extern const std::array<SignalDoc, 12> kSignalTable;

// The number of keys of a signal (its rows before the first empty one).
std::size_t KeyCount(const SignalDoc& doc);
std::vector<std::string_view> SignalNames();
std::vector<std::string_view> KeyNames(const SignalDoc& doc);
// A key's allowed range as "[0, inf)", or "any".
std::string RangeText(const KeyDoc& k);
bool InRange(const KeyDoc& k, double v);

// The text of SignalSpecHelp() (signal_spec_help.cc).
std::string HelpText();

}  // namespace hsd::internal::spec

#endif  // HSD_MODEL_SIGNAL_SPEC_INTERNAL_H_
