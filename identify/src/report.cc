#include "hsd/identify/report.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <sstream>

#include "hsd/identify/diagnostics.h"
#include "hsd/model/param_file.h"

#ifndef HSD_VERSION
#error "HSD_VERSION must be defined by the build"
#endif

namespace hsd {
namespace {

// A TOML basic string.
std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// A TOML float: FormatNumber gives the shortest round-trip text, and nan /
// inf are TOML floats too; a decimal point keeps integral values floats.
std::string Float(double v) {
  std::string s = FormatNumber(v);
  if (std::isfinite(v) && s.find_first_of(".eE") == std::string::npos) {
    s += ".0";
  }
  return s;
}

// JSON has no inf or nan: null stands for "not determined".
nlohmann::json JsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

// A channel's residual statistics in the report, each key the field's name;
// the name, unit and fit % are added beside them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ChannelResidualStats, sigma, sigma_estimated,
                                   sigma_optimum, samples, mean, std, rms,
                                   max_abs)

std::string UtcNow() {
  const std::time_t now =
      std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string ToolkitVersion() { return HSD_VERSION; }

namespace {

// The [identification.diagnostics] table: the level, and the findings as
// their messages (report.json has the statistics).
std::string DiagnosticsToml(const MismatchDiagnostics& d) {
  std::ostringstream os;
  os << "\n[identification.diagnostics]\n";
  os << "# Mismatch diagnostics of the fitted trajectory (docs/model.md\n"
        "# section 5); report.json has the correlations and maps.\n";
  if (!d.ok) {
    os << "message = " << Quote(d.message) << "\n";
    return os.str();
  }
  os << "family_level = " << Float(d.family_level) << "\n";
  os << "tests = " << d.num_tests << "\n";
  os << "threshold_z = " << Float(d.threshold) << "\n";
  os << "findings = [";
  for (std::size_t i = 0; i < d.findings.size(); ++i) {
    os << (i == 0 ? "\n  " : ",\n  ") << Quote(d.findings[i].Message());
  }
  os << (d.findings.empty() ? "]\n" : "\n]\n");
  return os.str();
}

}  // namespace

std::string FormatIdentificationToml(const IdentifySummary& s,
                                     const IdentifyOptions& o,
                                     const IdentificationProvenance& src) {
  std::ostringstream os;
  os << "[identification]\n";
  os << "# Written by hsd identify; the loader ignores this table.\n";
  os << "data_file = " << Quote(src.data_file) << "\n";
  os << "data_sha256 = " << Quote(src.data_sha256) << "\n";
  os << "start_file = " << Quote(src.start_file) << "\n";
  os << "samples = " << s.num_samples << "\n";
  os << "segments = " << s.num_segments << "\n";
  os << "end_stop_samples = " << s.end_stop_samples << "  # "
     << (o.fit_end_stops ? "fitted" : "left out of the fit") << "\n";
  os << "segment_length = " << Float(o.segment_length) << "  # [s]\n";
  os << "continuity_weight = " << Float(o.continuity_weight) << "\n";
  os << "jacobian = " << Quote(ToString(o.jacobian)) << "\n";
  os << "loss = " << Quote(ToString(o.loss)) << "\n";
  os << "initial_cost = " << Float(s.initial_cost) << "\n";
  os << "final_cost = " << Float(s.final_cost) << "\n";
  os << "reduced_chi2 = " << Float(s.reduced_chi2) << "\n";
  os << "reduced_chi2_spreads = " << Float(s.chi2_spreads)
     << "  # (reduced_chi2 - 1) / its sampling std\n";
  os << "iterations = " << s.iterations << "\n";
  os << "termination = " << Quote(ToString(s.termination)) << "\n";
  os << "ceres_termination = " << Quote(s.ceres_termination) << "\n";
  os << "starts = " << s.starts.size() << "\n";
  os << "wall_time = " << Float(s.wall_time) << "  # [s]\n";
  os << "toolkit_version = " << Quote(src.version) << "\n";
  os << "date = " << Quote(src.date) << "\n";
  os << "warnings = [";
  for (std::size_t i = 0; i < s.warnings.size(); ++i) {
    os << (i == 0 ? "\n  " : ",\n  ") << Quote(s.warnings[i]);
  }
  os << (s.warnings.empty() ? "]\n" : "\n]\n");
  os << "\n[identification.noise_sigma]\n";
  os << "# Noise standard deviation per channel [SI]; estimated ones come\n"
        "# from the third difference of the data.\n";
  for (const ChannelResidualStats& c : s.channels) {
    os << c.name << " = " << Float(c.sigma) << "  # "
       << (c.sigma_estimated ? "estimated" : "given") << "\n";
  }
  // Before the parameter tables, which end the file (a reader checks the
  // last one's last key to see the file is complete).
  os << DiagnosticsToml(s.diagnostics);
  for (const ParameterEstimate& e : s.estimates) {
    const ParamSpec& spec = Spec(e.param);
    os << "\n[identification.parameters." << Quote(std::string(spec.key))
       << "]\n";
    os << "unit = " << Quote(std::string(spec.unit)) << "\n";
    os << "start = " << Float(e.start) << "\n";
    os << "estimate = " << Float(e.estimate) << "\n";
    os << "std = " << Float(e.std) << "\n";
    os << "interval95 = [" << Float(e.lower95) << ", " << Float(e.upper95)
       << "]\n";
    os << "interval95_kind = " << Quote(ToString(e.interval_kind)) << "\n";
    if (std::isfinite(e.profile_lower95)) {
      os << "profile95 = [" << Float(e.profile_lower95) << ", "
         << Float(e.profile_upper95) << "]"
         << (e.profile_open ? "  # open: reached the profile's range" : "")
         << "\n";
    }
    os << "bounds = [" << Float(e.lower_bound) << ", " << Float(e.upper_bound)
       << "]\n";
    os << "identifiable = " << (e.identifiable ? "true" : "false") << "\n";
  }
  return os.str();
}

namespace {

nlohmann::json EstimateJson(const ParameterEstimate& e) {
  const ParamSpec& spec = Spec(e.param);
  return {{"key", spec.key},
          {"unit", spec.unit},
          {"log_scale", spec.log_scale},
          {"start", e.start},
          {"estimate", e.estimate},
          {"std", JsonNumber(e.std)},
          {"lower95", JsonNumber(e.lower95)},
          {"upper95", JsonNumber(e.upper95)},
          {"interval_kind", ToString(e.interval_kind)},
          {"profile_lower95", JsonNumber(e.profile_lower95)},
          {"profile_upper95", JsonNumber(e.profile_upper95)},
          {"profile_open", e.profile_open},
          {"lower_bound", e.lower_bound},
          {"upper_bound", e.upper_bound},
          {"at_bound", e.at_bound},
          {"identifiable", e.identifiable}};
}

nlohmann::json ChannelsJson(const std::vector<ChannelResidualStats>& stats) {
  nlohmann::json channels = nlohmann::json::array();
  for (const ChannelResidualStats& c : stats) {
    nlohmann::json channel = c;
    channel["channel"] = c.name;
    channel["unit"] = SiUnit(c.kind).name;
    channel["fit_percent"] = JsonNumber(c.fit_percent);
    channels.push_back(channel);
  }
  return channels;
}

}  // namespace

nlohmann::json IdentificationReportJson(const IdentifySummary& s,
                                        const IdentifyOptions& o,
                                        const IdentificationProvenance& src) {
  using nlohmann::json;
  json j;
  j["toolkit_version"] = src.version;
  j["date"] = src.date;
  j["data"] = {{"file", src.data_file},
               {"sha256", src.data_sha256},
               {"samples", s.num_samples},
               {"end_stop_samples", s.end_stop_samples},
               {"end_stops_fitted", o.fit_end_stops}};
  j["start_file"] = src.start_file;
  j["termination"] = ToString(s.termination);
  j["ceres_termination"] = s.ceres_termination;
  j["message"] = s.message;
  j["iterations"] = s.iterations;
  j["initial_cost"] = JsonNumber(s.initial_cost);
  j["final_cost"] = JsonNumber(s.final_cost);
  j["reduced_chi2"] = JsonNumber(s.reduced_chi2);
  j["reduced_chi2_spreads"] = JsonNumber(s.chi2_spreads);
  j["open_joints"] = s.open_joints;
  j["wall_time_s"] = s.wall_time;
  j["formulation"] = {{"segments", s.num_segments},
                      {"segment_length_s", o.segment_length},
                      {"continuity_weight", o.continuity_weight},
                      {"residuals", s.num_residuals},
                      {"unknowns", s.num_unknowns},
                      {"jacobian", ToString(o.jacobian)},
                      {"loss", ToString(o.loss)},
                      {"loss_scale_sigma", o.loss_scale}};
  j["counters"] = {{"jacobian_evaluations", s.jacobian_evaluations},
                   {"residual_evaluations", s.residual_evaluations},
                   {"segment_integrations", s.segment_integrations}};
  j["covariance_ok"] = s.covariance_ok;
  j["impossible_segments"] = s.impossible_segments;
  j["impossible_state"] = s.impossible_state;
  j["jacobian_rank"] = s.jacobian_rank;
  json params = json::array();
  json keys = json::array();
  for (const ParameterEstimate& e : s.estimates) {
    keys.push_back(Spec(e.param).key);
    params.push_back(EstimateJson(e));
  }
  j["parameters"] = params;
  json matrix = json::array();
  for (const auto& row : s.correlation) {
    json r = json::array();
    for (const double v : row) r.push_back(JsonNumber(v));
    matrix.push_back(r);
  }
  j["correlation"] = {{"keys", keys}, {"matrix", matrix}};
  j["channels"] = ChannelsJson(s.channels);
  j["diagnostics"] = DiagnosticsJson(s.diagnostics);
  j["warnings"] = s.warnings;
  j["notes"] = s.notes;
  json starts = json::array();
  for (const StartResult& r : s.starts) {
    starts.push_back({{"index", r.index},
                      {"termination", ToString(r.termination)},
                      {"message", r.message},
                      {"initial_cost", JsonNumber(r.initial_cost)},
                      {"final_cost", JsonNumber(r.final_cost)},
                      {"iterations", r.iterations},
                      {"start", r.start},
                      {"estimates", r.estimates}});
  }
  json spread = json::object();
  for (std::size_t i = 0; i < s.estimates.size() && i < s.spread_min.size();
       ++i) {
    spread[std::string(Spec(s.estimates[i].param).key)] = {s.spread_min[i],
                                                           s.spread_max[i]};
  }
  j["multistart"] = {{"starts", s.starts.size()},
                     {"best", s.best_start},
                     {"within_1_percent_of_best", s.starts_near_best},
                     {"spread", spread},
                     {"runs", starts}};
  if (!s.logs.empty()) {
    json logs = json::array();
    json per_log = json::array();
    for (const Param p : o.per_log) per_log.push_back(Spec(p).key);
    for (std::size_t i = 0; i < s.logs.size(); ++i) {
      const LogFitSummary& l = s.logs[i];
      json estimates = json::array();
      for (const ParameterEstimate& e : l.estimates) {
        estimates.push_back(EstimateJson(e));
      }
      logs.push_back(
          {{"file", l.name},
           {"sha256", i < src.log_sha256.size() ? src.log_sha256[i] : ""},
           {"samples", l.num_samples},
           {"segments", l.num_segments},
           {"channels", ChannelsJson(l.channels)},
           {"parameters", estimates}});
    }
    j["per_log"] = per_log;
    j["logs"] = logs;
  }
  return j;
}

}  // namespace hsd
