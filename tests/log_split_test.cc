// The log reader on files it reads in two parts at once (64 KB and more):
// the same columns, counts, line numbers and messages as one sequential
// pass, including what only the whole file decides (the time increasing
// across the parts, max_rows, the first row's time form).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "hsd/model/log.h"
#include "test_util.h"

namespace hsd {
namespace {

using testing::TempDir;
using testing::WriteFile;

constexpr int kRows = 4000;  // about 110 KB of rows: read in two parts

// The text of row k (t = k ms, the other channels exact binary fractions,
// so that every value reads back exactly).
std::string Row(int k, const char* t_format = "%.3f") {
  char t[64];
  std::snprintf(t, sizeof t, t_format, k * 1e-3);
  char rest[96];
  std::snprintf(rest, sizeof rest, ",%.6f,%.4f,%d,%d\n", (k % 97) * 0.125,
                (k % 13) * 0.0625, 100000 + k, 200000 - k);
  return t + std::string(rest);
}

// The 1-based line at which the second reader starts: the first line start
// at or after the middle of the file (the reader's rule, log.cc).
int SecondPartLine(const std::string& text) {
  const std::size_t end = text.find('\n', text.size() / 2);
  return 1 + static_cast<int>(
                 std::count(text.begin(), text.begin() + end + 1, '\n'));
}

class LogSplitTest : public ::testing::Test {
 protected:
  // The rows [0, kRows) under the SI header, row k on line k + 2, with
  // rows[k] replaced by edit(k) where it returns a non-empty string.
  std::string Text(const std::function<std::string(int)>& edit = nullptr) {
    std::string text = "t,u,x_p,p1,p2\n";
    for (int k = 0; k < kRows; ++k) {
      const std::string e = edit ? edit(k) : "";
      text += e.empty() ? Row(k) : e;
    }
    return text;
  }
  const std::string& Write(const std::string& text) {
    WriteFile(path_, text);
    return path_;
  }
  std::string Error(const std::string& text, const LogReadOptions& o = {}) {
    try {
      ReadLog(Write(text), o);
    } catch (const LogError& e) {
      return e.what();
    }
    return "(no LogError)";
  }

  TempDir dir_;
  const std::string path_ = dir_.File("big.csv");
};

TEST_F(LogSplitTest, ReadsEveryRowExactlyAndInOrder) {
  const std::string text = Text();
  ASSERT_GT(text.size(), 1u << 16);
  const Log log = ReadLog(Write(text));
  ASSERT_EQ(log.num_rows, kRows);
  ASSERT_EQ(log.lines.size(), static_cast<std::size_t>(kRows));
  for (int k = 0; k < kRows; ++k) {
    ASSERT_EQ(log.lines[k], k + 2);
    const std::string row = Row(k);
    ASSERT_EQ(log.get(Channel::kT)[k], std::stod(row)) << "row " << k;
    ASSERT_EQ(log.get(Channel::kU)[k], (k % 97) * 0.125) << "row " << k;
    ASSERT_EQ(log.get(Channel::kXp)[k], (k % 13) * 0.0625) << "row " << k;
    ASSERT_EQ(log.get(Channel::kP1)[k], 100000 + k) << "row " << k;
    ASSERT_EQ(log.get(Channel::kP2)[k], 200000 - k) << "row " << k;
  }
}

TEST_F(LogSplitTest, CommentsAndCrLfKeepTheLineNumbers) {
  // A comment every 100 rows and CRLF line ends shift every later line.
  std::string text = "# rig A\r\nt,u,x_p,p1,p2\r\n";
  std::vector<int> lines;
  int line = 2;
  for (int k = 0; k < kRows; ++k) {
    if (k % 100 == 50) {
      text += "# note\r\n";
      ++line;
    }
    std::string row = Row(k);
    row.insert(row.size() - 1, "\r");
    text += row;
    lines.push_back(++line);
  }
  const Log log = ReadLog(Write(text));
  ASSERT_EQ(log.num_rows, kRows);
  EXPECT_EQ(log.lines, lines);
  EXPECT_EQ(log.get(Channel::kP2).back(), 200000 - (kRows - 1));
}

TEST_F(LogSplitTest, AFirstPartWithoutRowsLeavesThemAllToTheSecond) {
  std::string text = "t,u,x_p,p1,p2\n";
  for (int i = 0; i < 5000; ++i) text += "# calibration table row\n";
  for (int k = 0; k < 100; ++k) text += Row(k);
  const Log log = ReadLog(Write(text));
  ASSERT_EQ(log.num_rows, 100);
  EXPECT_EQ(log.lines.front(), 5002);
  EXPECT_EQ(log.get(Channel::kP1).back(), 100099);
}

TEST_F(LogSplitTest, ErrorInTheSecondPartNamesItsLine) {
  const int bad = SecondPartLine(Text()) + 7;
  EXPECT_EQ(Error(Text([&](int k) {
              return k + 2 == bad ? std::string("1,1,2,abc,4\n") : "";
            })),
            path_ + ":" + std::to_string(bad) +
                ": column 'p1': value 'abc' is not a number");
  EXPECT_EQ(Error(Text([&](int k) {
              return k + 2 == bad ? std::string("1,1,2\n") : "";
            })),
            path_ + ":" + std::to_string(bad) +
                ": too few fields: the header on line 1 has 5 columns");
}

TEST_F(LogSplitTest, TheFirstPartsErrorComesFirst) {
  const int second = SecondPartLine(Text());
  EXPECT_EQ(Error(Text([&](int k) {
              if (k + 2 == 10) return std::string("0.01,1,2,3,x\n");
              return k + 2 == second + 3 ? std::string("1,1,2,abc,4\n")
                                         : std::string();
            })),
            path_ + ":10: column 'p2': value 'x' is not a number");
}

TEST_F(LogSplitTest, TimeMustIncreaseAcrossTheParts) {
  const int second = SecondPartLine(Text());
  // The second part's first row repeats the first part's last time.
  const std::string last = Row(second - 3);
  const std::string last_time = last.substr(0, last.find(','));
  EXPECT_EQ(
      Error(
          Text([&](int k) { return k + 2 == second ? last : std::string(); })),
      path_ + ":" + std::to_string(second) + ": column 't': time '" +
          last_time + "' is not after time '" + last_time + "' on line " +
          std::to_string(second - 1) + "; the time must increase strictly");
}

TEST_F(LogSplitTest, MaxRowsCountsBothParts) {
  LogReadOptions options;
  options.max_rows = kRows - 10;
  EXPECT_EQ(Error(Text(), options),
            path_ + ":" + std::to_string(kRows - 10 + 2) +
                ": the log has more than " + std::to_string(kRows - 10) +
                " data rows (max_rows); split it into shorter logs");
}

TEST_F(LogSplitTest, DroppedAndOutsideRowsOfBothPartsAreCounted) {
  const int second = SecondPartLine(Text());
  // Rows 5 and one in the second part lack u.
  const auto gap = [&](int k) {
    if (k != 5 && k + 2 != second + 5) return std::string();
    std::string row = Row(k);
    const std::size_t a = row.find(','), b = row.find(',', a + 1);
    return row.erase(a + 1, b - a - 1);
  };
  LogReadOptions options;
  options.drop_missing = true;
  options.exclude = {{0.1, 0.2}, {3.5, 3.6}};
  const Log log = ReadLog(Write(Text(gap)), options);
  EXPECT_EQ(log.num_dropped, 2);
  // Rows at 0.100 ... 0.200 s and 3.500 ... 3.600 s: 101 each.
  EXPECT_EQ(log.num_outside, 202);
  EXPECT_EQ(log.num_rows, kRows - 2 - 202);
  EXPECT_EQ(log.lines.back(), kRows + 1);
}

TEST_F(LogSplitTest, EpochTimesOfTheSecondPartAreRebasedOnTheFirstRow) {
  // Whole seconds since 1970 and milliseconds, as a rig's clock writes.
  std::string text = "t,u,x_p,p1,p2\n";
  for (int k = 0; k < kRows; ++k) {
    const std::string row = Row(k);
    char t[32];
    std::snprintf(t, sizeof t, "%d.%03d", 1700000000 + k / 1000, k % 1000);
    text += t + row.substr(row.find(','));
  }
  const Log log = ReadLog(Write(text));
  ASSERT_EQ(log.num_rows, kRows);
  EXPECT_TRUE(log.time_rebased);
  EXPECT_EQ(log.time_origin, "1700000000.000");
  for (int k = 0; k < kRows; ++k) {
    ASSERT_NEAR(log.get(Channel::kT)[k], k * 1e-3, 1e-12) << "row " << k;
  }
}

}  // namespace
}  // namespace hsd
