// The import forms of rig logs as acquisition software writes them: a
// preamble, a units row, timestamps and epoch times, imperial and absolute
// units, % and mA with their ranges, per-column offset and scale,
// whitespace separators, a time window and excluded intervals, rows with a
// missing value skipped and counted, a mapping naming a missing column, and
// a differential pressure in place of the chamber pressures.
// Each reads without editing the file.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "hsd/model/log.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::TempDir;
using testing::WriteFile;

class LogImportTest : public ::testing::Test {
 protected:
  Log Read(const std::string& content, const LogReadOptions& options = {}) {
    WriteFile(path_, content);
    return ReadLog(path_, options);
  }
  std::string Error(const std::string& content,
                    const LogReadOptions& options = {}) {
    WriteFile(path_, content);
    try {
      ReadLog(path_, options);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(no error)";
  }
  static LogReadOptions Mapped(const std::vector<std::string>& m) {
    LogReadOptions o;
    o.columns = ColumnMap::Parse(m);
    return o;
  }
  static std::string MapError(const std::string& mapping) {
    return testing::ThrownMessage([&] { ColumnMap().Add(mapping); });
  }
  TempDir dir_;
  const std::string path_ = dir_.File("log.csv");
};

TEST_F(LogImportTest, PreambleIsDetected) {
  const Log log = Read(
      "Test rig 3, export v2\nDate: 2026-12-01\nOperator;A. B.\n"
      "t,u,x_p,p1,p2\n0,1,0.05,3e6,4e6\n0.001,1,0.05,3e6,4e6\n");
  EXPECT_EQ(log.header_line, 4);
  EXPECT_EQ(log.preamble_lines, 3);
  EXPECT_EQ(log.lines, (std::vector<int>{5, 6}));
  EXPECT_EQ(log.get(Channel::kP2)[1], 4e6);
}

// The head is looked for in the first 64 KB of the text and, when those
// hold too few lines, in the whole text: 80 KB of comments before the
// preamble change nothing.
TEST_F(LogImportTest, PreambleIsDetectedBehindLongComments) {
  std::string comments;
  for (int i = 0; i < 2000; ++i) {
    comments +=
        "# acquisition note " + std::to_string(i) + " ......................\n";
  }
  ASSERT_GT(comments.size(), 80000u);
  const Log log =
      Read(comments +
           "Test rig 3, export v2\nDate: 2026-12-01\nOperator;A. B.\n"
           "t,u,x_p,p1,p2\n0,1,0.05,3e6,4e6\n0.001,1,0.05,3e6,4.5e6\n");
  EXPECT_EQ(log.header_line, 2004);
  EXPECT_EQ(log.preamble_lines, 2003);
  EXPECT_EQ(log.lines, (std::vector<int>{2005, 2006}));
  EXPECT_EQ(log.get(Channel::kP2)[1], 4.5e6);
}

TEST_F(LogImportTest, DataRowsAreNeverTakenForAHeaderAfterAPreamble) {
  // Rows with one field more than the header: the header stays line 1 (a
  // data row, or one with an empty field, is no header) and the reader
  // names the row.
  EXPECT_EQ(Error("t,u,x_p,p1,p2\n0,1,2,3,4,\n1,1,2,3,4,\n2,1,2,3,4,\n"),
            path_ + ":2: too many fields: the header on line 1 has 5 columns");
  EXPECT_EQ(Error("t,u,x_p,p1,p2\n0,1,2,3,4,5\n1,1,2,3,4,5\n2,1,2,3,4,5\n"),
            path_ + ":2: too many fields: the header on line 1 has 5 columns");
}

TEST_F(LogImportTest, SkipLinesSkipsAPreambleThatLooksLikeATable) {
  // Two fields on each preamble line, as many as the table: not detected.
  const std::string text = "rig,3\nrun,7\nt,u\n0,1\n0.5,2\n";
  LogReadOptions o;
  o.required_channels = {Channel::kT, Channel::kU};
  EXPECT_NE(Error(text, o).find("Found columns: 'rig', '3'."),
            std::string::npos);
  o.skip_lines = 2;
  const Log log = Read(text, o);
  EXPECT_EQ(log.header_line, 3);
  EXPECT_EQ(log.get(Channel::kU), (std::vector<double>{1, 2}));
  EXPECT_EQ(log.lines, (std::vector<int>{4, 5}));
}

TEST_F(LogImportTest, UnitsRowGivesTheUnits) {
  const Log log = Read(
      "t;u;x_p;p1;p2\n[ms];mV;mm;bar;(kPa)\n0;1000;50;30;4000\n"
      "1;1000;50,5;30;4000\n");
  EXPECT_EQ(log.units_line, 2);
  EXPECT_EQ(log.get(Channel::kT)[1], 1e-3);
  EXPECT_EQ(log.get(Channel::kU)[0], 1.0);
  EXPECT_EQ(log.get(Channel::kXp)[1], 50.5e-3);
  EXPECT_EQ(log.get(Channel::kP1)[0], 30e5);
  EXPECT_EQ(log.get(Channel::kP2)[0], 4000e3);
  EXPECT_EQ(log.channel(Channel::kXp).unit.name, "mm");
}

TEST_F(LogImportTest, UnitsRowIsCheckedAgainstTheMapping) {
  const std::string text = "t,u,x_p,p1,p2\ns,V,mm,bar,bar\n0,1,50,30,40\n";
  EXPECT_EQ(Read(text, Mapped({"x_p=:mm"})).get(Channel::kXp)[0], 0.05);
  EXPECT_EQ(Error(text, Mapped({"x_p=:m"})),
            path_ +
                ":2: column 'x_p': the units row gives 'mm' but 'x_p=:m' "
                "says 'm'; correct the mapping or drop its unit");
  EXPECT_EQ(Error("t,u,x_p,p1,p2\ns,V,bar,bar,bar\n0,1,50,30,40\n"),
            path_ +
                ":2: column 'x_p': the units row gives 'bar', which is not a "
                "length unit (known length units: m, cm, mm, um, \u00b5m, "
                "in); give one with --column x_p=x_p:UNIT");
}

TEST_F(LogImportTest, TimestampsAreRebasedExactly) {
  LogReadOptions o;
  o.required_channels = {Channel::kT, Channel::kU};
  const Log log = Read(
      "t,u\n2026-12-01 10:00:00.001,1\n2026-12-01 10:00:00.002,2\n"
      "2026-12-01 10:00:01.001,3\n",
      o);
  EXPECT_TRUE(log.time_rebased);
  EXPECT_EQ(log.time_origin, "2026-12-01 10:00:00.001");
  EXPECT_EQ(log.get(Channel::kT), (std::vector<double>{0, 0.001, 1.0}));
  const Log iso = Read(
      "t,u\n2026-12-31T23:59:59.5Z,1\n2027-01-01T00:00:00.25Z,2\n"
      "2027-01-01T01:00:00.375+01:00,3\n",
      o);
  EXPECT_EQ(iso.get(Channel::kT), (std::vector<double>{0, 0.75, 0.875}));
}

TEST_F(LogImportTest, EpochSecondsKeepTheirPrecision) {
  LogReadOptions o;
  o.required_channels = {Channel::kT, Channel::kU};
  const Log log = Read(
      "t,u\n1765000000.000100,1\n1765000000.000200,2\n1765000001.000100,3\n",
      o);
  EXPECT_TRUE(log.time_rebased);
  // As a double, 1765000000.0002 - 1765000000.0001 is 1.0001e-4 off by
  // 2.4e-8; split into parts it is the decimal difference.
  EXPECT_EQ(log.get(Channel::kT)[1], 0.0002 - 0.0001);
  EXPECT_EQ(log.get(Channel::kT)[2], 1.0);
  o.columns = ColumnMap::Parse(std::vector<std::string>{"t=:ms"});
  const Log ms = Read("t,u\n1765000000100,1\n1765000000101,2\n", o);
  EXPECT_EQ(ms.get(Channel::kT)[1], 1e-3);
  // A small time is kept as written.
  LogReadOptions plain;
  plain.required_channels = {Channel::kT, Channel::kU};
  EXPECT_EQ(Read("t,u\n5,1\n6,2\n", plain).get(Channel::kT)[0], 5.0);
}

TEST_F(LogImportTest, ImperialAndAbsoluteUnits) {
  const Log log =
      Read("t,u,x_p,p1,p2,force\n0,1,2,1.01325,100,3\n",
           Mapped({"x_p=:in", "p1=:bar(a)", "p2=:psi", "force=:lbf"}));
  EXPECT_DOUBLE_EQ(log.get(Channel::kXp)[0], 0.0508);
  EXPECT_NEAR(log.get(Channel::kP1)[0], 0.0, 1e-9);  // one atmosphere
  EXPECT_NEAR(log.get(Channel::kP2)[0], 689475.729, 1e-3);
  EXPECT_NEAR(log.get(Channel::kForce)[0], 13.3446648, 1e-6);
  const Log kilo = Read("t,u,x_p,p1,p2,force\n0,1,2,3,4,1.5\n",
                        Mapped({"p1=:kPa", "p2=:bar(g)", "force=:kN"}));
  EXPECT_EQ(kilo.get(Channel::kP1)[0], 3e3);
  EXPECT_EQ(kilo.get(Channel::kP2)[0], 4e5);
  EXPECT_EQ(kilo.get(Channel::kForce)[0], 1500);
}

TEST_F(LogImportTest, PercentAndMilliampereWithTheirRanges) {
  const Log log = Read("t,I,pos,p1,p2\n0,4,50,3,4\n1,12,25,3,4\n2,20,0,3,4\n",
                       Mapped({"u=I:mA:min=4,max=20,full_scale=10",
                               "x_p=pos:%:full_scale=0.2"}));
  EXPECT_EQ(log.get(Channel::kU), (std::vector<double>{-10, 0, 10}));
  EXPECT_EQ(log.get(Channel::kXp), (std::vector<double>{0.1, 0.05, 0}));
  EXPECT_EQ(MapError("x_p=pos:%"),
            "column mapping 'x_p=pos:%': unit '%' needs full_scale=Z, the "
            "channel's value at 100 % in SI units, e.g. "
            "x_p=pos:%:full_scale=0.2");
  EXPECT_EQ(MapError("u=I:mA:full_scale=10"),
            "column mapping 'u=I:mA:full_scale=10': unit 'mA' needs "
            "min=A,max=B with A < B, the current range in mA, e.g. "
            "u=I:mA:min=4,max=20,full_scale=10");
}

TEST_F(LogImportTest, OffsetAndScaleCorrectASensor) {
  const Log log = Read("t,u,pos,p1,p2\n0,1,50,3,4\n",
                       Mapped({"x_p=pos:mm:offset=-2,scale=0.5"}));
  EXPECT_EQ(log.get(Channel::kXp)[0], 23e-3);  // (50 * 0.5 - 2) mm
  EXPECT_EQ(MapError("x_p=pos:mm:gain=2"),
            "column mapping 'x_p=pos:mm:gain=2': unknown modifier 'gain' "
            "(known: offset, scale, full_scale, min, max)");
}

TEST_F(LogImportTest, WindowAndExclusions) {
  LogReadOptions o;
  o.required_channels = {Channel::kT, Channel::kU};
  o.window_start = 1;
  o.window_end = 5;
  o.exclude = {{2, 3}};
  const Log log = Read("t,u\n0,0\n1,1\n2,2\n3,3\n4,4\n5,5\n6,6\n", o);
  EXPECT_EQ(log.get(Channel::kT), (std::vector<double>{1, 4, 5}));
  EXPECT_EQ(log.num_outside, 4);
}

TEST_F(LogImportTest, MissingValuesRefusedOrSkippedAndCounted) {
  const std::string text = "t,u,x_p,p1,p2\n0,1,2,3,4\n1,,2,3,4\n2,1,2,3,4\n";
  EXPECT_EQ(Error(text), path_ +
                             ":3: column 'u': empty value (--drop-missing "
                             "would skip the row)");
  LogReadOptions o;
  o.drop_missing = true;
  const Log log = Read(text, o);
  EXPECT_EQ(log.num_rows, 2);
  EXPECT_EQ(log.num_dropped, 1);
}

TEST_F(LogImportTest, AnOptionalChannelMappedToAMissingColumnIsAnError) {
  EXPECT_EQ(
      Error("t,u,x_p,p1,p2,F_N\n0,1,2,3,4,5\n", Mapped({"force=Force_N:N"})),
      path_ +
          ":1: column 'Force_N': mapped to channel 'force' (external "
          "load force) by --column 'force=Force_N:N' but not in the "
          "header. Found columns: 't', 'u', 'x_p', 'p1', 'p2', 'F_N'. "
          "Map another column with --column force=NAME[:UNIT].");
}

TEST_F(LogImportTest, ADifferentialPressureAloneIsRefusedWithAdvice) {
  const std::string advice =
      " reads like a differential pressure p1 - p2, which the model cannot "
      "use: it integrates each chamber's pressure (docs/model.md section "
      "2), and p1 - p2 does not give them. Log the cap-side and the "
      "rod-side pressure and map them with --column p1=COLUMN:UNIT "
      "--column p2=COLUMN:UNIT.";
  // No "Did you mean 'dp'?": a differential pressure is no p1.
  EXPECT_EQ(Error("t,u,x_p,dp\n0,1,2,3\n"),
            path_ +
                ":1: column 'p1': required for channel 'p1' (cap-side "
                "pressure) but not in the header. Found columns: 't', 'u', "
                "'x_p', 'dp'. Column 'dp'" +
                advice + " Also missing: 'p2' (channel p2).");
  for (const char* name : {"delta_p", "dP [bar]", "p_diff", "Load pressure",
                           "p1-p2 (kPa)", "\xCE\x94p"}) {
    const std::string text = std::string("t,u,x_p,\"") + name + "\"\n0,1,2,3\n";
    EXPECT_NE(Error(text).find(advice), std::string::npos) << name;
  }
  // A pressure that is not a difference gets the usual hint.
  EXPECT_EQ(Error("t,u,x_p,pA,p2\n0,1,2,3,4\n").find(advice),
            std::string::npos);
}

}  // namespace
}  // namespace hsd
