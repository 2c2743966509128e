// Resource bounds and physically impossible states (issue 12, items 4 and
// 5): the memory estimate of identify against --max-memory, the bounds on
// rates, run lengths and controller sample times, no glog lines of Ceres
// on the terminal, and the named warnings of impossible states.
#include <glog/logging.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>

#include "hsd/identify/identify.h"
#include "hsd/model/state_checks.h"
#include "identify_test_util.h"
#include "test_util.h"

namespace hsd {
namespace {

// A closed-loop log of the nominal drive, duration [s] long.
Log NominalLog(double duration) {
  testing::TestLogOptions o;
  o.duration = duration;
  return testing::MakeClosedLoopLog(Parameters(), o);
}

// A fit of friction.viscous alone in at most max_iterations iterations:
// the cheapest fit that still runs the whole pipeline.
IdentifyOptions ViscousOnly(int max_iterations) {
  IdentifyOptions o;
  o.free = {Param::kViscousFriction};
  o.max_iterations = max_iterations;
  return o;
}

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

// Every candidate of a search whose reference runs exceed the controller
// step budget fails at once: the search ends in a second with the budget's
// figure, not with a bare "failed".
TEST(Budget, ATuneWhoseRunsExceedTheStepBudgetNamesIt) {
  TempDir dir;
  const std::string req = dir.File("req.toml");
  testing::WriteFile(req, "duration = 20000\n");
  const std::string out = dir.File("g.toml");
  const auto r = RunHsd(
      "tune --quiet --controller pid --global-evals 3 --local-evals 3 "
      "--requirements " +
      Quote(req) + " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 1);
  // The last line (the summary before it says the same).
  ASSERT_GT(r.err.size(), 2u);
  EXPECT_EQ(r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1),
            "hsd tune: error: no candidate simulated without failure; the "
            "best candidate's: invalid closed-loop options: duration 20000 s "
            "at sample_time 0.001 s is 2e+07 controller steps, above the "
            "budget of 1e+07; shorten the run or lengthen the sample time\n");
  EXPECT_FALSE(std::filesystem::exists(out));
}

// Ceres logs through glog; a line it logs during a fit must become a
// warning of the summary and never reach stderr. The line is planted from
// the progress callback, which runs inside the fit on the solver's thread
// as Ceres' own logging does.
TEST(Budget, LinesCeresLogsBecomeWarningsNotTerminalLines) {
  const Log log = NominalLog(0.3);
  IdentifyOptions options = ViscousOnly(2);
  int planted = 0;
  options.progress = [&](std::string_view) {
    if (planted++ == 0) LOG(WARNING) << "planted line";
  };
  ::testing::internal::CaptureStderr();
  const IdentifySummary s = Identify(Parameters(), log, options);
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_GT(planted, 0);
  EXPECT_EQ(err, "");
  const auto it = std::find_if(
      s.warnings.begin(), s.warnings.end(), [](const std::string& w) {
        return w.find("): planted line") != std::string::npos;
      });
  ASSERT_NE(it, s.warnings.end());
  EXPECT_EQ(it->rfind("Ceres (cli_budget_test.cc:", 0), 0u) << *it;
}

// load.mass = 1e-3 kg puts omega_h at mid-stroke (docs/model.md section
// 3.2) near 8 kHz, above the 500 Hz Nyquist frequency of a 1 kHz log: named
// before the fit, which the iteration limit bounds, and kept first among
// the report's warnings.
TEST(Budget, DynamicsTheLogCannotResolveAreNamedBeforeTheFit) {
  TempDir dir;
  const std::string log = ShortLog(dir);
  const std::string report = dir.File("r.json");
  const auto r = RunHsd(
      "identify --quiet --set load.mass=1e-3 --max-iterations "
      "3 --data " +
      Quote(log) + " --out " + Quote(dir.File("fit.toml")) + " --report " +
      Quote(report));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The figure from the formula, sqrt(E (A1^2 / V1 + A2^2 / V2) / m), to
  // half a unit of its last printed digit.
  Parameters p;
  const double x = 0.5 * p[Param::kStroke];
  const double a1 = p[Param::kPistonArea];
  const double a2 = a1 * p[Param::kAreaRatio];
  const double v1 = p[Param::kDeadVolume1] + a1 * x;
  const double v2 = p[Param::kDeadVolume2] + a2 * (p[Param::kStroke] - x);
  EXPECT_NEAR(
      std::sqrt(p[Param::kBulkModulus] * (a1 * a1 / v1 + a2 * a2 / v2) / 1e-3) /
          (2 * std::numbers::pi),
      7942.54, 0.005);
  const std::string expected =
      "load.mass = 0.001 kg and fluid.bulk_modulus = 1.72e+08 Pa put the "
      "hydraulic natural frequency at mid-stroke at 7942.54 Hz (docs/model.md "
      "section 3.2), above the log's Nyquist frequency of 500 Hz: the log "
      "cannot show these dynamics, so the fit is ill-conditioned and its "
      "stiff integrations take many times longer (up to --max-iterations "
      "iterations); check load.mass (piston, rod and load together) and "
      "fluid.bulk_modulus";
  EXPECT_EQ(r.err.substr(0, r.err.find('\n') + 1),
            "hsd identify: warning: " + expected + "\n");
  EXPECT_EQ(r.err.find(expected, r.err.find('\n')), std::string::npos)
      << "printed twice";
  EXPECT_NE(r.err.find("the fit stopped at the iteration limit (3)"),
            std::string::npos)
      << r.err;
  const auto j = nlohmann::json::parse(testing::ReadFile(report));
  EXPECT_EQ(j["warnings"][0], expected);
  // The nominal 20 kg (56 Hz) draws no such warning.
  const auto nominal =
      RunHsd("identify --quiet --max-iterations 0 --data " + Quote(log) +
             " --out " + Quote(dir.File("fit.toml")));
  EXPECT_EQ(nominal.exit_code, 0) << nominal.err;
  EXPECT_EQ(nominal.err.find("natural frequency"), std::string::npos)
      << nominal.err;
}

// A start whose internal leakage (1e-6 m^3/(s Pa), held fixed) empties the
// cap side faster than the valve fills it: the segments integrated at the
// estimate cavitate, which the summary counts and names.
TEST(ImpossibleStates, IdentifyCountsTheSegmentsThatReachOne) {
  const Log log = NominalLog(1.0);
  IdentifyOptions o = ViscousOnly(0);
  for (OutputChannel& c : o.channels) {
    c.noise_sigma =
        c.kind == QuantityKind::kPressure ? testing::kSigmaP : testing::kSigmaX;
  }
  const IdentifySummary nominal = Identify(Parameters(), log, o);
  EXPECT_EQ(nominal.impossible_segments, 0) << nominal.impossible_state;
  Parameters leaky;
  leaky.Set(Param::kInternalLeakage, 1e-6);
  const IdentifySummary s = Identify(leaky, log, o);
  EXPECT_EQ(s.impossible_segments, 5);
  EXPECT_EQ(s.impossible_state,
            "at t = 0.089 s: cavitation: p1 = -1.172e+05 Pa gauge, below "
            "-101325 Pa (absolute pressure below zero)");
  const std::string warning =
      "5 of 10 segments reach a physically impossible state at the estimate "
      "(first " +
      s.impossible_state +
      "): the fit is not a description of the rig there; check the start "
      "values and bounds";
  EXPECT_NE(std::find(s.warnings.begin(), s.warnings.end(), warning),
            s.warnings.end())
      << ::testing::PrintToString(s.warnings);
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
