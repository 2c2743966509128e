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

#include "hsd/controller/gains_file.h"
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

// The outputs of hsd calibrate, each with what a complete one holds.
std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = text.find(what); pos != std::string::npos;
       pos = text.find(what, pos + 1)) {
    ++n;
  }
  return n;
}

bool Fail(std::string* why, const std::string& what) {
  *why = what;
  return false;
}

// Two free parameters, three design masses (20, 125 kg and the file's).
constexpr int kCalibrateFree = 2;
constexpr int kDesignMasses = 3;

bool CompleteCalibrated(const std::string& path, std::string* why) {
  try {
    LoadParameterFile(path);
  } catch (const std::exception& e) {
    return Fail(why, e.what());
  }
  const std::string toml = testing::ReadFile(path);
  const std::string table = "\n[identification.parameters.\"";
  if (Count(toml, table) != kCalibrateFree) {
    return Fail(why, "not " + std::to_string(kCalibrateFree) + " tables");
  }
  if (toml.substr(toml.rfind(table)).find("\nidentifiable = ") ==
      std::string::npos) {
    return Fail(why, "the last parameter table has no 'identifiable' line");
  }
  return true;
}

// Stage by stage report.json grows; any version that parses and lists its
// stages is a complete file.
bool CompleteCalibrateReport(const std::string& path, std::string* why) {
  try {
    const auto j = nlohmann::json::parse(testing::ReadFile(path));
    if (!j.contains("stages") || j["stages"].empty() || !j.contains("files")) {
      return Fail(why, "no stages or files");
    }
  } catch (const std::exception& e) {
    return Fail(why, e.what());
  }
  return true;
}

bool CompleteGains(const std::string& path, std::string* why) {
  try {
    LoadGainsFile(path);
  } catch (const std::exception& e) {
    return Fail(why, e.what());
  }
  const std::string toml = testing::ReadFile(path);
  const std::string block = "\n[[tuning.achieved]]\n";
  if (Count(toml, block) != kDesignMasses) {
    return Fail(why, "not one [[tuning.achieved]] per design mass");
  }
  if (toml.substr(toml.rfind(block)).find("\nmeets_requirements = ") ==
      std::string::npos) {
    return Fail(why, "the last [[tuning.achieved]] is cut short");
  }
  return true;
}

// A CSV with a header and exactly rows data rows, each with the header's
// field count.
bool CompleteCsv(const std::string& path, std::size_t rows, std::string* why) {
  const std::string csv = testing::ReadFile(path);
  if (csv.empty() || csv.back() != '\n') return Fail(why, "no final newline");
  const std::size_t fields = Count(csv.substr(0, csv.find('\n')), ",") + 1;
  std::size_t lines = 0, start = 0;
  while (start < csv.size()) {
    const std::size_t end = csv.find('\n', start);
    if (Count(csv.substr(start, end - start), ",") + 1 != fields) {
      return Fail(why, "line " + std::to_string(lines + 1) + " is short");
    }
    ++lines;
    start = end + 1;
  }
  if (lines != rows + 1) {
    return Fail(
        why, std::to_string(lines) + " lines, not " + std::to_string(rows + 1));
  }
  return true;
}

bool CompleteSummary(const std::string& path, std::string* why) {
  const std::string text = testing::ReadFile(path);
  const std::string last = "closed loop on the truth plant: ";
  const std::size_t at = text.rfind(last);
  if (at == std::string::npos) return Fail(why, "no closed-loop verdict");
  if (text.find(" mm)\n", at) == std::string::npos) {
    return Fail(why, "the verdict is cut short");
  }
  return true;
}

// hsd calibrate on 1.5 s logs with small budgets (about a second per run):
// every stage writes its files atomically before the next starts, so each
// output is absent (killed before its stage), the previous run's, or
// complete, whatever the moment. Each output is checked alone: a kill
// between two stages leaves new early files next to old later ones, which
// report.json's stages list tells apart. Without the pictures: drawing
// them costs seconds per run, and tools/plot.py writes each PNG through a
// temporary file and a rename of its own.
TEST(Kill, CalibrateNeverLeavesAPartialOutput) {
  testing::TempDir dir;
  const std::string truth = testing::SourcePath("datasets/rig_a/truth.toml");
  const std::string train = dir.File("train.csv");
  const std::string validate = dir.File("validate.csv");
  for (const auto& [file, seed] : {std::pair{train, 3}, {validate, 4}}) {
    const auto g = testing::RunHsd(
        "generate --quiet --params '" + truth +
        "' --excitation 'p2p:from=0.05,to=0.1,move_time=0.6 for 0.8 then "
        "hold for 0.7' --force 'steps:times=0.9,levels=1500' --duration 1.5 "
        "--seed " +
        std::to_string(seed) + " --out '" + file + "'");
    ASSERT_EQ(g.exit_code, 0) << g.err;
  }
  const std::size_t samples = 1501;           // 1.5 s at 1 kHz, both ends
  const std::size_t closed_loop_rows = 1001;  // 1 s at T_s = 1 ms
  const std::string out = dir.File("out");
  auto at = [&](const char* name) { return out + "/" + name; };
  std::vector<KillOutput> outputs = {
      {at("calibrated.toml"), CompleteCalibrated},
      {at("report.json"), CompleteCalibrateReport},
      {at("compare.csv"),
       [&](const std::string& p, std::string* why) {
         return CompleteCsv(p, samples, why);
       }},
      {at("gains.toml"), CompleteGains},
      {at("gains_nominal.toml"), CompleteGains},
      {at("closed_loop.truth.calibrated.csv"),
       [&](const std::string& p, std::string* why) {
         return CompleteCsv(p, closed_loop_rows, why);
       }},
      {at("summary.txt"), CompleteSummary},
  };
  const KillTally t = KillRepeatedly(
      {"calibrate", "--quiet", "--data", train, "--validate", validate,
       "--truth", truth, "--free", "friction.viscous,friction.coulomb",
       "--max-iterations", "8", "--global-evals", "40", "--local-evals", "10",
       "--no-plots", "--out", out},
      outputs, 30);
  ExpectEveryOutcome(t);
}

}  // namespace
}  // namespace hsd
