// Sizes beyond what a log should be: the reader stops with a clear error
// at LogReadOptions::max_rows instead of allocating without bound.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "hsd/model/log.h"
#include "test_util.h"

namespace hsd {
namespace {

// Writes "t,u,x_p,p1,p2" and rows k,0,0.05,3e6,4e6 for k = 1..rows.
void WriteLongLog(const std::string& path, long rows) {
  FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("t,u,x_p,p1,p2\n", f);
  for (long k = 1; k <= rows; ++k) std::fprintf(f, "%ld,0,0.05,3e6,4e6\n", k);
  std::fclose(f);
}

TEST(Limits, TenMillionRowsStopAtMaxRows) {
  testing::TempDir dir;
  const std::string path = dir.File("huge.csv");
  WriteLongLog(path, 10'000'000);
  LogReadOptions options;  // max_rows = 5 million by default
  try {
    ReadLog(path, options);
    FAIL() << "a 10 million row log was read";
  } catch (const LogError& e) {
    // Row 5,000,001 is line 5,000,002 of the file (after the header).
    EXPECT_EQ(std::string(e.what()),
              path +
                  ":5000002: the log has more than 5000000 data rows "
                  "(max_rows); split it into shorter logs");
  }
}

TEST(Limits, MaxRowsIsAnOption) {
  testing::TempDir dir;
  const std::string path = dir.File("ten.csv");
  WriteLongLog(path, 10);
  LogReadOptions options;
  options.max_rows = 10;
  EXPECT_EQ(ReadLog(path, options).num_rows, 10);
  options.max_rows = 9;
  EXPECT_THROW(ReadLog(path, options), LogError);
  options.max_rows = 0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "max_rows must be at least 1, not 0");
}

}  // namespace
}  // namespace hsd
