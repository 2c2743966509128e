// The simulator's value types: SimulatorOptions::IsValid, the status and
// summary text, the trajectory CSV and the output-time grid.
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string_view>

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

namespace {

constexpr std::string_view kTrajectoryHeader =
    "t,u,x_p,v_p,a_p,p1,p2,x_s,v_s\n";
// The bytes of a row to reserve: 9 fields of up to about 19 characters.
constexpr std::size_t kTrajectoryRowBytes = 9 * 19;

void AppendRow(double t, double u, const State& x, double accel,
               internal::CsvWriter* w) {
  for (const double v :
       {t, u, x[kXp], x[kVp], accel, x[kP1], x[kP2], x[kXs], x[kVs]}) {
    w->Number(v);
  }
  w->EndRow();
}

}  // namespace

std::string FormatTrajectoryCsv(const Trajectory& tr) {
  internal::CsvWriter w;
  w.Reserve(tr.t.size() + 1, kTrajectoryRowBytes);
  w.Text(kTrajectoryHeader);
  for (std::size_t k = 0; k < tr.t.size(); ++k) {
    AppendRow(tr.t[k], tr.u[k], tr.x[k], tr.accel[k], &w);
  }
  return w.Take();
}

TrajectoryCsvFormatter::TrajectoryCsvFormatter(std::size_t rows)
    : writer_(std::make_unique<internal::CsvWriter>()) {
  writer_->Reserve(rows + 1, kTrajectoryRowBytes);
  writer_->Text(kTrajectoryHeader);
}

TrajectoryCsvFormatter::~TrajectoryCsvFormatter() = default;

void TrajectoryCsvFormatter::Append(const RecordedRows& rows) {
  for (; formatted_ < rows.count; ++formatted_) {
    const std::size_t k = formatted_;
    AppendRow(rows.t[k], rows.u[k], rows.x[k], rows.accel[k], writer_.get());
  }
}

std::string_view TrajectoryCsvFormatter::text() const {
  return writer_->text();
}

void TrajectoryCsvFormatter::Clear() { writer_->Clear(); }

std::string TrajectoryCsvFormatter::Take() {
  formatted_ = 0;
  return writer_->Take();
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
