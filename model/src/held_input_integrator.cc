// HeldInputIntegrator: four hydraulic states on CvodesDriver, the spool in
// closed form.
#include "held_input_integrator.h"

#include <algorithm>
#include <cmath>

namespace hsd::internal {
HeldInputIntegrator::HeldInputIntegrator(const Parameters& params,
                                         const SimulatorOptions& o)
    : params_(params),
      options_(o),
      limits_(params),
      spool_(params),
      driver_(this, DriveSettings(params, o, kN)) {}

bool HeldInputIntegrator::Advance(double t, double t1, const DriveInput& in,
                                  State* x, SimulationSummary* s) {
  if (!fresh_ || in.force != input_.force || t != t_now_) {
    for (int i = 0; i < kN; ++i) driver_.y()[i] = (*x)[i];
    driver_.Restart(t);
    fresh_ = true;
    ++s->restarts;
  }
  spool0_ = {(*x)[kXs], (*x)[kVs]};
  input_ = in;
  t_hold_ = t;
  driver_.SetStopTime(t1);
  const CvodesCounters before = driver_.Totals();
  double t_now = t;
  while (t_now < t1) {
    double t_ret = t_now;
    const CvodesStatus status = driver_.Advance(t1, &t_ret);
    if (!RecordReturn(driver_, status, t_ret, options_.end_stop, s)) {
      fresh_ = false;
      if (status == CvodesStatus::kEndStop)
        FullState(t_ret, driver_.y(), x->data());
      return Finish(before, s);
    }
    t_now = t_ret;
  }
  t_now_ = t1;
  FullState(t1, driver_.y(), x->data());
  s->t_end = t1;
  return Finish(before, s);
}

bool HeldInputIntegrator::Finish(const CvodesCounters& before,
                                 SimulationSummary* s) const {
  const CvodesCounters after = driver_.Totals();
  s->steps += after.steps - before.steps;
  s->rhs_evals += after.rhs_evals - before.rhs_evals;
  s->jac_evals += after.jac_evals - before.jac_evals;
  s->error_test_failures +=
      after.error_test_failures - before.error_test_failures;
  return s->ok();
}

SpoolState HeldInputIntegrator::SpoolAt(double t) const {
  if (options_.ideal_spool) return {spool_.StaticPosition(input_.u), 0.0};
  return spool_.Propagate(spool0_, input_.u, std::max(0.0, t - t_hold_));
}

void HeldInputIntegrator::FullState(double t, const double* y,
                                    double* x) const {
  for (int i = 0; i < kN; ++i) x[i] = y[i];
  const SpoolState sp = SpoolAt(t);
  x[kXs] = sp.x;
  x[kVs] = sp.v;
}

int HeldInputIntegrator::Rhs(double t, const double* y, double* ydot) {
  double x[kNumStates], dx[kNumStates];
  FullState(t, y, x);
  if (!limits_.Inside(x[kXp])) {
    driver_.Refuse(limits_.Why(x[kXp]));
    return 1;  // recoverable: a smaller step may stay inside
  }
  DriveModel::Derivatives<double>(params_.values(), x, input_.u, input_.force,
                                  dx, nullptr);
  for (int i = 0; i < kN; ++i) {
    if (!std::isfinite(dx[i])) return 1;
    ydot[i] = dx[i];
  }
  return 0;
}

int HeldInputIntegrator::Jacobian(double t, const double* y, double* jac) {
  double x[kNumStates];
  FullState(t, y, x);
  hsd::Jacobian j;
  DriveModel::StateJacobian(params_.values(), x, input_.u, input_.force, &j);
  for (int r = 0; r < kN; ++r) {
    for (int c = 0; c < kN; ++c) {
      if (!std::isfinite(j[r][c])) return 1;
      jac[c * kN + r] = j[r][c];
    }
  }
  return 0;
}

}  // namespace hsd::internal
