#include "hsd/model/log.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_util.h"

namespace hsd {
namespace {

using testing::TempDir;
using testing::WriteFile;

constexpr const char* kSiHeader = "t,u,x_p,p1,p2\n";
// How a column mapping error ends.
const std::string kMapForm =
    "(expected CHANNEL=COLUMN[:UNIT] or CHANNEL=:UNIT, e.g. x_p=pos:mm)";
constexpr const char* kKnownLength = "m, cm, mm, um, \u00b5m, in";

// The message of the std::invalid_argument f throws.
std::string ArgumentError(const std::function<void()>& f) {
  return testing::ThrownMessage(f);
}

void ExpectRelNear(const std::vector<double>& actual,
                   const std::vector<double>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t i = 0; i < actual.size(); ++i) {
    EXPECT_NEAR(actual[i], expected[i], 1e-12 * std::abs(expected[i]))
        << "at row " << i;
  }
}

ColumnMap Map(const std::vector<std::string>& mappings) {
  return ColumnMap::Parse(mappings);
}

// The message of the std::invalid_argument a single column mapping throws.
std::string MapError(const std::string& mapping) {
  return ArgumentError([&] { Map({mapping}); });
}

// Read options with the given column mappings.
LogReadOptions Mapped(const std::vector<std::string>& mappings) {
  LogReadOptions options;
  options.columns = Map(mappings);
  return options;
}

// ---------------------------------------------------------------- channels

TEST(LogChannelTest, TableHasNamesKindsAndDefaults) {
  ASSERT_EQ(ChannelTable().size(), static_cast<std::size_t>(kNumChannels));
  for (int i = 0; i < kNumChannels; ++i) {
    EXPECT_EQ(Index(ChannelTable()[i].id), i);
  }
  EXPECT_EQ(Spec(Channel::kXp).name, "x_p");
  EXPECT_EQ(Spec(Channel::kP2).kind, QuantityKind::kPressure);
  EXPECT_EQ(Spec(Channel::kVp).kind, QuantityKind::kVelocity);
  EXPECT_EQ(FindChannel("x_ref"), Channel::kXref);
  EXPECT_EQ(FindChannel("force"), Channel::kForce);
  EXPECT_EQ(FindChannel("X_P"), std::nullopt);

  const ColumnMap map;
  for (const ChannelSpec& s : ChannelTable()) {
    EXPECT_EQ(map.column(s.id), s.name);
    EXPECT_EQ(map.unit(s.id).name, SiUnit(s.kind).name);
    EXPECT_EQ(map.unit(s.id).to_si, 1.0);
    EXPECT_FALSE(map.unit_given(s.id));
    EXPECT_FALSE(map.column_given(s.id));
  }
}

// -------------------------------------------------------------- column map

TEST(LogColumnMapTest, ParsesColumnAndUnit) {
  const ColumnMap map =
      Map({"x_p=pos:mm", "p1=pA:bar", "t=time:ms", " p2 = pB : MPa "});
  EXPECT_EQ(map.column(Channel::kXp), "pos");
  EXPECT_EQ(map.unit(Channel::kXp).name, "mm");
  EXPECT_EQ(map.column(Channel::kP1), "pA");
  EXPECT_EQ(map.unit(Channel::kP1).to_si, 1e5);
  EXPECT_EQ(map.column(Channel::kT), "time");
  EXPECT_EQ(map.unit(Channel::kT).to_si, 1e-3);
  EXPECT_EQ(map.column(Channel::kP2), "pB");
  EXPECT_EQ(map.unit(Channel::kP2).name, "MPa");
  EXPECT_TRUE(map.column_given(Channel::kXp));
  EXPECT_EQ(map.column(Channel::kU), "u");
  EXPECT_EQ(map.unit(Channel::kU).name, "V");
}

TEST(LogColumnMapTest, ColumnOnlyKeepsSiUnitAndUnitOnlyKeepsColumn) {
  const ColumnMap map = Map({"u=Coil Voltage", "x_p=:mm", "x_s=:\u03bcm"});
  EXPECT_EQ(map.column(Channel::kU), "Coil Voltage");
  EXPECT_EQ(map.unit(Channel::kU).name, "V");
  EXPECT_EQ(map.column(Channel::kXp), "x_p");
  EXPECT_FALSE(map.column_given(Channel::kXp));
  EXPECT_EQ(map.unit(Channel::kXp).name, "mm");
  EXPECT_EQ(map.unit(Channel::kXs).to_si, 1e-6);
}

TEST(LogColumnMapTest, LastColonSplitsOffTheUnit) {
  const ColumnMap map = Map({"x_p=pos:raw:mm", "force=F=load:kN"});
  EXPECT_EQ(map.column(Channel::kXp), "pos:raw");
  EXPECT_EQ(map.column(Channel::kForce), "F=load");
  EXPECT_EQ(map.unit(Channel::kForce).to_si, 1e3);
}

TEST(LogColumnMapTest, MissingEquals) {
  EXPECT_EQ(MapError("x_p"), "column mapping 'x_p': no '=' " + kMapForm);
}

TEST(LogColumnMapTest, NoChannel) {
  EXPECT_EQ(MapError("=pos:mm"),
            "column mapping '=pos:mm': no channel before '=' " + kMapForm);
}

TEST(LogColumnMapTest, UnknownChannelSuggestsTheClosest) {
  EXPECT_EQ(MapError("xp=pos:mm"),
            "column mapping 'xp=pos:mm': unknown channel 'xp' (did you mean "
            "'x_p'?); known channels: t, u, x_p, p1, p2, x_s, v_p, x_ref, "
            "force, p_s");
  EXPECT_EQ(MapError("P1=pA"),
            "column mapping 'P1=pA': unknown channel 'P1' (did you mean "
            "'p1'?); known channels: t, u, x_p, p1, p2, x_s, v_p, x_ref, "
            "force, p_s");
  EXPECT_EQ(MapError("pressure=pA"),
            "column mapping 'pressure=pA': unknown channel 'pressure'; known "
            "channels: t, u, x_p, p1, p2, x_s, v_p, x_ref, force, p_s");
}

TEST(LogColumnMapTest, EmptyColumn) {
  EXPECT_EQ(MapError("x_p="),
            "column mapping 'x_p=': empty column name " + kMapForm);
  EXPECT_EQ(MapError("x_p=  "),
            "column mapping 'x_p=  ': empty column name " + kMapForm);
}

TEST(LogColumnMapTest, EmptyUnit) {
  EXPECT_EQ(MapError("x_p=pos:"),
            "column mapping 'x_p=pos:': empty unit after ':' " + kMapForm);
}

TEST(LogColumnMapTest, UnitOfTheWrongKind) {
  EXPECT_EQ(MapError("x_p=pos:bar"),
            std::string("column mapping 'x_p=pos:bar': unit 'bar' is a "
                        "pressure unit, but channel 'x_p' is a length (known "
                        "length units: ") +
                kKnownLength + ")");
  EXPECT_EQ(MapError("t=:mm"),
            "column mapping 't=:mm': unit 'mm' is a length unit, but channel "
            "'t' is a time (known time units: s, ms, us, \u00b5s)");
}

TEST(LogColumnMapTest, UnknownUnitListsTheChannelsUnits) {
  EXPECT_EQ(MapError("x_p=pos:inch"),
            std::string("column mapping 'x_p=pos:inch': unknown length unit "
                        "'inch' (known: ") +
                kKnownLength + ")");
  EXPECT_EQ(MapError("p1=pA:mpa"),
            "column mapping 'p1=pA:mpa': unknown pressure unit 'mpa' (known: "
            "Pa, kPa, bar, MPa, psi, bar(g), bar(a), psi(g), psi(a))");
}

TEST(LogColumnMapTest, ChannelMappedTwice) {
  EXPECT_EQ(ArgumentError([] {
              Map({"x_p=pos:mm", "x_p=:m"});
            }),
            "column mapping 'x_p=:m': channel 'x_p' is already mapped by "
            "'x_p=pos:mm'");
}

TEST(LogColumnMapTest, ColumnMappedToTwoChannels) {
  EXPECT_EQ(ArgumentError([] {
              Map({"x_p=pos", "x_ref=pos:mm"});
            }),
            "column mapping 'x_ref=pos:mm': column 'pos' is already mapped to "
            "channel 'x_p' by 'x_p=pos'");
}

TEST(LogColumnMapTest, ExplicitMappingShadowsADefaultColumn) {
  const ColumnMap map = Map({"x_p=x_s"});
  EXPECT_EQ(map.ShadowedBy(Channel::kXs), Channel::kXp);
  EXPECT_EQ(map.ShadowedBy(Channel::kXp), std::nullopt);
  EXPECT_EQ(map.ShadowedBy(Channel::kU), std::nullopt);
  // Swapping two columns is fine: both are explicit.
  const ColumnMap swapped = Map({"x_p=x_ref", "x_ref=x_p"});
  EXPECT_EQ(swapped.ShadowedBy(Channel::kXp), std::nullopt);
  EXPECT_EQ(swapped.ShadowedBy(Channel::kXref), std::nullopt);
}

// ----------------------------------------------------------------- options

TEST(LogReadOptionsTest, DefaultsAreValid) {
  const LogReadOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  EXPECT_EQ(options.separator, 0);
  EXPECT_FALSE(options.drop_missing);
  EXPECT_EQ(options.required_channels,
            (std::vector<Channel>{Channel::kT, Channel::kU, Channel::kXp,
                                  Channel::kP1, Channel::kP2}));
}

TEST(LogReadOptionsTest, RejectsOtherSeparators) {
  LogReadOptions options;
  std::string error;
  options.separator = ' ';
  EXPECT_TRUE(options.IsValid(&error));
  options.separator = '|';
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "separator must be ',', ';', tab, space or 0 (detect), not '|'");
  EXPECT_EQ(ArgumentError([&] { ReadLog("unused.csv", options); }),
            "log reader options: separator must be ',', ';', tab, space or "
            "0 (detect), not '|'");
}

// ----------------------------------------------------------------- reading

class LogReadTest : public ::testing::Test {
 protected:
  const std::string& Write(const std::string& content) {
    WriteFile(path_, content);
    return path_;
  }

  // The message of the LogError that reading content throws.
  std::string ReadError(const std::string& content,
                        const LogReadOptions& options = {}) {
    Write(content);
    return ErrorOfPath(path_, options);
  }

  // The same for rows under the SI header kSiHeader.
  std::string SiReadError(const std::string& rows,
                          const LogReadOptions& options = {}) {
    return ReadError(kSiHeader + rows, options);
  }

  static std::string ErrorOfPath(const std::string& path,
                                 const LogReadOptions& options = {}) {
    try {
      ReadLog(path, options);
    } catch (const LogError& e) {
      return e.what();
    }
    return "(no LogError)";
  }

  TempDir dir_;
  // Fixed up front: the expected messages are built from it, maybe before
  // the file is written.
  const std::string path_ = dir_.File("log.csv");
};

TEST_F(LogReadTest, ReadsDefaultSiLog) {
  const Log log =
      ReadLog(Write(std::string(kSiHeader) + "0,1.5,0.01,8e6,4e6\n"
                                             "0.001,-2,0.0105,7.5e6,4.25e6\n"
                                             "0.002,10,0.011,1e-3,0\n"));
  EXPECT_EQ(log.path, path_);
  EXPECT_EQ(log.separator, ',');
  EXPECT_EQ(log.header_line, 1);
  EXPECT_EQ(log.num_rows, 3);
  EXPECT_EQ(log.num_dropped, 0);
  EXPECT_EQ(log.lines, (std::vector<int>{2, 3, 4}));
  EXPECT_EQ(log.get(Channel::kT), (std::vector<double>{0, 0.001, 0.002}));
  EXPECT_EQ(log.get(Channel::kU), (std::vector<double>{1.5, -2, 10}));
  EXPECT_EQ(log.get(Channel::kXp), (std::vector<double>{0.01, 0.0105, 0.011}));
  EXPECT_EQ(log.get(Channel::kP1), (std::vector<double>{8e6, 7.5e6, 1e-3}));
  EXPECT_EQ(log.get(Channel::kP2), (std::vector<double>{4e6, 4.25e6, 0}));
  for (Channel c :
       {Channel::kT, Channel::kU, Channel::kXp, Channel::kP1, Channel::kP2}) {
    EXPECT_TRUE(log.has(c));
    EXPECT_EQ(log.channel(c).column, Spec(c).name);
    EXPECT_EQ(log.channel(c).unit.name, SiUnit(Spec(c).kind).name);
  }
  for (Channel c :
       {Channel::kXs, Channel::kVp, Channel::kXref, Channel::kForce}) {
    EXPECT_FALSE(log.has(c));
  }
}

TEST_F(LogReadTest, GetOfAnAbsentChannelThrows) {
  const Log log = ReadLog(Write(std::string(kSiHeader) + "0,1,2,3,4\n"));
  try {
    log.get(Channel::kXs);
    ADD_FAILURE() << "no exception";
  } catch (const std::out_of_range& e) {
    EXPECT_EQ(std::string(e.what()),
              "channel 'x_s' is not in log '" + path_ + "'");
  }
}

TEST_F(LogReadTest, ReadsRigLogWithUnitsCommentsAndCustomNames) {
  Write(
      "# Rig 3, test bench HSD-40\n"
      "# units: time ms, position mm, pressures bar, force kN\n"
      "time,\"Coil Voltage\",pos,pA,pB,\"Force [kN]\",note\n"
      "0,0.5,12.5,80.5,40.25,1.5,start\n"
      "# valve switched\n"
      "1.5,-2.25,12.75,81,39.5,-0.5,\n"
      "\n"
      "3,10,100,250,0.125,0,\"end, ok\"\n");
  LogReadOptions options;
  options.columns = Map({"t=time:ms", "u=Coil Voltage", "x_p=pos:mm",
                         "p1=pA:bar", "p2=pB:bar", "force=Force [kN]:kN"});
  const Log log = ReadLog(path_, options);
  EXPECT_EQ(log.header_line, 3);
  EXPECT_EQ(log.num_rows, 3);
  EXPECT_EQ(log.lines, (std::vector<int>{4, 6, 8}));
  ExpectRelNear(log.get(Channel::kT), {0, 1.5e-3, 3e-3});
  ExpectRelNear(log.get(Channel::kU), {0.5, -2.25, 10});
  ExpectRelNear(log.get(Channel::kXp), {12.5e-3, 12.75e-3, 0.1});
  ExpectRelNear(log.get(Channel::kP1), {80.5e5, 81e5, 250e5});
  ExpectRelNear(log.get(Channel::kP2), {40.25e5, 39.5e5, 0.125e5});
  ExpectRelNear(log.get(Channel::kForce), {1.5e3, -0.5e3, 0});
  EXPECT_EQ(log.channel(Channel::kXp).column, "pos");
  EXPECT_EQ(log.channel(Channel::kXp).unit.name, "mm");
  EXPECT_EQ(log.channel(Channel::kForce).column, "Force [kN]");
  EXPECT_EQ(log.channel(Channel::kT).unit.name, "ms");
  EXPECT_FALSE(log.has(Channel::kXs));
}

TEST_F(LogReadTest, ReadsOptionalChannelsWhenPresent) {
  const Log log =
      ReadLog(Write("t,u,x_p,p1,p2,x_s,v_p,x_ref\n0,1,2,3,4,5e-4,0.25,0.1\n"));
  EXPECT_TRUE(log.has(Channel::kXs));
  EXPECT_TRUE(log.has(Channel::kVp));
  EXPECT_TRUE(log.has(Channel::kXref));
  EXPECT_FALSE(log.has(Channel::kForce));
  EXPECT_EQ(log.get(Channel::kXs), std::vector<double>{5e-4});
  EXPECT_EQ(log.get(Channel::kVp), std::vector<double>{0.25});
}

TEST_F(LogReadTest, DetectsSemicolonWithDecimalComma) {
  const Log log = ReadLog(Write(
      "t;u;x_p;p1;p2\n0;1,5;0,01;8e6;4e6\n0,001;-2;0.0105;7,5e6;+4.25e6\n"));
  EXPECT_EQ(log.separator, ';');
  EXPECT_EQ(log.get(Channel::kT), (std::vector<double>{0, 0.001}));
  EXPECT_EQ(log.get(Channel::kU), (std::vector<double>{1.5, -2}));
  EXPECT_EQ(log.get(Channel::kXp), (std::vector<double>{0.01, 0.0105}));
  EXPECT_EQ(log.get(Channel::kP1), (std::vector<double>{8e6, 7.5e6}));
  EXPECT_EQ(log.get(Channel::kP2), (std::vector<double>{4e6, 4.25e6}));
}

TEST_F(LogReadTest, DetectsTab) {
  LogReadOptions options;
  options.required_channels = {Channel::kT, Channel::kU};
  const Log log = ReadLog(
      Write(
          "t\tu\tx_p\tp1\t\"p 2\"\n0\t1\t2\t3\t4\n0.5\t 1.5 \t2.5\t3.5\t4.5\n"),
      options);
  EXPECT_EQ(log.separator, '\t');
  EXPECT_FALSE(log.has(Channel::kP2));
  EXPECT_EQ(log.get(Channel::kU), (std::vector<double>{1, 1.5}));
}

TEST_F(LogReadTest, TabDetectionTolerantOfCommasInQuotedNames) {
  LogReadOptions options;
  options.columns = Map({"p2=\"p2, rod\""});
  // The quotes are not part of the mapped name: fccp unquotes header fields.
  EXPECT_EQ(ReadError("t\tu\tx_p\tp1\t\"p2, rod\"\n0\t1\t2\t3\t4\n", options),
            path_ +
                ":1: column '\"p2, rod\"': required for channel 'p2' "
                "(rod-side pressure) but not in the header. Did you mean "
                "'p2, rod'? Found columns: "
                "'t', 'u', 'x_p', 'p1', 'p2, rod'. Map another column with "
                "--column p2=NAME[:UNIT].");
  options.columns = Map({"p2=p2, rod"});
  const Log log =
      ReadLog(Write("t\tu\tx_p\tp1\t\"p2, rod\"\n0\t1\t2\t3\t4\n"), options);
  EXPECT_EQ(log.separator, '\t');
  EXPECT_EQ(log.get(Channel::kP2), std::vector<double>{4});
}

TEST_F(LogReadTest, ExplicitSeparatorOverridesDetection) {
  LogReadOptions options;
  options.separator = ';';
  options.columns = Map({"x_p=x,p"});
  const Log log = ReadLog(Write("t;u;x,p;p1;p2\n0;1;2;3;4\n"), options);
  EXPECT_EQ(log.separator, ';');
  EXPECT_EQ(log.get(Channel::kXp), std::vector<double>{2});
}

TEST_F(LogReadTest, RequiresOnlyWhatTheCallerAsksFor) {
  LogReadOptions options;
  options.required_channels = {Channel::kU};  // t is implied
  const Log log = ReadLog(Write("t,u\n0,1\n1,2\n"), options);
  EXPECT_TRUE(log.has(Channel::kT));
  EXPECT_TRUE(log.has(Channel::kU));
  EXPECT_FALSE(log.has(Channel::kXp));
  EXPECT_EQ(log.num_rows, 2);
}

TEST_F(LogReadTest, HandlesByteOrderMarkAndCrLf) {
  const Log log =
      ReadLog(Write("\xEF\xBB\xBFt,u,x_p,p1,p2\r\n0,1,2,3,4\r\n1,1,2,3,4\r\n"));
  EXPECT_EQ(log.num_rows, 2);
  EXPECT_EQ(log.get(Channel::kP2), (std::vector<double>{4, 4}));
}

TEST_F(LogReadTest, MappedColumnTakesADefaultColumnFromItsChannel) {
  LogReadOptions options;
  options.columns = Map({"x_p=x_s:mm"});
  const Log log = ReadLog(Write("t,u,x_s,p1,p2\n0,1,2,3,4\n"), options);
  EXPECT_EQ(log.get(Channel::kXp), std::vector<double>{2e-3});
  EXPECT_FALSE(log.has(Channel::kXs));
}

TEST_F(LogReadTest, ToleratesMegabyteLines) {
  const std::string big(1 << 20, 'x');
  // A 1 MB column name nobody reads, with 1 MB values.
  const Log log = ReadLog(
      Write(std::string("t,u,x_p,p1,p2,") + big + "\n0,1,2,3,4," + big + "\n"));
  EXPECT_EQ(log.num_rows, 1);
  // A 1 MB value in a channel is reported, shortened.
  EXPECT_EQ(SiReadError("0," + big + ",2,3,4\n"),
            path_ +
                ":2: column 'u': value 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx...' "
                "(1048576 characters) is not a number");
  // A 1 MB line of fields.
  std::string many = "0";
  while (many.size() < (1u << 20)) many += ",1";
  EXPECT_EQ(SiReadError(many + "\n"),
            path_ + ":2: too many fields: the header on line 1 has 5 columns");
}

// ------------------------------------------------------------------ errors

TEST_F(LogReadTest, MissingFile) {
  const std::string path = dir_.File("none.csv");
  EXPECT_EQ(ErrorOfPath(path),
            path + ": cannot open: No such file or directory");
}

TEST_F(LogReadTest, Directory) {
  EXPECT_EQ(ErrorOfPath(dir_.path().string()),
            dir_.path().string() + ": is a directory, not a log file");
}

TEST_F(LogReadTest, PathThroughAFile) {
  Write(std::string(kSiHeader) + "0,1,2,3,4\n");
  EXPECT_EQ(ErrorOfPath(path_ + "/log.csv"),
            path_ + "/log.csv: cannot open: Not a directory");
}

TEST_F(LogReadTest, UnreadableFile) {
  if (geteuid() == 0) GTEST_SKIP() << "root reads any file";
  Write(std::string(kSiHeader) + "0,1,2,3,4\n");
  ASSERT_EQ(chmod(path_.c_str(), 0), 0);
  EXPECT_EQ(ErrorOfPath(path_), path_ + ": cannot open: Permission denied");
}

TEST_F(LogReadTest, EmptyFile) {
  EXPECT_EQ(ReadError(""),
            path_ +
                ": empty file (expected a header line with the column names, "
                "then one row per sample)");
}

TEST_F(LogReadTest, OnlyComments) {
  EXPECT_EQ(ReadError("# rig 3\n\n# nothing logged\n"),
            path_ +
                ": no header line: the file holds only comments and blank "
                "lines");
}

TEST_F(LogReadTest, HeaderOnly) {
  EXPECT_EQ(ReadError(std::string("# rig 3\n") + kSiHeader + "# end\n\n"),
            path_ + ":2: the header is not followed by any data rows");
}

TEST_F(LogReadTest, MissingRequiredColumnSuggestsAndExplainsMapping) {
  EXPECT_EQ(
      ReadError("# rig 3\ntime,u,xp,p1,p2\n0,1,2,3,4\n", Mapped({"t=time:ms"})),
      path_ +
          ":2: column 'x_p': required for channel 'x_p' (piston position) "
          "but not in the header. Did you mean 'xp'? Found columns: 'time', "
          "'u', 'xp', 'p1', 'p2'. Map another column with --column "
          "x_p=NAME[:UNIT].");
}

TEST_F(LogReadTest, MissingColumnsAreAllNamed) {
  EXPECT_EQ(
      ReadError("t,u,\"x_p [mm]\",p_A,p2x\n0,1,2,3,4\n", Mapped({"p1=pA:bar"})),
      path_ +
          ":1: column 'x_p': required for channel 'x_p' (piston "
          "position) but not in the header. Did you mean 'x_p [mm]'? "
          "Found columns: 't', 'u', 'x_p [mm]', 'p_A', 'p2x'. Map "
          "another column with --column x_p=NAME[:UNIT]. Also missing: "
          "'pA' (channel p1), 'p2' (channel p2).");
}

TEST_F(LogReadTest, MissingColumnOfAShadowedChannel) {
  EXPECT_EQ(SiReadError("0,1,2,3,4\n", Mapped({"x_ref=x_p"})),
            path_ +
                ":1: column 'x_p': required for channel 'x_p' (piston "
                "position) but not in the header (column 'x_p' is mapped to "
                "channel 'x_ref'). Found columns: 't', 'u', 'x_p', 'p1', "
                "'p2'. Map another column with --column x_p=NAME[:UNIT].");
}

TEST_F(LogReadTest, HeaderThatLooksLikeData) {
  EXPECT_EQ(ReadError("# t,u,x_p,p1,p2\n0,1,2,3,4\n1,1,2,3,4\n"),
            path_ +
                ":2: column 't': required for channel 't' (time) but not in "
                "the header. Found columns: '0', '1', '2', '3', '4'. Line 2 "
                "looks like data: the file needs a header line with the "
                "column names. Map another column with --column "
                "t=NAME[:UNIT]. Also missing: 'u' (channel u), 'x_p' "
                "(channel x_p), 'p1' (channel p1), 'p2' (channel p2).");
}

TEST_F(LogReadTest, SpaceSeparatedFileReadsItsColumns) {
  LogReadOptions options;
  options.required_channels = {Channel::kT};
  const Log log = ReadLog(Write("  t   u\n0 1\n 0.5\t\t2  \n"), options);
  EXPECT_EQ(log.separator, ' ');
  EXPECT_EQ(log.get(Channel::kU), (std::vector<double>{1, 2}));
  EXPECT_EQ(log.get(Channel::kT), (std::vector<double>{0, 0.5}));
}

TEST_F(LogReadTest, DuplicatedColumn) {
  EXPECT_EQ(ReadError("t,u,x_p,p1,p2,u\n0,1,2,3,4,5\n"),
            path_ +
                ":1: column 'u': appears more than once in the header, so "
                "channel 'u' cannot tell which one to read");
}

TEST_F(LogReadTest, ValueNotANumber) {
  EXPECT_EQ(ReadError("# rig\nt,u,x_p,pA,p2\n0,1,2,3,4\n# ok\n"
                      "1,1,2,abc,4\n",
                      Mapped({"p1=pA:bar"})),
            path_ + ":5: column 'pA': value 'abc' is not a number");
  EXPECT_EQ(SiReadError("0,1,2,3,4x\n"),
            path_ + ":2: column 'p2': value '4x' is not a number");
  EXPECT_EQ(SiReadError("0,1,2,0x10,4\n"),
            path_ + ":2: column 'p1': value '0x10' is not a number");
  EXPECT_EQ(SiReadError("0,1,2,1,5,4\n"),
            path_ + ":2: too many fields: the header on line 1 has 5 columns");
}

TEST_F(LogReadTest, DecimalCommaIsNotANumberWithCommaSeparator) {
  EXPECT_EQ(SiReadError("0,1,2,\"1,5\",4\n"),
            path_ + ":2: column 'p1': value '1,5' is not a number");
}

TEST_F(LogReadTest, NonFiniteValue) {
  EXPECT_EQ(SiReadError("0,1,2,3,4\n1,1,nan,3,4\n"),
            path_ +
                ":3: column 'x_p': value 'nan' is not a finite number "
                "(--drop-missing would skip the row)");
  EXPECT_EQ(SiReadError("0,-inf,2,3,4\n"),
            path_ +
                ":2: column 'u': value '-inf' is not a finite number "
                "(--drop-missing would skip the row)");
  EXPECT_EQ(SiReadError("0,1,2,3,1e999\n"),
            path_ +
                ":2: column 'p2': value '1e999' is out of the range of a "
                "double");
}

TEST_F(LogReadTest, EmptyValue) {
  EXPECT_EQ(SiReadError("0,1,2,3,4\n1, ,2,3,4\n"),
            path_ +
                ":3: column 'u': empty value (--drop-missing would skip "
                "the row)");
}

TEST_F(LogReadTest, EmptyValueOfAnOptionalChannel) {
  EXPECT_EQ(ReadError("t,u,x_p,p1,p2,force\n0,1,2,3,4,\n"),
            path_ +
                ":2: column 'force': empty value (--drop-missing would skip "
                "the row)");
}

TEST_F(LogReadTest, TimeNotStrictlyIncreasing) {
  EXPECT_EQ(
      ReadError(
          "time,u,x_p,p1,p2\n0,1,2,3,4\n# gap\n1.5,1,2,3,4\n1.5,1,2,3,4\n",
          Mapped({"t=time:ms"})),
      path_ +
          ":5: column 'time': time '1.5' is not after time '1.5' on line 4; "
          "the time must increase strictly");
  EXPECT_EQ(SiReadError("1,1,2,3,4\n0.5,1,2,3,4\n"),
            path_ +
                ":3: column 't': time '0.5' is not after time '1' on line 2; "
                "the time must increase strictly");
}

TEST_F(LogReadTest, TooFewFields) {
  EXPECT_EQ(SiReadError("0,1,2,3,4\n# x\n1,1,2\n"),
            path_ + ":4: too few fields: the header on line 1 has 5 columns");
}

TEST_F(LogReadTest, TooManyFields) {
  EXPECT_EQ(SiReadError("0,1,2,3,4,\n"),
            path_ + ":2: too many fields: the header on line 1 has 5 columns");
}

TEST_F(LogReadTest, UnclosedQuote) {
  EXPECT_EQ(SiReadError("0,\"1,2,3,4\n"),
            path_ + ":2: a quoted field is not closed (missing '\"')");
  EXPECT_EQ(ReadError("# rig\nt,\"u,x_p,p1,p2\n0,1,2,3,4\n"),
            path_ + ":2: a quoted column name is not closed (missing '\"')");
}

TEST_F(LogReadTest, BinaryFile) {
  EXPECT_EQ(SiReadError("0,1,2,3,4\n" + std::string("\x7f"
                                                    "ELF\0\1\2",
                                                    7)),
            path_ +
                ":3: not a text file (byte 0x7f at offset 24); a log must be "
                "CSV text");
  EXPECT_EQ(SiReadError("0,1," + std::string("2\0", 2) + ",3,4\n"),
            path_ +
                ":2: not a text file (byte 0x00 at offset 19); a log must be "
                "CSV text");
}

TEST_F(LogReadTest, LineBeyondTheParsersLimit) {
  const std::string huge(1 << 24, '1');
  EXPECT_EQ(SiReadError("0,1,2,3,4\n0," + huge + "\n"),
            path_ + ":3: line longer than 16777215 bytes");
}

// ------------------------------------------------------------- drop_missing

TEST_F(LogReadTest, DropMissingCountsDroppedRows) {
  LogReadOptions options;
  options.drop_missing = true;
  const Log log = ReadLog(Write("t,u,x_p,p1,p2,x_s\n"
                                "0,1,0.1,1e6,2e6,0.001\n"
                                "0.1,,0.1,1e6,2e6,0.001\n"
                                "0.2,1,NaN,1e6,2e6,0.001\n"
                                ",1,0.1,1e6,2e6,0.001\n"
                                "0.3,1,0.1,inf,2e6,\n"
                                "0.4,1,0.2,1e6,2e6,nan\n"
                                "0.5,2,0.3,1e6,2e6,0.002\n"),
                          options);
  EXPECT_EQ(log.num_rows, 3);
  EXPECT_EQ(log.num_dropped, 4);
  EXPECT_EQ(log.lines, (std::vector<int>{2, 7, 8}));
  EXPECT_EQ(log.get(Channel::kT), (std::vector<double>{0, 0.4, 0.5}));
  EXPECT_EQ(log.get(Channel::kXp), (std::vector<double>{0.1, 0.2, 0.3}));
  // Not required: a gap in x_s is kept as NaN.
  const std::vector<double>& xs = log.get(Channel::kXs);
  ASSERT_EQ(xs.size(), 3u);
  EXPECT_EQ(xs[0], 0.001);
  EXPECT_TRUE(std::isnan(xs[1]));
  EXPECT_EQ(xs[2], 0.002);
}

TEST_F(LogReadTest, DropMissingKeepsRowsWithGapsInOptionalChannels) {
  LogReadOptions options;
  options.drop_missing = true;
  options.required_channels = {Channel::kT, Channel::kU};
  const Log log = ReadLog(
      Write(std::string(kSiHeader) + "0,1,,3,4\n1,2,2,nan,4\n"), options);
  EXPECT_EQ(log.num_rows, 2);
  EXPECT_EQ(log.num_dropped, 0);
  EXPECT_TRUE(std::isnan(log.get(Channel::kXp)[0]));
  EXPECT_TRUE(std::isnan(log.get(Channel::kP1)[1]));
}

TEST_F(LogReadTest, DropMissingStillRejectsGarbage) {
  LogReadOptions options;
  options.drop_missing = true;
  EXPECT_EQ(SiReadError("0,,2,3,4\n1,1,2,n/a,4\n", options),
            path_ + ":3: column 'p1': value 'n/a' is not a number");
}

TEST_F(LogReadTest, DropMissingOfEveryRow) {
  LogReadOptions options;
  options.drop_missing = true;
  EXPECT_EQ(SiReadError("0,,2,3,4\n1,1,2,nan,4\n", options),
            path_ +
                ": all 2 data rows lack a value in a required channel and were "
                "dropped (--drop-missing)");
}

TEST_F(LogReadTest, ErrorCarriesFileLineAndColumn) {
  Write(std::string(kSiHeader) + "0,1,2,3,x\n");
  try {
    ReadLog(path_);
    ADD_FAILURE() << "no exception";
  } catch (const LogError& e) {
    EXPECT_EQ(e.path(), path_);
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.column(), "p2");
    EXPECT_EQ(e.reason(), "value 'x' is not a number");
  }
}

}  // namespace
}  // namespace hsd
