// hsd generate's internal shapes: its options and the checked run plan,
// shared by generate_command.cc (checking and running) and
// generate_sidecar.cc (the OUT.meta.json that says how a log was made).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/controller/rig_emulator.h"
#include "hsd/model/signal_spec.h"

namespace hsd::app::generate {

struct GenerateOptions {
  double atol_scale = 1.0;  // on RigEmulatorOptions::PlantSimulatorOptions()
  std::string params;
  std::vector<std::string> overrides;
  std::string excitation;
  std::string force;
  double duration = 0;  // 0: the excitation's own length
  std::string out;
  RigEmulatorOptions rig;
  std::string feedback = "true";
  std::uint64_t seed = 1;
  std::vector<std::string> noise;
  std::vector<std::string> quantum;
  std::vector<std::string> bias;
  std::vector<std::string> gain;
  std::vector<std::string> range;
  std::vector<std::string> extra;
  std::vector<std::string> columns;
  std::string separator = ",";
  bool decimal_comma = false;
  std::vector<std::string> comments;
  bool quiet = false;
};

// What a run is made of once its options are checked.
struct GeneratePlan {
  Parameters truth;
  std::unique_ptr<SpecSignal> x_ref;
  std::unique_ptr<SpecSignal> force;  // nullptr: the constant load.force
  RigLogFormat format;
};

// OUT.meta.json: how the log was made. Throws when the parameter file
// cannot be hashed.
nlohmann::ordered_json Sidecar(const GenerateOptions& o,
                               const GeneratePlan& plan,
                               const RigSummary& summary,
                               const std::string& csv);

}  // namespace hsd::app::generate
