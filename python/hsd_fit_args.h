// The keywords every fitting binding takes (identify, profile,
// calibrate_log): hsd identify's fit flags (app::AddFitOptions) under the
// flags' names with their defaults, and the log-format keywords column and
// separator, defined once. DefFit binds a function of the filled
// app::FitCliOptions and LogFormatCli with them appended to its own
// arguments.
#pragma once

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "cli_common.h"
#include "identify_cli.h"

namespace hsd::python {

namespace py = pybind11;

// The fit keywords' py::arg list, in the order FitKeywordsTo takes them;
// threads defaults to default_threads.
inline auto FitKeywordArgs(int default_threads) {
  const app::FitCliOptions d;
  using Strings = std::vector<std::string>;
  return std::make_tuple(
      py::arg("free") = Strings{}, py::arg("fix") = Strings{},
      py::arg("bound") = Strings{}, py::arg("noise") = Strings{},
      py::arg("segment_length") = d.segment_length,
      py::arg("continuity_weight") = d.continuity_weight,
      py::arg("jacobian") = d.jacobian, py::arg("loss") = d.loss,
      py::arg("loss_scale") = d.loss_scale, py::arg("starts") = d.starts,
      py::arg("seed") = d.seed, py::arg("threads") = default_threads,
      py::arg("max_iterations") = d.max_iterations, py::arg("rtol") = d.rtol,
      py::arg("max_memory") = d.max_memory,
      py::arg("fit_end_stops") = d.fit_end_stops, py::arg("column") = Strings{},
      py::arg("separator") = "");
}

// Throws std::invalid_argument naming the keyword when value is not one of
// choices: the flags' CLI11 IsMember check, which MakeIdentifyOptions
// leaves to the parser.
inline void RequireChoice(const std::string& name, const std::string& value,
                          std::initializer_list<const char*> choices) {
  std::string list;
  for (const char* c : choices) {
    if (value == c) return;
    list += (list.empty() ? "" : ", ") + std::string("'") + c + "'";
  }
  throw std::invalid_argument(name + " must be one of " + list + ", not '" +
                              value + "'");
}

// Binds name as f's Python function: f(fit, format, lead...) is called as
// name(lead..., fit keywords...), lead_args naming lead (positional ones,
// then py::kw_only() and the function's own keywords).
template <typename R, typename... Lead, typename LeadArgs>
void DefFit(py::module_& m, const char* name,
            R (*f)(const app::FitCliOptions&, const app::LogFormatCli&,
                   Lead...),
            LeadArgs lead_args, int default_threads, const char* doc) {
  using Strings = std::vector<std::string>;
  auto bound = [f](Lead... lead, Strings free, Strings fix, Strings bounds,
                   Strings noise, double segment_length,
                   double continuity_weight, std::string jacobian,
                   std::string loss, double loss_scale, int starts,
                   std::uint64_t seed, int threads, int max_iterations,
                   double rtol, std::string max_memory, bool fit_end_stops,
                   Strings column, std::string separator) {
    RequireChoice("jacobian", jacobian, {"sensitivity", "numeric"});
    RequireChoice("loss", loss, {"none", "huber", "cauchy"});
    app::FitCliOptions fit;
    fit.free = std::move(free);
    fit.fix = std::move(fix);
    fit.bounds = std::move(bounds);
    fit.noise = std::move(noise);
    fit.segment_length = segment_length;
    fit.continuity_weight = continuity_weight;
    fit.jacobian = std::move(jacobian);
    fit.loss = std::move(loss);
    fit.loss_scale = loss_scale;
    fit.starts = starts;
    fit.seed = seed;
    fit.threads = threads;
    fit.max_iterations = max_iterations;
    fit.rtol = rtol;
    fit.max_memory = std::move(max_memory);
    fit.fit_end_stops = fit_end_stops;
    app::LogFormatCli format;
    format.columns = std::move(column);
    format.separator = std::move(separator);
    return f(fit, format, std::forward<Lead>(lead)...);
  };
  std::apply(
      [&](auto&&... a) { m.def(name, bound, a..., doc); },
      std::tuple_cat(std::move(lead_args), FitKeywordArgs(default_threads)));
}

}  // namespace hsd::python
