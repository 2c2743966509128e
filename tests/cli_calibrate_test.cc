// hsd calibrate end to end on small logs made by hsd generate: every
// listed output, a calibrated file that reloads, the stage-named failure
// that keeps the earlier outputs (the previous run's folder kept as
// DIR.prev), the folders it refuses to replace, and pictures skipped (only
// they) without Python or matplotlib.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "hsd/controller/gains_file.h"
#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

namespace fs = std::filesystem;
using testing::Quote;
using testing::ReadFile;
using testing::RunHsd;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteFile;

// Sets an environment variable for the scope (hsd inherits it).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    const char* old = getenv(name);
    if (old != nullptr) old_ = old;
    had_ = old != nullptr;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had_) {
      setenv(name_, old_.c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

bool HavePlotting() {
  return std::system(
             "/usr/bin/python3 -c 'import matplotlib, pandas' "
             ">/dev/null 2>&1") == 0;
}

// The worn rig of datasets/rig_a: a short training log with moves, a
// multisine and load steps, and a shorter validation log on other seeds.
class CliCalibrate : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const std::string truth = SourcePath("datasets/rig_a/truth.toml");
    const auto train = RunHsd(
        "generate --quiet --params " + Quote(truth) +
        " --excitation 'p2p:from=0.05,to=0.1,move_time=0.5 for 0.8 then "
        "multisine:amplitude=0.02,offset=0.1,f_min=0.5,f_max=6,count=8,"
        "seed=3 for 1.5 then aprbs:low=0.06,high=0.14,hold_min=0.2,hold_max="
        "0.5,rise=0.15,seed=4 for 1.2' --force 'steps:times=0.5;1.2;2.5,"
        "levels=1000;0;-600' --seed 7 --out " +
        Quote(dir_->File("train.csv")));
    ASSERT_EQ(train.exit_code, 0) << train.err;
    const auto validate = RunHsd(
        "generate --quiet --params " + Quote(truth) +
        " --excitation 'p2p:from=0.05,to=0.11,move_time=0.5 for 0.7 then "
        "multisine:amplitude=0.02,offset=0.11,f_min=0.4,f_max=5,count=6,"
        "seed=9 for 1.3' --seed 8 --out " +
        Quote(dir_->File("validate.csv")));
    ASSERT_EQ(validate.exit_code, 0) << validate.err;
    // The validation log without its p2 column, for the failing stage.
    std::string text = ReadFile(dir_->File("validate.csv"));
    std::string cut;
    std::size_t pos = 0;
    int p2 = -1;
    while (pos < text.size()) {
      std::size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      std::string line = text.substr(pos, end - pos);
      pos = end + 1;
      if (!line.empty() && line[0] == '#') {
        cut += line + "\n";
        continue;
      }
      std::vector<std::string> fields;
      std::size_t a = 0;
      for (;;) {
        const std::size_t b = line.find(',', a);
        fields.push_back(line.substr(a, b - a));
        if (b == std::string::npos) break;
        a = b + 1;
      }
      if (p2 < 0) {
        for (std::size_t i = 0; i < fields.size(); ++i) {
          if (fields[i] == "p2") p2 = static_cast<int>(i);
        }
        ASSERT_GE(p2, 0) << "no p2 column in the generated log";
      }
      std::string kept;
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (static_cast<int>(i) == p2) continue;
        kept += (kept.empty() ? "" : ",") + fields[i];
      }
      cut += kept + "\n";
    }
    WriteFile(dir_->File("validate_no_p2.csv"), cut);
  }
  static void TearDownTestSuite() { delete dir_; }

  // The command on the small logs with budgets that keep it to seconds:
  // three free parameters, short tuning stages.
  static std::string Command(const std::string& out,
                             const std::string& validate = "validate.csv") {
    return "calibrate --quiet --data " + Quote(dir_->File("train.csv")) +
           " --validate " + Quote(dir_->File(validate)) + " --truth " +
           Quote(SourcePath("datasets/rig_a/truth.toml")) +
           " --free fluid.bulk_modulus,friction.viscous,friction.coulomb"
           " --global-evals 150 --local-evals 30 --out " +
           Quote(out);
  }

  static TempDir* dir_;
  TempDir out_;
};
TempDir* CliCalibrate::dir_ = nullptr;

bool IsPng(const std::string& path) {
  return ReadFile(path).rfind("\x89PNG\r\n\x1a\n", 0) == 0;
}

TEST_F(CliCalibrate, WritesEveryOutputAndASummary) {
  const std::string dir = out_.File("run");
  const auto r = RunHsd(Command(dir));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // The calibrated file reloads and carries the estimates; both gains
  // files load.
  const Parameters cal = LoadParameterFile(dir + "/calibrated.toml");
  const Parameters truth =
      LoadParameterFile(SourcePath("datasets/rig_a/truth.toml"));
  // The bulk modulus is the best determined of the three (the nominal
  // start is 43 % off): within 5 % of the truth on 3.5 s of log.
  EXPECT_NEAR(cal[Param::kBulkModulus], truth[Param::kBulkModulus],
              0.05 * truth[Param::kBulkModulus]);
  EXPECT_NO_THROW(LoadGainsFile(dir + "/gains.toml"));
  EXPECT_NO_THROW(LoadGainsFile(dir + "/gains_nominal.toml"));
  GainsFileInfo info;
  LoadGainsFile(dir + "/gains.toml", &info);
  EXPECT_EQ(info.model_sha256.size(), 64u);

  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(dir + "/report.json"));
  std::vector<std::string> stages;
  for (const auto& s : j["stages"]) {
    EXPECT_EQ(s["status"], "done") << s.dump();
    stages.push_back(s["name"]);
  }
  const std::vector<std::string> expected = {"identify", "compare", "tune",
                                             "verify", "plots"};
  EXPECT_EQ(stages, expected);
  EXPECT_EQ(j["parameters"].size(), 3u);
  EXPECT_TRUE(j["identification"].contains("correlation"));
  // Three plants (nominal, calibrated, truth) x two designs.
  EXPECT_EQ(j["verify"]["summary"].size(), 6u);
  EXPECT_EQ(j["files"]["closed_loop"].size(), 6u);
  for (const auto& t : j["files"]["closed_loop"]) {
    const std::string csv = ReadFile(dir + "/" + t["file"].get<std::string>());
    EXPECT_EQ(csv.rfind("t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,v_s,force\n", 0), 0u)
        << t.dump();
  }
  EXPECT_EQ(ReadFile(dir + "/compare.csv").rfind("t,x_p,p1,p2,", 0), 0u);

  if (HavePlotting()) {
    const std::set<std::string> pictures = {"traces.png", "residuals.png",
                                            "diagnostics.png", "parameters.png",
                                            "steps.png"};
    std::set<std::string> listed;
    for (const auto& f : j["files"]["plots"]) listed.insert(f);
    EXPECT_EQ(listed, pictures);
    for (const std::string& p : pictures) {
      EXPECT_TRUE(IsPng(dir + "/" + p)) << p;
    }
  }

  // The summary on stdout is summary.txt, and names what it compares.
  EXPECT_EQ(ReadFile(dir + "/summary.txt"), r.out);
  for (const char* s :
       {"identified on ", "fluid.bulk_modulus", "validation on ",
        "segments x_p", "free run p2",
        "closed loop, worst case over the "
        "masses 20, 100, 125 kg",
        "truth       calibrated",
        "validation: the calibrated model fits every channel better than "
        "nominal (x_p, p1, p2)",
        "closed loop on the truth plant: "}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  }
}

TEST_F(CliCalibrate, AFailingStageIsNamedAndKeepsTheEarlierOutputs) {
  const std::string dir = out_.File("run");
  // An earlier run's folder (its report.json names the tool) becomes
  // run.prev, its gains file as it was; the failing run's folder, with only
  // what its stages before the failure wrote, replaces it.
  fs::create_directories(dir);
  WriteFile(dir + "/report.json", "{\"tool\": \"hsd calibrate\"}\n");
  WriteFile(dir + "/gains.toml", "old");
  const auto r = RunHsd(Command(dir, "validate_no_p2.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const std::string expected_start =
      "hsd calibrate: error: stage 'compare' failed: " +
      dir_->File("validate_no_p2.csv") +
      ":1: column 'p2': required for channel 'p2' (rod-side pressure) but "
      "not in the header.";
  // The one error line (warnings of the fit come before it).
  const std::size_t at = r.err.find("hsd calibrate: error: ");
  ASSERT_NE(at, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("hsd calibrate: error: ", at + 1), std::string::npos);
  EXPECT_EQ(r.err.compare(at, expected_start.size(), expected_start), 0)
      << r.err;
  EXPECT_NE(r.err.find("(" + dir +
                       " keeps the outputs of identify; the previous run's "
                       "folder is " +
                       dir + ".prev)\n"),
            std::string::npos)
      << r.err;
  EXPECT_NO_THROW(LoadParameterFile(dir + "/calibrated.toml"));
  EXPECT_FALSE(fs::exists(dir + "/gains.toml"));
  EXPECT_EQ(ReadFile(dir + ".prev/gains.toml"), "old");
  EXPECT_FALSE(fs::exists(dir + "/compare.csv"));
  EXPECT_FALSE(fs::exists(dir + "/summary.txt"));
  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(dir + "/report.json"));
  ASSERT_EQ(j["stages"].size(), 2u);
  EXPECT_EQ(j["stages"][0]["status"], "done");
  EXPECT_EQ(j["stages"][1]["name"], "compare");
  EXPECT_EQ(j["stages"][1]["status"], "failed");
  EXPECT_TRUE(j.contains("identification"));
  EXPECT_FALSE(j.contains("tune"));
}

// The run replaces --out as a whole, so it refuses a folder it did not
// write and an input that the swap would move away; nothing is created.
TEST_F(CliCalibrate, RefusesAFolderItDidNotWriteAndInputsInsideIt) {
  const std::string dir = out_.File("mine");
  fs::create_directories(dir);
  WriteFile(dir + "/notes.txt", "my notes");
  auto r = RunHsd(Command(dir));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err, "hsd calibrate: error: --out '" + dir + "': '" + dir +
                       "' is not a folder hsd calibrate wrote (no "
                       "report.json of hsd calibrate in it); calibrate "
                       "replaces its --out folder as a whole and keeps the "
                       "previous one as NAME.prev, so name a new or empty "
                       "folder, or move that one away\n");
  EXPECT_EQ(ReadFile(dir + "/notes.txt"), "my notes");

  const std::string run = out_.File("run");
  fs::create_directories(run);
  WriteFile(run + "/report.json", "{\"tool\": \"hsd calibrate\"}\n");
  const std::string params = run + "/calibrated.toml";
  fs::copy_file(SourcePath("datasets/nominal.toml"), params);
  r = RunHsd(Command(run) + " --params " + Quote(params));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err, "hsd calibrate: error: --params '" + params +
                       "' is inside '" + run + "' or '" + run +
                       ".prev', which this run replaces; copy it out of "
                       "there first\n");
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(out_.path())) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"mine", "run"}));
}

TEST_F(CliCalibrate, WithoutPythonOnlyThePicturesAreSkipped) {
  const std::string dir = out_.File("run");
  const std::string missing = out_.File("no/python3");
  ScopedEnv env("HSD_PYTHON", missing);
  const auto r = RunHsd(Command(dir));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string note = "no pictures: " + missing +
                           " is missing (install python3 and "
                           "python3-matplotlib)";
  EXPECT_NE(r.err.find("hsd calibrate: warning: " + note + "\n"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find(note), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir + "/steps.png"));
  EXPECT_NO_THROW(LoadParameterFile(dir + "/calibrated.toml"));
  EXPECT_NO_THROW(LoadGainsFile(dir + "/gains.toml"));
}

TEST_F(CliCalibrate, WithoutMatplotlibOnlyThePicturesAreSkipped) {
  // A Python that behaves like plot.py on a machine without matplotlib.
  const std::string fake = out_.File("python3");
  WriteFile(fake, "#!/bin/sh\nexit 3\n");
  fs::permissions(fake, fs::perms::owner_all);
  ScopedEnv env("HSD_PYTHON", fake);
  const std::string dir = out_.File("run");
  const auto r = RunHsd(Command(dir));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("hsd calibrate: warning: no pictures: matplotlib or "
                       "pandas is missing (install python3-matplotlib and "
                       "python3-pandas)\n"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(fs::exists(dir + "/summary.txt"));
}

TEST_F(CliCalibrate, BadInputStopsBeforeAnyStage) {
  struct Case {
    std::string args;
    std::string error;
  };
  const std::string file = out_.File("a_file");
  WriteFile(file, "x");
  const std::string train = Quote(dir_->File("train.csv"));
  const std::string validate = Quote(dir_->File("validate.csv"));
  const std::vector<Case> cases = {
      {"--data " + train + " --validate " + validate + " --out " + Quote(file),
       "--out '" + file + "' exists and is not a folder"},
      {"--data " + train + " --validate " + validate +
           " --free friction.coulom"
           " --out " +
           Quote(out_.File("x")),
       "unknown parameter 'friction.coulom' (did you mean "
       "'friction.coulomb'?)"},
      {"--data " + train + " --validate " + validate +
           " --separator '::' --out " + Quote(out_.File("x")),
       "--separator takes one character (or 'tab'), got '::'"},
  };
  for (const Case& c : cases) {
    const auto r = RunHsd("calibrate --quiet " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args;
    EXPECT_EQ(r.err, "hsd calibrate: error: " + c.error + "\n") << c.args;
  }
  EXPECT_FALSE(fs::exists(out_.File("x")));
}

}  // namespace
}  // namespace hsd
