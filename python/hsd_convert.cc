// Definitions of hsd_convert.h: Python objects to and from the toolkit's
// types.
#include "hsd_convert.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "cli_common.h"
#include "hsd/model/param_file.h"

namespace hsd::python {

py::array_t<double> ToArray(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

std::vector<double> ToVector(const Array& a, const char* name) {
  if (a.ndim() != 1) {
    throw std::invalid_argument(std::string(name) +
                                " must be a one-dimensional array");
  }
  return std::vector<double>(a.data(), a.data() + a.size());
}

// JSON the libraries build, as Python objects (through the json module,
// so NaN and nested tables come out as json.loads gives them).
py::object ToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// "controller.NAME" for a gain of the parameter files' [controller] table.
std::string ControllerKey(const GainSpec& g) {
  return std::string(kControllerSection) + "." + std::string(g.name);
}

py::dict ParamsToDict(const Parameters& p) {
  py::dict d;
  for (const ParamSpec& s : ParameterTable()) {
    d[py::str(std::string(s.key))] = p.Get(s.id);
  }
  const std::span<const GainSpec> gains = ControllerSectionTable();
  for (std::size_t i = 0; i < gains.size(); ++i) {
    d[py::str(ControllerKey(gains[i]))] = p.controller_gains()[i];
  }
  return d;
}

// The nominal set with the dict's keys set; unknown keys and values outside
// their range throw the messages of a --set override.
Parameters DictToParams(const py::dict& d) {
  Parameters p;
  for (const auto& [k, v] : d) {
    const std::string key = py::cast<std::string>(k);
    const double value = py::cast<double>(v);
    const std::string prefix = std::string(kControllerSection) + ".";
    if (key.rfind(prefix, 0) == 0) {
      const GainSpec* g = FindControllerKey(key.substr(prefix.size()));
      if (g == nullptr) {
        throw std::invalid_argument("unknown key '" + key + "'");
      }
      p.SetControllerGain(
          static_cast<std::size_t>(g - ControllerSectionTable().data()), value);
    } else if (const ParamSpec* spec = FindSpec(key);
               spec == nullptr || !std::isnan(value) ||
               !std::isnan(p.Get(spec->id))) {
      // NaN stands for a derived value (initial.pressure_2) as in
      // load_params' dicts; elsewhere Set names the allowed range.
      p.Set(key, value);
    }
  }
  std::string error;
  if (!p.IsValid(&error)) throw std::invalid_argument(error);
  return p;
}

// A parameter argument: None (the nominal set), a file path or a dict.
Parameters ParamsArg(const py::object& o) {
  if (o.is_none()) return Parameters();
  if (py::isinstance<py::dict>(o)) return DictToParams(o.cast<py::dict>());
  return app::LoadParameters(py::str(o).cast<std::string>(), {});
}

std::string PathOrEmpty(const py::object& o) {
  return o.is_none() || py::isinstance<py::dict>(o)
             ? std::string()
             : py::str(o).cast<std::string>();
}

// A log argument: a CSV path (read with the CLI's --column/--separator
// options) or a dict of arrays keyed by channel name (t, u, x_p, ...; SI).
Log LogArg(const py::object& o, const std::vector<std::string>& columns,
           const std::string& separator) {
  if (!py::isinstance<py::dict>(o)) {
    app::LogFormatCli format;
    format.columns = columns;
    format.separator = separator;
    return ReadLog(py::str(o).cast<std::string>(),
                   app::MakeLogReadOptions(format));
  }
  Log log;
  log.path = "<arrays>";
  log.header_line = 1;  // rows numbered as in a CSV file with a header
  std::size_t n = 0;
  for (const auto& [k, v] : o.cast<py::dict>()) {
    const std::string name = py::cast<std::string>(k);
    const std::optional<Channel> c = FindChannel(name);
    if (!c) throw std::invalid_argument("unknown log channel '" + name + "'");
    LogChannel& ch = log.channels[Index(*c)];
    ch.present = true;
    ch.column = name;
    ch.unit = SiUnit(Spec(*c).kind);
    ch.values = ToVector(py::cast<Array>(v), name.c_str());
    if (n != 0 && ch.values.size() != n) {
      throw std::invalid_argument("log channel '" + name +
                                  "' differs in length from the others");
    }
    n = ch.values.size();
  }
  if (!log.has(Channel::kT)) {
    throw std::invalid_argument("a log needs the channel 't'");
  }
  log.num_rows = static_cast<int>(n);
  log.lines.resize(n);
  for (std::size_t i = 0; i < n; ++i) log.lines[i] = static_cast<int>(i) + 2;
  return log;
}

}  // namespace hsd::python
