// hsd calibrate end to end on small logs made by hsd generate: every
// listed output, a calibrated file that reloads, the stage-named failure
// that keeps the earlier outputs (the previous run's folder kept as
// DIR.prev), the folders it refuses to replace, and pictures skipped (only
// they) without Python or matplotlib.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "hsd/controller/gains_file.h"
#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

namespace fs = std::filesystem;
using testing::HavePlotting;
using testing::Quote;
using testing::ReadFile;
using testing::RunHsd;
using testing::ScopedEnv;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteFile;

// The fixture's truth: the worn rig of datasets/rig_a in the three
// parameters the fit frees (its other wear the fit would hold at nominal,
// which no fit of three can explain).
Parameters WornTruth() {
  const Parameters rig_a =
      LoadParameterFile(SourcePath("datasets/rig_a/truth.toml"));
  Parameters p = LoadParameterFile(SourcePath("datasets/nominal.toml"));
  for (const Param k : {Param::kBulkModulus, Param::kViscousFriction,
                        Param::kCoulombFriction}) {
    p.Set(k, rig_a[k]);
  }
  return p;
}

// A short training log with moves, a multisine and load steps (the force
// logged, as the model needs it), a shorter validation log on other seeds,
// and for the verdict "not to be used": the training log without its force
// column, and the validation log of the nominal rig (another plant than
// the one trained on).
class CliCalibrate : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    SaveParameterFile(dir_->File("truth.toml"), WornTruth());
    const std::string truth = dir_->File("truth.toml");
    const std::string train_args =
        " --excitation 'p2p:from=0.05,to=0.1,move_time=0.5 for 0.8 then "
        "multisine:amplitude=0.02,offset=0.1,f_min=0.5,f_max=6,count=8,"
        "seed=3 for 1.5 then aprbs:low=0.06,high=0.14,hold_min=0.2,hold_max="
        "0.5,rise=0.15,seed=4 for 1.2' --force 'steps:times=0.5;1.2;2.5,"
        "levels=1000;0;-600' --seed 7";
    // hsd generate --quiet --params params args --out dir_/out.
    const auto generate = [](const std::string& params, const std::string& args,
                             const std::string& out) {
      const auto r = RunHsd("generate --quiet --params " + Quote(params) +
                            args + " --out " + Quote(dir_->File(out)));
      EXPECT_EQ(r.exit_code, 0) << r.err;
      return r.exit_code == 0;
    };
    ASSERT_TRUE(generate(truth, train_args + " --extra force", "train.csv"));
    ASSERT_TRUE(generate(truth, train_args, "train_no_force.csv"));
    const std::string validate_args =
        " --excitation 'p2p:from=0.05,to=0.11,move_time=0.5 for 0.7 then "
        "multisine:amplitude=0.02,offset=0.11,f_min=0.4,f_max=5,count=6,"
        "seed=9 for 1.3' --seed 8";
    ASSERT_TRUE(generate(truth, validate_args, "validate.csv"));
    ASSERT_TRUE(generate(SourcePath("datasets/nominal.toml"), validate_args,
                         "validate_nominal.csv"));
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
                             const std::string& validate = "validate.csv",
                             const std::string& train = "train.csv") {
    return "calibrate --quiet --data " + Quote(dir_->File(train)) +
           " --validate " + Quote(dir_->File(validate)) + " --truth " +
           Quote(dir_->File("truth.toml")) +
           " --free fluid.bulk_modulus,friction.viscous,friction.coulomb"
           " --global-evals 150 --local-evals 30 --out " +
           Quote(out);
  }

  // A run without pictures: exit 0, the note as a warning and in the
  // summary, every other output written.
  void ExpectOnlyThePicturesSkipped(const std::string& note) {
    const std::string dir = out_.File("run");
    const auto r = RunHsd(Command(dir));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("hsd calibrate: warning: " + note + "\n"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.out.find(note), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(dir + "/plots.json"));
    EXPECT_FALSE(fs::exists(dir + "/steps.png"));
    EXPECT_TRUE(fs::exists(dir + "/summary.txt"));
    EXPECT_NO_THROW(LoadParameterFile(dir + "/calibrated.toml"));
    EXPECT_NO_THROW(LoadGainsFile(dir + "/gains.toml"));
  }

  static TempDir* dir_;
  TempDir out_;
};
TempDir* CliCalibrate::dir_ = nullptr;

bool IsPng(const std::string& path) {
  return ReadFile(path).rfind("\x89PNG\r\n\x1a\n", 0) == 0;
}

// The last line of a text that ends in a newline, without it.
std::string LastLine(const std::string& text) {
  if (text.empty() || text.back() != '\n') return "(no final newline)";
  const std::size_t start = text.rfind('\n', text.size() - 2);
  return text.substr(
      start == std::string::npos ? 0 : start + 1,
      text.size() - 1 - (start == std::string::npos ? 0 : start + 1));
}

// "%.3g", as the verdict prints a figure below 1000.
std::string Sig3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Every file of a complete run is in dir, as report.json lists them.
void ExpectEveryFile(const std::string& dir, const nlohmann::json& j) {
  for (const char* f : {"calibrated.toml", "compare.csv", "gains.toml",
                        "gains_nominal.toml", "report.json", "summary.txt"}) {
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  }
  EXPECT_EQ(j["files"]["summary"], "summary.txt");
  EXPECT_EQ(j["files"]["gains"], "gains.toml");
  ASSERT_EQ(j["files"]["closed_loop"].size(), 6u);
  for (const auto& t : j["files"]["closed_loop"]) {
    EXPECT_TRUE(fs::exists(dir + "/" + t["file"].get<std::string>()))
        << t.dump();
  }
  std::vector<std::string> stages;
  for (const auto& s : j["stages"]) {
    EXPECT_EQ(s["status"], "done") << s.dump();
    stages.push_back(s["name"]);
  }
  EXPECT_EQ(stages, (std::vector<std::string>{"identify", "compare", "tune",
                                              "verify", "plots"}));
  if (HavePlotting()) {
    for (const auto& f : j["files"]["plots"]) {
      EXPECT_TRUE(IsPng(dir + "/" + f.get<std::string>())) << f;
    }
  }
}

TEST_F(CliCalibrate, WritesEveryOutputAndASummary) {
  const std::string dir = out_.File("run");
  const auto r = RunHsd(Command(dir));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // The calibrated file reloads and carries the estimates; both gains
  // files load.
  const Parameters cal = LoadParameterFile(dir + "/calibrated.toml");
  const Parameters truth = WornTruth();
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

  // The model is the rig's and the force is logged: the fit is at its
  // noise and validates on every channel, so the calibration is usable,
  // the summary's last line says so and report.json holds the same.
  EXPECT_EQ(LastLine(r.out), "verdict: usable") << r.out;
  // The summary says whose intervals it shows exactly when the fit kept
  // the weighted fit's (a note in report.json names the setting).
  bool weighted = false;
  for (const auto& n : j["identification"]["notes"]) {
    weighted = weighted || n.get<std::string>().find("(--continuity-weight)") !=
                               std::string::npos;
  }
  EXPECT_EQ(
      r.out.find("\n  the intervals are those of the fit at continuity "
                 "weight 1, not of exact continuity") != std::string::npos,
      weighted)
      << r.out;
  const nlohmann::json& v = j["verdict"];
  EXPECT_EQ(v["level"], "usable");
  EXPECT_EQ(v["line"], "verdict: usable");
  EXPECT_TRUE(v["reasons"].empty()) << v.dump();
  EXPECT_TRUE(v["reservations"].empty()) << v.dump();
  EXPECT_EQ(v["reduced_chi2"], j["identification"]["reduced_chi2"]);
  EXPECT_LT(std::abs(v["reduced_chi2"].get<double>() - 1),
            v["reduced_chi2_band"].get<double>());
  EXPECT_EQ(v["validation"].size(), 3u);
  // A usable calibration headlines the closed-loop comparison.
  EXPECT_NE(r.out.find("closed loop on the truth plant: the calibrated "
                       "design's ITAE "),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("no improvement is claimed"), std::string::npos);
  ExpectEveryFile(dir, j);
}

// A load force that acts but is not logged: no parameter can explain it,
// the reduced chi-square is hundreds of times its noise although the
// validation log (without a force) is fitted better than by nominal. Not
// to be used: exit 3, every file written, the closed loop not headlined.
TEST_F(CliCalibrate, AnUnloggedLoadForceIsNotToBeUsed) {
  const std::string dir = out_.File("run");
  const auto r = RunHsd(Command(dir, "validate.csv", "train_no_force.csv"));
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(dir + "/report.json"));
  const nlohmann::json& v = j["verdict"];
  const double chi2 = v["reduced_chi2"].get<double>();
  EXPECT_GT(chi2, 100);
  // 10639 residuals, 143 unknowns, three estimated noise levels of 3501
  // samples: sqrt(2 / 10496 + 3 (2 / 3 1.54 / sqrt(3501))^2) = 0.03307.
  EXPECT_NEAR(v["reduced_chi2_spread"].get<double>(), 0.03307, 0.00001);
  const std::string reason =
      "reduced chi-square " + Sig3(chi2) + " (expected 1 +- 0.099)";
  EXPECT_EQ(v["level"], "not to be used");
  EXPECT_EQ(v["reasons"], nlohmann::json::array({reason}));
  EXPECT_EQ(LastLine(r.out), "verdict: not to be used: " + reason) << r.out;
  EXPECT_EQ(v["line"], LastLine(r.out));
  EXPECT_NE(r.out.find("validation: the calibrated model fits every channel "
                       "better than nominal"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("; no improvement is claimed: the calibration is not "
                       "to be used\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("% below the nominal design's"), std::string::npos);
  // A fit that cannot follow the log is not taken to exact continuity:
  // the summary says whose intervals it shows.
  EXPECT_NE(r.out.find("\n  the intervals are those of the fit at continuity "
                       "weight 1, not of exact continuity, and depend on that "
                       "weight (the notes on stderr and in report.json say "
                       "why)\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(ReadFile(dir + "/summary.txt"), r.out);
  ExpectEveryFile(dir, j);
}

// Trained on the worn rig, validated on a log of the nominal one: the
// calibrated model fits the pressures worse than nominal there, and the
// verdict names each such channel with both figures.
TEST_F(CliCalibrate, ValidationWorseThanNominalIsNotToBeUsed) {
  const std::string dir = out_.File("run");
  const auto r = RunHsd(Command(dir, "validate_nominal.csv") + " --no-plots");
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(dir + "/report.json"));
  const nlohmann::json& v = j["verdict"];
  EXPECT_EQ(v["level"], "not to be used");
  std::string expected;
  std::vector<std::string> worse;
  ASSERT_EQ(v["validation"].size(), 3u);
  for (const auto& c : v["validation"]) {
    const double cal = c["calibrated_fit_percent"].get<double>();
    const double nom = c["nominal_fit_percent"].get<double>();
    EXPECT_EQ(c["worse"].get<bool>(), c["calibrated_rms"].get<double>() >
                                          1.01 * c["nominal_rms"].get<double>())
        << c.dump();
    if (!c["worse"].get<bool>()) continue;
    EXPECT_LT(cal, nom) << c.dump();
    worse.push_back(c["channel"]);
    expected += std::string(expected.empty() ? "" : "; ") + "validation " +
                c["channel"].get<std::string>() + " fit " + Sig3(cal) +
                " % vs nominal " + Sig3(nom) + " %";
  }
  EXPECT_NE(std::find(worse.begin(), worse.end(), "p1"), worse.end());
  EXPECT_NE(std::find(worse.begin(), worse.end(), "p2"), worse.end());
  EXPECT_EQ(LastLine(r.out), "verdict: not to be used: " + expected) << r.out;
  EXPECT_NE(r.out.find("no improvement is claimed"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir + "/gains.toml"));
  EXPECT_TRUE(fs::exists(dir + "/summary.txt"));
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
  const std::string missing = out_.File("no/python3");
  ScopedEnv env("HSD_PYTHON", missing);
  ExpectOnlyThePicturesSkipped("no pictures: " + missing +
                               " is missing (install python3 and "
                               "python3-matplotlib)");
}

// HSD_PLOT_SCRIPT naming a script that is not there: --help shows it, the
// run warns naming it.
TEST_F(CliCalibrate, WithoutThePlottingScriptOnlyThePicturesAreSkipped) {
  const std::string missing = out_.File("no/plot.py");
  ScopedEnv env("HSD_PLOT_SCRIPT", missing);
  const auto help = RunHsd("calibrate --help");
  EXPECT_NE(help.out.find("The pictures come from " + missing + " run by "),
            std::string::npos)
      << help.out;
  ExpectOnlyThePicturesSkipped("no pictures: the plotting script " + missing +
                               " (HSD_PLOT_SCRIPT) is missing");
}

TEST_F(CliCalibrate, WithoutMatplotlibOnlyThePicturesAreSkipped) {
  // A Python that behaves like plot.py on a machine without matplotlib.
  const std::string fake = out_.File("python3");
  WriteFile(fake, "#!/bin/sh\nexit 3\n");
  fs::permissions(fake, fs::perms::owner_all);
  ScopedEnv env("HSD_PYTHON", fake);
  ExpectOnlyThePicturesSkipped(
      "no pictures: matplotlib or pandas is missing (install "
      "python3-matplotlib and python3-pandas)");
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
       "--separator takes one character (or 'tab', 'space'), got '::'"},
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
