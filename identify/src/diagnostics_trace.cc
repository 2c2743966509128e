// Where the mismatch diagnostics get their residuals: the shooting
// trajectory of a fit or a comparison (the model over segments started from
// the fitted or measured states), and the diagnosis as JSON for reports and
// tools/plot.py.
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "channel_eval.h"
#include "diagnostics_internal.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/model/log.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

nlohmann::json Number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

// The JSON of the diagnostics' parts: each key is the field's name.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ResidualBin, lower, upper, center, samples,
                                   effective_samples, mean, standard_error,
                                   tested, significant)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ResidualMap, variable, unit,
                                   autocorrelation_time, slope, slope_z,
                                   explained, bins)
// Without the severity, the message and the two numbers that may be
// non-finite, which the report writes beside these.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(Finding, id, channel, pattern, statistic,
                                   cause, action, advice)
// Without name and kind, which the report writes as "channel" and "unit".
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ChannelDiagnostics, samples, mean, std,
                                   mean_standard_error, autocorrelation_time,
                                   autocorrelation, autocorrelation_band,
                                   cross_correlation, cross_correlation_band,
                                   ljung_box, ljung_box_p,
                                   fraction_outside_band, maps)

namespace internal {

MismatchDiagnostics DiagnoseShooting(const ShootingProblem& problem,
                                     const double* theta, const double* states,
                                     const Log& log,
                                     const DiagnosticsOptions& options) {
  MismatchDiagnostics d;
  std::string error;
  if (!options.IsValid(&error)) {
    d.message = "invalid diagnostics options: " + error;
    return d;
  }
  ResidualTrace trace;
  if (!problem.Simulate(theta, states, &trace.model, &error)) {
    d.message = "the model trajectory failed: " + error;
    return d;
  }
  const Parameters params =
      theta != nullptr ? problem.ParametersAt(theta) : problem.start();
  trace.t = log.get(Channel::kT);
  trace.u = log.get(Channel::kU);
  if (trace.t.size() != trace.model.size()) {
    d.message = "the model trajectory and the log differ in length";
    return d;
  }
  for (int j = 0; j < problem.num_segments(); ++j) {
    trace.segment_starts.push_back(
        static_cast<std::size_t>(problem.segment(j).first));
  }
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t c = 0; c < problem.channels().size(); ++c) {
    const OutputChannel& ch = problem.channels()[c];
    const std::vector<double>& y = problem.measured(static_cast<int>(c));
    ResidualTrace::Channel rc;
    rc.name = ch.name;
    rc.kind = ch.kind;
    rc.state = ch.state;
    rc.residual.assign(y.size(), kNaN);
    for (std::size_t k = 0; k < y.size() && k < trace.model.size(); ++k) {
      if (std::isfinite(y[k])) {
        rc.residual[k] = Predict(ch, trace.model[k], params) - y[k];
      }
    }
    trace.channels.push_back(std::move(rc));
  }
  try {
    return DiagnoseResiduals(trace, params, options);
  } catch (const std::exception& e) {
    d.message = e.what();
    return d;
  }
}

}  // namespace internal

nlohmann::json DiagnosticsJson(const MismatchDiagnostics& d) {
  using nlohmann::json;
  json j;
  j["ok"] = d.ok;
  if (!d.ok) {
    j["message"] = d.message;
    return j;
  }
  j["max_lag"] = d.max_lag;
  j["sample_time_s"] = d.sample_time;
  j["band_z"] = d.band_z;
  j["family_level"] = d.family_level;
  j["tests"] = d.num_tests;
  j["threshold_z"] = d.threshold;
  json findings = json::array();
  for (const Finding& f : d.findings) {
    json finding = f;
    finding["severity"] = ToString(f.severity);
    finding["value"] = Number(f.value);
    finding["threshold"] = Number(f.threshold);
    finding["message"] = f.Message();
    findings.push_back(finding);
  }
  j["findings"] = findings;
  json channels = json::array();
  for (const ChannelDiagnostics& c : d.channels) {
    json channel = c;
    channel["channel"] = c.name;
    channel["unit"] = SiUnit(c.kind).name;
    // The rate regression of a chamber pressure (docs/model.md section
    // 5.9): what the air and supply_sag findings are judged from.
    channel["rates"] = nullptr;
    if (c.rates_ok) {
      channel["rates"] = {{"air_coefficient", Number(c.air_coefficient)},
                          {"air_z", Number(c.air_z)},
                          {"air_amplitude", Number(c.air_amplitude)},
                          {"sag_coefficient", Number(c.sag_coefficient)},
                          {"sag_z", Number(c.sag_z)},
                          {"sag_amplitude", Number(c.sag_amplitude)}};
    }
    channels.push_back(channel);
  }
  j["channels"] = channels;
  return j;
}

}  // namespace hsd
