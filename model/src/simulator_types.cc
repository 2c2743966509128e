// The simulator's value types: SimulatorOptions::IsValid, the status and
// summary text, the trajectory CSV and the output-time grid.
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "hsd/model/internal/csv_writer.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/simulator.h"
#include "simulator_internal.h"

namespace hsd {

using internal::Num;

bool SimulatorOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  if (!(rtol > 0 && rtol < 1)) {
    return fail("rtol = " + Num(rtol) + " must lie in (0, 1)");
  }
  static constexpr const char* kNames[kNumStates] = {"x_p", "v_p", "p1",
                                                     "p2",  "x_s", "v_s"};
  for (int i = 0; i < kNumStates; ++i) {
    if (!(atol[i] > 0 && std::isfinite(atol[i]))) {
      return fail(std::string("atol of ") + kNames[i] + " = " + Num(atol[i]) +
                  " must be positive and finite");
    }
  }
  if (!(atol_supply > 0 && std::isfinite(atol_supply))) {
    return fail("atol_supply = " + Num(atol_supply) +
                " must be positive and finite");
  }
  if (!(max_step >= 0 && std::isfinite(max_step))) {
    return fail("max_step = " + Num(max_step) + " must be >= 0 and finite");
  }
  if (max_steps <= 0) {
    return fail("max_steps = " + std::to_string(max_steps) +
                " must be positive");
  }
  return true;
}

std::string ToString(SimulationStatus status) {
  constexpr std::array<std::string_view, 4> kNames = {
      "success", "solver failure", "end stop reached", "invalid input"};
  static_assert(static_cast<std::size_t>(SimulationStatus::kInvalidInput) + 1 ==
                kNames.size());
  return std::string(internal::EnumName(status, kNames, "unknown"));
}

std::string SimulationSummary::BriefReport() const {
  std::ostringstream os;
  os << "simulation: " << ToString(status) << ", t_end " << Num(t_end) << " s, "
     << steps << " steps, " << rhs_evals << " rhs evals, " << jac_evals
     << " jacobian evals, " << restarts << " restarts, " << Num(wall_time)
     << " s wall";
  if (end_stop_contact) {
    os << "; piston touched an end stop first at t = "
       << Num(first_contact_time) << " s";
  }
  if (!message.empty()) os << "; " << message;
  return os.str();
}

void Trajectory::Clear() {
  t.clear();
  x.clear();
  u.clear();
  accel.clear();
  supply.clear();
}

std::string FormatTrajectoryCsv(const Trajectory& tr) {
  internal::CsvWriter w;
  w.Reserve(tr.t.size() + 1, 9 * 19);
  w.Text("t,u,x_p,v_p,a_p,p1,p2,x_s,v_s\n");
  for (std::size_t k = 0; k < tr.t.size(); ++k) {
    const State& x = tr.x[k];
    for (const double v : {tr.t[k], tr.u[k], x[kXp], x[kVp], tr.accel[k],
                           x[kP1], x[kP2], x[kXs], x[kVs]}) {
      w.Number(v);
    }
    w.EndRow();
  }
  return w.Take();
}

std::vector<double> UniformTimes(double t0, double t_end, double dt) {
  if (!(dt > 0) || !(t_end >= t0) || !std::isfinite(t_end) ||
      !std::isfinite(t0)) {
    throw std::invalid_argument("output times need dt > 0 and t_end >= t0");
  }
  const auto n = static_cast<std::size_t>(std::floor((t_end - t0) / dt + 1e-6));
  std::vector<double> t(n + 1);
  // Multiplying instead of accumulating keeps the grid free of drift.
  for (std::size_t k = 0; k <= n; ++k) t[k] = t0 + static_cast<double>(k) * dt;
  return t;
}

}  // namespace hsd
