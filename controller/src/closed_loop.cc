#include "hsd/controller/closed_loop.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hsd/model/internal/csv_writer.h"

namespace hsd {

bool ClosedLoopOptions::IsValid(std::string* error) const {
  if (!(sample_time > 0) || !std::isfinite(sample_time)) {
    if (error != nullptr) *error = "sample_time must be a positive number of s";
    return false;
  }
  if (!(duration > 0) || !std::isfinite(duration)) {
    if (error != nullptr) *error = "duration must be a positive number of s";
    return false;
  }
  char buf[256];
  if (sample_time < kMinControllerSampleTime) {
    std::snprintf(buf, sizeof buf,
                  "sample_time = %g s is below the smallest controller "
                  "sample time %g s",
                  sample_time, kMinControllerSampleTime);
    if (error != nullptr) *error = buf;
    return false;
  }
  if (duration / sample_time > kMaxControllerSteps) {
    std::snprintf(buf, sizeof buf,
                  "duration %g s at sample_time %g s is %.3g controller "
                  "steps, above the budget of %g; shorten the run or "
                  "lengthen the sample time",
                  duration, sample_time, duration / sample_time,
                  kMaxControllerSteps);
    if (error != nullptr) *error = buf;
    return false;
  }
  return simulator.IsValid(error);
}

void ClosedLoopTrajectory::Clear() {
  plant.Clear();
  x_ref.clear();
  force.clear();
  saturated.clear();
}

std::string FormatClosedLoopCsv(const ClosedLoopTrajectory& tr) {
  internal::CsvWriter w;
  w.Reserve(tr.plant.t.size() + 1, 11 * 19);
  w.Text("t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,v_s,force\n");
  for (std::size_t k = 0; k < tr.plant.t.size(); ++k) {
    const State& x = tr.plant.x[k];
    for (const double v :
         {tr.plant.t[k], tr.x_ref[k], tr.plant.u[k], x[kXp], x[kVp],
          tr.plant.accel[k], x[kP1], x[kP2], x[kXs], x[kVs], tr.force[k]}) {
      w.Number(v);
    }
    w.EndRow();
  }
  return w.Take();
}

SimulationSummary RunClosedLoop(const Parameters& plant, Controller& controller,
                                const Signal& x_ref, const Signal* force,
                                const ClosedLoopOptions& options,
                                ClosedLoopTrajectory* out) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid closed-loop options: " + error);
  }
  const auto start = std::chrono::steady_clock::now();
  Simulator sim(plant, options.simulator);
  out->Clear();
  const auto init = plant.InitialState();
  State x;
  for (int i = 0; i < kNumStates; ++i) x[i] = init[i];
  sim.Reset(0.0, x);
  controller.Reset();

  const auto n = static_cast<long>(
      std::floor(options.duration / options.sample_time + 1e-9));
  SimulationSummary total;
  for (long k = 0; k <= n; ++k) {
    // Multiplying keeps the sample grid free of accumulated round-off.
    const double t = static_cast<double>(k) * options.sample_time;
    const double r = x_ref.Value(t);
    DriveInput in;
    in.u = controller.Update(t, x, r);
    in.force = force != nullptr ? force->Value(t) : plant[Param::kLoadForce];
    State dx;
    DriveModel::Derivatives<double>(plant.values(), x.data(), in.u, in.force,
                                    dx.data(), nullptr);
    out->plant.t.push_back(t);
    out->plant.x.push_back(x);
    out->plant.u.push_back(DriveModel::SaturatedVoltage(plant.values(), in.u));
    out->plant.accel.push_back(dx[kVp]);
    out->plant.supply.push_back(sim.supply_pressure());
    out->x_ref.push_back(r);
    out->force.push_back(in.force);
    out->saturated.push_back(controller.Saturated());
    if (k == n) break;
    const double t_next = static_cast<double>(k + 1) * options.sample_time;
    const SimulationSummary s = sim.AdvanceTo(t_next, in, &x);
    total.steps += s.steps;
    total.rhs_evals += s.rhs_evals;
    total.jac_evals += s.jac_evals;
    total.error_test_failures += s.error_test_failures;
    total.restarts += s.restarts;
    if (s.end_stop_contact && !total.end_stop_contact) {
      total.end_stop_contact = true;
      total.first_contact_time = s.first_contact_time;
    }
    if (!s.ok()) {
      total.status = s.status;
      total.message = s.message;
      total.solver_flag = s.solver_flag;
      total.t_end = s.t_end;
      break;
    }
    total.t_end = t_next;
  }
  total.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return total;
}

}  // namespace hsd
