// The names of the tuner's algorithms and terminations, and the check of
// TunerOptions: the text a user types or reads, apart from the NLopt driver.
#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "hsd/controller/tuner.h"
#include "hsd/model/internal/text.h"

namespace hsd {
namespace {

constexpr std::array<std::string_view, 3> kGlobalNames = {"none", "GN_DIRECT_L",
                                                          "GN_CRS2_LM"};
constexpr std::array<std::string_view, 3> kLocalNames = {"none", "LN_BOBYQA",
                                                         "LN_COBYLA"};

}  // namespace

std::string ToString(GlobalAlgorithm a) {
  return std::string(internal::EnumName(a, kGlobalNames, "none"));
}

std::string ToString(LocalAlgorithm a) {
  return std::string(internal::EnumName(a, kLocalNames, "none"));
}

bool ParseGlobalAlgorithm(std::string_view name, GlobalAlgorithm* a) {
  for (std::size_t i = 0; i < kGlobalNames.size(); ++i) {
    if (kGlobalNames[i] == name) {
      *a = static_cast<GlobalAlgorithm>(i);
      return true;
    }
  }
  return false;
}

bool ParseLocalAlgorithm(std::string_view name, LocalAlgorithm* a) {
  for (std::size_t i = 0; i < kLocalNames.size(); ++i) {
    if (kLocalNames[i] == name) {
      *a = static_cast<LocalAlgorithm>(i);
      return true;
    }
  }
  return false;
}

std::string ToString(TuneTermination t) {
  static constexpr std::array<std::string_view, 5> kNames = {
      "converged", "evaluation limit", "time limit", "no stable design",
      "optimizer failure"};
  return std::string(internal::EnumName(t, kNames, "unknown"));
}

bool TunerOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  if (global_max_evaluations < 1) {
    return fail("global_max_evaluations must be >= 1");
  }
  if (!(global_max_time > 0) || !std::isfinite(global_max_time)) {
    return fail("global_max_time must be a positive number of s");
  }
  if (local_max_evaluations < 1) {
    return fail("local_max_evaluations must be >= 1");
  }
  if (!(local_max_time > 0) || !std::isfinite(local_max_time)) {
    return fail("local_max_time must be a positive number of s");
  }
  if (!(local_xtol > 0) || !std::isfinite(local_xtol)) {
    return fail("local_xtol must be positive");
  }
  if (!(local_initial_step > 0) || !std::isfinite(local_initial_step)) {
    return fail("local_initial_step must be positive");
  }
  if (num_threads < 0) return fail("num_threads must be >= 0");
  if (!(cvar_level > 0 && cvar_level <= 1)) {
    return fail("cvar_level must be in (0, 1]");
  }
  for (const Parameters& p : plants) {
    if (!p.IsValid(error)) return false;
  }
  try {
    FindControllerFamily(controller);
  } catch (const std::invalid_argument& e) {
    if (error != nullptr) *error = e.what();
    return false;
  }
  if (!(progress_interval >= 0) || std::isnan(progress_interval)) {
    return fail("progress_interval must be >= 0 s");
  }
  return simulator.IsValid(error);
}

}  // namespace hsd
