// DriveModel with ceres::Jet scalars. drive_model.h calls internal::sqrt,
// internal::exp and internal::tanh qualified, which turns off argument-
// dependent lookup, so ceres' Jet overloads are not found; overloads for the
// one Jet type identification uses are declared in that namespace before the
// header is read. Include this instead of drive_model.h. Internal to
// hsd_identify; the fix belongs in drive_model.h (unqualified calls after
// using-declarations), after which this header reduces to the include.
#ifndef HSD_IDENTIFY_SRC_DRIVE_MODEL_JET_H_
#define HSD_IDENTIFY_SRC_DRIVE_MODEL_JET_H_

#ifdef HSD_MODEL_DRIVE_MODEL_H_
#error "include drive_model_jet.h before anything that includes drive_model.h"
#endif

#include <ceres/jet.h>

namespace hsd::internal_identify {
// Free-parameter derivatives are carried in chunks of this many parameters:
// the default set (8) takes one pass of the right-hand side.
inline constexpr int kJetSize = 8;
using ParamJet = ceres::Jet<double, kJetSize>;
}  // namespace hsd::internal_identify

namespace hsd::internal {
// Non-templates, so that they win over ceres' templates where drive_model.h
// calls unqualified (SignedRoot).
inline internal_identify::ParamJet sqrt(const internal_identify::ParamJet& x) {
  return ceres::sqrt(x);
}
inline internal_identify::ParamJet exp(const internal_identify::ParamJet& x) {
  return ceres::exp(x);
}
inline internal_identify::ParamJet tanh(const internal_identify::ParamJet& x) {
  return ceres::tanh(x);
}
}  // namespace hsd::internal

#include "hsd/model/drive_model.h"

#endif  // HSD_IDENTIFY_SRC_DRIVE_MODEL_JET_H_
