#include "hsd/controller/verification.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include "hsd/model/param_file.h"

namespace hsd {

bool VerificationOptions::IsValid(std::string* error) const {
  if (!(duration > 0) || !std::isfinite(duration)) {
    if (error != nullptr) *error = "duration must be a positive number of s";
    return false;
  }
  return simulator.IsValid(error);
}

VerificationRun RunVerification(const Parameters& plant,
                                const Parameters& model, const GainSet& gains,
                                const Signal& x_ref,
                                const VerificationOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid verification options: " + error);
  }
  if (!plant.IsValid(&error)) {
    throw std::invalid_argument("invalid plant: " + error);
  }
  const std::unique_ptr<Controller> controller = MakeController(model, gains);
  ClosedLoopOptions loop;
  loop.sample_time = controller->SampleTime();
  loop.duration = options.duration;
  loop.simulator = options.simulator;
  VerificationRun run;
  run.simulation =
      RunClosedLoop(plant, *controller, x_ref, nullptr, loop, &run.trajectory);
  if (run.trajectory.plant.t.size() >= 2) {
    run.figures = MeasureClosedLoop(run.trajectory, x_ref);
  }
  return run;
}

VerificationRun RunVerification(const Parameters& plant,
                                const Parameters& model,
                                const LinearizingGains& gains,
                                const Signal& x_ref,
                                const VerificationOptions& options) {
  return RunVerification(plant, model, gains.ToGainSet(), x_ref, options);
}

DesignFigures SummarizeRuns(double mass,
                            std::span<const VerificationRun> runs) {
  DesignFigures d;
  d.mass = mass;
  for (const VerificationRun& run : runs) {
    if (!run.simulation.ok() && d.simulated) {
      d.simulated = false;
      d.failure = run.simulation.message;
    }
    const RunMetrics& m = run.figures.run;
    d.itae += m.itae;
    d.rms_error = std::max(d.rms_error, m.rms_error);
    d.saturated_fraction = std::max(d.saturated_fraction, m.saturated_fraction);
    d.peak_u = std::max(d.peak_u, m.peak_u);
    for (const StepMetrics& s : run.figures.steps) {
      ++d.steps;
      // NaN (90 % never reached) must win the maximum, so it is not lost.
      if (std::isnan(s.rise_time) || std::isnan(d.rise_time)) {
        d.rise_time = std::numeric_limits<double>::quiet_NaN();
      } else {
        d.rise_time = std::max(d.rise_time, s.rise_time);
      }
      d.settling_time = std::max(d.settling_time, s.settling_time);
      d.overshoot = std::max(d.overshoot, s.overshoot);
      d.steady_state_error =
          std::max(d.steady_state_error, std::abs(s.steady_state_error));
    }
  }
  return d;
}

std::vector<std::string> Violations(const Requirements& r,
                                    const DesignFigures& f) {
  std::vector<std::string> out;
  if (!f.simulated) {
    out.push_back("the closed loop did not simulate: " + f.failure);
    return out;
  }
  auto check = [&](double value, double limit, const char* what,
                   const char* unit) {
    if (value > limit || std::isnan(value)) {
      out.push_back(std::string(what) + " " + FormatNumber(value) + " " + unit +
                    " > " + FormatNumber(limit) + " " + unit);
    }
  };
  check(f.overshoot, r.max_overshoot, "overshoot", "%");
  check(f.settling_time, r.settling_time, "settling time", "s");
  check(f.steady_state_error, r.steady_state_error, "steady-state error", "m");
  check(f.saturated_fraction, r.saturation_fraction, "saturated fraction", "-");
  return out;
}

}  // namespace hsd
