// CompareReportJson: the comparison as JSON (hsd/identify/compare_report.h).
#include "hsd/identify/compare_report.h"

#include <cmath>

#include "hsd/identify/diagnostics.h"
#include "hsd/identify/report.h"
#include "hsd/model/units.h"

namespace hsd {
namespace {

nlohmann::json Number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json CompareReportJson(const CompareResult& result,
                                 const std::vector<std::string>& labels,
                                 const CompareOptions& options,
                                 const std::string& data_file) {
  using nlohmann::json;
  json sets = json::array();
  for (std::size_t i = 0; i < result.runs.size(); ++i) {
    json modes = json::object();
    for (const CompareRun& run : result.runs[i]) {
      json channels = json::array();
      for (const ChannelFit& c : run.channels) {
        channels.push_back({{"channel", c.name},
                            {"unit", SiUnit(c.kind).name},
                            {"fit_percent", Number(c.fit_percent)},
                            {"rms", Number(c.rms)}});
      }
      json m = {
          {"ok", run.ok}, {"message", run.message}, {"channels", channels}};
      if (run.mode == CompareMode::kSegments && run.ok) {
        m["diagnostics"] = DiagnosticsJson(run.diagnostics);
      }
      modes[ToString(run.mode)] = m;
    }
    sets.push_back(
        {{"params", i < labels.size() ? labels[i] : ""}, {"runs", modes}});
  }
  return {{"toolkit_version", ToolkitVersion()},
          {"data", {{"file", data_file}, {"samples", result.t.size()}}},
          {"segment_length_s", options.segment_length},
          {"segments", result.num_segments},
          {"rtol", options.rtol},
          {"ok", result.ok()},
          {"sets", sets}};
}

}  // namespace hsd
