// Built-in test signals given by a short text spec, such as
// "step:amplitude=2,start=0.1" or "multisine:f_min=0.2,f_max=20,seed=1".
// The same parser serves the coil voltage u(t) of `hsd simulate --signal`
// (values in V) and position references x_ref(t) (values in m), so the spec
// carries plain SI numbers and no unit of its own. The signals, their keys,
// units, defaults and allowed ranges live in one table in signal_spec.cc;
// the help text is generated from it.
#ifndef HSD_MODEL_SIGNAL_SPEC_H_
#define HSD_MODEL_SIGNAL_SPEC_H_

#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "hsd/model/signal.h"

namespace hsd {

// What a spec needs to know about the run it drives.
struct SignalContext {
  // Total run length [s], from t = 0. The chirp sweeps over it, the
  // multisine peak is measured over it and breakpoints are listed up to it.
  double duration = 1.0;
};

// A signal built from a spec: a FunctionSignal (so breakpoints come from
// its break list) plus bounds of its value, which callers use to check, for
// example, that a position reference stays inside the stroke.
class SpecSignal final : public Signal {
 public:
  SpecSignal(std::string name, FunctionSignal signal, double min, double max)
      : name_(std::move(name)),
        signal_(std::move(signal)),
        min_(min),
        max_(max) {}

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

 private:
  std::string name_;
  FunctionSignal signal_;
  double min_;
  double max_;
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
std::unique_ptr<SpecSignal> ParseSignalSpec(
    std::string_view spec, const SignalContext& context = SignalContext());

// The text for --help: the syntax, then one block per signal listing its
// keys with units, defaults, allowed ranges and meanings.
std::string SignalSpecHelp();

}  // namespace hsd

#endif  // HSD_MODEL_SIGNAL_SPEC_H_
