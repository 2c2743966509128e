#include "hsd/controller/verification.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "hsd/controller/margins.h"
#include "hsd/model/param_file.h"

namespace hsd {
namespace {

// value, known to be beyond limit (above it, or below when !above), to 4
// significant digits, or to as many more as it takes not to print it on
// the limit's side.
std::string ValueBeyond(double value, double limit, bool above) {
  for (const int digits : {4, 6, 9}) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", digits, value);
    const double printed = std::strtod(buf, nullptr);
    if (above ? printed > limit : printed < limit) return buf;
  }
  return FormatNumber(value);
}

}  // namespace

bool VerificationOptions::IsValid(std::string* error) const {
  if (!(duration > 0) || !std::isfinite(duration)) {
    if (error != nullptr) *error = "duration must be a positive number of s";
    return false;
  }
  return simulator.IsValid(error) && hold.IsValid(error);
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
    run.figures = MeasureClosedLoop(run.trajectory, x_ref, options.hold);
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
  double cycle_p2p = 0;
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
    // A run without steps (a smooth reference) is one window from t = 0.
    if (run.figures.steps.empty() && m.still_itae > 0) {
      d.normalized_itae += m.itae / m.still_itae;
    }
    for (const StepMetrics& s : run.figures.steps) {
      ++d.steps;
      d.normalized_itae += s.normalized_itae();
      if (std::isnan(s.rise_time)) {
        ++d.unreached_steps;
        const double z = 1.0 - s.steady_state_error / s.step.amplitude();
        d.unreached_shortfall +=
            std::isnan(z) ? 1.0 : std::clamp((0.9 - z) / 0.9, 0.0, 1.0);
      }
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
      const HoldMetrics& h = s.hold;
      if (std::isnan(h.peak_to_peak)) continue;
      d.hold_sign_changes = std::max(d.hold_sign_changes, h.sign_changes);
      if (h.limit_cycle && (!d.limit_cycle || h.peak_to_peak > cycle_p2p)) {
        d.limit_cycle = true;
        cycle_p2p = h.peak_to_peak;
        d.cycle_frequency = h.frequency;
      }
      d.hold_peak_to_peak = std::max(d.hold_peak_to_peak, h.peak_to_peak);
    }
  }
  return d;
}

void AddMargins(const Parameters& plant, const Parameters& model,
                const GainSet& gains, DesignFigures* figures) {
  const LoopMargins m = ComputeMargins(plant, model, gains);
  figures->delay_margin =
      m.ok ? m.delay_margin : std::numeric_limits<double>::quiet_NaN();
  figures->gain_margin =
      m.ok ? m.gain_margin : std::numeric_limits<double>::quiet_NaN();
}

std::vector<std::string> Violations(const Requirements& r,
                                    const DesignFigures& f) {
  std::vector<std::string> out;
  if (!f.simulated) {
    out.push_back("the closed loop did not simulate: " + f.failure);
    return out;
  }
  auto check = [&](double value, double limit, const std::string& what,
                   const std::string& unit) {
    if (!(value > limit) && !std::isnan(value)) return;
    const std::string with_unit = unit.empty() ? "" : " " + unit;
    if (std::isnan(value)) {
      out.push_back(what + " n/a (limit " + FormatNumber(limit) + with_unit +
                    ")");
    } else if (std::isinf(value) && what == "settling time") {
      out.push_back(what + ": not settled (limit " + FormatNumber(limit) +
                    with_unit + ")");
    } else {
      out.push_back(what + " " + ValueBeyond(value, limit, true) + with_unit +
                    " > " + FormatNumber(limit) + with_unit);
    }
  };
  // A lower bound; 0 is none.
  auto check_min = [&](double value, double limit, const std::string& what,
                       const std::string& unit) {
    if (!(limit > 0) || value >= limit) return;
    const std::string with_unit = unit.empty() ? "" : " " + unit;
    if (std::isnan(value)) {
      out.push_back(what + " n/a (limit " + FormatNumber(limit) + with_unit +
                    ")");
    } else {
      out.push_back(what + " " + ValueBeyond(value, limit, false) + with_unit +
                    " < " + FormatNumber(limit) + with_unit);
    }
  };
  check(f.overshoot, r.max_overshoot, "overshoot", "%");
  check(f.settling_time, r.settling_time, "settling time", "s");
  check(f.steady_state_error, r.steady_state_error, "steady-state error", "m");
  check(f.saturated_fraction, r.saturation_fraction, "saturated fraction", "");
  check(f.hold_peak_to_peak, r.max_hold_peak_to_peak, "hold peak-to-peak", "m");
  check(f.hold_sign_changes, r.max_hold_sign_changes, "hold sign changes of u",
        "");
  check_min(f.delay_margin, r.min_delay_margin, "delay margin", "s");
  check_min(f.gain_margin, r.min_gain_margin, "gain margin", "");
  return out;
}

}  // namespace hsd
