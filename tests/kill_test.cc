// Outputs are never half-written: each command is killed with SIGKILL at
// random moments, many times, and every output path must then be absent,
// hold its previous content, or be complete and loadable
// (testing::KillRepeatedly does the killing and the checks); hsd
// calibrate's output folder as a whole is the previous run's or a complete
// new one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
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
using testing::ReadFile;
namespace fs = std::filesystem;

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
      20);
  ExpectEveryOutcome(t);
}

// The default free set of hsd identify (docs/model.md section 5).
constexpr int kFreeParameters = 10;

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
      {{calibrated, CompleteCalibration}, {report, CompleteReport}}, 20);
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
// A finished calibrate run of this test exits 3: its budget (8 iterations,
// an unlogged load step) makes a calibration whose verdict is "not to be
// used", which still writes every output.
constexpr int kCalibrateFinished = 3;

// A TOML output that load accepts, with count copies of block, the last
// one through its line starting with last_key (the last line written).
struct TomlBlocks {
  std::function<void(const std::string&)> load;
  std::string block;
  std::size_t count = 0;
  std::string count_error;
  std::string last_key;
  std::string cut_error;
};

// The check of a TOML output of blocks b, for KillOutput::complete.
std::function<bool(const std::string&, std::string*)> CompleteToml(
    TomlBlocks b) {
  return [b = std::move(b)](const std::string& path, std::string* why) {
    try {
      b.load(path);
    } catch (const std::exception& e) {
      return Fail(why, e.what());
    }
    const std::string toml = testing::ReadFile(path);
    if (Count(toml, b.block) != b.count) return Fail(why, b.count_error);
    if (toml.substr(toml.rfind(b.block)).find(b.last_key) ==
        std::string::npos) {
      return Fail(why, b.cut_error);
    }
    return true;
  };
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
  // It ends with the calibration's verdict, one whole line.
  const std::size_t verdict = text.rfind("\nverdict: ");
  if (verdict == std::string::npos || verdict < at || text.back() != '\n' ||
      text.find('\n', verdict + 1) != text.size() - 1) {
    return Fail(why, "the verdict is cut short");
  }
  return true;
}

// hsd calibrate on 1.5 s logs with small budgets (about a second per run):
// the stages write into a staging folder that replaces --out only at the
// end, so whatever the moment of the kill, --out is the previous run's
// folder byte for byte, absent (when there was none, or between the two
// renames of the swap, the previous run then in out.prev), or a complete
// new one: every output complete and every stage done, never a mix. The
// killed run's staging folder (named incomplete) is removed by the next
// run. Without the pictures: drawing them costs seconds per run, and
// tools/plot.py writes each PNG through a temporary file and a rename of
// its own.
TEST(Kill, CalibrateLeavesThePreviousFolderOrACompleteOne) {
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
  testing::TempDir runs_dir;
  const std::string out = runs_dir.File("out");
  const std::string prev = out + ".prev";
  auto at = [&](const char* name) { return out + "/" + name; };
  const auto complete_gains = CompleteToml(
      {[](const std::string& p) { LoadGainsFile(p); },
       "\n[[tuning.achieved]]\n", kDesignMasses,
       "not one [[tuning.achieved]] per design mass",
       "\nmeets_requirements = ", "the last [[tuning.achieved]] is cut short"});
  std::vector<KillOutput> outputs = {
      {at("calibrated.toml"),
       CompleteToml({[](const std::string& p) { LoadParameterFile(p); },
                     "\n[identification.parameters.\"", kCalibrateFree,
                     "not " + std::to_string(kCalibrateFree) + " tables",
                     "\nidentifiable = ",
                     "the last parameter table has no 'identifiable' line"})},
      {at("report.json"), CompleteCalibrateReport},
      {at("compare.csv"),
       [&](const std::string& p, std::string* why) {
         return CompleteCsv(p, samples, why);
       }},
      {at("gains.toml"), complete_gains},
      {at("gains_nominal.toml"), complete_gains},
      {at("closed_loop.truth.calibrated.csv"),
       [&](const std::string& p, std::string* why) {
         return CompleteCsv(p, closed_loop_rows, why);
       }},
      {at("summary.txt"), CompleteSummary},
  };
  const std::vector<std::string> args = {"calibrate",
                                         "--quiet",
                                         "--data",
                                         train,
                                         "--validate",
                                         validate,
                                         "--truth",
                                         truth,
                                         "--free",
                                         "friction.viscous,friction.coulomb",
                                         "--max-iterations",
                                         "8",
                                         "--global-evals",
                                         "40",
                                         "--local-evals",
                                         "10",
                                         "--no-plots",
                                         "--out",
                                         out};
  // A complete folder: every stage done, every output complete.
  auto complete = [&](std::string* why) {
    for (const KillOutput& o : outputs) {
      if (!o.complete(o.path, why)) return Fail(why, o.path + ": " + *why);
    }
    const auto j = nlohmann::json::parse(ReadFile(at("report.json")));
    if (j["stages"].size() != 4) return Fail(why, "not four stages");
    for (const auto& stage : j["stages"]) {
      if (stage["status"] != "done") return Fail(why, stage.dump());
    }
    if (!j["files"].contains("summary")) return Fail(why, "no summary");
    return true;
  };

  // One uninterrupted run: its wall time, the previous folder of the
  // rounds that have one, and outputs the validators must accept whole
  // and reject cut short (else the test could not fail).
  int code = 0;
  double run_time = 0;
  ASSERT_FALSE(testing::RunAndKill(args, 600, &code, &run_time));
  ASSERT_EQ(code, kCalibrateFinished);
  std::string why;
  ASSERT_TRUE(complete(&why)) << why;
  const auto previous = testing::FolderSnapshot(out);
  for (const KillOutput& o : outputs) {
    const std::string whole = ReadFile(o.path);
    const std::string cut = runs_dir.File("cut");
    const std::size_t last_line = whole.rfind('\n', whole.size() - 2);
    for (const std::size_t size : {whole.size() / 2, last_line + 1}) {
      testing::WriteFile(cut, whole.substr(0, size));
      EXPECT_FALSE(o.complete(cut, &why)) << o.path << " cut to " << size;
    }
    fs::remove(cut);
  }

  double time_sum = run_time;
  int timed_runs = 1;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int killed_runs = 0, absent = 0, kept = 0, replaced = 0;
  constexpr int kRuns = 20;
  for (int k = 0; k < kRuns; ++k) {
    // The killed runs' staging folders and locks stay: the next run must
    // take them over.
    fs::remove_all(out);
    fs::remove_all(prev);
    const bool seeded = k % 2 == 1;
    if (seeded) {
      fs::create_directories(out);
      for (const auto& [name, bytes] : previous) {
        testing::WriteFile(out + "/" + name, bytes);
      }
    }
    const double mean_time = time_sum / timed_runs;
    const bool timed = k % 5 == 4;
    const double delay = timed ? 60 + 100 * mean_time
                               : mean_time * (k % 3 == 2 ? 0.9 + 0.2 * unit(rng)
                                                         : 1.3 * unit(rng));
    double duration = 0;
    const bool killed = testing::RunAndKill(args, delay, &code, &duration);
    EXPECT_FALSE(timed && killed) << "run " << k << " took over " << delay;
    if (!killed) {
      EXPECT_EQ(code, kCalibrateFinished)
          << "run " << k << " finished but failed";
    }
    if (timed) {
      time_sum += duration;
      ++timed_runs;
    }
    killed_runs += killed;
    int staging = 0;
    for (const auto& e : fs::directory_iterator(runs_dir.path())) {
      staging += e.path().filename().string().rfind(".out.incomplete.", 0) == 0;
    }
    EXPECT_LE(staging, killed ? 1 : 0) << "run " << k;
    if (!fs::exists(out)) {
      EXPECT_TRUE(killed) << "run " << k << " finished without " << out;
      if (seeded) {
        EXPECT_TRUE(testing::FolderSnapshot(prev) == previous)
            << "run " << k << " lost the previous folder";
      }
      ++absent;
      continue;
    }
    if (seeded && testing::FolderSnapshot(out) == previous) {
      EXPECT_TRUE(killed) << "run " << k << " finished without replacing";
      ++kept;
      continue;
    }
    EXPECT_TRUE(complete(&why))
        << "run " << k << " (killed at " << delay << " s of " << mean_time
        << " s): a mixed or partial " << out << ": " << why;
    if (seeded) {
      EXPECT_TRUE(testing::FolderSnapshot(prev) == previous) << "run " << k;
    }
    ++replaced;
  }
  std::printf("%d runs, %d killed: %d absent, %d previous, %d complete\n",
              kRuns, killed_runs, absent, kept, replaced);
  EXPECT_GT(killed_runs, 0);
  EXPECT_LT(killed_runs, kRuns);
  EXPECT_GT(absent, 0);
  EXPECT_GT(kept, 0);
  EXPECT_GT(replaced, 0);
}

}  // namespace
}  // namespace hsd
