// The Python module's conversions between Python objects and the
// toolkit's types: numpy arrays, parameter dicts, log arguments, JSON, and
// the progress callback that takes the GIL back for each call.
#pragma once

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "hsd/controller/gains_file.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd::python {

namespace py = pybind11;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

py::array_t<double> ToArray(const std::vector<double>& v);

// a as a vector; throws naming the argument when a is not one-dimensional.
std::vector<double> ToVector(const Array& a, const char* name);

// JSON the libraries build, as Python objects (through the json module,
// so NaN and nested tables come out as json.loads gives them).
py::object ToPython(const nlohmann::json& j);

// "controller.NAME" for a gain of the parameter files' [controller] table.
std::string ControllerKey(const GainSpec& g);

py::dict ParamsToDict(const Parameters& p);

// The nominal set with the dict's keys set; unknown keys and values outside
// their range throw the messages of a --set override.
Parameters DictToParams(const py::dict& d);

// A parameter argument: None (the nominal set), a file path or a dict.
Parameters ParamsArg(const py::object& o);

// The path of a parameter argument, "" for None or a dict.
std::string PathOrEmpty(const py::object& o);

// A log argument: a CSV path (read with the CLI's --column/--separator
// options) or a dict of arrays keyed by channel name (t, u, x_p, ...; SI).
Log LogArg(const py::object& o, const std::vector<std::string>& columns,
           const std::string& separator);

// Calls a Python progress callable from the library's threads, one at a
// time; an exception it raises is kept and re-raised after the solve.
struct Progress {
  py::object callback;
  std::mutex mutex;
  std::optional<py::error_already_set> error;

  // make builds the callback's argument with the GIL held.
  void Call(const std::function<py::object()>& make) {
    std::lock_guard<std::mutex> lock(mutex);
    py::gil_scoped_acquire gil;
    if (error) return;
    try {
      callback(make());
    } catch (py::error_already_set& e) {
      error = std::move(e);
    }
  }
  void Rethrow() {
    if (error) throw *error;
  }
};

}  // namespace hsd::python
