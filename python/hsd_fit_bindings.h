// The bindings of the fit and its logs (hsd_fit_bindings.cc), added to
// hsd._hsd by hsd_module.cc.
#pragma once

#include <pybind11/pybind11.h>

namespace hsd::python {

// Adds compare, read_experiments and identify to m.
void AddFitBindings(pybind11::module_& m);

}  // namespace hsd::python
