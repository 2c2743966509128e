// hsd simulate end to end: outputs, input files with unit mapping, and the
// bad-input contract (clear message, non-zero exit, no partial output,
// existing output untouched).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "test_util.h"

namespace hsd {
namespace {

using testing::RunHsd;
using testing::TempDir;
using testing::WriteFile;

std::vector<std::vector<double>> ReadCsv(const std::string& path,
                                         std::string* header) {
  std::istringstream in(testing::ReadFile(path));
  std::getline(in, *header);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

TEST(CliSimulate, SignalRunWritesTheDocumentedColumns) {
  TempDir dir;
  const auto r = RunHsd(
      "simulate --signal step:amplitude=1,start=0.05 "
      "--duration 0.5 --rate 200 --out " +
      dir.File("sim.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string header;
  const auto rows = ReadCsv(dir.File("sim.csv"), &header);
  EXPECT_EQ(header, "t,u,x_p,v_p,a_p,p1,p2,x_s,v_s");
  ASSERT_EQ(rows.size(), 101u);  // 0.5 s at 200 Hz, both ends
  EXPECT_DOUBLE_EQ(rows[100][0], 0.5);
  EXPECT_DOUBLE_EQ(rows[0][1], 0.0);
  EXPECT_DOUBLE_EQ(rows[100][1], 1.0);
  // The spool settles at 0.3 K_e u / c_s = 0.1 mm.
  EXPECT_NEAR(rows[100][7], 1e-4, 1e-7);
  EXPECT_NE(r.err.find("simulation: success"), std::string::npos);
}

TEST(CliSimulate, InputFileInMillisecondsAndMillivoltsEqualsTheSignal) {
  TempDir dir;
  // The same 1 V step at 50 ms, logged by a rig in ms and mV with its own
  // column names, a comment header and ';' separators.
  std::string log = "# rig 7, run 3\ntime_ms;coil_mV\n";
  for (int k = 0; k <= 500; ++k) {
    log += std::to_string(k) + ";" + (k >= 50 ? "1000" : "0") + "\n";
  }
  WriteFile(dir.File("u.csv"), log);
  // The logged input runs on the held-input path (exact spool), the signal
  // on the six-state path: tight tolerances make both exact to far below
  // the levels asserted.
  const std::string tight = " --rtol 1e-10 --atol-scale 1e-3";
  auto a = RunHsd("simulate --input " + dir.File("u.csv") +
                  " --column t=time_ms:ms --column u=coil_mV:mV --rate 1000 "
                  "--out " +
                  dir.File("a.csv") + tight);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  auto b = RunHsd(
      "simulate --signal step:amplitude=1,start=0.05 --duration 0.5 --out " +
      dir.File("b.csv") + tight);
  ASSERT_EQ(b.exit_code, 0) << b.err;
  std::string ha, hb;
  const auto ra = ReadCsv(dir.File("a.csv"), &ha);
  const auto rb = ReadCsv(dir.File("b.csv"), &hb);
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t k = 0; k < ra.size(); ++k) {
    // Same breakpoint, same held input: the runs differ only by the
    // integrators' errors, far below the 1e-7 m / 100 Pa level.
    EXPECT_NEAR(ra[k][2], rb[k][2], 1e-7) << "row " << k;
    EXPECT_NEAR(ra[k][5], rb[k][5], 100.0) << "row " << k;
  }
}

TEST(CliSimulate, InputRunsOutputOneRowPerInputSampleByDefault) {
  TempDir dir;
  WriteFile(dir.File("u.csv"), "t,u\n0,0\n0.002,1\n0.005,1\n0.01,-1\n");
  const auto r = RunHsd("simulate --quiet --input " + dir.File("u.csv") +
                        " --out " + dir.File("o.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string header;
  const auto rows = ReadCsv(dir.File("o.csv"), &header);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_DOUBLE_EQ(rows[1][0], 0.002);
  EXPECT_DOUBLE_EQ(rows[3][0], 0.01);
  // The held voltage of each row is the input's sample there.
  EXPECT_DOUBLE_EQ(rows[1][1], 1.0);
  EXPECT_DOUBLE_EQ(rows[3][1], -1.0);
}

// Failure injection: a physical parameter set on which CVODES fails in the
// middle of the run. A soft end stop (1e6 N/m instead of 1e9, a rubber
// bumper) and a cap-side dead volume of 0.1 ml (instead of 50 ml): at -10 V
// the piston retracts and reaches x_p = 0 at t = 0.13517 s at 0.84 m/s with
// 35 J of kinetic energy (100 kg). The cap oil can take at most about
// E V01 = 172e6 Pa * 1e-7 m^3 = 17 J, the stop's damper about
// c v dx = 1e5 * 0.84 * 8e-5 = 7 J over the 80 um of dead volume, and its
// spring nothing worth naming: the piston crushes the cap chamber towards
// x_p = -V01 / A1 = -79.6 um, where V1 = V01 + A1 x_p is zero. The model
// means nothing there (a negative volume flips the sign of dp1/dt; before
// the simulator refused such states, the 1e-9 case below "succeeded" with
// x_p = -21.6 m and p1 = -1.8e10 Pa), so the right-hand side refuses a
// non-positive volume, p1 rises without bound as V1 shrinks, CVODES' steps
// shrink until it gives up, and the message says why.
const char kCrushedChamber[] =
    "--signal step:amplitude=-10,start=0.05 --set "
    "cylinder.stop_stiffness=1e6 --set cylinder.dead_volume_1=";

TEST(CliSimulateSolverFailure, CrushedChamberFailsMidRunNamingTimeAndFlag) {
  TempDir dir;
  // The run up to the contact succeeds: the failure is mid-run.
  const std::string before = dir.File("before.csv");
  auto r = RunHsd(std::string("simulate ") + kCrushedChamber +
                  "1e-7 --duration 0.135 --out " + before);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string header;
  const auto rows = ReadCsv(before, &header);
  ASSERT_EQ(header, "t,u,x_p,v_p,a_p,p1,p2,x_s,v_s");
  EXPECT_GT(rows.back()[2], 0.0);

  // The whole run: exit code 1 (the run failed), one line naming the time,
  // the flag and the crushed chamber, no output, and an existing output
  // keeps its bytes. Both dead volumes fail; 1e-9 used to return numbers.
  const std::string out = dir.File("sim.csv");
  for (const char* v01 : {"1e-7", "1e-9"}) {
    for (const bool existing : {false, true}) {
      if (existing) {
        WriteFile(out, "previous content\n");
      } else {
        std::filesystem::remove(out);
      }
      r = RunHsd(std::string("simulate ") + kCrushedChamber + v01 +
                 " --duration 1 --out " + out);
      EXPECT_EQ(r.exit_code, 1) << r.err;
      const std::string prefix = "hsd simulate: error: CVODES failed at t = ";
      ASSERT_EQ(r.err.rfind(prefix, 0), 0u) << r.err;
      std::size_t end = 0;
      const double t = std::stod(r.err.substr(prefix.size()), &end);
      // After the contact at 0.13517 s, and within 2 ms of it: the chamber
      // is crushed in well under a millisecond.
      EXPECT_GT(t, 0.13517) << r.err;
      EXPECT_LT(t, 0.1372) << r.err;
      EXPECT_EQ(r.err.substr(prefix.size() + end, 8), " s with ") << r.err;
      EXPECT_NE(r.err.find("the cap-side chamber "), std::string::npos)
          << r.err;
      EXPECT_NE(r.err.find("cylinder.stop_stiffness or the dead volume is too "
                           "small for this run"),
                std::string::npos)
          << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
      if (existing) {
        EXPECT_EQ(testing::ReadFile(out), "previous content\n");
      } else {
        EXPECT_FALSE(std::filesystem::exists(out));
      }
    }
  }
  // No temporary file is left behind.
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos)
        << e.path();
  }
}

struct BadCase {
  const char* name;
  std::string args;     // after "simulate"; {dir} is the temp folder
  std::string message;  // expected on stderr
  int exit_code;
};

std::string Expand(std::string s, const std::string& dir) {
  for (std::size_t pos; (pos = s.find("{dir}")) != std::string::npos;) {
    s.replace(pos, 5, dir);
  }
  return s;
}

class CliSimulateBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(CliSimulateBadInput, ClearErrorNoOutputExistingOutputKept) {
  TempDir dir;
  const std::string d = dir.path().string();
  WriteFile(dir.File("bad_value.csv"), "t,u\n0,1\n0.001,abc\n");
  WriteFile(dir.File("bad_time.csv"), "t,u\n0,1\n0.002,1\n0.001,1\n");
  WriteFile(dir.File("no_u.csv"), "t,volts\n0,1\n0.001,1\n");
  WriteFile(dir.File("unknown_key.toml"), "[load]\nmas = 100\n");
  WriteFile(dir.File("bad_range.toml"), "[load]\nmass = -5\n");
  WriteFile(dir.File("bad_syntax.toml"), "[load\nmass = 5\n");
  const BadCase& c = GetParam();
  const std::string out = dir.File("sim.csv");
  // First: no file there, and none afterwards.
  auto r = RunHsd("simulate " + Expand(c.args, d) + " --out " + out);
  EXPECT_EQ(r.exit_code, c.exit_code) << r.err;
  EXPECT_NE(r.err.find(Expand(c.message, d)), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  // Second: an existing output keeps its bytes.
  WriteFile(out, "previous content\n");
  r = RunHsd("simulate " + Expand(c.args, d) + " --out " + out);
  EXPECT_EQ(r.exit_code, c.exit_code);
  EXPECT_EQ(testing::ReadFile(out), "previous content\n");
  // And no temporary file is left behind.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    files += e.path().filename().string().rfind(".sim.csv.tmp", 0) == 0;
  }
  EXPECT_EQ(files, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CliSimulateBadInput,
    ::testing::Values(
        BadCase{"MissingParams", "--params {dir}/none.toml --signal step",
                "hsd simulate: error: {dir}/none.toml: cannot open parameter "
                "file: No such file or directory",
                2},
        BadCase{"UnknownKey", "--params {dir}/unknown_key.toml --signal step",
                "{dir}/unknown_key.toml:2: unknown parameter 'load.mas' (did "
                "you mean 'load.mass'?)",
                2},
        BadCase{"OutOfRange", "--params {dir}/bad_range.toml --signal step",
                "{dir}/bad_range.toml:2: 'load.mass' = -5 is outside its "
                "allowed range (0, inf) [kg]",
                2},
        BadCase{"TomlSyntax", "--params {dir}/bad_syntax.toml --signal step",
                "{dir}/bad_syntax.toml:1:", 2},
        BadCase{"NotANumber", "--input {dir}/bad_value.csv",
                "hsd simulate: error: {dir}/bad_value.csv:3: column 'u': "
                "value 'abc' is not a number",
                2},
        BadCase{"TimeNotIncreasing", "--input {dir}/bad_time.csv",
                "{dir}/bad_time.csv:4: column 't':", 2},
        BadCase{"MissingColumn", "--input {dir}/no_u.csv",
                "{dir}/no_u.csv:1: column 'u'", 2},
        BadCase{"UnknownSignal", "--signal sinus",
                "unknown signal 'sinus' (did you mean 'sine'?)", 2},
        BadCase{"BadOverride", "--signal step --set load.mass=-1",
                "override 'load.mass=-1': 'load.mass' = -1 is outside its "
                "allowed range (0, inf) [kg]",
                2},
        BadCase{"NeitherInput", "",
                "give exactly one of --input FILE or "
                "--signal SPEC",
                2},
        // A run that cannot finish: the stop policy ends it at the stop and
        // the message names the time.
        BadCase{"EndStop",
                "--signal step:amplitude=10 --duration 2 --end-stops error",
                "hsd simulate: error: piston reached the end stop at x_p = "
                "0.2 m at t = ",
                1}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace hsd
