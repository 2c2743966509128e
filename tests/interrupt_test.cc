// SIGINT, SIGTERM and concurrent runs: hsd calibrate's --out is always one
// run's folder (a second run on it fails at once; an interrupted run
// leaves the previous folder byte for byte, no staging folder and no
// temporary file; a --no-plots rerun has no pictures; a dead run's lock
// and staging folder are taken over), and an interrupted write of
// hsd simulate leaves no temporary file, and a signal during identify's fit
// or tune's search keeps the previous output. Every run is bounded: the
// processes are waited for with timeouts.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"

namespace hsd {
namespace {

namespace fs = std::filesystem;
using testing::HavePlotting;
using testing::HsdProcess;
using testing::ReadFile;
using testing::RunHsd;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteFile;

// The names in dir.
std::vector<std::string> Names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
      .count();
}

// An interrupted process must end this promptly [s]: the handling thread
// exits without waiting for the solvers (a loaded test machine gets slack).
constexpr double kPromptExit = 2.0;

// A finished calibrate run of these tests exits 3: its budget (8
// iterations, an unlogged load step) makes a calibration whose verdict is
// "not to be used", which still writes every output.
constexpr int kCalibrateFinished = 3;

// hsd calibrate on 1.5 s logs of the worn rig with small budgets (about a
// second per run, the settings of the calibrate kill test); the "slow"
// variant tunes with a budget that keeps the tune stage busy for many
// seconds, so a signal lands in it.
class Interrupt : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    logs_ = new TempDir();
    const std::string truth = SourcePath("datasets/rig_a/truth.toml");
    for (const auto& [name, seed] :
         {std::pair{"train.csv", 3}, {"validate.csv", 4}}) {
      const auto g = RunHsd(
          "generate --quiet --params '" + truth +
          "' --excitation 'p2p:from=0.05,to=0.1,move_time=0.6 for 0.8 then "
          "hold for 0.7' --force 'steps:times=0.9,levels=1500' --duration "
          "1.5 --seed " +
          std::to_string(seed) + " --out '" + logs_->File(name) + "'");
      ASSERT_EQ(g.exit_code, 0) << g.err;
    }
  }
  static void TearDownTestSuite() { delete logs_; }

  static std::vector<std::string> Calibrate(const std::string& out,
                                            bool slow_tune,
                                            bool plots = false) {
    std::vector<std::string> args = {"calibrate",
                                     "--data",
                                     logs_->File("train.csv"),
                                     "--validate",
                                     logs_->File("validate.csv"),
                                     "--truth",
                                     SourcePath("datasets/rig_a/truth.toml"),
                                     "--free",
                                     "friction.viscous,friction.coulomb",
                                     "--max-iterations",
                                     "8",
                                     "--global-evals",
                                     slow_tune ? "100000" : "40",
                                     "--local-evals",
                                     "10",
                                     "--out",
                                     out};
    if (!plots) args.push_back("--no-plots");
    return args;
  }
  static std::string Shell(const std::vector<std::string>& args) {
    std::string s;
    for (const std::string& a : args) s += " '" + a + "'";
    return s;
  }
  // A finished run into out, as the previous run's folder.
  static void MakePrevious(const std::string& out) {
    const auto r = RunHsd(Shell(Calibrate(out, false)) + " --quiet");
    ASSERT_EQ(r.exit_code, kCalibrateFinished) << r.err;
  }

  static TempDir* logs_;
  TempDir dir_;
};
TempDir* Interrupt::logs_ = nullptr;

TEST_F(Interrupt, ASecondCalibrateOnTheSameOutFailsAtOnce) {
  const std::string out = dir_.File("out");
  HsdProcess first(Calibrate(out, true));
  ASSERT_TRUE(first.WaitForStderr("] tune\n", 60)) << first.err();
  // The second run's validation log cannot be read: the lock error proves
  // that the lock is taken before any log is read.
  const std::string unreadable = dir_.File("unreadable.csv");
  WriteFile(unreadable, "t,u,x_p\nnot,a,number\n");
  std::vector<std::string> args = Calibrate(out, false);
  *std::find(args.begin(), args.end(), logs_->File("validate.csv")) =
      unreadable;
  const auto t0 = std::chrono::steady_clock::now();
  const auto second = RunHsd(Shell(args) + " --quiet");
  const double took = Since(t0);
  EXPECT_EQ(second.exit_code, 2) << second.err;
  const std::string expected = "hsd calibrate: error: --out '" + out +
                               "' is in use by another hsd calibrate (PID " +
                               std::to_string(first.pid()) + ", started ";
  EXPECT_EQ(second.err.rfind(expected, 0), 0u) << second.err;
  EXPECT_NE(second.err.find("; lock file '" + out + ".lock')\n"),
            std::string::npos)
      << second.err;
  // Not after waiting for the first run, whose tune alone takes minutes.
  EXPECT_LT(took, 60.0);
  first.Signal(SIGTERM);
  EXPECT_EQ(first.Wait(kPromptExit), 143) << first.err();
  EXPECT_EQ(Names(dir_.path()), std::vector<std::string>{"unreadable.csv"})
      << first.err();
}

// A signal in the tune stage: the previous folder is untouched byte for
// byte, the staging folder and the lock are gone, and one line says so.
TEST_F(Interrupt, SigintOrSigtermInTuneLeavesThePreviousFolder) {
  for (const int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig);
    const std::string out = dir_.File("out");
    fs::remove_all(out);
    MakePrevious(out);
    const auto before = testing::FolderSnapshot(out);
    ASSERT_FALSE(before.empty());
    HsdProcess run(Calibrate(out, true));
    ASSERT_TRUE(run.WaitForStderr("] tune\n", 60)) << run.err();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto t0 = std::chrono::steady_clock::now();
    run.Signal(sig);
    const int code = run.Wait(kPromptExit);
    EXPECT_LT(Since(t0), kPromptExit);
    EXPECT_EQ(code, sig == SIGINT ? 130 : 143) << run.err();
    const std::string line = "hsd calibrate: interrupted; '" + out +
                             "' is unchanged (the previous run's); this "
                             "run's staging folder removed\n";
    const std::string err = run.err();
    ASSERT_GE(err.size(), line.size());
    EXPECT_EQ(err.substr(err.size() - line.size()), line) << err;
    EXPECT_EQ(err.find("error"), std::string::npos) << err;
    EXPECT_EQ(testing::FolderSnapshot(out), before);
    // Only the folder: no staging folder, lock, .prev or temporary file.
    EXPECT_EQ(Names(dir_.path()), std::vector<std::string>{"out"});
  }
}

// A signal in the plots stage stops the plotting child too. The fake
// interpreter records its PID and sleeps, as a slow plot.py would.
TEST_F(Interrupt, SigintInThePlotsStageStopsTheChild) {
  const std::string out = dir_.File("out");
  MakePrevious(out);
  const auto before = testing::FolderSnapshot(out);
  TempDir tools;
  const std::string child_pid = tools.File("child.pid");
  const std::string fake = tools.File("python3");
  WriteFile(fake, "#!/bin/sh\necho $$ > '" + child_pid + "'\nexec sleep 60\n");
  fs::permissions(fake, fs::perms::owner_all);
  setenv("HSD_PYTHON", fake.c_str(), 1);
  HsdProcess run(Calibrate(out, false, /*plots=*/true));
  unsetenv("HSD_PYTHON");
  ASSERT_TRUE(run.WaitForStderr("[5/5] plots\n", 60)) << run.err();
  const auto t0 = std::chrono::steady_clock::now();
  while (ReadFile(child_pid).empty() && Since(t0) < 10) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const int pid = std::stoi(ReadFile(child_pid));
  run.Signal(SIGINT);
  EXPECT_EQ(run.Wait(kPromptExit), 130) << run.err();
  // The child got SIGTERM (it ignores SIGINT) and was reaped.
  EXPECT_NE(kill(pid, 0), 0);
  EXPECT_EQ(testing::FolderSnapshot(out), before);
  EXPECT_EQ(Names(dir_.path()), std::vector<std::string>{"out"});
}

// Ctrl-C in a terminal signals the whole process group: plot.py ignores
// the SIGINT, hsd stops it with SIGTERM, and it ends quietly, without a
// traceback, whether it was still starting or already drawing.
TEST_F(Interrupt, CtrlCWhileDrawingIsQuiet) {
  if (!HavePlotting()) GTEST_SKIP() << "no matplotlib or pandas";
  const std::string out = dir_.File("out");
  HsdProcess run(Calibrate(out, false, /*plots=*/true));
  ASSERT_TRUE(run.WaitForStderr("[5/5] plots\n", 60)) << run.err();
  // Inside the script: importing matplotlib takes longer than this.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(-run.pid(), SIGINT);
  EXPECT_EQ(run.Wait(kPromptExit), 130) << run.err();
  const std::string err = run.err();
  EXPECT_EQ(err.find("Traceback"), std::string::npos) << err;
  EXPECT_EQ(err.find("KeyboardInterrupt"), std::string::npos) << err;
  const std::string line = "hsd calibrate: interrupted; '" + out +
                           "' was not created; this run's staging folder "
                           "removed\n";
  ASSERT_GE(err.size(), line.size());
  EXPECT_EQ(err.substr(err.size() - line.size()), line) << err;
  EXPECT_EQ(Names(dir_.path()), std::vector<std::string>{});
}

// A rerun without the pictures: none of the previous run's PNGs is left
// beside the new results (they are in out.prev). The fake interpreter
// draws one "picture" the way plot.py lists them.
TEST_F(Interrupt, ANoPlotsRerunHasNoPictures) {
  TempDir tools;
  const std::string fake = tools.File("python3");
  WriteFile(fake,
            "#!/bin/sh\nprintf '\\211PNG' > \"$3/steps.png\"\n"
            "echo '[\"steps.png\"]' > \"$3/plots.json\"\n");
  fs::permissions(fake, fs::perms::owner_all);
  const std::string out = dir_.File("out");
  setenv("HSD_PYTHON", fake.c_str(), 1);
  const auto first =
      RunHsd(Shell(Calibrate(out, false, /*plots=*/true)) + " --quiet");
  unsetenv("HSD_PYTHON");
  ASSERT_EQ(first.exit_code, kCalibrateFinished) << first.err;
  ASSERT_TRUE(fs::exists(out + "/steps.png"));
  const auto rerun = RunHsd(Shell(Calibrate(out, false)) + " --quiet");
  ASSERT_EQ(rerun.exit_code, kCalibrateFinished) << rerun.err;
  for (const auto& [name, bytes] : testing::FolderSnapshot(out)) {
    EXPECT_NE(fs::path(name).extension(), ".png") << name;
    EXPECT_NE(name, "plots.json");
  }
  EXPECT_TRUE(fs::exists(out + ".prev/steps.png"));
  EXPECT_EQ(Names(dir_.path()), (std::vector<std::string>{"out", "out.prev"}));
}

// A run killed with SIGKILL leaves its lock file and its staging folder
// (named incomplete); the next run takes both over, with a warning each.
TEST_F(Interrupt, ADeadRunsLockAndStagingFolderAreTakenOver) {
  const std::string out = dir_.File("out");
  WriteFile(out + ".lock", "999999 2026-01-01T00:00:00Z\n");
  const std::string stale = dir_.File(".out.incomplete.999999");
  fs::create_directories(stale);
  WriteFile(stale + "/calibrated.toml", "half");
  const auto r = RunHsd(Shell(Calibrate(out, false)) + " --quiet");
  ASSERT_EQ(r.exit_code, kCalibrateFinished) << r.err;
  EXPECT_NE(
      r.err.find("hsd calibrate: warning: took over the lock file '" + out +
                 ".lock' of a run that ended without finishing (PID "
                 "999999, started 2026-01-01T00:00:00Z)\n"),
      std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("hsd calibrate: warning: removed '" + stale +
                       "', the incomplete folder of a run that ended "
                       "without finishing (PID 999999)\n"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(Names(dir_.path()), std::vector<std::string>{"out"});
}

// A simulation output big enough that its write takes a while (about 40
// MB): SIGINT as soon as the temporary file appears.
TEST_F(Interrupt, SigintWhileSimulateWritesLeavesNoTemporaryFile) {
  const std::string out = dir_.File("out.csv");
  WriteFile(out, "previous\n");
  HsdProcess run({"simulate", "--signal",
                  "multisine:amplitude=1,f_min=0.5,f_max=10,count=10,seed=1",
                  "--duration", "40", "--rate", "5000", "--quiet", "--out",
                  out});
  auto temporary = [&] {
    for (const std::string& n : Names(dir_.path())) {
      if (n.rfind(".out.csv.tmp.", 0) == 0) return true;
    }
    return false;
  };
  const auto t0 = std::chrono::steady_clock::now();
  bool seen = false;
  while (!(seen = temporary()) && Since(t0) < 120 && run.Wait(0) == -1) {
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  ASSERT_TRUE(seen) << "the temporary file never appeared: " << run.err();
  run.Signal(SIGINT);
  EXPECT_EQ(run.Wait(kPromptExit), 130) << run.err();
  EXPECT_EQ(run.err(), "hsd simulate: interrupted; '" + out +
                           "' is as before the run (the temporary file "
                           "removed)\n");
  EXPECT_FALSE(temporary());
  EXPECT_EQ(ReadFile(out), "previous\n");
}

// A signal while identify fits or tune searches, nothing being written:
// exit 130 or 143 at once, the previous --out byte for byte, no temporary
// file, one line saying so.
TEST_F(Interrupt, ASignalDuringAFitOrASearchKeepsThePreviousOutput) {
  struct Case {
    std::vector<std::string> args;
    int sig;
  };
  const std::string out = dir_.File("out.toml");
  const std::vector<Case> cases = {
      {{"identify", "--data", logs_->File("train.csv"), "--starts", "8",
        "--out", out},
       SIGTERM},
      {{"tune", "--global-evals", "100000", "--out", out}, SIGINT},
  };
  for (const Case& c : cases) {
    const std::string cmd = c.args[0];
    SCOPED_TRACE(cmd);
    WriteFile(out, "previous\n");
    HsdProcess run(c.args);
    // The first progress line: the fit or the search is under way.
    ASSERT_TRUE(run.WaitForStderr("hsd " + cmd + ": ", 60)) << run.err();
    const auto t0 = std::chrono::steady_clock::now();
    run.Signal(c.sig);
    EXPECT_EQ(run.Wait(kPromptExit), c.sig == SIGINT ? 130 : 143) << run.err();
    EXPECT_LT(Since(t0), kPromptExit);
    const std::string line = "hsd " + cmd +
                             ": interrupted; no file was being written (the "
                             "files written before are complete)\n";
    const std::string err = run.err();
    ASSERT_GE(err.size(), line.size()) << err;
    EXPECT_EQ(err.substr(err.size() - line.size()), line) << err;
    // The fit's threads print whole lines, none after the interrupt's.
    std::istringstream lines(err);
    for (std::string l; std::getline(lines, l);) {
      EXPECT_EQ(l.rfind("hsd " + cmd + ": ", 0), 0u) << l << "\n" << err;
      EXPECT_EQ(l.find("hsd ", 1), std::string::npos) << l << "\n" << err;
    }
    EXPECT_EQ(ReadFile(out), "previous\n");
    EXPECT_EQ(Names(dir_.path()), std::vector<std::string>{"out.toml"});
  }
}

}  // namespace
}  // namespace hsd
