// HeldInputIntegrator: four hydraulic states on CvodesDriver, the spool in
// closed form.
#include "held_input_integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

namespace hsd::internal {
HeldInputIntegrator::HeldInputIntegrator(const Parameters& params,
                                         const SimulatorOptions& o)
    : params_(params),
      options_(o),
      parts_(params.values()),
      sags_(parts_.supply.sags()),
      n_(kN + (sags_ ? 1 : 0)),
      supply_(parts_.valve.supply_pressure()),
      limits_(params),
      spool_(params),
      driver_(this, DriveSettings(params, o, kN)) {}

double HeldInputIntegrator::SupplyAt(double t, const double* y) const {
  if (run_supply_ != nullptr) {
    // A step that ends at a break of p_s sees its left limit there.
    return t == supply_stop_ ? run_supply_->LeftValue(t)
                             : run_supply_->Value(t);
  }
  if (input_.has_supply_pressure()) return input_.supply_pressure;
  return sags_ ? y[kN] : parts_.valve.supply_pressure();
}

bool HeldInputIntegrator::Advance(double t, double t1, const DriveInput& in,
                                  State* x, SimulationSummary* s) {
  if (!fresh_ || in.force != input_.force || t != t_now_) {
    for (int i = 0; i < kN; ++i) driver_.y()[i] = (*x)[i];
    if (sags_) driver_.y()[kN] = supply_;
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
  if (sags_) supply_ = driver_.y()[kN];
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

bool HeldInputIntegrator::Run(const SampledSignal& u,
                              const SampledSignal* force, const Signal* supply,
                              double t0, const State& x0,
                              std::span<const double> times,
                              const Recorder& record, SimulationSummary* s) {
  // The spool trajectory starts from x0 at t0: the samples of u after t0,
  // behind the value held at t0.
  std::unique_ptr<SampledSignal> from_t0;
  const SampledSignal* held_u = &u;
  if (u.times().front() != t0) {
    std::vector<double> tt = {t0}, vv = {u.Value(t0)};
    for (std::size_t k = 0; k < u.times().size(); ++k) {
      if (u.times()[k] <= t0) continue;
      tt.push_back(u.times()[k]);
      vv.push_back(u.values()[k]);
    }
    from_t0 = std::make_unique<SampledSignal>(std::move(tt), std::move(vv));
    held_u = from_t0.get();
  }
  const SpoolTrajectory spool(params_, *held_u, {x0[kXs], x0[kVs]});
  run_spool_ = &spool;
  spool_hint_ = 0;
  std::size_t output_hint = 0;  // the sample of the last output time
  run_supply_ = supply;
  fresh_ = false;  // AdvanceTo starts afresh after a run
  struct Detach {
    HeldInputIntegrator* self;
    ~Detach() {
      self->run_spool_ = nullptr;
      self->run_supply_ = nullptr;
    }
  } detach{this};

  // The hydraulic rows do not read u (the spool comes from its
  // trajectory), so input_.u stays 0.
  input_ = DriveInput{};
  input_.u = 0.0;
  input_.force =
      force != nullptr ? force->Value(t0) : params_[Param::kLoadForce];
  double* y = driver_.y();
  for (int i = 0; i < kN; ++i) y[i] = x0[i];
  supply_ = parts_.valve.supply_pressure();
  if (sags_) y[kN] = supply_;
  driver_.Restart(t0);
  driver_.ResetCounters();

  // A new value of u bends the spool trajectory (its acceleration jumps):
  // the integration stops at every sample of u, as the closed loop does,
  // so that no step and no interpolating polynomial spans a bend (and a
  // step after a long hold cannot grow past the next sample), but keeps
  // its history, which stays valid for the continuously differentiable
  // hydraulic input. Only a jump of the load force is a discontinuity of
  // the right-hand side: the history restarts there. A supply pressure
  // p_s linear between its samples (a logged one) is continuous, so the
  // integration stops at its samples, where the slope of p_s changes, and
  // keeps its history too; it restarts only where p_s jumps by more than
  // rtol |p_s|, which the integrator could not follow as a bend.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double t_current = t0;
  const std::vector<double>& samples = u.times();
  auto next_sample = [&](double t) {
    const auto it = std::upper_bound(samples.begin(), samples.end(), t);
    return it == samples.end() ? kInf : *it;
  };
  double next_u = next_sample(t0);
  double next_jump = force != nullptr ? force->NextBreak(t0) : kInf;
  supply_stop_ = supply != nullptr ? supply->NextBreak(t0) : kInf;
  const double t_last = times.empty() ? t0 : times.back();
  auto set_stop = [&] {
    const double stop = std::min({next_u, next_jump, supply_stop_, t_last});
    if (stop > t_current) driver_.SetStopTime(stop);
  };
  auto next_stop = [&] { return std::min({next_u, next_jump, supply_stop_}); };
  set_stop();
  const auto fill = [&] {
    const CvodesCounters c = driver_.Totals();
    s->steps = c.steps;
    s->rhs_evals = c.rhs_evals;
    s->jac_evals = c.jac_evals;
    s->error_test_failures = c.error_test_failures;
    s->restarts = c.restarts;
    return s->ok();
  };
  for (const double t_out : times) {
    for (double b = next_stop(); b <= t_out; b = next_stop()) {
      if (!IntegrateTo(driver_, options_.end_stop, b, &t_current, s)) {
        return fill();
      }
      bool restart = false;
      if (b == next_jump) {
        input_.force = force->Value(b);
        restart = true;
        next_jump = force->NextBreak(b);
      }
      if (b == supply_stop_) {
        const double right = supply->Value(b);
        restart = restart || std::abs(right - supply->LeftValue(b)) >
                                 options_.rtol * std::abs(right);
        supply_stop_ = supply->NextBreak(b);
      }
      if (restart) driver_.Restart(b);
      if (b == next_u) next_u = next_sample(b);
      set_stop();
    }
    double yo[kN + 1];
    if (t_out == t_current) {
      for (int i = 0; i < n_; ++i) yo[i] = y[i];
    } else if (!InterpolateAt(driver_, options_, t_out, yo, s)) {
      return fill();
    }
    State x;
    for (int i = 0; i < kN; ++i) x[i] = yo[i];
    const SpoolState sp = spool.At(t_out, &output_hint);
    x[kXs] = sp.x;
    x[kVs] = sp.v;
    if (sags_) supply_ = yo[kN];
    record(t_out, x, supply_);
  }
  s->t_end = t_last;
  return fill();
}

SpoolState HeldInputIntegrator::SpoolAt(double t) const {
  if (run_spool_ != nullptr) return run_spool_->At(t, &spool_hint_);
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
  const double ps = SupplyAt(t, y);
  DriveTerms<double> terms;
  DriveModel::Derivatives<double>(parts_, x, input_.u, input_.force, ps, dx,
                                  sags_ ? &terms : nullptr);
  for (int i = 0; i < kN; ++i) {
    if (!std::isfinite(dx[i])) return 1;
    ydot[i] = dx[i];
  }
  if (sags_) {
    // A logged supply pressure replaces the model: the state rests.
    ydot[kN] =
        SupplyGiven() ? 0.0 : parts_.supply.PressureRate(ps, terms.supply_flow);
    if (!std::isfinite(ydot[kN])) return 1;
  }
  return 0;
}

int HeldInputIntegrator::Jacobian(double t, const double* y, double* jac) {
  double x[kNumStates];
  FullState(t, y, x);
  hsd::Jacobian j;
  SupplyCoupling sc;
  DriveModel::StateJacobian(parts_, x, input_.u, input_.force, SupplyAt(t, y),
                            &j, sags_ ? &sc : nullptr);
  for (int r = 0; r < kN; ++r) {
    for (int c = 0; c < kN; ++c) {
      if (!std::isfinite(j[r][c])) return 1;
      jac[c * n_ + r] = j[r][c];
    }
  }
  if (sags_) {
    if (SupplyGiven()) sc = SupplyCoupling{};
    // The spool is not among the unknowns here: its row entry drops out.
    for (int i = 0; i < kN; ++i) {
      jac[kN * n_ + i] = sc.column[i];
      jac[i * n_ + kN] = sc.row[i];
    }
    jac[kN * n_ + kN] = sc.diagonal;
  }
  return 0;
}

}  // namespace hsd::internal
