// CsvWriter writes every number in its shortest round-trip form: read back
// with std::from_chars (as ReadLog reads), each is the same double bit for
// bit, in no more characters than that form needs.
#include "hsd/model/internal/csv_writer.h"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace hsd::internal {
namespace {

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

// Splits text at ',' and '\n'.
std::vector<std::string> Fields(const std::string& text) {
  std::vector<std::string> fields(1);
  for (const char c : text) {
    if (c == ',' || c == '\n') {
      fields.emplace_back();
    } else {
      fields.back().push_back(c);
    }
  }
  fields.pop_back();  // after the last '\n'
  return fields;
}

TEST(CsvWriter, EveryNumberReadsBackBitForBit) {
  const std::vector<double> values = Values();
  CsvWriter w;
  int column = 0;
  for (const double v : values) {
    w.Number(v);
    if (++column == 7) {
      w.EndRow();
      column = 0;
    }
  }
  if (column > 0) w.EndRow();
  const std::vector<std::string> fields = Fields(w.Take());
  ASSERT_EQ(fields.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    double back = 0;
    const std::string& f = fields[i];
    const auto r = std::from_chars(f.data(), f.data() + f.size(), back);
    ASSERT_EQ(r.ec, std::errc()) << f;
    ASSERT_EQ(r.ptr, f.data() + f.size()) << f;
    if (std::isnan(values[i])) {
      EXPECT_TRUE(std::isnan(back)) << f;
    } else {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(back),
                std::bit_cast<std::uint64_t>(values[i]))
          << f;
    }
    // 17 significant digits always round-trip; the shortest form never
    // needs more ("-d.dddddddddddddddde-308": 24 characters).
    EXPECT_LE(f.size(), 24u) << f;
  }
}

TEST(CsvWriter, ShortestForms) {
  CsvWriter w;
  for (const double v :
       {0.1, 1.0 / 3, -2e-9, 60.0, 0.001 * 3, 2985348.0, 1e22, -0.0, 5e-324}) {
    w.Number(v);
  }
  EXPECT_EQ(w.Take(),
            "0.1,0.3333333333333333,-2e-09,60,0.003,2985348,1e+22,-0,5e-324");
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
