// Resource bounds and physically impossible states (issue 12, items 4 and
// 5): the memory estimate of identify against --max-memory, the bounds on
// rates, run lengths and controller sample times, no glog lines of Ceres
// on the terminal, and the named warnings of impossible states.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>

#include "hsd/identify/identify.h"
#include "hsd/model/state_checks.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::ExpectHsdError;
using testing::Quote;
using testing::RunHsd;
using testing::TempDir;

// A 1 s log of 1001 samples at 1 kHz.
std::string ShortLog(const TempDir& dir) {
  const std::string log = dir.File("short.csv");
  const auto r = RunHsd(
      "generate --quiet --excitation "
      "'multisine:amplitude=0.03,offset=0.1,f_min=0.2,f_max=6,count=16,"
      "seed=11,crest=4' --duration 1 --out " +
      Quote(log));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return log;
}

TEST(Budget, TheMemoryEstimateFollowsItsFormula) {
  // 1001 samples, 10 segments, 3 channels, 8 free, 1 start: per sample
  // 3 (2 * 8 * 16 + 32) + 200 = 1064 bytes, 4 KB per segment, 16 MB fixed.
  EXPECT_DOUBLE_EQ(EstimateIdentifyMemory(1001, 10, 3, 8, 1),
                   1001 * 1064.0 + 10 * 4096.0 + 16e6);
  EXPECT_DOUBLE_EQ(EstimateIdentifyMemory(1000, 0, 3, 8, 2) - 16e6,
                   1000 * (2 * 864.0 + 200));
}

TEST(Budget, ATinyMemoryLimitRefusesBeforeAnyWork) {
  TempDir dir;
  const std::string log = ShortLog(dir);
  const std::string out = dir.File("fit.toml");
  ExpectHsdError(
      "identify --quiet --data " + Quote(log) + " --out " + Quote(out) +
          " --max-memory 1M",
      "hsd identify: error: the fit would need about 17.2 MB of memory (1001 "
      "samples in 10 segments, 10 free parameters, 1 start(s) at once), above "
      "the limit of 1 MB (--max-memory); fit a shorter log, decimate it "
      "(fewer samples per second), fit fewer parameters or run fewer starts "
      "at once (--threads)\n");
  EXPECT_FALSE(std::filesystem::exists(out));
  ExpectHsdError("identify --quiet --data " + Quote(log) + " --out " +
                     Quote(out) + " --max-memory lots",
                 "hsd identify: error: --max-memory 'lots' is not a size: "
                 "give bytes or a number with K, M, G or T (e.g. 512M, 2G); "
                 "0: no limit\n");
}

TEST(Budget, RatesAndRunLengthsAreBounded) {
  TempDir dir;
  const std::string out = dir.File("x.csv");
  ExpectHsdError(
      "generate --excitation hold --duration 1 --rate 1e7 "
      "--controller-rate 1e7 --out " +
          Quote(out),
      "hsd generate: error: --rate = 1e+07 Hz is above the highest "
      "rate 1e+06 Hz\n");
  ExpectHsdError(
      "generate --excitation hold --duration 10000 --out " + Quote(out),
      "hsd generate: error: --duration 10000 s at --rate 1000 Hz "
      "gives 1e+07 samples, above the budget of 5e+06 (the log "
      "reader's max_rows); shorten --duration or lower --rate\n");
  ExpectHsdError(
      "generate --excitation hold --duration 4000 "
      "--controller-rate 10000 --out " +
          Quote(out),
      "hsd generate: error: --duration 4000 s at --controller-rate "
      "10000 Hz gives 4e+07 controller steps, above the budget of "
      "1e+07 (about 100 bytes each are kept); shorten --duration "
      "or lower --controller-rate\n");
  ExpectHsdError("simulate --signal step --duration 1e5 --out " + Quote(out),
                 "hsd simulate: error: --duration 100000 s at --rate 1000 Hz "
                 "gives 1e+08 samples, above the budget of 5e+06 (the log "
                 "reader's max_rows); shorten --duration or lower --rate\n");
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(Budget, ControllerSampleTimesAreBounded) {
  TempDir dir;
  const std::string gains = dir.File("g.toml");
  testing::WriteFile(gains, "[controller]\nkp = 150\nsample_time = 1e-9\n");
  const std::string plant =
      " --plant " + Quote(testing::SourcePath("datasets/nominal.toml"));
  ExpectHsdError("verify --controller pid" + plant + " --gains " + Quote(gains),
                 "hsd verify: error: " + gains +
                     ":3: 'controller.sample_time' = 1e-9 is outside its "
                     "allowed range [1e-06, inf) [s]\n");
  testing::WriteFile(gains, "[controller]\nkp = 150\nsample_time = 1e-6\n");
  ExpectHsdError(
      "verify --controller pid --duration 100" + plant + " --gains " +
          Quote(gains),
      "hsd verify: error: --gains '" + gains +
          "': duration 100 s at sample_time 1e-06 s is 1e+08 controller "
          "steps, above the budget of 1e+07; shorten the run or lengthen the "
          "sample time\n");
}

TEST(Budget, NoGlogLinesOfCeresOnTheTerminal) {
  TempDir dir;
  const std::string log = ShortLog(dir);
  const auto r = RunHsd("identify --quiet --set load.mass=1e-3 --data " +
                        Quote(log) + " --out " + Quote(dir.File("fit.toml")));
  const std::regex glog_line("^[IWEF][0-9]{4} ");
  std::istringstream lines(r.err);
  for (std::string line; std::getline(lines, line);) {
    EXPECT_FALSE(std::regex_search(line, glog_line)) << line;
  }
}

TEST(ImpossibleStates, EachCheckNamesItsQuantityAndFigure) {
  const Parameters p;
  const double ok[4] = {0.1, 0.0, 5e6, 5e6};
  EXPECT_EQ(ImpossibleState(p, ok), "");
  const double cavitating[4] = {0.1, 0.0, -2e5, 5e6};
  EXPECT_EQ(ImpossibleState(p, cavitating),
            "cavitation: p1 = -2e+05 Pa gauge, below -101325 Pa (absolute "
            "pressure below zero)");
  const double high[4] = {0.1, 0.0, 5e6, 4 * p[Param::kSupplyPressure]};
  EXPECT_EQ(ImpossibleState(p, high).substr(0, 14), "p2 = 3.2e+07 P")
      << ImpossibleState(p, high);
  const double crushed[4] = {-1.0, 0.0, 5e6, 5e6};
  EXPECT_EQ(ImpossibleState(p, crushed).substr(0, 30),
            "the cap-side chamber volume is");
  const double fast[4] = {0.1, 11 * NoLoadSpeed(p), 5e6, 5e6};
  EXPECT_NE(ImpossibleState(p, fast).find("beyond 10 times the valve's "
                                          "no-load speed"),
            std::string::npos);
  const double just[4] = {0.1, 9 * NoLoadSpeed(p), 5e6, 5e6};
  EXPECT_EQ(ImpossibleState(p, just), "");
}

TEST(ImpossibleStates, SimulateWarnsOfCavitationWithTheTimeAndFigure) {
  TempDir dir;
  const auto r = RunHsd(
      "simulate --quiet --signal sine --set leakage.internal=1e-6 --out " +
      Quote(dir.File("x.csv")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err,
            "hsd simulate: warning: the piston reached an end stop at t = "
            "0.786837 s; the stops are modelled as a stiff contact\n"
            "hsd simulate: warning: physically impossible state from t = "
            "0.067 s: cavitation: p1 = -1.349e+05 Pa gauge, below -101325 Pa "
            "(absolute pressure below zero); the model does not describe it, "
            "so the run after that time is not a prediction (check the "
            "parameters)\n");
  EXPECT_TRUE(std::filesystem::exists(dir.File("x.csv")));
}

}  // namespace
}  // namespace hsd
