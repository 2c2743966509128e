// CsvWriter writes every number byte for byte as printf's %.12g did, which
// the output files of simulate, compare and the closed loop keep.
#include "hsd/model/internal/csv_writer.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace hsd::internal {
namespace {

std::string Printf(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// Edge cases (zeros, non-finite values, the extremes, the switch between
// fixed and exponent notation at 1e-5 and 1e12, halfway cases of the 12th
// digit) and 20000 doubles with random bits, so every exponent occurs.
std::vector<double> Values() {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> v = {0.0,
                           -0.0,
                           kInf,
                           -kInf,
                           std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::min(),
                           std::numeric_limits<double>::denorm_min(),
                           1e-5,
                           9.99999999999e-6,
                           999999999999.0,
                           999999999999.5,
                           1e12,
                           0.1,
                           1.0 / 3,
                           2.5e-7,
                           123456789012.5,
                           0.0000123456789012345,
                           -7.5,
                           60.0};
  std::mt19937_64 rng(7);
  for (int i = 0; i < 20000; ++i) {
    double d = std::bit_cast<double>(rng());
    v.push_back(i % 2 == 0 ? d
                           : std::ldexp(static_cast<double>(rng() >> 11),
                                        static_cast<int>(rng() % 80) - 70));
  }
  return v;
}

TEST(CsvWriter, NumbersAreByteIdenticalToPrintfG) {
  for (const int precision : {6, 12, 17}) {
    const std::string format = "%." + std::to_string(precision) + "g";
    CsvWriter w(precision);
    std::string expected;
    int column = 0;
    for (const double v : Values()) {
      if (column > 0) expected += ",";
      expected += Printf(format.c_str(), v);
      w.Number(v);
      if (++column == 7) {
        expected += "\n";
        w.EndRow();
        column = 0;
      }
    }
    const std::string got = w.Take();
    ASSERT_EQ(got.size(), expected.size()) << "precision " << precision;
    EXPECT_TRUE(got == expected) << "precision " << precision;
  }
}

TEST(CsvWriter, RowsFieldsAndTake) {
  CsvWriter w;
  w.Text("a,b,c\n");
  w.Number(1.5);
  w.Field("nan");
  w.Number(-2e-9);
  w.EndRow();
  w.Number(3);
  w.EndRow();
  EXPECT_EQ(w.Take(), "a,b,c\n1.5,nan,-2e-09\n3\n");
  // Take leaves an empty writer whose next field starts a row.
  w.Number(4);
  EXPECT_EQ(w.Take(), "4");
}

}  // namespace
}  // namespace hsd::internal
