// hsd check end to end on logs made by hsd generate and then edited the way
// real logs go wrong: each defect is reported with its line and verdict,
// errors give exit code 2, and identify stops on the same errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "hsd/model/internal/text.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::Quote;
using testing::RunHsd;
using testing::SourcePath;
using testing::TempDir;
using testing::WriteFile;

constexpr auto Num = internal::Sig6;

// The README's example, shortened: a move, a hold with a 1500 N load step,
// a multisine; the load force is logged.
std::string GenerateArgs(const std::string& out) {
  return "generate --quiet --params " +
         Quote(SourcePath("datasets/rig_a/truth.toml")) +
         " --excitation 'p2p:from=0.05,to=0.1,move_time=1 for 1.5 then hold "
         "for 1.5 then multisine:amplitude=0.03,offset=0.1,f_min=0.2,f_max=6,"
         "count=16,seed=4' --force 'steps:times=0;2;2.6,levels=0;1500;0' "
         "--duration 5 --seed 1 --extra force --out " +
         Quote(out);
}

// A CSV log as rows of fields (the header first).
using Table = std::vector<std::vector<std::string>>;

Table Parse(const std::string& text) {
  Table rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::istringstream fs(line);
    std::string f;
    while (std::getline(fs, f, ',')) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

std::string Format(const Table& rows) {
  std::string out;
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) out += (i ? "," : "") + r[i];
    out += "\n";
  }
  return out;
}

int Col(const Table& t, const std::string& name) {
  for (std::size_t i = 0; i < t[0].size(); ++i) {
    if (t[0][i] == name) return static_cast<int>(i);
  }
  return -1;
}

double At(const Table& t, std::size_t row, const std::string& name) {
  return std::stod(t[row][static_cast<std::size_t>(Col(t, name))]);
}

// The line of out that starts with prefix, or "" when none does.
std::string LineStarting(const std::string& out, const std::string& prefix) {
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) == 0) return line;
  }
  return "";
}

class CliCheck : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    TempDir dir;
    const auto r = RunHsd(GenerateArgs(dir.File("log.csv")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    table_ = new Table(Parse(testing::ReadFile(dir.File("log.csv"))));
  }
  static void TearDownTestSuite() { delete table_; }

  // hsd check on rows, written to DIR/log.csv, with args.
  testing::CommandResult Check(const Table& rows,
                               const std::string& args = "") {
    WriteFile(path_, Format(rows));
    return RunHsd("check --data " + Quote(path_) + " --params " +
                  Quote(SourcePath("datasets/rig_a/truth.toml")) + " " + args);
  }

  static Table* table_;
  TempDir dir_;
  const std::string path_ = dir_.File("log.csv");
};
Table* CliCheck::table_ = nullptr;

TEST_F(CliCheck, ACleanLogPassesWithTheMappingShown) {
  const auto r = Check(*table_);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(LineStarting(r.out, "ok       columns:"),
            "ok       columns: t = 't' [s], u = 'u' [V], x_p = 'x_p' [m], p1 "
            "= 'p1' [Pa], p2 = 'p2' [Pa], force = 'force' [N]; not in the "
            "log: x_s, v_p, x_ref, p_s");
  EXPECT_EQ(LineStarting(r.out, "ok       sample rate:"),
            "ok       sample rate: 1000 Hz (mean interval 0.001 s, jitter 0 "
            "%), controller.sample_time 0.001 s");
  EXPECT_EQ(LineStarting(r.out, "ok       gaps:"),
            "ok       gaps: none (no interval over 1.5 median intervals)");
  EXPECT_EQ(LineStarting(r.out, "ok       force balance:"),
            "ok       force balance: A1 p1 - A2 p2 - m a matches the logged "
            "load force within the friction the parameter file allows");
  EXPECT_EQ(LineStarting(r.out, "ok       load force:"),
            "ok       load force: logged (column 'force')");
  EXPECT_NE(r.out.find("\n0 errors, "), std::string::npos) << r.out;
}

TEST_F(CliCheck, AGapIsNamed) {
  Table rows = {(*table_)[0]};
  for (std::size_t k = 1; k < table_->size(); ++k) {
    const double t = At(*table_, k, "t");
    if (t < 1.0 || t > 2.0) rows.push_back((*table_)[k]);
  }
  const auto r = Check(rows);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(
      LineStarting(r.out, "warning  gaps:"),
      "warning  gaps: 1 gap (1.002 s in all): 0.999 to 2.001 s; no shooting "
      "segment spans a gap, and the samples while the spool settles "
      "after one are not fitted");
}

TEST_F(CliCheck, ALogSlowerThanTheControllerIsNamedWithTheRatio) {
  Table rows = {(*table_)[0]};
  for (std::size_t k = 1; k < table_->size(); k += 5) {
    rows.push_back((*table_)[k]);
  }
  const auto r = Check(rows);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(LineStarting(r.out, "warning  sample rate:"),
            "warning  sample rate: 200 Hz (mean interval 0.005 s, jitter 0 "
            "%); the log is 5 times slower than the controller "
            "(controller.sample_time 0.001 s): the model holds the logged u "
            "between samples, so it is driven by a wrong input; log u at the "
            "controller's rate");
}

TEST_F(CliCheck, AnUnloggedLoadForceIsNamed) {
  Table rows;
  const int f = Col(*table_, "force");
  for (auto row : *table_) {
    row.erase(row.begin() + f);
    rows.push_back(row);
  }
  const auto r = Check(rows);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const std::string line = LineStarting(r.out, "warning  force balance:");
  EXPECT_EQ(line.rfind("warning  force balance: likely missing load force: "
                       "at ",
                       0),
            0u)
      << r.out;
  // The load step lies between 2 and 2.6 s.
  EXPECT_NE(line.find("(2."), std::string::npos) << line;
  EXPECT_EQ(LineStarting(r.out, "ok       load force:"),
            "ok       load force: not logged: the constant load.force 0 N is "
            "assumed");
}

TEST_F(CliCheck, PositionOutsideTheStrokeIsAnErrorNamingTheSensorZero) {
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t k = 1; k < table_->size(); ++k) {
    lo = std::min(lo, At(*table_, k, "x_p"));
    hi = std::max(hi, At(*table_, k, "x_p"));
  }
  const auto r = Check(*table_, "--column x_p=x_p:m:offset=-0.06");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(LineStarting(r.out, "error    position:"),
            "error    position: x_p from " + Num(lo - 0.06) + " to " +
                Num(hi - 0.06) + " m, cylinder.stroke 0.2 m; x_p goes " +
                Num(0.06 - lo) +
                " m below 0 (the cap-side end): the position sensor's zero "
                "is off (shift it with --column x_p=COLUMN:UNIT:offset=X) or "
                "it measures from the other end");
  // A sensor zero that puts the top of the motion 2 mm past the stroke.
  const auto past =
      Check(*table_, "--column x_p=x_p:m:offset=" + Num(0.202 - hi));
  EXPECT_EQ(past.exit_code, 2);
  EXPECT_NE(LineStarting(past.out, "error    position:")
                .find(" m beyond cylinder.stroke: the stroke in the parameter "
                      "file is too short or the position sensor's zero is off"),
            std::string::npos)
      << past.out;

  // identify runs the same checks and stops before any fit.
  const auto id =
      RunHsd("identify --data " + Quote(path_) + " --params " +
             Quote(SourcePath("datasets/rig_a/truth.toml")) + " --out " +
             Quote(dir_.File("c.toml")) + " --column x_p=x_p:m:offset=-0.06");
  EXPECT_EQ(id.exit_code, 2);
  EXPECT_EQ(id.err.rfind(
                "hsd identify: error: " + path_ + ": position: x_p from ", 0),
            0u)
      << id.err;
  EXPECT_NE(
      id.err.find("(hsd check --data '" + path_ + "' reports every check)\n"),
      std::string::npos)
      << id.err;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("c.toml")));
}

TEST_F(CliCheck, EndStopContactIsReported) {
  Table rows = *table_;
  const int x = Col(rows, "x_p");
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const double t = At(rows, k, "t");
    if (t >= 1.0 && t <= 1.1) rows[k][static_cast<std::size_t>(x)] = "0.0001";
  }
  const auto r = Check(rows);
  EXPECT_EQ(LineStarting(r.out, "warning  end stops:"),
            "warning  end stops: the piston touches an end stop (within "
            "0.0005 m of 0 or the stroke) 1 to 1.1 s, 101 samples: the "
            "stop force is not friction, so these samples are left out of "
            "the fit of identify and calibrate and of compare's segments "
            "(--fit-end-stops fits them)");
}

TEST_F(CliCheck, SaturationAndPressuresAboveTheSupplyAreWarned) {
  Table rows = *table_;
  const int u = Col(rows, "u");
  // 251 of the 5001 rows.
  for (std::size_t k = 1; k < rows.size(); k += 20) {
    rows[k][static_cast<std::size_t>(u)] = "10";
  }
  const auto r = Check(rows, "--column p1=:kPa");
  EXPECT_EQ(LineStarting(r.out, "warning  saturation:"),
            "warning  saturation: 5.019 % of the samples at |u| >= "
            "spool.max_voltage 10 V; a saturated valve tells the fit little "
            "beyond its flow limit");
  EXPECT_NE(LineStarting(r.out, "warning  pressure p1:")
                .find("; above the supply pressure by "),
            std::string::npos)
      << r.out;
}

TEST_F(CliCheck, AnOptionalMappingToAMissingColumnIsAnError) {
  const auto r = Check(*table_, "--column force=Force_N:N");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err,
            "hsd check: error: " + path_ +
                ":1: column 'Force_N': mapped to channel 'force' (external "
                "load force) by --column 'force=Force_N:N' but not in the "
                "header. Did you mean 'force'? Found columns: 't', 'u', "
                "'x_p', 'p1', 'p2', 'force'. Map another column with --column "
                "force=NAME[:UNIT].\n");
}

TEST_F(CliCheck, AnExportWithPreambleUnitsRowTimestampsAndSpacesReads) {
  // The generated log as a bench's software might export it: a preamble,
  // whitespace columns, a units row, ISO timestamps, a row with a NaN.
  std::string text = "Bench 3 export\nRun: 7 (load steps)\n";
  for (std::size_t k = 0; k < table_->size(); ++k) {
    std::vector<std::string> row = (*table_)[k];
    if (k > 0) {
      char stamp[64];
      std::snprintf(stamp, sizeof stamp, "2026-12-01T10:00:%06.3f",
                    std::stod(row[0]));
      row[0] = stamp;
      if (std::stod((*table_)[k][0]) == 3.0) row[3] = "nan";
    }
    for (std::size_t i = 0; i < row.size(); ++i) {
      text += (i ? "   " : "") + row[i];
    }
    text += "\n";
    if (k == 0) text += "s  V  m  Pa  Pa  N\n";
  }
  WriteFile(path_, text);
  const auto r = RunHsd("check --data " + Quote(path_) + " --params " +
                        Quote(SourcePath("datasets/rig_a/truth.toml")) +
                        " --window 1:4 --exclude 2:2.5 --drop-missing");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(LineStarting(r.out, "ok       file:"),
            "ok       file: separator spaces, header on line 3 after a "
            "preamble of 2 lines, units row on line 4, time re-based to 0 "
            "at '2026-12-01T10:00:00.000', 2501 rows outside --window or in "
            "--exclude left out");
  EXPECT_EQ(LineStarting(r.out, "warning  rows:"),
            "warning  rows: 2499 rows from t = 1 to 4 s; 1 rows with a "
            "missing value were skipped (--drop-missing), each leaving a gap");
  // Without --drop-missing the NaN is refused, naming the option.
  const auto refused = RunHsd("check --data " + Quote(path_));
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find(": column 'p1': value 'nan' is not a finite "
                             "number (--drop-missing would skip the row)\n"),
            std::string::npos)
      << refused.err;
}

}  // namespace
}  // namespace hsd
