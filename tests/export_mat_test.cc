// The MAT-file export's bytes (hsd/controller/export.h): the Level 5
// header, reproducible output, and the values stored as doubles. Python's
// module_test reads the files back with scipy against the json export;
// this one runs in the instrumented builds too.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "hsd/controller/export.h"

namespace hsd {
namespace {

ExportTable SmallTable() {
  ExportTable t;
  t.params = {
      {"cylinder.piston_area", "m^2", 1.2345e-3, 6.5e-7},
      {"initial.pressure_2", "Pa", std::numeric_limits<double>::quiet_NaN(),
       std::numeric_limits<double>::quiet_NaN()}};
  t.gains = {{"controller.kp", "V/m", 271.5,
              std::numeric_limits<double>::quiet_NaN()}};
  t.fitted = {"cylinder.piston_area"};
  t.correlation = {{1.0}};
  t.covariance = {{6.5e-7 * 6.5e-7}};
  return t;
}

bool Holds(const std::string& bytes, double v) {
  char raw[sizeof v];
  std::memcpy(raw, &v, sizeof v);
  return bytes.find(std::string(raw, sizeof v)) != std::string::npos;
}

TEST(ExportMat, Level5FileWithTheTablesValues) {
  const ExportTable t = SmallTable();
  if (!MatExportAvailable()) {
    EXPECT_ANY_THROW(FormatExport(t, "mat"));
    GTEST_SKIP() << "built without matio";
  }
  const std::string bytes = FormatExport(t, "mat");
  ASSERT_GT(bytes.size(), 128u);
  // 116 bytes of text, 8 of subsystem offset, version 0x0100, "IM" on a
  // little-endian machine.
  EXPECT_EQ(bytes.substr(0, 42), "MATLAB 5.0 MAT-file, written by hsd export");
  EXPECT_EQ(bytes.substr(124, 4), std::string("\x00\x01IM", 4));
  EXPECT_EQ(bytes, FormatMatExport(t)) << "the same table, the same bytes";
  for (const double v : {1.2345e-3, 6.5e-7, 271.5, 6.5e-7 * 6.5e-7}) {
    EXPECT_TRUE(Holds(bytes, v)) << v;
  }
  EXPECT_TRUE(Holds(bytes, std::numeric_limits<double>::quiet_NaN()));
  for (const char* name :
       {"hsd", "params", "cylinder_piston_area", "units", "m^2", "gains",
        "controller_kp", "fitted", "cylinder.piston_area", "covariance"}) {
    EXPECT_NE(bytes.find(name), std::string::npos) << name;
  }
}

// matio (with HDF5 and curl behind it) is opened only by the export
// (export_mat.cc): a hsd that links it again loads some thirty more shared
// libraries at every start.
TEST(ExportMat, TheCommandDoesNotLinkMatio) {
  FILE* pipe = popen("objdump -p '" HSD_BINARY "' 2>&1", "r");
  ASSERT_NE(pipe, nullptr);
  std::string dynamic;
  char chunk[4096];
  while (const std::size_t n = std::fread(chunk, 1, sizeof chunk, pipe)) {
    dynamic.append(chunk, n);
  }
  ASSERT_EQ(pclose(pipe), 0) << dynamic;
  ASSERT_NE(dynamic.find("NEEDED"), std::string::npos) << dynamic;
  EXPECT_EQ(dynamic.find("libmatio"), std::string::npos) << dynamic;
}

}  // namespace
}  // namespace hsd
