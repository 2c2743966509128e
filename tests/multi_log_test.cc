// Identification over several logs (the Identify overload on experiments):
// shared parameters from logs at different known masses, a mass fitted per
// log, and the experiments-file reader.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "hsd/identify/identify.h"
#include "hsd/model/experiments_file.h"
#include "hsd/model/param_file.h"
#include "identify_test_util.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::WornRigTruth;

// The worn rig with its moving mass set to mass [kg].
Parameters TruthAt(double mass) {
  Parameters p = WornRigTruth();
  p.Set(Param::kLoadMass, mass);
  return p;
}

// A noisy 1.5 s closed-loop log of TruthAt(mass).
Log LogAt(double mass, std::uint64_t seed) {
  testing::TestLogOptions lo;
  lo.duration = 1.5;
  Log log = testing::MakeClosedLoopLog(TruthAt(mass), lo);
  testing::AddNoise(&log, testing::kSigmaX, testing::kSigmaP, seed);
  return log;
}

// Four parameters the logs determine well, from the nominal values; the
// rest of the start set is the truth's (the mass set per log).
IdentifyOptions FourFree() {
  IdentifyOptions o;
  o.free = {Param::kBulkModulus, Param::kViscousFriction,
            Param::kCoulombFriction, Param::kInternalLeakage};
  return o;
}

Parameters Start() {
  Parameters p = WornRigTruth();
  const Parameters nominal;
  for (const Param q : FourFree().free) p.Set(q, nominal[q]);
  return p;
}

const ParameterEstimate& EstimateOf(const IdentifySummary& s, Param p) {
  for (const ParameterEstimate& e : s.estimates) {
    if (e.param == p) return e;
  }
  throw std::runtime_error("no estimate of " + std::string(Spec(p).key));
}

constexpr double kLight = 60, kHeavy = 140;  // [kg]

TEST(MultiLogIdentify, TwoLogsAtKnownMassesNarrowTheSharedIntervals) {
  const std::vector<Experiment> both = {
      {"light", LogAt(kLight, 11), {{Param::kLoadMass, kLight}}},
      {"heavy", LogAt(kHeavy, 12), {{Param::kLoadMass, kHeavy}}}};
  const IdentifySummary joint = Identify(Start(), both, FourFree());
  ASSERT_TRUE(joint.ok()) << joint.message;
  ASSERT_EQ(joint.logs.size(), 2u);
  EXPECT_EQ(joint.num_segments,
            joint.logs[0].num_segments + joint.logs[1].num_segments);
  for (const LogFitSummary& l : joint.logs) {
    ASSERT_EQ(l.channels.size(), 3u) << l.name;
    for (const ChannelResidualStats& c : l.channels) {
      // Each log's own noise estimate (1500 samples: within 15 %), and
      // residuals at the noise level.
      const double sigma =
          c.name == "x_p" ? testing::kSigmaX : testing::kSigmaP;
      EXPECT_NEAR(c.sigma, sigma, 0.15 * sigma) << l.name << " " << c.name;
      EXPECT_NEAR(c.rms, sigma, 0.15 * sigma) << l.name << " " << c.name;
      EXPECT_GT(c.fit_percent, 90) << l.name << " " << c.name;
    }
  }
  EXPECT_DOUBLE_EQ(joint.logs[0].calibrated[Param::kLoadMass], kLight);
  EXPECT_DOUBLE_EQ(joint.logs[1].calibrated[Param::kLoadMass], kHeavy);
  // The calibrated set keeps the start's mass: only shared estimates.
  EXPECT_DOUBLE_EQ(joint.calibrated[Param::kLoadMass],
                   WornRigTruth()[Param::kLoadMass]);
  for (std::size_t i = 0; i < both.size(); ++i) {
    Parameters start = Start();
    start.Set(Param::kLoadMass, both[i].set[0].second);
    const IdentifySummary one = Identify(start, both[i].log, FourFree());
    ASSERT_TRUE(one.ok()) << one.message;
    for (const ParameterEstimate& e : joint.estimates) {
      const std::string key(Spec(e.param).key);
      const double truth = WornRigTruth()[e.param];
      EXPECT_LE(e.lower95, truth) << key;
      EXPECT_GE(e.upper95, truth) << key;
      const ParameterEstimate& alone = EstimateOf(one, e.param);
      // Twice the data: about 1 / sqrt(2) of either log's width; narrower
      // in any case.
      EXPECT_LT(e.upper95 - e.lower95, alone.upper95 - alone.lower95)
          << key << " against " << both[i].name;
    }
  }
}

TEST(MultiLogIdentify, MassFittedPerLogIsRecoveredForEachLog) {
  IdentifyOptions o = FourFree();
  o.free.push_back(Param::kLoadMass);
  o.per_log = {Param::kLoadMass};
  // Both logs start from the start set's 100 kg.
  const std::vector<Experiment> both = {{"light", LogAt(kLight, 21), {}},
                                        {"heavy", LogAt(kHeavy, 22), {}}};
  const IdentifySummary s = Identify(Start(), both, o);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.estimates.size(), 4u);
  ASSERT_EQ(s.correlation.size(), 4u);
  ASSERT_EQ(s.logs.size(), 2u);
  const double masses[] = {kLight, kHeavy};
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_EQ(s.logs[i].estimates.size(), 1u);
    const ParameterEstimate& m = s.logs[i].estimates[0];
    EXPECT_EQ(m.param, Param::kLoadMass);
    EXPECT_LE(m.lower95, masses[i]) << s.logs[i].name;
    EXPECT_GE(m.upper95, masses[i]) << s.logs[i].name;
    // Determined to within 1 % (the accelerations of the steps and the
    // multisine show the mass in p1 - p2).
    EXPECT_LT(m.upper95 - m.lower95, 0.01 * masses[i]);
    EXPECT_DOUBLE_EQ(s.logs[i].calibrated[Param::kLoadMass], m.estimate);
  }
  for (const ParameterEstimate& e : s.estimates) {
    EXPECT_LE(e.lower95, WornRigTruth()[e.param]) << Spec(e.param).key;
    EXPECT_GE(e.upper95, WornRigTruth()[e.param]) << Spec(e.param).key;
  }
}

TEST(MultiLogIdentify, AWarningOfOneLogNamesTheLog) {
  // Log 2's x_p jumps by 200 noise levels at 0.5 s (a sensor that
  // slipped): its joint there opens, log 1's do not.
  const Parameters truth = WornRigTruth();
  Log slipped = testing::WornRigLog(1.0, 8);
  std::vector<double>& x = slipped.channels[Index(Channel::kXp)].values;
  for (std::size_t k = 500; k < x.size(); ++k) x[k] += 200 * testing::kSigmaX;
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  o.staged_start = false;
  const std::vector<Experiment> logs = {
      {"clean.csv", testing::WornRigLog(1.0, 9), {}},
      {"slipped.csv", slipped, {}}};
  const IdentifySummary s = Identify(truth, logs, o);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.open_joints, 1);
  const std::string head =
      "log 2 (slipped.csv): 1 of 9 segment joints are open (a state defect "
      "above 10 noise levels; the largest ";
  const std::string tail =
      " at t = 0.5 s): the model cannot follow the log there; check the "
      "start values or the model";
  int named = 0;
  for (const std::string& w : s.warnings) {
    EXPECT_NE(w.rfind("log 1", 0), 0u) << w;
    if (w.rfind(head, 0) != 0) continue;
    ++named;
    ASSERT_GT(w.size(), head.size() + tail.size());
    EXPECT_EQ(w.substr(w.size() - tail.size()), tail);
    // The largest defect, with one decimal, in between.
    const std::string defect =
        w.substr(head.size(), w.size() - head.size() - tail.size());
    EXPECT_GT(std::stod(defect), 10) << defect;
  }
  EXPECT_EQ(named, 1);
}

TEST(MultiLogIdentify, NoiseIsReestimatedPerLog) {
  // Log 2's p1 carries twice the noise given for it (an added normal
  // noise of sqrt(3) sigma): only its p1 level is re-estimated up.
  const Parameters truth = WornRigTruth();
  Log noisy = testing::WornRigLog(1.0, 8);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> extra(0.0,
                                         std::sqrt(3.0) * testing::kSigmaP);
  for (double& v : noisy.channels[Index(Channel::kP1)].values) v += extra(rng);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kBulkModulus, Param::kViscousFriction};
  o.staged_start = false;
  o.reestimate_noise = true;
  const std::vector<Experiment> logs = {
      {"a.csv", testing::WornRigLog(1.0, 9), {}}, {"b.csv", noisy, {}}};
  const IdentifySummary s = Identify(truth, logs, o);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.logs.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_EQ(s.logs[i].channels.size(), 3u);
    for (const ChannelResidualStats& c : s.logs[i].channels) {
      const double given =
          c.name == "x_p" ? testing::kSigmaX : testing::kSigmaP;
      const double real = i == 1 && c.name == "p1" ? 2 * given : given;
      // 1000 samples: the level's sampling std is sqrt(1 / 2000) = 2 %.
      EXPECT_NEAR(c.sigma_optimum, real, 0.1 * real)
          << s.logs[i].name << " " << c.name;
    }
  }
}

TEST(MultiLogIdentify, BadExperimentsAreRejectedWithAClearMessage) {
  const Log log = LogAt(kLight, 1);
  IdentifyOptions o = FourFree();
  o.per_log = {Param::kLoadMass};
  try {
    Identify(Start(), {{"a", log, {}}, {"b", log, {}}}, o);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "per-log parameter load.mass is not a free parameter; free "
                 "it (--free) to fit it per log");
  }
  try {
    Identify(Start(),
             {{"a", log, {}}, {"b", log, {{Param::kBulkModulus, 1e9}}}},
             FourFree());
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "log 2 'b' sets fluid.bulk_modulus, which is fitted and "
                 "shared by every log; fit it per log (--per-log "
                 "fluid.bulk_modulus) or leave it out of the free parameters");
  }
}

// A folder with an experiments file and the logs it names.
class ExperimentsFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tmp_.Write("m20.csv", "t,u,x_p,p1,p2\n0,0,0.1,1e6,1e6\n");
  }

  std::string Write(const std::string& text) {
    return tmp_.Write("exp.toml", text);
  }

  testing::TempDir tmp_;
  const std::filesystem::path& dir_ = tmp_.path();
};

TEST_F(ExperimentsFileTest, ReadsEachLogWithItsValuesAndLayout) {
  const std::string path = Write(
      "[[log]]\n"
      "data = \"m20.csv\"\n"
      "set = { \"load.mass\" = 20.0, \"supply.pressure\" = 7.0e6 }\n"
      "columns = { t = \"time_ms:ms\", x_p = \"pos_mm:mm\" }\n"
      "separator = \";\"\n"
      "[[log]]\n"
      "data = \"m20.csv\"\n");
  const std::vector<ExperimentEntry> e = ReadExperimentsFile(path);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].data, "m20.csv");
  EXPECT_EQ(e[0].path, (dir_ / "m20.csv").string());
  EXPECT_EQ(e[0].line, 2);
  ASSERT_EQ(e[0].set.size(), 2u);
  EXPECT_EQ(e[0].set[0].first, Param::kLoadMass);
  EXPECT_DOUBLE_EQ(e[0].set[0].second, 20.0);
  EXPECT_EQ(e[0].set[1].first, Param::kSupplyPressure);
  EXPECT_DOUBLE_EQ(e[0].set[1].second, 7.0e6);
  EXPECT_EQ(e[0].read.columns.column(Channel::kT), "time_ms");
  EXPECT_EQ(e[0].read.columns.column(Channel::kXp), "pos_mm");
  EXPECT_EQ(e[0].read.separator, ';');
  EXPECT_TRUE(e[1].set.empty());
  EXPECT_EQ(e[1].read.columns.column(Channel::kXp), "x_p");
  EXPECT_EQ(e[1].read.separator, 0);
}

TEST_F(ExperimentsFileTest, UnknownKeysNameTheFileLineAndClosestKey) {
  const std::string path =
      Write("[[log]]\ndata = \"m20.csv\"\nset = { \"load.mas\" = 20.0 }\n");
  try {
    ReadExperimentsFile(path);
    FAIL() << "no throw";
  } catch (const ParamFileError& e) {
    EXPECT_EQ(e.key(), "set.load.mas");
    EXPECT_EQ(std::string(e.what()),
              path +
                  ":3:22: unknown parameter 'load.mas' (did you mean "
                  "'load.mass'?)");
  }
  const std::string path2 = Write("[[log]]\ndata = \"m20.csv\"\nsett = 1\n");
  try {
    ReadExperimentsFile(path2);
    FAIL() << "no throw";
  } catch (const ParamFileError& e) {
    EXPECT_EQ(std::string(e.what()),
              path2 +
                  ":3:8: unknown key 'sett' in [[log]] (did you mean "
                  "'set'?); a [[log]] table holds data, set, columns and "
                  "separator");
  }
}

TEST_F(ExperimentsFileTest, MissingDataFileAndBadColumnsAreErrors) {
  const std::string path = Write("[[log]]\ndata = \"m30.csv\"\n");
  try {
    ReadExperimentsFile(path);
    FAIL() << "no throw";
  } catch (const ParamFileError& e) {
    EXPECT_EQ(std::string(e.what()),
              path + ":2:8: data file 'm30.csv' does not exist (looked for '" +
                  (dir_ / "m30.csv").string() + "')");
  }
  const std::string bad = Write(
      "[[log]]\ndata = \"m20.csv\"\ncolumns = { x_p = \"pos:furlong\" }\n");
  try {
    ReadExperimentsFile(bad);
    FAIL() << "no throw";
  } catch (const ParamFileError& e) {
    EXPECT_EQ(e.key(), "columns");
    EXPECT_EQ(e.line(), 3);
    EXPECT_NE(std::string(e.what()).find("furlong"), std::string::npos)
        << e.what();
  }
  const std::string sep =
      Write("[[log]]\ndata = \"m20.csv\"\nseparator = \";;\"\n");
  try {
    ReadExperimentsFile(sep);
    FAIL() << "no throw";
  } catch (const ParamFileError& e) {
    EXPECT_EQ(std::string(e.what()),
              sep +
                  ":3:13: 'separator' takes one character (or 'tab', "
                  "'space'), got ';;'");
  }
}

// hsd identify --experiments: each log with its known mass and own column
// names, the report with one entry per log.
TEST(CliMultiLog, IdentifyReadsAnExperimentsFile) {
  testing::TempDir dir;
  testing::WriteFile(dir.File("light.csv"),
                     testing::FormatLogCsv(LogAt(kLight, 31)));
  std::string heavy = testing::FormatLogCsv(LogAt(kHeavy, 32));
  heavy.replace(heavy.find("x_p"), 3, "pos");
  testing::WriteFile(dir.File("heavy.csv"), heavy);
  testing::WriteFile(dir.File("exp.toml"),
                     "[[log]]\ndata = \"light.csv\"\n"
                     "set = { \"load.mass\" = 60.0 }\n"
                     "[[log]]\ndata = \"heavy.csv\"\n"
                     "set = { \"load.mass\" = 140.0 }\n"
                     "columns = { x_p = \"pos\" }\n");
  const std::string out = dir.File("calibrated.toml");
  const std::string report = dir.File("report.json");
  // The worn rig but for the fitted parameters, which start nominal.
  const std::string start =
      dir.Write("start.toml", FormatParameterToml(Start()));
  const auto r = testing::RunHsd(
      "identify --quiet --experiments '" + dir.File("exp.toml") +
      "' --params '" + start + "' --out '" + out + "' --report '" + report +
      "' --free fluid.bulk_modulus,friction.viscous,friction.coulomb,"
      "leakage.internal");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadFile(report));
  ASSERT_EQ(j["logs"].size(), 2u);
  EXPECT_EQ(j["logs"][1]["file"], dir.File("heavy.csv"));
  EXPECT_EQ(j["logs"][1]["channels"].size(), 3u);
  ASSERT_EQ(j["parameters"].size(), 4u);
  const nlohmann::json& bulk = j["parameters"][0];
  EXPECT_EQ(bulk["key"], "fluid.bulk_modulus");
  const double truth = WornRigTruth()[Param::kBulkModulus];
  EXPECT_LE(bulk["lower95"].get<double>(), truth);
  EXPECT_GE(bulk["upper95"].get<double>(), truth);
  const Parameters p = LoadParameterFile(out);
  EXPECT_DOUBLE_EQ(p[Param::kBulkModulus], bulk["estimate"].get<double>());
  // A bad file: exit 2, nothing written.
  testing::WriteFile(dir.File("bad.toml"), "[[log]]\ndata = 3\n");
  const std::string out2 = dir.File("never.toml");
  const auto bad =
      testing::RunHsd("identify --quiet --experiments '" +
                      dir.File("bad.toml") + "' --out '" + out2 + "'");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find(dir.File("bad.toml") +
                         ":2:8: 'data' must be a string, not an integer"),
            std::string::npos)
      << bad.err;
  EXPECT_FALSE(std::filesystem::exists(out2));
}

}  // namespace
}  // namespace hsd
