// hsd._hsd.profile: hsd profile's fit and likelihood profile of one
// parameter (identify/include/hsd/identify/profile.h) through the CLI's own
// option builders and steps (profile_cli.h), with the CSV of hsd profile
// --out, so that the two give the same bytes and the same messages.
#include "hsd_profile_binding.h"

#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "check_cli.h"
#include "cli_common.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/profile.h"
#include "hsd/model/log.h"
#include "hsd_convert.h"
#include "hsd_fit_args.h"
#include "identify_cli.h"
#include "profile_cli.h"

namespace py = pybind11;

namespace hsd::python {
namespace {

py::dict ProfileBinding(const app::FitCliOptions& fit,
                        const app::LogFormatCli& format,
                        const py::object& params, const py::object& data,
                        const std::string& parameter, int points, double lower,
                        double upper) {
  const Parameters start = ParamsArg(params);
  const Log log = LogArg(data, format.columns, format.separator);
  const IdentifyOptions o = app::MakeIdentifyOptions(fit);
  const ProfileOptions po =
      app::MakeProfileOptions(parameter, points, o.num_threads, lower, upper);
  app::RequireLogPassesChecks(log, start, o.free);
  ProfileSummary p;
  {
    py::gil_scoped_release release;
    p = app::FitAndProfile(start, log, o, po).profile;
  }
  std::vector<double> value, cost, delta;
  std::vector<bool> ok;
  for (const ProfilePoint& q : p.points) {
    value.push_back(q.value);
    cost.push_back(q.cost);
    delta.push_back(q.delta);
    ok.push_back(q.ok);
  }
  py::dict out;
  out["parameter"] = std::string(Spec(p.parameter).key);
  out["estimate"] = p.estimate;
  out["wald_lower95"] = p.wald_lower;
  out["wald_upper95"] = p.wald_upper;
  out["lower95"] = p.lower95;
  out["upper95"] = p.upper95;
  out["lower_open"] = p.lower_open;
  out["upper_open"] = p.upper_open;
  out["threshold"] = p.threshold;
  out["value"] = ToArray(value);
  out["cost"] = ToArray(cost);
  out["delta"] = ToArray(delta);
  out["ok"] = ok;
  out["csv"] = ProfileCsv(p);
  out["summary"] = p.Brief();
  return out;
}

}  // namespace

void AddProfileBinding(py::module_& m) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  DefFit(m, "profile", &ProfileBinding,
         std::make_tuple(py::arg("params"), py::arg("data"),
                         py::arg("parameter"), py::kw_only(),
                         py::arg("points") = ProfileOptions().points,
                         py::arg("lower") = kNaN, py::arg("upper") = kNaN),
         app::DefaultThreads(),
         "hsd profile: fits as hsd identify does, then profiles one "
         "parameter (lower/upper: its range, NaN: the estimate +- 4 Wald "
         "std); returns the likelihood-ratio 95 % interval next to the Wald "
         "one, the points and the CSV of hsd profile --out");
}

}  // namespace hsd::python
