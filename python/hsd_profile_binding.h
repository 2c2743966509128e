// The profile-likelihood binding (hsd_profile_binding.cc), added to
// hsd._hsd by hsd_module.cc.
#pragma once

#include <pybind11/pybind11.h>

namespace hsd::python {

// Adds profile to m.
void AddProfileBinding(pybind11::module_& m);

}  // namespace hsd::python
