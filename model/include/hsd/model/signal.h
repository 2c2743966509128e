// Time signals that drive the model: the coil voltage u(t), a load force or a
// position reference. A signal may have breakpoints, times at which its value
// jumps; the simulator stops exactly there instead of integrating across the
// jump, so that zero-order-hold inputs are integrated exactly.
#ifndef HSD_MODEL_SIGNAL_H_
#define HSD_MODEL_SIGNAL_H_

#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace hsd {

class Signal {
 public:
  virtual ~Signal() = default;
  // The value at t; right-continuous at breakpoints.
  virtual double Value(double t) const = 0;
  // The left limit at t (differs from Value(t) only at a breakpoint).
  virtual double LeftValue(double t) const { return Value(t); }
  // The first breakpoint strictly after t, or +inf when there is none.
  virtual double NextBreak(double /*t*/) const {
    return std::numeric_limits<double>::infinity();
  }
};

class ConstantSignal final : public Signal {
 public:
  explicit ConstantSignal(double value) : value_(value) {}
  double Value(double) const override { return value_; }

 private:
  double value_;
};

// Samples (t_k, v_k) held constant until the next sample (zero-order hold):
// Value(t) = v_k for t_k <= t < t_{k+1}, v_0 before t_0, the last value after
// the last sample. Breakpoints are the sample times where the value changes.
class SampledSignal final : public Signal {
 public:
  // Throws std::invalid_argument unless times is non-empty, finite and
  // strictly increasing and values has the same length.
  SampledSignal(std::vector<double> times, std::vector<double> values);
  double Value(double t) const override;
  double LeftValue(double t) const override;
  double NextBreak(double t) const override;
  const std::vector<double>& times() const { return times_; }
  const std::vector<double>& values() const { return values_; }

 private:
  std::vector<double> times_;
  std::vector<double> values_;
};

// A function of time with optional breakpoints (for example a step).
class FunctionSignal final : public Signal {
 public:
  FunctionSignal(std::function<double(double)> f,
                 std::vector<double> breaks = {});
  double Value(double t) const override { return f_(t); }
  double LeftValue(double t) const override;
  double NextBreak(double t) const override;

 private:
  std::function<double(double)> f_;
  std::vector<double> breaks_;  // sorted
};

// The samples v at the sorted times t (as many, at least one) linear
// between samples and held beyond the ends: how a logged, continuous
// quantity such as the supply pressure p_s is read between rows
// (docs/model.md section 8).
double InterpolateLinear(const std::vector<double>& t,
                         const std::vector<double>& v, double time);

}  // namespace hsd

#endif  // HSD_MODEL_SIGNAL_H_
