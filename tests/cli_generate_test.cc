// hsd generate end to end: determinism, the sidecar, the rig-style format
// read back through --column, bad input, --help, and the bundled datasets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/model/file_hash.h"
#include "hsd/model/log.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::ReadFile;
using testing::RunHsd;
using testing::SourcePath;
using testing::TempDir;

// A short rich run: a move, a hold, random steps; 4 s at 1 kHz.
const char kExcitation[] =
    "'p2p:from=0.05,to=0.1,move_time=0.8 for 1 then hold for 1 then "
    "aprbs:low=0.06,high=0.14,hold_min=0.3,hold_max=0.6,rise=0.2,seed=2'";

std::string Generate(const std::string& out, const std::string& more = "") {
  return std::string("generate --quiet --duration 4 --excitation ") +
         kExcitation + " --out '" + out + "' " + more;
}

// "hsd generate --quiet ARGS" writing DIR/log.csv.
testing::CommandResult GenerateLog(const TempDir& dir,
                                   const std::string& args) {
  return RunHsd("generate --quiet " + args + " --out '" + dir.File("log.csv") +
                "'");
}

TEST(CliGenerateTest, SameSeedSameBytesOtherSeedOtherBytes) {
  TempDir dir;
  const auto a = RunHsd(Generate(dir.File("a.csv"), "--seed 5"));
  const auto b = RunHsd(Generate(dir.File("b.csv"), "--seed 5"));
  const auto c = RunHsd(Generate(dir.File("c.csv"), "--seed 6"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(a.err, "");  // --quiet, and nothing to warn about
  const std::string ha = Sha256File(dir.File("a.csv"));
  EXPECT_EQ(ha, Sha256File(dir.File("b.csv")));
  EXPECT_NE(ha, Sha256File(dir.File("c.csv")));
  // The sidecar names the log's hash.
  const auto meta =
      nlohmann::json::parse(ReadFile(dir.File("a.csv.meta.json")));
  EXPECT_EQ(meta["log"]["sha256"], ha);
}

TEST(CliGenerateTest, SidecarSaysHowTheLogWasMade) {
  TempDir dir;
  const std::string truth = SourcePath("datasets/rig_a/truth.toml");
  const auto r = RunHsd(
      Generate(dir.File("log.csv"), "--params '" + truth +
                                        "' --seed 9 --noise p1=3e4 --extra "
                                        "x_ref,force --drop 0.01"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = ReadFile(dir.File("log.csv"));
  const auto meta =
      nlohmann::json::parse(ReadFile(dir.File("log.csv.meta.json")));
  const std::string command = meta["command"];
  EXPECT_EQ(command.rfind("hsd generate --quiet --duration 4 --excitation "
                          "'p2p:from=0.05,to=0.1,move_time=0.8 for 1 then",
                          0),
            0u)
      << command;
  EXPECT_NE(command.find(" --seed 9 --noise p1=3e4 --extra x_ref,force"),
            std::string::npos)
      << command;
  EXPECT_EQ(meta["hsd_version"], HSD_VERSION);
  EXPECT_EQ(meta["truth"]["file"], truth);
  EXPECT_EQ(meta["truth"]["sha256"], Sha256File(truth));
  EXPECT_EQ(meta["excitation"],
            std::string(kExcitation + 1, sizeof kExcitation - 3));
  EXPECT_EQ(meta["duration"], 4.0);
  EXPECT_EQ(meta["controller"]["kp"], 150.0);
  EXPECT_EQ(meta["controller"]["rate"], 1000.0);
  EXPECT_EQ(meta["sensor"]["seed"], 9);
  EXPECT_EQ(meta["sensor"]["sample_rate"], 1000.0);
  EXPECT_EQ(meta["sensor"]["drop_probability"], 0.01);
  EXPECT_EQ(meta["sensor"]["channels"]["x_p"]["noise_std"], 2e-6);
  EXPECT_EQ(meta["sensor"]["channels"]["x_p"]["quantum"], 1e-6);
  EXPECT_EQ(meta["sensor"]["channels"]["x_p"]["min"], nullptr);
  EXPECT_EQ(meta["sensor"]["channels"]["p1"]["noise_std"], 3e4);
  EXPECT_EQ(meta["sensor"]["channels"]["p2"]["noise_std"], 2e4);
  EXPECT_EQ(meta["sensor"]["channels"]["p2"]["quantum"], 25e6 / 4095);
  EXPECT_EQ(meta["sensor"]["channels"]["p2"]["max"], 25e6);
  // Rows: every line but the header.
  const long lines = std::count(csv.begin(), csv.end(), '\n');
  EXPECT_EQ(meta["log"]["rows"], lines - 1);
  EXPECT_EQ(
      meta["log"]["rows"].get<long>() + meta["log"]["dropped_rows"].get<long>(),
      4001);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,u,x_p,p1,p2,x_ref,force");
}

TEST(CliGenerateTest, RigStyleLogReadsBackToTheSiLog) {
  TempDir dir;
  const std::string common = "--seed 3 --drop 0.002 --extra x_ref";
  ASSERT_EQ(RunHsd(Generate(dir.File("si.csv"), common)).exit_code, 0);
  const auto r = RunHsd(Generate(
      dir.File("rig.csv"),
      common +
          " --column 't=time[ms]:ms' --column 'x_p=pos[mm]:mm' --column "
          "'p1=pA[bar]:bar' --column 'p2=pB[bar]:bar' --column "
          "'x_ref=set[mm]:mm' --column u=valve --separator ';' "
          "--decimal-comma --comment 'RigLogger 4.1' --comment 'bench B'"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string text = ReadFile(dir.File("rig.csv"));
  std::size_t end = 0;
  for (int line = 0; line < 4; ++line) end = text.find('\n', end) + 1;
  // The comments, the header, and a first row in ms, V, mm, bar with
  // decimal commas.
  EXPECT_EQ(text.substr(0, end),
            "# RigLogger 4.1\n# bench B\n"
            "time[ms];valve;pos[mm];pA[bar];pB[bar];set[mm]\n" +
                text.substr(text.find("\n0;") + 1,
                            text.find('\n', text.find("\n0;") + 1) -
                                text.find("\n0;")));
  EXPECT_EQ(text.substr(text.find("\n0;") + 1, 9), "0;0,0000;");

  const Log si = ReadLog(dir.File("si.csv"));
  LogReadOptions options;
  options.columns = ColumnMap::Parse(std::vector<std::string>{
      "t=time[ms]:ms", "x_p=pos[mm]:mm", "p1=pA[bar]:bar", "p2=pB[bar]:bar",
      "x_ref=set[mm]:mm", "u=valve"});
  options.separator = ';';
  const Log rig = ReadLog(dir.File("rig.csv"), options);
  ASSERT_EQ(rig.num_rows, si.num_rows);
  ASSERT_LT(si.num_rows, 4001);  // rows were dropped, the same in both
  // Both print every reading to at most a hundredth of its step (1 us,
  // 1e-3 mm; 1 Pa, 1e-4 bar), so they agree within that.
  const double q_p = 25e6 / 4095;
  struct Tolerance {
    Channel c;
    double tol;
  };
  for (const Tolerance t :
       {Tolerance{Channel::kT, 1e-9}, Tolerance{Channel::kU, 1e-12},
        Tolerance{Channel::kXp, 1e-12}, Tolerance{Channel::kXref, 1e-12},
        Tolerance{Channel::kP1, q_p / 100},
        Tolerance{Channel::kP2, q_p / 100}}) {
    const auto& a = si.get(t.c);
    const auto& b = rig.get(t.c);
    double worst = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
      worst = std::max(worst, std::abs(a[k] - b[k]));
    }
    EXPECT_LE(worst, t.tol) << Spec(t.c).name;
  }
}

TEST(CliGenerateTest, DurationComesFromTheSequence) {
  TempDir dir;
  const auto r = GenerateLog(dir,
                             "--excitation 'p2p:from=0.05,to=0.06 for 0.5 "
                             "then hold for 0.25'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Log log = ReadLog(dir.File("log.csv"));
  EXPECT_EQ(log.num_rows, 751);
  EXPECT_DOUBLE_EQ(log.get(Channel::kT).back(), 0.75);
}

TEST(CliGenerateTest, WarnsWhenTheReferenceStartsAwayFromThePiston) {
  TempDir dir;
  const auto r =
      GenerateLog(dir, "--duration 0.5 --excitation constant:value=0.06");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err,
            "hsd generate: warning: the reference starts at 0.06 m but the "
            "piston at initial.position = 0.05 m: the run starts with a "
            "step\n");
}

TEST(CliGenerateTest, BadInputGivesAClearErrorAndNoFile) {
  struct Case {
    std::string args;
    std::string error;
  };
  const std::string known =
      "known signals: constant, step, sine, square, chirp, multisine, ramp, "
      "triangle, steps, p2p, aprbs, hold";
  const std::vector<Case> cases = {
      {"--duration 1 --excitation wobble:amplitude=0.01",
       "--excitation: signal spec 'wobble:amplitude=0.01': unknown signal "
       "'wobble'; " +
           known},
      {"--excitation 'p2p:from=0.05,to=0.1 for 1 then wobble'",
       "give --duration: the excitation does not say how long it lasts (a "
       "sequence whose segments all have 'for SECONDS' does)"},
      {"--duration 2 --excitation 'p2p:from=0.05,to=0.1 for 1 then wobble'",
       "--excitation: signal spec 'p2p:from=0.05,to=0.1 for 1 then wobble': "
       "segment 2: signal spec 'wobble': unknown signal 'wobble'; " +
           known},
      {"--duration 1 --excitation sine:amplitude=0.1,offset=0.1",
       "--excitation: x_ref spans [0, 0.2] m, outside [margin, stroke - "
       "margin] = [0.01, 0.19] m (cylinder.stroke 0.2 m, margin 0.01 m)"},
      {"--duration 1 --excitation constant:value=0.05 --margin 0.06",
       "--excitation: x_ref spans [0.05, 0.05] m, outside [margin, stroke - "
       "margin] = [0.06, 0.14] m (cylinder.stroke 0.2 m, margin 0.06 m)"},
      {"--duration 1 --excitation constant:value=0.05 --rate=-5",
       "--rate must be a positive number of Hz, got -5"},
      {"--duration 1 --excitation constant:value=0.05 --controller-rate=0",
       "--controller-rate must be a positive number of Hz, got 0"},
      {"--duration 1 --excitation constant:value=0.05 --rate 300",
       "--controller-rate (1000 Hz) must be a whole multiple of --rate (300 "
       "Hz)"},
      {"--duration 1 --excitation constant:value=0.05 --drop 1",
       "--drop must lie in [0, 1), got 1"},
      {"--duration 1 --excitation constant:value=0.05 --noise xp=1e-6",
       "--noise 'xp=1e-6': unknown sensor channel 'xp' (sensor channels: "
       "x_p, p1, p2, x_s, v_p, force, p_s)"},
      {"--duration 1 --excitation constant:value=0.05 --quantum p1=-1",
       "sensor channel p1: quantum must be a finite number >= 0, got -1"},
      {"--duration 1 --excitation constant:value=0.05 --force steps:times=x",
       "--force: signal spec 'steps:times=x': key 'times' of signal 'steps' "
       "has item 'x', not a finite number"},
      {"--duration 1 --excitation constant:value=0.05 --column x_s=spool",
       "--column maps 'x_s', which is not written (add --extra x_s)"},
      {"--duration 1 --excitation constant:value=0.05 --extra p3",
       "--extra 'p3' is not one of x_s, v_p, x_ref, force, p_s"},
      {"--duration 1 --excitation constant:value=0.05 --decimal-comma",
       "a decimal comma needs the separator ';' or a tab"},
  };
  for (const Case& c : cases) {
    TempDir dir;
    const std::string out = dir.File("log.csv");
    const auto r = RunHsd("generate " + c.args + " --out '" + out + "'");
    EXPECT_EQ(r.exit_code, 2) << c.args;
    EXPECT_EQ(r.err, "hsd generate: error: " + c.error + "\n") << c.args;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.args;
    EXPECT_FALSE(std::filesystem::exists(out + ".meta.json")) << c.args;
  }
}

TEST(CliGenerateTest, FailedRunWritesNoFile) {
  TempDir dir;
  const std::string out = dir.File("log.csv");
  // A pull of 20 kN drags the piston to its end stop.
  const auto r = RunHsd(
      "generate --duration 1 --excitation constant:value=0.05 --set "
      "load.force=-20000 --out '" +
      out + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("hsd generate: error: rig: end stop, ", 0), 0u)
      << r.err;
  EXPECT_NE(r.err.find("; no log written\n"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(CliGenerateTest, HelpDocumentsEverySignalAndOption) {
  const auto r = RunHsd("generate --help");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* word : {"--params",       "--set",
                           "--excitation",   "--force",
                           "--duration",     "--out",
                           "--kp",           "--ki",
                           "--kd",           "--controller-rate",
                           "--u-resolution", "--feedback",
                           "--margin",       "--allow-end-stops",
                           "--rtol",         "--atol-scale",
                           "--rate",         "--seed",
                           "--noise",        "--quantum",
                           "--bias",         "--gain",
                           "--range",        "--drop",
                           "--extra",        "--column",
                           "--separator",    "--decimal-comma",
                           "--comment",      "--quiet",
                           "Sequences:",     "constant:",
                           "step:",          "sine:",
                           "square:",        "chirp:",
                           "multisine:",     "ramp:",
                           "triangle:",      "steps:",
                           "p2p:",           "aprbs:",
                           "hold:",          "crest",
                           "move_time",      "hold_min",
                           "12 bits",        "meta.json"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word;
  }
}

// Every bundled log: its sidecar matches it, it reads back, and it is
// physically sensible (inside the stroke with room to spare, pressures
// within the transducers' span, the valve never saturated).
TEST(BundledDatasetsTest, LogsMatchTheirSidecarsAndAreSensible) {
  struct Dataset {
    std::string path;
    std::vector<std::string> mapping;
    char separator;
    double seconds;
  };
  const std::vector<std::string> rig_c_mapping = {
      "t=time[ms]:ms",  "u=valve_cmd[V]:V", "x_p=pos[mm]:mm",
      "p1=pA[bar]:bar", "p2=pB[bar]:bar",   "x_ref=pos_set[mm]:mm"};
  const std::vector<Dataset> datasets = {
      {"datasets/rig_a/train.csv", {}, ',', 39},
      {"datasets/rig_a/validate.csv", {}, ',', 24},
      {"datasets/rig_b/m20.csv", {}, ',', 18},
      {"datasets/rig_b/m125.csv", {}, ',', 18},
      {"datasets/rig_c/bench_log.csv", rig_c_mapping, ';', 15},
  };
  std::uintmax_t total = 0;
  for (const Dataset& d : datasets) {
    SCOPED_TRACE(d.path);
    const std::string path = SourcePath(d.path);
    total += std::filesystem::file_size(path);
    const auto meta = nlohmann::json::parse(ReadFile(path + ".meta.json"));
    EXPECT_EQ(meta["log"]["sha256"], Sha256File(path));
    LogReadOptions options;
    options.columns = ColumnMap::Parse(d.mapping);
    options.separator = d.separator;
    const Log log = ReadLog(path, options);
    EXPECT_EQ(log.num_rows, meta["log"]["rows"].get<int>());
    const auto& t = log.get(Channel::kT);
    EXPECT_NEAR(t.back(), d.seconds, 1e-9);
    EXPECT_NEAR(t[1] - t[0], 1e-3, 1e-12);  // 1 kHz
    const auto [x_lo, x_hi] = std::minmax_element(log.get(Channel::kXp).begin(),
                                                  log.get(Channel::kXp).end());
    EXPECT_GT(*x_lo, 0.04);
    EXPECT_LT(*x_hi, 0.17);
    for (Channel c : {Channel::kP1, Channel::kP2}) {
      for (double p : log.get(c)) {
        ASSERT_GE(p, 0.0);
        ASSERT_LT(p, 8e6);  // below the supply pressure
      }
    }
    for (double u : log.get(Channel::kU)) ASSERT_LT(std::abs(u), 10.0);
    EXPECT_EQ(meta["summary"]["saturated_fraction"], 0.0);
    EXPECT_EQ(meta["summary"]["end_stop_contact"], false);
  }
  EXPECT_LT(total, 6u << 20);
  // The rig_c README shows the mapping used above.
  const std::string readme = ReadFile(SourcePath("datasets/rig_c/README.md"));
  for (const std::string& m : rig_c_mapping) {
    EXPECT_NE(readme.find("--column '" + m + "'"), std::string::npos) << m;
  }
  // The training log is at least 20 s at 1 kHz, as identification needs.
  EXPECT_GE(ReadLog(SourcePath("datasets/rig_a/train.csv")).num_rows, 20001);
}

}  // namespace
}  // namespace hsd
