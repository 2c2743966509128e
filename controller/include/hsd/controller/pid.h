// A sampled PID position controller, the baseline beside the linearising
// controller and the position loop that closes a test rig around the drive.
// Its gains are the rows of PidFamily() (hsd/controller/controller.h), so
// hsd tune and hsd verify take it as --controller pid.
#ifndef HSD_CONTROLLER_PID_H_
#define HSD_CONTROLLER_PID_H_

#include <cstddef>
#include <string>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/controller.h"

namespace hsd {

// The rows of the PID family's gains in their order.
enum PidGainRow : std::size_t {
  kRowKp,
  kRowPidKi,
  kRowKd,
  kRowUMax,
  kRowPidSampleTime,
  kNumPidGains
};

// The PID family's rows: name, unit, range, tuning, default.
std::span<const GainSpec> PidGainTable();

struct PidGains {
  // Proportional gain [V/m].
  double kp = PidGainTable()[kRowKp].nominal;
  // Integral gain [V/(m s)].
  double ki = PidGainTable()[kRowPidKi].nominal;
  // Derivative gain on the measured velocity [V s/m].
  double kd = PidGainTable()[kRowKd].nominal;
  // Output saturation [V].
  double u_max = PidGainTable()[kRowUMax].nominal;
  // Sample time [s] (the integrator's step).
  double sample_time = PidGainTable()[kRowPidSampleTime].nominal;

  // false names the first bad field: "kp must be >= 0 [V/m]".
  bool IsValid(std::string* error) const;

  // The gains of a GainSet of PidFamily(); throws std::invalid_argument for
  // a set of another family.
  static PidGains FromGainSet(const GainSet& gains);
  GainSet ToGainSet() const;
};

// u = kp e + ki integral(e) - kd v_p, e = x_ref - x_p, clamped to u_max; the
// integrator stops while the output is saturated (anti-windup), and the
// derivative acts on the velocity, not on the error, so reference steps do
// not kick the valve.
class PidController final : public Controller {
 public:
  explicit PidController(const PidGains& gains);
  void Reset() override;
  double Update(double t, const State& x, double x_ref) override;
  bool Saturated() const override { return saturated_; }
  double SampleTime() const override { return gains_.sample_time; }

 private:
  PidGains gains_;
  double integral_ = 0;
  bool saturated_ = false;
};

}  // namespace hsd

#endif  // HSD_CONTROLLER_PID_H_
