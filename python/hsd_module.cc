// The extension hsd._hsd: the toolkit's library calls on numpy arrays and
// plain dicts. Options are the CLI's option structs, filled by the same
// translation functions (app/*_cli.h), so a keyword here means what the
// flag of the same name means there; library errors reach Python as
// exceptions with the CLI's messages (std::invalid_argument -> ValueError,
// anything else -> RuntimeError). Solves run without the GIL; progress
// callbacks take it back for each call.
#include <pybind11/complex.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <complex>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "check_cli.h"
#include "cli_common.h"
#include "figures_json.h"
#include "hsd/controller/export.h"
#include "hsd/controller/frequency_response.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/tuner.h"
#include "hsd/controller/verification.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/log_check.h"
#include "hsd/identify/report.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/log.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal.h"
#include "hsd/model/signal_spec.h"
#include "hsd/model/simulator.h"
#include "hsd_convert.h"
#include "hsd_fit_bindings.h"
#include "hsd_fleet_bindings.h"
#include "hsd_profile_binding.h"
#include "identify_cli.h"
#include "tune_cli.h"
#include "verify_internal.h"

namespace py = pybind11;

namespace hsd::python {
namespace {

// --- Bindings ---------------------------------------------------------

// A trajectory's states as arrays keyed x_p, v_p, p1, p2, x_s, v_s, with
// accel the acceleration a_p after v_p.
void AddStateColumns(const Trajectory& tr, bool accel, py::dict* out) {
  const char* names[] = {"x_p", "v_p", "p1", "p2", "x_s", "v_s"};
  for (int i = 0; i < kNumStates; ++i) {
    std::vector<double> c(tr.x.size());
    for (std::size_t k = 0; k < c.size(); ++k) c[k] = tr.x[k][i];
    (*out)[names[i]] = ToArray(c);
    if (accel && i == kVp) (*out)["a_p"] = ToArray(tr.accel);
  }
}

// One row of param_table(): a parameter's or a [controller] gain's spec.
template <typename Spec>
py::dict SpecRow(const Spec& s, const std::string& key) {
  py::dict r;
  r["key"] = key;
  r["symbol"] = std::string(s.symbol);
  r["description"] = std::string(s.description);
  r["unit"] = std::string(s.unit);
  r["nominal"] = s.nominal;
  r["min"] = s.min;
  r["max"] = s.max;
  r["range"] = RangeText(s);
  r["required"] = s.required;
  r["log_scale"] = s.log_scale;
  r["source"] = std::string(s.source);
  return r;
}

py::list ParamTable() {
  py::list rows;
  for (const ParamSpec& s : ParameterTable()) {
    rows.append(SpecRow(s, std::string(s.key)));
  }
  for (const GainSpec& g : ControllerSectionTable()) {
    rows.append(SpecRow(g, ControllerKey(g)));
  }
  return rows;
}

void SaveParams(const py::dict& d, const std::string& path) {
  SaveParameterFile(path, DictToParams(d));
}

py::dict Simulate(const py::object& params, const Array& t_in,
                  const Array& u_in, const std::optional<Array>& force_in,
                  double rtol, double atol_scale,
                  const std::string& end_stops) {
  const Parameters p = ParamsArg(params);
  const std::vector<double> t = ToVector(t_in, "t");
  const std::vector<double> u = ToVector(u_in, "u");
  if (t.empty() || t.size() != u.size()) {
    throw std::invalid_argument("t and u must be non-empty and of one length");
  }
  if (end_stops != "contact" && end_stops != "error") {
    throw std::invalid_argument("end_stops must be 'contact' or 'error'");
  }
  SimulatorOptions o;
  o.rtol = rtol;
  for (double& a : o.atol) a *= atol_scale;
  o.end_stop =
      end_stops == "error" ? EndStopPolicy::kError : EndStopPolicy::kContact;
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  // As hsd simulate --input: u (and force) held between samples, one output
  // row per sample, from the initial.* state.
  const SampledSignal u_signal(t, u);
  std::unique_ptr<SampledSignal> force;
  if (force_in) {
    force = std::make_unique<SampledSignal>(t, ToVector(*force_in, "force"));
  }
  State x0;
  const auto init = p.InitialState();
  for (int i = 0; i < kNumStates; ++i) x0[i] = init[i];
  Trajectory tr;
  SimulationSummary summary;
  {
    py::gil_scoped_release release;
    Simulator sim(p, o);
    summary = sim.Run(u_signal, force.get(), t.front(), x0, t, &tr);
  }
  if (!summary.ok()) throw std::runtime_error(summary.message);
  py::dict out;
  out["t"] = ToArray(tr.t);
  out["u"] = ToArray(tr.u);
  AddStateColumns(tr, /*accel=*/true, &out);
  return out;
}

py::dict Check(const py::object& params, const py::object& data,
               const std::vector<std::string>& free,
               const std::vector<std::string>& columns,
               const std::string& separator) {
  const Parameters p = ParamsArg(params);
  const Log log = LogArg(data, columns, separator);
  LogCheckOptions o;
  for (const std::string& f : free) {
    for (const Param q : ParseParameterList(f)) o.free.push_back(q);
  }
  const LogCheckSummary s = CheckLog(log, p, o);
  py::list items;
  for (const LogCheckItem& i : s.items) {
    py::dict r;
    r["verdict"] = std::string(VerdictName(i.verdict));
    r["topic"] = i.topic;
    r["message"] = i.message;
    items.append(r);
  }
  py::dict out;
  out["items"] = items;
  out["errors"] = s.Errors();
  out["warnings"] = s.num_warnings();
  out["report"] = s.Report();
  return out;
}

py::dict GainsToDict(const GainSet& g) {
  py::dict d;
  for (std::size_t i = 0; i < g.specs().size(); ++i) {
    d[py::str(std::string(g.specs()[i].name))] = g[i];
  }
  return d;
}

py::dict TuneBinding(const py::object& params, const app::TunerCliOptions& c,
                     const std::string& out_path, const py::object& progress) {
  const Parameters model = ParamsArg(params);
  Requirements requirements;
  TunerOptions options;
  app::MakeTunerSetup(c, &requirements, &options);
  auto callback = std::make_shared<Progress>();
  if (!progress.is_none()) {
    callback->callback = progress;
    options.progress = [callback](const TuneProgress& p) {
      callback->Call([&] {
        py::dict d;
        d["stage"] = p.stage;
        d["evaluations"] = p.evaluations;
        d["best_cost"] = p.best_cost;
        d["elapsed"] = p.elapsed;
        return py::object(d);
      });
    };
  }
  TuneSummary summary;
  {
    py::gil_scoped_release release;
    summary = Tune(model, requirements, options);
  }
  callback->Rethrow();
  if (!summary.ok()) throw std::runtime_error(summary.message);
  bool missed = false;
  py::dict out;
  out["gains"] = GainsToDict(summary.best.gains);
  out["cost"] = summary.best.cost;
  out["meets_requirements"] = summary.best.meets_requirements;
  out["designs"] = app::FormatDesignLines(summary, requirements, &missed);
  out["summary"] = summary.BriefReport();
  if (!out_path.empty()) {
    GainsRecord record;
    record.model_file = PathOrEmpty(params);
    record.model_sha256 =
        record.model_file.empty() ? "" : Sha256File(record.model_file);
    record.requirements = requirements;
    record.references = ReferenceSet(requirements, model);
    record.options = options;
    record.summary = summary;
    SaveGainsFile(out_path, summary.best.gains, &record);
  }
  return out;
}

py::dict VerifyBinding(const py::object& plant_arg, const py::object& model_arg,
                       const std::string& gains_path,
                       const std::string& controller, const std::string& signal,
                       double mass, double duration, double rtol) {
  const Parameters file_plant = ParamsArg(plant_arg);
  const Parameters model =
      model_arg.is_none() ? file_plant : ParamsArg(model_arg);
  const ControllerFamily& family = FindControllerFamily(controller);
  const GainSet gains = gains_path.empty() ? family.start(model)
                                           : LoadGainsFile(gains_path, family);
  // As hsd verify without --requirements: the default reference of the
  // plant file, the mass set on the plant alone.
  const std::string reference =
      signal.empty() ? DefaultReferences(file_plant, duration).front() : signal;
  Parameters plant = file_plant;
  if (!std::isnan(mass)) {
    if (!(mass > 0) || !std::isfinite(mass)) {
      throw std::invalid_argument("--mass must be a positive number of kg");
    }
    plant.Set(Param::kLoadMass, mass);
  }
  SignalContext context;
  context.duration = duration;
  const std::unique_ptr<Signal> x_ref = ParseSignalSpec(reference, context);
  VerificationOptions o;
  o.duration = duration;
  o.simulator.rtol = rtol;
  VerificationRun run;
  {
    py::gil_scoped_release release;
    run = RunVerification(plant, model, gains, *x_ref, o);
  }
  if (!run.simulation.ok()) throw std::runtime_error(run.simulation.message);
  const Trajectory& tr = run.trajectory.plant;
  py::dict out;
  out["t"] = ToArray(tr.t);
  out["x_ref"] = ToArray(run.trajectory.x_ref);
  out["u"] = ToArray(tr.u);
  AddStateColumns(tr, /*accel=*/false, &out);
  out["gains"] = GainsToDict(gains);
  out["reference"] = reference;
  out["figures"] = ToPython(app::ClosedLoopFiguresJson(run.figures));
  return out;
}

py::array_t<std::complex<double>> ToComplexArray(
    const std::vector<std::complex<double>>& v) {
  py::array_t<std::complex<double>> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::dict BodeBinding(const py::object& params, double position, double mass,
                     const std::string& gains_path,
                     const std::string& controller, const Array& f_in,
                     const py::object& data, int segment) {
  OperatingPoint point;
  point.position = position;
  point.mass = mass;
  const LinearizedDrive d = LinearizeDrive(ParamsArg(params), point);
  const std::vector<double> f = ToVector(f_in, "f");
  py::dict out;
  out["f"] = ToArray(f);
  out["natural_frequency"] = d.natural_frequency;
  out["damping"] = d.damping;
  out["formula_natural_frequency"] = d.formula_natural_frequency;
  for (const auto& [name, state] :
       {std::pair{"x_p", int{kXp}}, {"p1", int{kP1}}, {"p2", int{kP2}}}) {
    std::vector<std::complex<double>> h;
    for (double fk : f) h.push_back(OpenLoopResponse(d, state, fk));
    out[name] = ToComplexArray(h);
  }
  if (!gains_path.empty()) {
    const LinearizedLoop loop = LinearizeLoop(
        d, LoadGainsFile(gains_path, FindControllerFamily(controller)));
    std::vector<std::complex<double>> t, s;
    for (double fk : f) {
      const ClosedLoopPoint p = ClosedLoopResponse(loop, fk);
      t.push_back(p.t);
      s.push_back(p.s);
    }
    out["T"] = ToComplexArray(t);
    out["S"] = ToComplexArray(s);
    out["bandwidth"] = Bandwidth(loop, f.front(), f.back());
  }
  if (!data.is_none()) {
    const Log log = LogArg(data, {}, "");
    const SpectralEstimate e =
        EstimateResponse(log.get(Channel::kT), log.get(Channel::kU),
                         log.get(Channel::kXp), segment);
    out["f_data"] = ToArray(e.f);
    out["x_p_data"] = ToComplexArray(e.h);
    out["coherence"] = ToArray(e.coherence);
  }
  return out;
}

py::object ExportBinding(const std::string& params, const std::string& gains,
                         const std::string& controller,
                         const std::string& report, const std::string& format) {
  const std::string text =
      FormatExport(ReadExportTable(params, gains, controller, report), format);
  if (format == "mat") return py::bytes(text);
  return py::str(text);
}

}  // namespace
}  // namespace hsd::python

PYBIND11_MODULE(_hsd, m) {
  using namespace hsd;
  using namespace hsd::python;
  namespace app = hsd::app;
  m.doc() = "hsd: the hydraulic servo drive toolkit's libraries";
  m.attr("__version__") = ToolkitVersion();
  py::register_exception<ParamFileError>(m, "ParamFileError", PyExc_ValueError);
  m.def("param_table", &ParamTable,
        "The parameter table: key, symbol, description, unit, nominal, "
        "min, max, range, required, log_scale, source per row");
  m.def(
      "load_params",
      [](const std::string& path) {
        return ParamsToDict(LoadParameterFile(path));
      },
      py::arg("path"), "A parameter file as a flat dict keyed by TOML keys");
  m.def("save_params", &SaveParams, py::arg("params"), py::arg("path"),
        "Writes a dict of TOML keys (the rest nominal) as a parameter file");
  m.def("simulate", &Simulate, py::arg("params"), py::arg("t"), py::arg("u"),
        py::kw_only(), py::arg("force") = py::none(),
        py::arg("rtol") = SimulatorOptions().rtol, py::arg("atol_scale") = 1.0,
        py::arg("end_stops") = "contact",
        "hsd simulate --input: the open loop on u (held between samples), "
        "one row per t; a dict of arrays t,u,x_p,v_p,a_p,p1,p2,x_s,v_s");
  m.def("check", &Check, py::arg("params"), py::arg("data"), py::kw_only(),
        py::arg("free") = std::vector<std::string>{},
        py::arg("column") = std::vector<std::string>{},
        py::arg("separator") = "", "hsd check: the log checks");
  AddFitBindings(m);
  m.def(
      "tune",
      [](const py::object& params, const std::string& requirements,
         const std::vector<double>& masses, const std::string& controller,
         bool tune_ki, int global_evals, int local_evals, double global_time,
         double local_time, int threads, double rtol, const std::string& out,
         const py::object& progress) {
        app::TunerCliOptions c;
        c.requirements = requirements;
        c.masses = masses;
        c.controller = controller;
        c.tune_k_i = tune_ki;
        c.global.evals = global_evals;
        c.local.evals = local_evals;
        c.global.time = global_time;
        c.local.time = local_time;
        c.threads = threads;
        c.rtol = rtol;
        return TuneBinding(params, c, out, progress);
      },
      py::arg("params"), py::kw_only(), py::arg("requirements") = "",
      py::arg("mass") = std::vector<double>{},
      py::arg("controller") = app::TunerCliOptions().controller,
      py::arg("tune_ki") = false,
      py::arg("global_evals") = app::TunerCliOptions().global.evals,
      py::arg("local_evals") = app::TunerCliOptions().local.evals,
      py::arg("global_time") = app::TunerCliOptions().global.time,
      py::arg("local_time") = app::TunerCliOptions().local.time,
      py::arg("threads") = 0, py::arg("rtol") = app::TunerCliOptions().rtol,
      py::arg("out") = "", py::arg("progress") = py::none(),
      "hsd tune: tunes the controller on the nonlinear closed loop; "
      "out writes the gains file hsd tune writes");
  m.def("bode", &BodeBinding, py::arg("params"), py::kw_only(),
        py::arg("position") = std::nan(""), py::arg("mass") = std::nan(""),
        py::arg("gains") = "",
        py::arg("controller") = app::TunerCliOptions().controller, py::arg("f"),
        py::arg("data") = py::none(), py::arg("segment") = 1024,
        "hsd bode: complex responses at f [Hz] of the drive linearised at "
        "rest (x_p, p1, p2 per V), with gains the closed loop (T, S, "
        "bandwidth), with data Welch's estimate (f_data, x_p_data, "
        "coherence)");
  m.def("export", &ExportBinding, py::arg("params"), py::kw_only(),
        py::arg("gains") = "",
        py::arg("controller") = app::TunerCliOptions().controller,
        py::arg("report") = "", py::arg("format") = "json",
        "hsd export: the text of the flat export (bytes for mat)");
  m.def("verify", &VerifyBinding, py::arg("params"), py::kw_only(),
        py::arg("model") = py::none(), py::arg("gains") = "",
        py::arg("controller") = app::TunerCliOptions().controller,
        py::arg("signal") = "", py::arg("mass") = std::nan(""),
        py::arg("duration") = app::verify::VerifySetup().duration,
        py::arg("rtol") = SimulatorOptions().rtol,
        "One closed-loop run of hsd verify: the controller with the gains "
        "(default: the model's) on the plant (load.mass = mass when given) "
        "under the reference signal (default: hsd verify's); figures are "
        "the run's entry of hsd verify --report");
  AddFleetBindings(m);
  AddProfileBinding(m);
}
