// The hsd identify and hsd compare commands: outputs, progress, the
// bad-input contract (exit code 2, a clear message, no output file) and the
// datasets/rig_a check.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "identify_test_util.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::ReadFile;
using testing::RunHsd;
using testing::TempDir;
using testing::WriteFile;

// A noisy 1 s closed-loop log of the worn rig, as CSV.
std::string NoisyLogCsv(double duration) {
  testing::TestLogOptions lo;
  lo.duration = duration;
  Log log = testing::MakeClosedLoopLog(testing::WornRigTruth(), lo);
  testing::AddNoise(&log, testing::kSigmaX, testing::kSigmaP, 9);
  return testing::FormatLogCsv(log);
}

bool Exists(const std::string& path) { return std::filesystem::exists(path); }

class CliIdentify : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { log_ = new std::string(NoisyLogCsv(1.0)); }
  static void TearDownTestSuite() { delete log_; }
  static std::string* log_;
  TempDir dir_;
};
std::string* CliIdentify::log_ = nullptr;

TEST_F(CliIdentify, WritesACalibratedFileAndAReport) {
  const std::string data = dir_.File("log.csv");
  WriteFile(data, *log_);
  const std::string out = dir_.File("calibrated.toml");
  const std::string report = dir_.File("report.json");
  const auto r = RunHsd("identify --data '" + data + "' --out '" + out +
                        "' --report '" + report +
                        "' --free fluid.bulk_modulus,friction.viscous "
                        "--free friction.coulomb --noise x_p=2e-6 "
                        "--noise p1=2e4 --noise p2=2e4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // One progress line per iteration, then the brief report.
  EXPECT_NE(r.err.find("hsd identify: iter   0  cost "), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("identify: converged"), std::string::npos) << r.err;
  const Parameters p = LoadParameterFile(out);
  const Parameters truth = testing::WornRigTruth();
  EXPECT_NEAR(p[Param::kBulkModulus] / truth[Param::kBulkModulus], 1.0, 0.05);
  const std::string toml = ReadFile(out);
  EXPECT_NE(toml.find("data_sha256 = \"" + Sha256File(data) + "\""),
            std::string::npos);
  EXPECT_NE(toml.find("[identification.parameters.\"friction.coulomb\"]"),
            std::string::npos);
  // Fitted values say so; a value that was not fitted keeps the table's
  // source.
  const std::string fitted =
      "; source: fitted by hsd identify to " + data + " (see [identification])";
  EXPECT_NE(toml.find(fitted + "\nbulk_modulus = "), std::string::npos) << toml;
  EXPECT_NE(toml.find(fitted + "\ncoulomb = "), std::string::npos) << toml;
  EXPECT_NE(toml.find("source: assumed (breakaway excess)\nstiction = "),
            std::string::npos)
      << toml;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(report));
  EXPECT_EQ(j["parameters"].size(), 3u);
  EXPECT_EQ(j["correlation"]["keys"][0], "fluid.bulk_modulus");
  EXPECT_EQ(j["channels"][1]["channel"], "p1");
  EXPECT_FALSE(j["channels"][1]["sigma_estimated"].get<bool>());
  EXPECT_EQ(j["data"]["samples"], 1001);
}

TEST_F(CliIdentify, QuietSilencesTheProgress) {
  const std::string data = dir_.File("log.csv");
  WriteFile(data, *log_);
  const auto r = RunHsd("identify --quiet --data '" + data + "' --out '" +
                        dir_.File("c.toml") + "' --free friction.viscous");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("iter"), std::string::npos) << r.err;
}

TEST_F(CliIdentify, BadInputExitsWithTwoAndWritesNothing) {
  const std::string data = dir_.File("log.csv");
  WriteFile(data, *log_);
  const std::string out = dir_.File("calibrated.toml");
  auto expect_error = [&](const std::string& args, const std::string& err) {
    testing::ExpectHsdError(
        "identify --data '" + data + "' --out '" + out + "' " + args, err);
  };
  expect_error("--free fluid.bulk_modulus,friction.coulom",
               "hsd identify: error: unknown parameter 'friction.coulom' "
               "(did you mean 'friction.coulomb'?)\n");
  expect_error("--bound friction.coulomb=500:100",
               "hsd identify: error: bounds of friction.coulomb: lower bound "
               "500 N is not below upper bound 100 N\n");
  expect_error("--segment-length 2",
               "hsd identify: error: the log spans 1 s (1001 samples), "
               "shorter than one shooting segment of 2 s; give a longer log "
               "or a shorter segment length\n");
  EXPECT_FALSE(Exists(out));

  // A log without p2.
  std::string no_p2;
  std::istringstream in(*log_);
  for (std::string line; std::getline(in, line);) {
    no_p2 += line.substr(0, line.rfind(',', line.rfind(',') - 1)) + "," +
             line.substr(line.rfind(',') + 1) + "\n";
  }
  const std::string bad = dir_.File("no_p2.csv");
  WriteFile(bad, no_p2);
  const auto r = RunHsd("identify --data '" + bad + "' --out '" + out + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("hsd identify: error: " + bad +
                            ":1: column 'p2': "
                            "required for channel 'p2'",
                        0),
            0u)
      << r.err;
  EXPECT_FALSE(Exists(out));
}

TEST_F(CliIdentify, CompareTabulatesEverySet) {
  const std::string data = dir_.File("log.csv");
  WriteFile(data, *log_);
  const std::string truth = dir_.File("truth.toml");
  SaveParameterFile(truth, testing::WornRigTruth());
  const std::string traces = dir_.File("traces.csv");
  const auto r =
      RunHsd("compare --data '" + data + "' --params '" + truth +
             "' --params '" + testing::SourcePath("datasets/nominal.toml") +
             "' --out '" + traces + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("free-run: one simulation over the whole log"),
            std::string::npos);
  // One row per set, mode and channel: 2 x 2 x 3.
  int rows = 0;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("1    " + truth, 0) == 0 ||
        line.rfind("2    " + testing::SourcePath("datasets/nominal.toml"), 0) ==
            0) {
      ++rows;
    }
  }
  EXPECT_EQ(rows, 12) << r.out;
  const std::string csv = ReadFile(traces);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t,x_p,p1,p2,x_p_free_1,p1_free_1,p2_free_1,x_p_segments_1,"
            "p1_segments_1,p2_segments_1,x_p_free_2,p1_free_2,p2_free_2,"
            "x_p_segments_2,p1_segments_2,p2_segments_2");
}

// datasets/rig_a is made by `hsd generate` (another part of the project);
// this test runs once its files exist. It identifies on the first 8 s of
// train.csv (the whole log takes minutes) and checks that the calibrated
// set beats the nominal one on validate.csv.
TEST(CliIdentifyRigA, CalibratedBeatsNominalOnValidate) {
  const std::string train = testing::SourcePath("datasets/rig_a/train.csv");
  const std::string validate =
      testing::SourcePath("datasets/rig_a/validate.csv");
  if (!Exists(train) || !Exists(validate)) {
    GTEST_SKIP() << "datasets/rig_a/{train,validate}.csv not there yet";
  }
  TempDir dir;
  std::ifstream in(train);
  std::string part, line;
  for (int n = 0; n < 8002 && std::getline(in, line); ++n) part += line + "\n";
  const std::string data = dir.File("train_8s.csv");
  WriteFile(data, part);
  const std::string calibrated = dir.File("calibrated.toml");
  const std::string nominal = testing::SourcePath("datasets/nominal.toml");
  auto r = RunHsd("identify --quiet --threads 2 --params '" + nominal +
                  "' --data '" + data + "' --out '" + calibrated + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunHsd("compare --data '" + validate + "' --params '" + nominal +
             "' --params '" + calibrated + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Rows: "SET  LABEL  MODE  CHANNEL  FIT  RMS UNIT".
  std::map<std::string, double> fit;
  std::istringstream table(r.out.substr(r.out.find("set  ")));
  std::getline(table, line);
  for (std::string set, label, mode, channel;
       table >> set >> label >> mode >> channel;) {
    double f = 0, rms = 0;
    std::string unit;
    table >> f >> rms >> unit;
    fit[set + mode + channel] = f;
  }
  for (const std::string channel : {"x_p", "p1", "p2"}) {
    EXPECT_GT(fit["2segments" + channel], fit["1segments" + channel])
        << channel << "\n"
        << r.out;
  }
  for (const std::string channel : {"p1", "p2"}) {
    EXPECT_GT(fit["2free-run" + channel], fit["1free-run" + channel])
        << channel << "\n"
        << r.out;
  }
}

}  // namespace
}  // namespace hsd
