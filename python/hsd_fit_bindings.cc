// hsd._hsd's compare, read_experiments and identify: one log (a CSV path
// or a dict of arrays), several (a list of paths, as --data A --data B) or
// an experiments file (--experiments), read and fitted by the CLI's own
// steps (app/identify_cli.h: LoadFitData, SetsForExperiment,
// IdentifyFitData), so that results and messages are the commands'.
#include "hsd_fit_bindings.h"

#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "check_cli.h"
#include "cli_common.h"
#include "hsd/identify/compare.h"
#include "hsd/identify/compare_report.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/report.h"
#include "hsd/model/experiments_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/log.h"
#include "hsd_convert.h"
#include "hsd_fit_args.h"
#include "identify_cli.h"

namespace py = pybind11;

namespace hsd::python {
namespace {

// The logs of a fit or comparison as the CLI's LoadFitData reads them:
// data as --data (a path, or a list of paths for --data A --data B),
// experiments as --experiments, per_log as --per-log.
app::FitData FitDataArg(const py::object& data, const std::string& experiments,
                        const std::vector<std::string>& per_log,
                        const app::LogFormatCli& format) {
  app::FitDataCli cli;
  if (!data.is_none()) {
    if (!experiments.empty()) {
      throw std::invalid_argument(
          "data excludes experiments: give the logs in one of them");
    }
    const bool list =
        py::isinstance<py::list>(data) || py::isinstance<py::tuple>(data);
    for (const py::handle h :
         list ? py::iter(data) : py::iter(py::make_tuple(data))) {
      if (py::isinstance<py::dict>(h)) {
        throw std::invalid_argument(
            "a dict of arrays is one log: give several logs as CSV paths or "
            "an experiments file");
      }
      cli.data.push_back(py::str(h).cast<std::string>());
    }
  }
  cli.experiments = experiments;
  cli.per_log = per_log;
  return app::LoadFitData(cli, app::MakeLogReadOptions(format));
}

// compare's result on one log: the report (hsd compare --report), the
// table, and the predicted traces per set and mode.
py::dict CompareLog(const Log& log, const std::vector<Parameters>& sets,
                    const std::vector<std::string>& labels,
                    const CompareOptions& o) {
  CompareResult result;
  {
    py::gil_scoped_release release;
    result = Compare(log, sets, o);
  }
  py::dict out;
  out["report"] = ToPython(CompareReportJson(result, labels, o, log.path));
  out["table"] = FormatCompareTable(result, labels);
  out["t"] = ToArray(result.t);
  py::list traces;
  for (const auto& pair : result.runs) {
    py::dict modes;
    for (const CompareRun& run : pair) {
      py::dict channels;
      for (std::size_t c = 0; c < result.channels.size(); ++c) {
        if (c < run.predicted.size()) {
          channels[py::str(result.channels[c].name)] =
              ToArray(run.predicted[c]);
        }
      }
      modes[py::str(ToString(run.mode))] = channels;
    }
    traces.append(modes);
  }
  out["predicted"] = traces;
  return out;
}

// One log (a path or arrays): CompareLog's dict; a list of paths or an
// experiments file: {"logs": [...]}, one CompareLog dict per log (with its
// name) of the sets with the log's known values, as hsd compare prints one
// table per log.
py::dict CompareBinding(const py::object& data, const py::list& params,
                        double segment_length, double rtol,
                        const std::vector<std::string>& columns,
                        const std::string& separator,
                        const std::string& experiments) {
  std::vector<Parameters> sets;
  std::vector<std::string> labels;
  for (const py::handle h : params) {
    const py::object o = py::reinterpret_borrow<py::object>(h);
    sets.push_back(ParamsArg(o));
    labels.push_back(py::isinstance<py::dict>(o)
                         ? "set " + std::to_string(sets.size())
                         : PathOrEmpty(o));
  }
  if (sets.empty()) throw std::invalid_argument("give at least one set");
  CompareOptions o;
  o.segment_length = segment_length;
  o.rtol = rtol;
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  if (experiments.empty() && !py::isinstance<py::list>(data) &&
      !py::isinstance<py::tuple>(data)) {
    const Log log = LogArg(data, columns, separator);
    app::RequireLogPassesChecks(log, sets.front());
    return CompareLog(log, sets, labels, o);
  }
  app::LogFormatCli format;
  format.columns = columns;
  format.separator = separator;
  const app::FitData logs = FitDataArg(data, experiments, {}, format);
  py::list per_log;
  for (const Experiment& e : logs.experiments) {
    const std::vector<Parameters> at = app::SetsForExperiment(sets, e);
    app::RequireLogPassesChecks(e.log, at.front());
    py::dict one = CompareLog(e.log, at, labels, o);
    one["name"] = e.name;
    per_log.append(one);
  }
  py::dict out;
  out["logs"] = per_log;
  return out;
}

// identify on one log (a path or a dict of arrays), several (a list of
// paths) or an experiments file, through the CLI's steps: LoadFitData, the
// log checks, the unresolved-dynamics warning and IdentifyFitData.
py::dict IdentifyBinding(const app::FitCliOptions& fit,
                         const app::LogFormatCli& format,
                         const py::object& params, const py::object& data,
                         const std::vector<std::string>& per_log,
                         const std::string& experiments,
                         const py::object& progress) {
  const Parameters start = ParamsArg(params);
  const bool arrays = py::isinstance<py::dict>(data);
  app::FitData logs;
  if (arrays) {
    if (!experiments.empty() || !per_log.empty()) {
      throw std::invalid_argument(
          "a dict of arrays is one log: give several logs as CSV paths or "
          "an experiments file");
    }
    logs.experiments.push_back({"<arrays>", LogArg(data, {}, ""), {}});
  } else {
    logs = FitDataArg(data, experiments, per_log, format);
  }
  IdentifyOptions o = app::MakeIdentifyOptions(fit);
  std::string unresolved;
  for (const Experiment& e : logs.experiments) {
    app::RequireLogPassesChecks(e.log, start, o.free);
    if (unresolved.empty()) {
      unresolved = app::UnresolvedDynamicsWarning(start, e.log);
    }
  }
  auto callback = std::make_shared<Progress>();
  if (!progress.is_none()) {
    callback->callback = progress;
    o.progress = [callback](std::string_view line) {
      callback->Call([&] { return py::str(std::string(line)); });
    };
  }
  IdentifySummary summary;
  {
    py::gil_scoped_release release;
    summary = app::IdentifyFitData(start, logs, o);
  }
  callback->Rethrow();
  if (!unresolved.empty()) {
    summary.warnings.insert(summary.warnings.begin(), unresolved);
  }
  if (!summary.ok()) {
    throw std::runtime_error("the fit failed: " + summary.message);
  }
  py::dict out;
  out["params"] = ParamsToDict(summary.calibrated);
  if (arrays) {
    IdentificationProvenance src;
    src.data_file = logs.experiments[0].log.path;
    src.start_file = PathOrEmpty(params);
    src.date = UtcNow();
    src.version = ToolkitVersion();
    out["report"] = ToPython(IdentificationReportJson(summary, o, src));
  } else {
    const app::IdentifyOutputs files = app::FormatIdentifyOutputs(
        summary, o, logs.paths, PathOrEmpty(params), "hsd.identify");
    out["toml"] = files.toml;
    out["report"] = ToPython(files.report);
  }
  // Each log's own set (the shared and its per_log estimates, its known
  // values); its statistics and estimates are the report's "logs".
  py::list per_log_sets;
  for (const LogFitSummary& l : summary.logs) {
    py::dict one;
    one["name"] = l.name;
    one["params"] = ParamsToDict(l.calibrated);
    per_log_sets.append(one);
  }
  if (!summary.logs.empty()) out["logs"] = per_log_sets;
  out["summary"] = summary.BriefReport();
  return out;
}

// An experiments file's [[log]] tables as ReadExperimentsFile parses them
// (defaults: column and separator as --column, --separator): data as
// written, path resolved, set {key: value}, columns {channel: mapping}
// of the table (or the defaults), separator ("" detects) and line.
py::list ReadExperimentsBinding(const std::string& path,
                                const std::vector<std::string>& columns,
                                const std::string& separator) {
  app::LogFormatCli format;
  format.columns = columns;
  format.separator = separator;
  py::list out;
  for (const ExperimentEntry& e :
       ReadExperimentsFile(path, app::MakeLogReadOptions(format))) {
    py::dict set;
    for (const auto& [p, v] : e.set) set[py::str(std::string(Spec(p).key))] = v;
    py::dict mapping;
    for (const ChannelSpec& c : ChannelTable()) {
      const std::string& m = e.read.columns.mapping(c.id);
      if (!m.empty()) {
        mapping[py::str(std::string(c.name))] = m.substr(m.find('=') + 1);
      }
    }
    const char s = e.read.separator;
    py::dict r;
    r["data"] = e.data;
    r["path"] = e.path;
    r["set"] = set;
    r["columns"] = mapping;
    r["separator"] = s == 0      ? ""
                     : s == '\t' ? "tab"
                     : s == ' '  ? "space"
                                 : std::string(1, s);
    r["line"] = e.line;
    out.append(r);
  }
  return out;
}

}  // namespace

void AddFitBindings(py::module_& m) {
  m.def("compare", &CompareBinding, py::arg("data"), py::arg("params"),
        py::kw_only(),
        py::arg("segment_length") = CompareOptions().segment_length,
        py::arg("rtol") = CompareOptions().rtol,
        py::arg("column") = std::vector<std::string>{},
        py::arg("separator") = "", py::arg("experiments") = "",
        "hsd compare: the fit of each parameter set on a log; the report is "
        "the JSON of hsd compare --report. data a list of paths (or None "
        "with experiments, an experiments file): {'logs': [...]}, one such "
        "result per log, named, each set with the log's known values");
  m.def("read_experiments", &ReadExperimentsBinding, py::arg("path"),
        py::kw_only(), py::arg("column") = std::vector<std::string>{},
        py::arg("separator") = "",
        "An experiments file (--experiments) as hsd reads it: per [[log]] "
        "data (as written), path (resolved), set {key: value, SI}, columns "
        "{channel: 'COLUMN[:UNIT]'}, separator ('' detects) and line");
  DefFit(m, "identify", &IdentifyBinding,
         std::make_tuple(
             py::arg("params"), py::arg("data") = py::none(), py::kw_only(),
             py::arg("per_log") = std::vector<std::string>{},
             py::arg("experiments") = "", py::arg("progress") = py::none()),
         app::DefaultThreads(),
         "hsd identify: fits parameters to a log (data a path or a dict of "
         "arrays), to several with every parameter shared but per_log (data "
         "a list of paths, or experiments an experiments file); returns "
         "the calibrated params, the report (report.json, with 'logs' "
         "per log), the calibrated file text and, for several logs, 'logs': "
         "each log's name and params");
}

}  // namespace hsd::python
