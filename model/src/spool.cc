#include "hsd/model/spool.h"

#include <algorithm>
#include <cmath>

#include "hsd/model/internal/huge_pages.h"
#include "hsd/model/physics/spool_dynamics.h"

namespace hsd {

ExactSpool::ExactSpool(const Parameters& p) {
  const double m = p[Param::kSpoolMass];
  const double c = p[Param::kSpringStiffness];
  gain_ = physics::kCoilForceFactor * p[Param::kForceGain] / c;
  sigma_ = p[Param::kSpoolDamping] / (2.0 * m);
  stiffness_over_mass_ = c / m;
  omega2_ = stiffness_over_mass_ - sigma_ * sigma_;
  u_max_ = p[Param::kMaxVoltage];
}

double ExactSpool::StaticPosition(double u) const {
  return gain_ * std::clamp(u, -u_max_, u_max_);
}

SpoolState ExactSpool::Propagate(const SpoolState& s0, double u,
                                 double tau) const {
  // The deviation e = (x - x_ss, v) obeys e' = A e with
  // A = [0 1; -c/m -f/m], so e(tau) = exp(A tau) e(0) and
  // exp(A tau) = e^{-sigma tau} [C I + S (A + sigma I)], where C, S are
  // cos/sin, cosh/sinh or 1/tau for the under-, over- and critically damped
  // spool.
  const double x_ss = StaticPosition(u);
  const double e0 = s0.x - x_ss;
  const double v0 = s0.v;
  double c_term, s_term;
  if (omega2_ > 0) {
    const double w = std::sqrt(omega2_);
    c_term = std::cos(w * tau);
    s_term = std::sin(w * tau) / w;
  } else if (omega2_ < 0) {
    const double r = std::sqrt(-omega2_);
    c_term = std::cosh(r * tau);
    s_term = std::sinh(r * tau) / r;
  } else {
    c_term = 1.0;
    s_term = tau;
  }
  const double decay = std::exp(-sigma_ * tau);
  // (A + sigma I) e = (sigma e + v, -(c/m) e - (f/m) v + sigma v)
  //                 = (sigma e + v, -(c/m) e - sigma v).
  SpoolState s;
  s.x = x_ss + decay * (c_term * e0 + s_term * (sigma_ * e0 + v0));
  s.v = decay *
        (c_term * v0 + s_term * (-stiffness_over_mass_ * e0 - sigma_ * v0));
  return s;
}

SpoolTrajectory::SpoolTrajectory(const Parameters& params,
                                 const SampledSignal& u, const SpoolState& s0)
    : spool_(params), u_(u) {
  const std::vector<double>& t = u.times();
  const std::vector<double>& v = u.values();
  internal::ReserveInHugePages(&at_samples_, t.size());
  at_samples_.resize(t.size());
  at_samples_[0] = s0;
  for (std::size_t k = 1; k < t.size(); ++k) {
    at_samples_[k] =
        spool_.Propagate(at_samples_[k - 1], v[k - 1], t[k] - t[k - 1]);
  }
}

SpoolState SpoolTrajectory::At(double t) const {
  std::size_t k = 0;
  return At(t, &k);
}

SpoolState SpoolTrajectory::At(double t, std::size_t* hint) const {
  const std::vector<double>& times = u_.times();
  // The last sample at or before t (the first sample before them all).
  auto holds = [&](std::size_t k) {
    return k < times.size() && times[k] <= t &&
           (k + 1 == times.size() || t < times[k + 1]);
  };
  std::size_t k = *hint;
  if (!holds(k) && !holds(++k)) {
    auto it = std::upper_bound(times.begin(), times.end(), t);
    k = it == times.begin() ? 0
                            : static_cast<std::size_t>(it - times.begin()) - 1;
  }
  *hint = k;
  const double tau = std::max(0.0, t - times[k]);
  return spool_.Propagate(at_samples_[k], u_.values()[k], tau);
}

}  // namespace hsd
