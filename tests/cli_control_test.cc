// hsd tune and hsd verify end to end through the built executable: the
// tune -> verify sequence on the bundled nominal file, side-by-side
// columns, the traces, and the bad-input messages.
#include <gtest/gtest.h>

#include <sstream>

#include "hsd/controller/gains_file.h"
#include "hsd/controller/pid.h"
#include "hsd/model/file_hash.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::ExpectHsdError;
using testing::Quote;
using testing::ReadFile;
using testing::RunHsd;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteFile;

int CountOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos;
       p = text.find(what, p + 1)) {
    ++n;
  }
  return n;
}

int LineCount(const std::string& text) { return CountOf(text, "\n"); }

constexpr const char* kTriplePole25 =
    "[controller]\na0 = 0.0\na1 = 1875.0\na2 = 75.0\nk_s = 15625.0\n";

// A folder for each test's files, and the nominal parameter file.
class CliControl : public ::testing::Test {
 protected:
  TempDir dir_;
  const std::string nominal_ = SourcePath("datasets/nominal.toml");
};

TEST_F(CliControl, TuneThenVerifyOnTheNominalFile) {
  const std::string req =
      dir_.Write("req.toml", "max_overshoot = 5.0\nsettling_time = 0.25\n");
  const std::string gains = dir_.File("gains.toml");
  // A small budget (about 2 s); the default is 1000 + 300 evaluations.
  const auto tune = RunHsd("tune --params " + Quote(nominal_) + " --out " +
                           Quote(gains) + " --requirements " + Quote(req) +
                           " --global-evals 150 --local-evals 60");
  ASSERT_EQ(tune.exit_code, 0) << tune.err;
  EXPECT_NE(tune.err.find("hsd tune: global: "), std::string::npos);
  EXPECT_NE(tune.err.find(" evaluations, best cost "), std::string::npos);
  EXPECT_EQ(CountOf(tune.out, ": meets the requirements"), 3) << tune.out;

  GainsFileInfo info;
  const LinearizingGains g = LoadGainsFile(gains, &info);
  EXPECT_TRUE(info.has_tuning);
  EXPECT_EQ(info.model_sha256, Sha256File(nominal_));
  EXPECT_TRUE(IsHurwitz(g, nullptr));
  const std::string text = ReadFile(gains);
  EXPECT_NE(text.find("global_algorithm = 'GN_DIRECT_L'"), std::string::npos);
  EXPECT_NE(text.find("local_algorithm = 'LN_BOBYQA'"), std::string::npos);
  EXPECT_EQ(CountOf(text, "[[tuning.achieved]]"), 3);

  // verify with the same requirements: every mass meets them.
  const std::string traces = dir_.File("traces.csv");
  const auto verify = RunHsd(
      "verify --plant " + Quote(nominal_) + " --model " + Quote(nominal_) +
      " --gains " + Quote(gains) + " --requirements " + Quote(req) + " --out " +
      Quote(traces) + " --report " + Quote(dir_.File("r.json")));
  ASSERT_EQ(verify.exit_code, 0) << verify.out << verify.err;
  EXPECT_EQ(CountOf(verify.out, "  [1] met\n"), 3) << verify.out;
  EXPECT_EQ(CountOf(verify.out, "rise time 10-90 % [s]"), 6);  // 2 steps x 3
  // The tuned design settles at every mass: no step ends in a cycle.
  EXPECT_EQ(CountOf(verify.out,
                    "    limit cycle [Hz]                         none\n"),
            6)
      << verify.out;
  // One trace per mass, 1 s at 1 kHz plus the header.
  for (const char* m : {"20", "100", "125"}) {
    const std::string csv =
        ReadFile(dir_.File(std::string("traces.m") + m + ".csv"));
    EXPECT_EQ(csv.rfind("t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,v_s,force\n", 0), 0u);
    EXPECT_EQ(LineCount(csv), 1002) << m;
  }
  EXPECT_NE(ReadFile(dir_.File("r.json")).find("\"settling_time\""),
            std::string::npos);

  // Side by side with the table's triple pole at -25 rad/s, which stops
  // millimetres short (friction) and misses the settling time.
  const std::string triple = dir_.Write("triple.toml", kTriplePole25);
  const auto both = RunHsd("verify --plant " + Quote(nominal_) + " --gains " +
                           Quote(gains) + " --gains " + Quote(triple) +
                           " --requirements " + Quote(req) + " --mass 100");
  EXPECT_EQ(both.exit_code, 1) << both.err;  // a requirement is missed
  EXPECT_NE(both.out.find("  [1] met\n"), std::string::npos) << both.out;
  EXPECT_NE(both.out.find("  [2] MISSED: "), std::string::npos) << both.out;
  EXPECT_NE(both.out.find("[2] gains " + triple), std::string::npos);
}

TEST_F(CliControl, VerifyWithoutGainsUsesTheModelKeys) {
  const auto r = RunHsd("verify --plant " + Quote(nominal_) +
                        " --reference 'sine:amplitude=0.01,frequency=2,"
                        "offset=0.05' --duration 0.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(the model's controller.* keys)"), std::string::npos);
  EXPECT_NE(r.out.find("a1 1875, a2 75, k_s 1.562e+04"), std::string::npos);
  EXPECT_EQ(r.out.find("step 1"), std::string::npos);  // a sine: no steps
  EXPECT_NE(r.out.find("ITAE [m s^2]"), std::string::npos);
}

TEST_F(CliControl, BadRequirementsAreExitCode2WithTheirPlace) {
  const std::string req = dir_.File("req.toml");
  const std::string out = dir_.File("gains.toml");
  WriteFile(req, "max_overshot = 5.0\n");
  ExpectHsdError("tune --out " + Quote(out) + " --requirements " + Quote(req),
                 "hsd tune: error: " + req +
                     ":1: unknown requirement 'max_overshot' (did you mean "
                     "'max_overshoot'?)\n");
  WriteFile(req, "settling_time = 0.3\n\n[bounds]\nk_s = [1e6, 1e3]\n");
  ExpectHsdError("tune --out " + Quote(out) + " --requirements " + Quote(req),
                 "hsd tune: error: " + req +
                     ":4: 'bounds.k_s': lower bound 1e6 is above upper "
                     "bound 1e3\n");
  ExpectHsdError("tune --out " + Quote(out) + " --global GN_ISRES",
                 "hsd tune: error: --global 'GN_ISRES' is not GN_DIRECT_L, "
                 "GN_CRS2_LM or none\n");
  EXPECT_TRUE(ReadFile(out).empty());  // nothing written
}

TEST_F(CliControl, BadGainsAreExitCode2WithTheirPlace) {
  const std::string gains = dir_.Write(
      "gains.toml", "[controller]\na0 = 0.0\na1 = 100.0\na2 = 20.0\n");
  ExpectHsdError(
      "verify --plant " + Quote(nominal_) + " --gains " + Quote(gains),
      "hsd verify: error: " + gains +
          ": missing required gain 'controller.k_s'\n");

  // Not Hurwitz: an error unless --allow-unstable, then a warning.
  WriteFile(gains,
            "[controller]\na0 = 0.0\na1 = 100.0\na2 = 20.0\nk_s = 5000.0\n");
  ExpectHsdError(
      "verify --plant " + Quote(nominal_) + " --gains " + Quote(gains),
      "hsd verify: error: gains file '" + gains +
          "': the linear closed loop is not Hurwitz (a2 a1 = "
          "2000 is not > a0 + k_s = 5000); pass "
          "--allow-unstable to simulate it anyway\n");
  const auto r = RunHsd("verify --plant " + Quote(nominal_) + " --gains " +
                        Quote(gains) + " --allow-unstable --duration 0.3");
  EXPECT_NE(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err.rfind("hsd verify: warning: gains file '" + gains +
                            "': the linear closed loop is not Hurwitz",
                        0),
            0u)
      << r.err;

  const std::string triple = dir_.Write("triple.toml", kTriplePole25);
  ExpectHsdError("verify --plant " + Quote(nominal_) + " --gains " +
                     Quote(triple) + " --gains " + Quote(triple) + " --model " +
                     Quote(nominal_) + " --model " + Quote(nominal_) +
                     " --model " + Quote(nominal_),
                 "hsd verify: error: give --model once or once per --gains (2 "
                 "--gains, 3 --model)\n");
}

TEST_F(CliControl, TuneThenVerifyThePidBaseline) {
  const std::string req = dir_.File("req.toml");
  // Loose enough for a P(D) loop at the model's mass.
  WriteFile(req,
            "max_overshoot = 20.0\nsettling_time = 0.5\n"
            "steady_state_error = 2e-3\nsaturation_fraction = 0.5\n"
            "masses = []\nduration = 0.6\n[bounds]\nkd = [0.0, 10.0]\n");
  const std::string gains = dir_.File("pid.toml");
  const auto tune =
      RunHsd("tune --controller pid --params " + Quote(nominal_) + " --out " +
             Quote(gains) + " --requirements " + Quote(req) +
             " --global-evals 40 --local-evals 20 --quiet");
  ASSERT_EQ(tune.exit_code, 0) << tune.out << tune.err;
  EXPECT_EQ(tune.out.rfind("gains: kp ", 0), 0u) << tune.out;
  EXPECT_NE(tune.out.find(", ki 0, kd "), std::string::npos) << tune.out;
  EXPECT_EQ(CountOf(tune.out, ": meets the requirements"), 1) << tune.out;
  const std::string text = ReadFile(gains);
  EXPECT_EQ(text.rfind("# Gains of the PID position controller", 0), 0u);
  EXPECT_NE(text.find("\n[tuning.requirements.bounds]\nkp = [10.0, 1e4]\n"
                      "ki = [1.0, 1e5]\nkd = [0.0, 10.0]\n"),
            std::string::npos)
      << text;
  GainsFileInfo info;
  const GainSet g = LoadGainsFile(gains, PidFamily(), &info);
  EXPECT_TRUE(info.has_tuning);
  EXPECT_LE(g[kRowKd], 10.0);

  const auto verify =
      RunHsd("verify --controller pid --plant " + Quote(nominal_) +
             " --gains " + Quote(gains) + " --requirements " + Quote(req));
  ASSERT_EQ(verify.exit_code, 0) << verify.out << verify.err;
  EXPECT_NE(
      verify.out.find("[1] gains " + gains + ", model (the plant file): kp "),
      std::string::npos)
      << verify.out;
  EXPECT_NE(verify.out.find(", T_s 0.001 s\n"), std::string::npos);
  EXPECT_EQ(CountOf(verify.out, "  [1] met\n"), 1) << verify.out;
}

TEST_F(CliControl, VerifyThePidDefaultsAndAPidGainsFile) {
  const std::string gains =
      dir_.Write("pid.toml", "[controller]\nkp = 300.0\nkd = 2.0\n");
  const std::string report = dir_.File("r.json");
  const auto r = RunHsd("verify --controller pid --plant " + Quote(nominal_) +
                        " --gains " + Quote(gains) +
                        " --duration 0.5 --report " + Quote(report));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("[1] gains " + gains +
                       ", model (the plant file): kp 300, ki 0, kd 2, T_s "
                       "0.001 s\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  step 1 at 0 s: 0.05 -> 0.1 m\n"), std::string::npos)
      << r.out;
  EXPECT_NE(ReadFile(report).find("\"kp\": 300.0"), std::string::npos);

  const auto d = RunHsd("verify --controller pid --plant " + Quote(nominal_) +
                        " --duration 0.5");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_NE(d.out.find("[1] gains (the pid controller's defaults), model "
                       "(the plant file): kp 200, ki 0, kd 0, T_s 0.001 s\n"),
            std::string::npos)
      << d.out;
}

TEST_F(CliControl, GainsOfTheWrongControllerNameTheFileAndKey) {
  const std::string triple = dir_.Write("triple.toml", kTriplePole25);
  ExpectHsdError("verify --controller pid --plant " + Quote(nominal_) +
                     " --gains " + Quote(triple),
                 "hsd verify: error: " + triple +
                     ":2: 'controller.a0' is a gain of the linearizing "
                     "controller, not of the pid one\n");
  const std::string pid = dir_.Write("pid.toml", "[controller]\nkp = 300.0\n");
  ExpectHsdError("verify --plant " + Quote(nominal_) + " --gains " + Quote(pid),
                 "hsd verify: error: " + pid +
                     ":2: 'controller.kp' is a gain of the pid controller, "
                     "not of the linearizing one\n");
  ExpectHsdError("tune --controller pdi --out " + Quote(dir_.File("g.toml")),
                 "hsd tune: error: unknown controller 'pdi' (did you mean "
                 "'pid'?; known: linearizing, pid)\n");
}

// The nominal drive with 500 N of Coulomb and 500 N of breakaway friction.
std::string StickyPlant(const TempDir& dir) {
  std::string text = ReadFile(SourcePath("datasets/nominal.toml"));
  for (const auto& [from, to] : {std::pair<std::string, std::string>{
                                     "coulomb = 100.0", "coulomb = 500.0"},
                                 {"stiction = 50.0", "stiction = 500.0"}}) {
    const std::size_t at = text.find("\n" + from + "\n");
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at + 1, from.size(), to);
  }
  const std::string path = dir.File("sticky.toml");
  WriteFile(path, text);
  return path;
}

TEST_F(CliControl, VerifyReportsTheLimitCycleOfAHuntingPiLoop) {
  TempDir dir;
  const std::string plant = StickyPlant(dir);
  const std::string gains = dir.File("pi.toml");
  WriteFile(gains, "[controller]\nkp = 200.0\nki = 2000.0\n");
  const std::string req = dir.File("req.toml");
  WriteFile(req,
            "saturation_fraction = 0.001\nmasses = []\nduration = 3.0\n"
            "references = [\"steps:times=0,levels=0.1,initial=0.05\"]\n");
  const auto r = RunHsd("verify --controller pid --plant " + Quote(plant) +
                        " --gains " + Quote(gains) + " --requirements " +
                        Quote(req) + " --report " + Quote(dir.File("r.json")));
  EXPECT_EQ(r.exit_code, 1) << r.err;  // requirements missed
  EXPECT_NE(r.out.find("  step 1 at 0 s: 0.05 -> 0.1 m\n"
                       "    rise time 10-90 % [s]                 0.04461\n"
                       "    settling time 2 % [s]                  0.4684\n"
                       "    overshoot [%]                           31.03\n"
                       "    steady-state error [m]             -0.0003215\n"
                       "    end of the hold, 1.5-3 s\n"
                       "    peak-to-peak x_p [m]                0.0006566\n"
                       "    sign changes of u                           9\n"
                       "    limit cycle [Hz]                        3.021\n"),
            std::string::npos)
      << r.out;
  // Values to 4 digits, dimensionless ones without a unit.
  EXPECT_NE(r.out.find("  [1] MISSED: overshoot 31.03 % > 5 %; settling time "
                       "0.4684 s > 0.25 s; saturated fraction 0.006 > 1e-3; "
                       "hold peak-to-peak 0.0006566 m > 5e-4 m\n"),
            std::string::npos)
      << r.out;
  const std::string json = ReadFile(dir.File("r.json"));
  EXPECT_NE(json.find("\"limit_cycle\": true"), std::string::npos);
  EXPECT_NE(json.find("\"sign_changes\": 9"), std::string::npos);

  // The same loop without dry friction settles: no cycle, nothing moving.
  const std::string smooth = dir.File("smooth.toml");
  std::string text = ReadFile(plant);
  text.replace(text.find("coulomb = 500.0"), 15, "coulomb = 0.0");
  text.replace(text.find("stiction = 500.0"), 16, "stiction = 0.0");
  WriteFile(smooth, text);
  const auto s =
      RunHsd("verify --controller pid --plant " + Quote(smooth) + " --gains " +
             Quote(gains) + " --requirements " + Quote(req));
  EXPECT_NE(s.out.find("    sign changes of u                           0\n"
                       "    limit cycle [Hz]                         none\n"),
            std::string::npos)
      << s.out;
  EXPECT_EQ(s.out.find("hold peak-to-peak"), std::string::npos) << s.out;
}

TEST_F(CliControl, TuneSaysNotSettledWithoutAUnit) {
  // The start point alone: the table's triple pole, which does not settle
  // at 100 kg.
  TempDir dir;
  const auto r =
      RunHsd("tune --params " + Quote(SourcePath("datasets/nominal.toml")) +
             " --global none --local none --out " + Quote(dir.File("g.toml")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.out.find("mass 100 kg: ITAE 0.01313 m s^2, overshoot 5.142 %, "
                       "settling not settled, steady-state error 0.002571 m, "
                       "saturated 0: MISSES overshoot 5.142 % > 5 %; settling "
                       "time: not settled (limit 0.25 s); steady-state error "
                       "0.002571 m > 5e-4 m; hold peak-to-peak 0.03536 m > "
                       "5e-4 m\n"),
            std::string::npos)
      << r.out;
  const std::string text = ReadFile(dir.File("g.toml"));
  EXPECT_NE(text.find("max_hold_peak_to_peak = 5e-4\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("max_hold_sign_changes = inf\n"), std::string::npos);
  EXPECT_NE(text.find("limit_cycle = false\n"), std::string::npos);
}

}  // namespace
}  // namespace hsd
