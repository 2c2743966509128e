// Outputs are never half-written: each command is killed with SIGKILL at
// random moments, many times, and every output path must then be absent,
// hold its previous content, or be complete and loadable
// (testing::KillRepeatedly does the killing and the checks).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/model/log.h"
#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::KillOutput;
using testing::KillRepeatedly;
using testing::KillTally;

// A complete simulation CSV: it loads, and it has the last row.
bool CompleteSimulation(const std::string& path, double t_end,
                        std::string* why) {
  LogReadOptions o;
  o.required_channels = {Channel::kT, Channel::kU, Channel::kXp, Channel::kP1,
                         Channel::kP2};
  try {
    const Log log = ReadLog(path, o);
    const double last = log.get(Channel::kT).back();
    if (std::abs(last - t_end) < 1e-9) return true;
    *why = "the last row is at t = " + std::to_string(last) + " s";
  } catch (const std::exception& e) {
    *why = e.what();
  }
  return false;
}

// Every output got each of its three outcomes at least once: kills landed
// before the write with and without an old file there, and runs finished
// (the timed ones at least).
void ExpectEveryOutcome(const KillTally& t) {
  std::printf("%d runs, %d killed\n", t.runs, t.killed);
  for (std::size_t i = 0; i < t.complete.size(); ++i) {
    std::printf("  output %zu: %d absent, %d previous, %d complete\n", i,
                t.absent[i], t.kept[i], t.complete[i]);
  }
  EXPECT_GT(t.killed, 0);
  EXPECT_LT(t.killed, t.runs);
  for (std::size_t i = 0; i < t.complete.size(); ++i) {
    EXPECT_GT(t.absent[i], 0) << "output " << i;
    EXPECT_GT(t.kept[i], 0) << "output " << i;
    EXPECT_GT(t.complete[i], 0) << "output " << i;
  }
}

TEST(Kill, SimulateNeverLeavesAPartialOutput) {
  testing::TempDir dir;
  const std::string out = dir.File("out.csv");
  const KillTally t = KillRepeatedly(
      {"simulate", "--signal",
       "multisine:amplitude=1,f_min=0.5,f_max=10,count=10,seed=1", "--duration",
       "20", "--rate", "5000", "--quiet", "--out", out},
      {{out, [](const std::string& p,
                std::string* why) { return CompleteSimulation(p, 20, why); }}},
      30);
  ExpectEveryOutcome(t);
}

// The default free set of hsd identify (MODEL.md section 5).
constexpr int kFreeParameters = 8;

// The calibrated file loads as a parameter file, has one
// [identification.parameters."KEY"] table per free parameter, and the last
// of them ends with its last key, identifiable.
bool CompleteCalibration(const std::string& path, std::string* why) {
  try {
    LoadParameterFile(path);
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
  const std::string toml = testing::ReadFile(path);
  const std::string table = "\n[identification.parameters.\"";
  int tables = 0;
  for (std::size_t pos = toml.find(table); pos != std::string::npos;
       pos = toml.find(table, pos + 1)) {
    ++tables;
  }
  if (tables != kFreeParameters) {
    *why = std::to_string(tables) + " parameter tables, not " +
           std::to_string(kFreeParameters);
    return false;
  }
  const std::string last = toml.substr(toml.rfind(table));
  if (last.find("\nidentifiable = true\n") == std::string::npos &&
      last.find("\nidentifiable = false\n") == std::string::npos) {
    *why = "the last parameter table has no 'identifiable' line";
    return false;
  }
  return true;
}

bool CompleteReport(const std::string& path, std::string* why) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(testing::ReadFile(path));
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
  for (const char* key :
       {"toolkit_version", "data", "termination", "final_cost", "parameters",
        "correlation", "channels", "warnings", "multistart"}) {
    if (!j.contains(key)) {
      *why = std::string("no key '") + key + "'";
      return false;
    }
  }
  if (j["parameters"].size() != kFreeParameters) {
    *why =
        "parameters has " + std::to_string(j["parameters"].size()) + " entries";
    return false;
  }
  return true;
}

// hsd identify, the default free set from the truth, on a 1.5 s log of the
// worn rig with a load step (about 1 s per run in Release): both outputs,
// the calibrated file and the report, are written atomically one after the
// other, so a kill between the two leaves a new calibrated file next to an
// old or absent report, which is allowed.
TEST(Kill, IdentifyNeverLeavesAPartialOutput) {
  testing::TempDir dir;
  const std::string log = dir.File("log.csv");
  const auto g = testing::RunHsd(
      "generate --quiet --params '" +
      testing::SourcePath("datasets/rig_a/truth.toml") +
      "' --excitation 'p2p:from=0.05,to=0.1,move_time=0.6 for 0.8 then "
      "hold for 0.7' --force 'steps:times=0.9,levels=1500' --extra force "
      "--duration 1.5 --seed 3 --out '" +
      log + "'");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const std::string calibrated = dir.File("calibrated.toml");
  const std::string report = dir.File("report.json");
  const KillTally t = KillRepeatedly(
      {"identify", "--quiet", "--params",
       testing::SourcePath("datasets/rig_a/truth.toml"), "--data", log, "--out",
       calibrated, "--report", report},
      {{calibrated, CompleteCalibration}, {report, CompleteReport}}, 30);
  ExpectEveryOutcome(t);
}

}  // namespace
}  // namespace hsd
