// Built-in test signals given by a short text spec, such as
// "step:amplitude=2,start=0.1" or "multisine:f_min=0.2,f_max=20,seed=1".
// The same parser serves the coil voltage u(t) of `hsd simulate --signal`
// (values in V), position references x_ref(t) (values in m) and load forces
// (values in N) of `hsd generate`, so the spec carries plain SI numbers and
// no unit of its own. The signals, their keys, units, defaults and allowed
// ranges live in one table in signal_table.cc; the help text is generated
// from it.
//
// Specs chain into sequences: "SPEC for SECONDS then SPEC for SECONDS then
// SPEC". Each segment runs on its own clock (its t = 0 is where it starts,
// and its length is the duration its chirp sweeps over); only the last may
// leave out "for" and then runs to the end of the run. A rig excitation is
// typically a sequence of point-to-point moves, holds with the valve closed,
// random steps and sweeps.
#ifndef HSD_MODEL_SIGNAL_SPEC_H_
#define HSD_MODEL_SIGNAL_SPEC_H_

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hsd/model/signal.h"

namespace hsd {

// What a spec needs to know about the run it drives.
struct SignalContext {
  // Total run length [s], from t = 0. The chirp sweeps over it, the
  // multisine peak is measured over it and breakpoints are listed up to it.
  double duration = 1.0;
  // The value the signal continues from: in a sequence, where the previous
  // segment ended. `hold`, `p2p`, `aprbs` and `steps` start from it when
  // their own key for it is not given. NaN: nothing to continue from.
  double previous_value = std::numeric_limits<double>::quiet_NaN();
};

// A time interval [begin, end) [s].
struct TimeInterval {
  double begin;
  double end;
};

// A signal built from a spec: a FunctionSignal (so breakpoints come from
// its break list) plus bounds of its value, which callers use to check, for
// example, that a position reference stays inside the stroke, and the hold
// intervals of its `hold` segments.
class SpecSignal final : public Signal {
 public:
  SpecSignal(std::string name, FunctionSignal signal, double min, double max,
             std::vector<TimeInterval> holds = {})
      : name_(std::move(name)),
        signal_(std::move(signal)),
        min_(min),
        max_(max),
        holds_(std::move(holds)) {}

  double Value(double t) const override { return signal_.Value(t); }
  double LeftValue(double t) const override { return signal_.LeftValue(t); }
  double NextBreak(double t) const override { return signal_.NextBreak(t); }

  // The signal name of the spec ("sine").
  const std::string& name() const { return name_; }
  // Min() <= Value(t) <= Max() for every t (for the multisine: for every t
  // of its peak grid over [0, duration]). The bounds are the ones the
  // signal's shape can reach (offset -/+ |amplitude| for a sine), not the
  // extremes actually visited by a short run.
  double Min() const { return min_; }
  double Max() const { return max_; }
  // The largest |Value(t)|: max(|Min()|, |Max()|). For the multisine it is
  // amplitude + |offset|.
  double Peak() const;

  // The intervals of `hold` segments, sorted and disjoint: there a closed
  // loop should close the valve (u = 0) and stop controlling, so that the
  // piston is held by the locked oil alone and leakage shows in the log.
  // The value during a hold is the held position, for the log. Open-loop
  // users (hsd simulate) see only the value.
  const std::vector<TimeInterval>& holds() const { return holds_; }
  // True when t lies in one of holds().
  bool InHold(double t) const;

 private:
  std::string name_;
  FunctionSignal signal_;
  double min_;
  double max_;
  std::vector<TimeInterval> holds_;
};

// Parses "NAME" or "NAME:key=value,key=value,..." (whitespace around the
// tokens is allowed; keys not given take their defaults). Throws
// std::invalid_argument naming the spec text, the signal and the key for an
// unknown signal or key (with a "did you mean"), an item that is not
// key=value, a key given twice, a value that is not a finite number, a value
// outside its allowed range, inconsistent keys (f_min >= f_max) or a context
// duration that is not positive and finite.
//
// The multisine is scaled so that its largest |value - offset| on the grid
// t_k = k * duration / n, k = 0..n, with n = max(4096, ceil(64 * f_max *
// duration)) equals amplitude exactly (up to rounding); between grid points
// it may exceed amplitude by a fraction of a percent.
//
// A sequence "SPEC for T1 then SPEC for T2 then SPEC" is parsed segment by
// segment (an error in one is reported as "signal spec 'WHOLE': segment K:
// " followed by the segment's own message); segment k starts at T1 + ... +
// T(k-1) and its breakpoints, bounds and holds are shifted there. Each
// segment boundary is a breakpoint. Every segment but the last needs its
// "for"; when the last has one too, the lengths must add up to the run
// duration (within 1e-9 relative).
std::unique_ptr<SpecSignal> ParseSignalSpec(
    std::string_view spec, const SignalContext& context = SignalContext());

// The run length a spec asks for: the sum of its segments' "for" lengths
// when every segment, the last included, has one; std::nullopt otherwise
// (a single spec without "for", or a last segment that runs to the end).
// Throws like ParseSignalSpec for a malformed "for" or "then".
std::optional<double> SignalSpecLength(std::string_view spec);

// The text for --help: the syntax, the sequence syntax, then one block per
// signal listing its keys with units, defaults, allowed ranges and meanings.
std::string SignalSpecHelp();

}  // namespace hsd

#endif  // HSD_MODEL_SIGNAL_SPEC_H_
