// The exact solution of the spool equation of docs/model.md section 2,
//   m_s x_s'' + f_s x_s' + c_s x_s = c_u K_e u  (c_u = kCoilForceFactor),
// for a voltage held constant over an interval (zero-order hold). The spool
// is linear and driven by u alone, so its state at any time follows from the
// sampled u without integrating the hydraulics: the closed loop uses this to
// avoid restarting the integrator at every sample, and identification to
// take the spool out of the shooting unknowns (docs/model.md section 5). Tests
// check it against the spool rows of DriveModel::Derivatives, whose spool part
// is physics::SpoolDynamics.
#ifndef HSD_MODEL_SPOOL_H_
#define HSD_MODEL_SPOOL_H_

#include <cstddef>
#include <vector>

#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"

namespace hsd {

struct SpoolState {
  double x = 0;  // spool displacement [m]
  double v = 0;  // spool velocity [m/s]
};

class ExactSpool {
 public:
  explicit ExactSpool(const Parameters& params);
  // The state tau >= 0 seconds after s0 with the coil voltage u held
  // (saturated to [-u_max, u_max] as in the model).
  SpoolState Propagate(const SpoolState& s0, double u, double tau) const;
  // The static position c_u K_e u / c_s for the saturated u.
  double StaticPosition(double u) const;

 private:
  double gain_;    // c_u K_e / c_s [m/V]
  double sigma_;   // f_s / (2 m_s) [1/s]
  double omega2_;  // c_s / m_s - sigma^2 [1/s^2]; < 0 when overdamped
  double stiffness_over_mass_;  // c_s / m_s [1/s^2]
  double u_max_;
};

// The spool over a whole sampled input (zero-order hold between samples).
class SpoolTrajectory {
 public:
  // s0 is the spool state at times.front() of u.
  SpoolTrajectory(const Parameters& params, const SampledSignal& u,
                  const SpoolState& s0);
  // Exact at any t >= the first sample time.
  SpoolState At(double t) const;
  // The same, starting the search for t's sample at *hint (the sample of
  // the previous call; updated): a caller moving forward in time finds it
  // at once.
  SpoolState At(double t, std::size_t* hint) const;

 private:
  ExactSpool spool_;
  const SampledSignal& u_;
  std::vector<SpoolState> at_samples_;
};

}  // namespace hsd

#endif  // HSD_MODEL_SPOOL_H_
