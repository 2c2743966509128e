// The fleet's bindings (hsd_fleet_bindings.cc), added to hsd._hsd by
// hsd_module.cc.
#pragma once

#include <pybind11/pybind11.h>

namespace hsd::python {

// Adds calibrate_log to m.
void AddFleetBindings(pybind11::module_& m);

}  // namespace hsd::python
