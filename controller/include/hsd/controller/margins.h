// Stability margins of a design at one plant (docs/model.md, the tuning
// section): the closed loop linearised at rest at an operating position,
// the loop broken at the valve input for the delay margin and at the
// position error for the gain margin of the outer loop.
#ifndef HSD_CONTROLLER_MARGINS_H_
#define HSD_CONTROLLER_MARGINS_H_

#include <limits>
#include <string>

#include "hsd/controller/controller.h"
#include "hsd/model/parameters.h"

namespace hsd {

struct MarginOptions {
  // Operating position [m]; NaN: the plant's initial.position.
  double position = std::numeric_limits<double>::quiet_NaN();
  // The frequency sweep [rad/s], log-spaced.
  double min_frequency = 0.1;
  double max_frequency = 1e5;
  int points = 3000;

  bool IsValid(std::string* error) const;
};

struct LoopMargins {
  bool ok = false;
  std::string message;  // why not, when !ok
  // Largest extra delay at the valve input before the loop loses
  // stability, phase margin / crossover frequency, the smallest over the
  // gain crossovers [s]; inf when |L| never reaches 1.
  double delay_margin = std::numeric_limits<double>::infinity();
  double crossover = std::numeric_limits<double>::quiet_NaN();     // [rad/s]
  double phase_margin = std::numeric_limits<double>::quiet_NaN();  // [deg]
  // Factor on the outer loop's gain (the position error's) before
  // instability, 1 / |L_o| at the first phase crossover of -180 deg [-];
  // inf when there is none.
  double gain_margin = std::numeric_limits<double>::infinity();
};

// The controller MakeController(model, gains) on plant, linearised at rest
// at the operating position: the plant's Jacobian and input column at the
// state the closed loop holds there (a short run from rest at the
// position; the plant's dry friction, which has no derivative at rest,
// left out), the controller's by central differences of its output, the
// zero-order hold as half a sample of delay. Throws std::invalid_argument
// for invalid inputs; a run that fails is !ok.
LoopMargins ComputeMargins(const Parameters& plant, const Parameters& model,
                           const GainSet& gains,
                           const MarginOptions& options = {});

}  // namespace hsd

#endif  // HSD_CONTROLLER_MARGINS_H_
