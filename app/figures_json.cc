#include "figures_json.h"

#include <cmath>

namespace hsd::app {

nlohmann::json JsonFigure(double v) {
  if (std::isfinite(v)) return v;
  return nullptr;
}

nlohmann::json GainsJson(const GainSet& gains) {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < gains.specs().size(); ++i) {
    j[std::string(gains.specs()[i].name)] = gains[i];
  }
  return j;
}

nlohmann::json ClosedLoopFiguresJson(const ClosedLoopFigures& f) {
  nlohmann::json j;
  j["itae"] = JsonFigure(f.run.itae);
  j["rms_error"] = JsonFigure(f.run.rms_error);
  j["peak_u"] = JsonFigure(f.run.peak_u);
  j["saturated_fraction"] = JsonFigure(f.run.saturated_fraction);
  j["steps"] = nlohmann::json::array();
  for (const StepMetrics& s : f.steps) {
    j["steps"].push_back(
        {{"time", s.step.time},
         {"from", s.step.from},
         {"to", s.step.to},
         {"rise_time", JsonFigure(s.rise_time)},
         {"settling_time", JsonFigure(s.settling_time)},
         {"settled", s.settled()},
         {"overshoot", JsonFigure(s.overshoot)},
         {"steady_state_error", JsonFigure(s.steady_state_error)},
         {"hold",
          {{"start", s.hold.start},
           {"end", s.hold.end},
           {"peak_to_peak", JsonFigure(s.hold.peak_to_peak)},
           {"sign_changes", s.hold.sign_changes},
           {"limit_cycle", s.hold.limit_cycle},
           {"frequency", JsonFigure(s.hold.frequency)}}}});
  }
  return j;
}

nlohmann::json DesignFiguresJson(const DesignFigures& f) {
  return {{"mass", f.mass},
          {"simulated", f.simulated},
          {"failure", f.failure},
          {"itae", JsonFigure(f.itae)},
          {"rms_error", JsonFigure(f.rms_error)},
          {"rise_time", JsonFigure(f.rise_time)},
          {"settling_time", JsonFigure(f.settling_time)},
          {"overshoot", JsonFigure(f.overshoot)},
          {"steady_state_error", JsonFigure(f.steady_state_error)},
          {"saturated_fraction", JsonFigure(f.saturated_fraction)},
          {"peak_u", JsonFigure(f.peak_u)},
          {"hold_peak_to_peak", JsonFigure(f.hold_peak_to_peak)},
          {"hold_sign_changes", f.hold_sign_changes},
          {"limit_cycle", f.limit_cycle},
          {"cycle_frequency", JsonFigure(f.cycle_frequency)},
          {"steps", f.steps}};
}

nlohmann::json VerdictJson(const CalibrationVerdict& v,
                           const VerdictOptions& options) {
  nlohmann::json validation = nlohmann::json::array();
  for (const ChannelValidation& c : v.validation) {
    validation.push_back(
        {{"channel", c.name},
         {"nominal_fit_percent", JsonFigure(c.nominal_fit_percent)},
         {"calibrated_fit_percent", JsonFigure(c.calibrated_fit_percent)},
         {"nominal_rms", JsonFigure(c.nominal_rms)},
         {"calibrated_rms", JsonFigure(c.calibrated_rms)},
         {"worse", c.worse}});
  }
  return {{"level", ToString(v.level)},
          {"reasons", v.reasons},
          {"reservations", v.reservations},
          {"line", v.Line()},
          {"reduced_chi2", JsonFigure(v.reduced_chi2)},
          {"reduced_chi2_spread", JsonFigure(v.chi2_spread)},
          {"reduced_chi2_band", JsonFigure(v.chi2_band)},
          {"validation_mode", ToString(options.validation_mode)},
          {"validation", validation}};
}

}  // namespace hsd::app
