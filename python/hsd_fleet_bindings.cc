// The fleet's binding hsd._hsd.calibrate_log: one log's calibration as hsd
// calibrate's identify and compare stages run it (identify on the training
// part, compare nominal and calibrated on a held-back part or a validation
// log, the verdict of docs/model.md section 5.8), without tuning, for
// python -m hsd.fleet to run one per log on a cluster. Every figure comes
// from the libraries; the binding only sequences them.
#include "hsd_fleet_bindings.h"

#include <pybind11/stl.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "check_cli.h"
#include "cli_common.h"
#include "figures_json.h"
#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/verdict.h"
#include "hsd/model/log.h"
#include "hsd/model/param_file.h"
#include "hsd_convert.h"
#include "hsd_fit_args.h"
#include "identify_cli.h"

namespace hsd::python {
namespace {

using app::JsonFigure;
using nlohmann::json;

// The training and validation logs: data and validate, or without validate
// data's first (1 - holdout) of its time span and the rest, read through
// the log reader's window so that rows, gaps and lines stay the reader's.
void ReadLogs(const std::string& data, const std::string& validate,
              double holdout, const app::LogFormatCli& format, Log* train,
              Log* validation, json* split) {
  const LogReadOptions ro = app::MakeLogReadOptions(format);
  if (!validate.empty()) {
    *train = ReadLog(data, ro);
    *validation = ReadLog(validate, ro);
    *split = {{"validate", validate}};
    return;
  }
  if (!(holdout > 0 && holdout < 1)) {
    throw std::invalid_argument("holdout must lie in (0, 1), not " +
                                app::Figure(holdout));
  }
  const Log full = ReadLog(data, ro);
  const std::vector<double>& t = full.get(Channel::kT);
  const double t_split = t.front() + (1 - holdout) * (t.back() - t.front());
  LogReadOptions head = ro, tail = ro;
  head.window_end = std::min(ro.window_end, t_split);
  tail.window_start = std::max(ro.window_start, std::nextafter(t_split, 1e300));
  *train = ReadLog(data, head);
  *validation = ReadLog(data, tail);
  *split = {
      {"validate", data}, {"holdout", holdout}, {"split_time_s", t_split}};
}

json EstimatesJson(const IdentifySummary& s, const Parameters& start) {
  json params = json::array();
  for (const ParameterEstimate& e : s.estimates) {
    const ParamSpec& spec = Spec(e.param);
    params.push_back({{"key", spec.key},
                      {"unit", spec.unit},
                      {"start", start[e.param]},
                      {"estimate", e.estimate},
                      {"std", JsonFigure(e.std)},
                      {"lower95", JsonFigure(e.lower95)},
                      {"upper95", JsonFigure(e.upper95)},
                      {"identifiable", e.identifiable},
                      {"at_bound", e.at_bound}});
  }
  return params;
}

// calibrate_log's arguments: the fit keywords, params and its overrides
// (set), data and validate or holdout.
py::dict CalibrateLog(const app::FitCliOptions& fit_options,
                      const app::LogFormatCli& format,
                      const std::string& params, const std::string& data,
                      const std::string& validate, double holdout,
                      const std::vector<std::string>& overrides) {
  const Parameters start = app::LoadParameters(params, overrides);
  Log train, validation;
  json split;
  ReadLogs(data, validate, holdout, format, &train, &validation, &split);
  const IdentifyOptions o = app::MakeIdentifyOptions(fit_options);
  app::RequireLogPassesChecks(train, start, o.free);
  CompareOptions co;
  co.segment_length = o.segment_length;
  co.fit_end_stops = o.fit_end_stops;
  std::string error;
  if (!co.IsValid(&error)) throw std::invalid_argument(error);

  IdentifySummary fit;
  app::IdentifyOutputs files;
  CalibrationVerdict verdict;
  {
    py::gil_scoped_release release;
    fit = Identify(start, train, o);
    if (!fit.ok()) throw std::runtime_error("the fit failed: " + fit.message);
    files = app::FormatIdentifyOutputs(fit, o, data, params, "hsd.fleet");
    // Validated as written, like hsd calibrate: the file is what users get.
    const Parameters calibrated =
        ParseParameterToml(files.toml, "calibrated.toml");
    const CompareResult compare = Compare(validation, {start, calibrated}, co);
    std::vector<StructureFinding> structure =
        StructureFindingsOf(fit.diagnostics, "training fit");
    for (const CompareRun& run : compare.runs[1]) {
      if (run.mode != CompareMode::kSegments || !run.ok) continue;
      for (StructureFinding& f :
           StructureFindingsOf(run.diagnostics, "validation")) {
        structure.push_back(std::move(f));
      }
    }
    verdict = JudgeCalibration(fit, compare, structure);
  }
  json report = {{"identification", files.report},
                 {"parameters", EstimatesJson(fit, start)},
                 {"validation", split},
                 {"verdict", app::VerdictJson(verdict, VerdictOptions())}};
  py::dict out;
  out["toml"] = files.toml;
  out["report"] = ToPython(report);
  out["summary"] = fit.BriefReport();
  return out;
}

}  // namespace

void AddFleetBindings(py::module_& m) {
  DefFit(m, "calibrate_log", &CalibrateLog,
         std::make_tuple(py::arg("params"), py::arg("data"), py::kw_only(),
                         py::arg("validate") = "", py::arg("holdout") = 0.25,
                         py::arg("set") = std::vector<std::string>{}),
         /*default_threads=*/1,
         "One log's calibration as hsd calibrate's identify and compare "
         "stages: identify on data (its first 1 - holdout of the time span "
         "unless validate names a validation log), compare nominal and "
         "calibrated on the rest, and the verdict; returns the calibrated "
         "file text (toml), the report (identification, parameters with std "
         "and 95 % intervals, validation, verdict) and the fit's summary. "
         "params '' is the nominal set; set holds KEY=VALUE overrides; the "
         "fit keywords are hsd identify's");
}

}  // namespace hsd::python
