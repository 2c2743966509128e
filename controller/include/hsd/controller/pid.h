// A sampled PID position controller, the baseline beside the linearising
// controller and the position loop that closes a test rig around the drive.
#ifndef HSD_CONTROLLER_PID_H_
#define HSD_CONTROLLER_PID_H_

#include <string>

#include "hsd/controller/closed_loop.h"

namespace hsd {

struct PidGains {
  // Proportional gain [V/m].
  double kp = 200.0;
  // Integral gain [V/(m s)].
  double ki = 0.0;
  // Derivative gain on the measured velocity [V s/m].
  double kd = 0.0;
  // Output saturation [V].
  double u_max = 10.0;
  // Sample time [s] (the integrator's step).
  double sample_time = 1e-3;

  bool IsValid(std::string* error) const;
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

 private:
  PidGains gains_;
  double integral_ = 0;
  bool saturated_ = false;
};

}  // namespace hsd

#endif  // HSD_CONTROLLER_PID_H_
