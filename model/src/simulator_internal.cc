// The number format, chamber limits, settings and return bookkeeping of
// simulator_internal.h.
#include "simulator_internal.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "hsd/model/drive_model.h"
#include "hsd/model/internal/text.h"

namespace hsd::internal {

std::string Num(double v) { return Sig9(v); }

ChamberLimits::ChamberLimits(const Parameters& p)
    : params_(&p),
      lo_(-p[Param::kDeadVolume1] / p[Param::kPistonArea]),
      hi_(p[Param::kStroke] + p[Param::kDeadVolume2] / p.RodArea()) {}

std::string ChamberLimits::Why(double xp) const {
  const bool cap = xp <= lo_;
  return std::string(cap ? "the cap-side chamber volume V1 = V01 + A1 x_p"
                         : "the rod-side chamber volume V2 = V02 + A2 (L - "
                           "x_p)") +
         " is not positive at x_p = " + Num(xp) + " m (limit " +
         Num(cap ? lo_ : hi_) +
         " m): the load has crushed the oil column through the end stop; "
         "cylinder.stop_stiffness or the dead volume is too small for this "
         "run";
}

std::string ChamberLimits::Diagnose(const double* x) const {
  const Parameters& p = *params_;
  const double v1 = p.Volume1(x[kXp]);
  const double v2 = p.Volume2(x[kXp]);
  const double v01 = p[Param::kDeadVolume1];
  const double v02 = p[Param::kDeadVolume2];
  std::string why;
  if (v1 < 0.01 * v01 || v2 < 0.01 * v02) {
    const bool cap = v1 < 0.01 * v01;
    why = std::string(cap ? "the cap-side chamber is squeezed to V1 = "
                          : "the rod-side chamber is squeezed to V2 = ") +
          Num(cap ? v1 : v2) +
          " m^3 (below 1 % of its dead volume) at x_p = " + Num(x[kXp]) +
          " m: the load drives the piston through the end stop; "
          "cylinder.stop_stiffness or the dead volume is too small for this "
          "run";
  }
  for (const int i : {kP1, kP2}) {
    if (std::abs(x[i]) > 100 * p[Param::kSupplyPressure]) {
      why += std::string(why.empty() ? "" : "; ") + (i == kP1 ? "p1" : "p2") +
             " = " + Num(x[i]) + " Pa, over 100 times the supply pressure";
      break;
    }
  }
  return why.empty() ? "" : ": " + why;
}

CvodesSettings DriveSettings(const Parameters& params,
                             const SimulatorOptions& options, int n) {
  CvodesSettings s;
  s.rtol = options.rtol;
  s.atol.assign(options.atol.begin(), options.atol.begin() + n);
  if (DriveModel::NumSupplyStates(params.values()) > 0) {
    s.atol.push_back(options.atol_supply);
  }
  s.max_steps = options.max_steps;
  s.max_step = options.max_step;
  s.end_stop_stroke = params[Param::kStroke];
  return s;
}

bool RecordReturn(const CvodesDriver& driver, CvodesStatus status, double t,
                  EndStopPolicy policy, SimulationSummary* s) {
  if (status == CvodesStatus::kFailure) {
    s->status = SimulationStatus::kSolverFailure;
    s->solver_flag = driver.failure_flag();
    s->t_end = driver.CurrentTime();
    s->message = driver.FailureMessage();
    return false;
  }
  if (status == CvodesStatus::kEndStop) {
    if (!s->end_stop_contact) {
      s->end_stop_contact = true;
      s->first_contact_time = t;
    }
    if (policy == EndStopPolicy::kError) {
      s->status = SimulationStatus::kEndStop;
      s->t_end = t;
      s->message = driver.EndStopMessage(t);
      return false;
    }
  }
  return true;
}

bool IntegrateTo(CvodesDriver& driver, EndStopPolicy policy, double t_target,
                 double* t_current, SimulationSummary* s) {
  while (*t_current < t_target) {
    double t_ret = *t_current;
    const CvodesStatus status = driver.Advance(t_target, &t_ret);
    if (!RecordReturn(driver, status, t_ret, policy, s)) return false;
    *t_current = t_ret;
  }
  return true;
}

bool InterpolateAt(CvodesDriver& driver, const SimulatorOptions& options,
                   double t_out, double* y, SimulationSummary* s) {
  double t_internal = driver.CurrentTime();
  long steps_taken = 0;
  while (t_internal < t_out) {
    if (++steps_taken > options.max_steps) {
      driver.FailTooMuchWork(
          "more than max_steps = " + std::to_string(options.max_steps) +
          " internal steps before the output at t = " + Num(t_out) + " s");
      return RecordReturn(driver, CvodesStatus::kFailure, t_internal,
                          options.end_stop, s);
    }
    double t_ret = t_internal;
    const CvodesStatus status = driver.Step(t_out, &t_ret);
    if (!RecordReturn(driver, status, t_ret, options.end_stop, s)) {
      return false;
    }
    t_internal = driver.CurrentTime();
  }
  if (!driver.Interpolate(t_out, y)) {
    return RecordReturn(driver, CvodesStatus::kFailure, t_out, options.end_stop,
                        s);
  }
  return true;
}

}  // namespace hsd::internal
