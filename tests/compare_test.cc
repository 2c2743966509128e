// hsd::Compare: the MATLAB fit definition, the truth on its own log, and a
// wrong parameter set.
#include "hsd/identify/compare.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "identify_test_util.h"

namespace hsd {
namespace {

TEST(FitPercent, IsTheMatlabCompareDefinition) {
  const std::vector<double> y = {1, 2, 3, 4, 5};
  EXPECT_DOUBLE_EQ(FitPercent(y, y), 100.0);
  // ||y - mean|| = sqrt(10); an error of 1 on one sample: 100 (1 - 1/sqrt 10).
  EXPECT_DOUBLE_EQ(FitPercent(y, {1, 2, 3, 4, 6}),
                   100.0 * (1.0 - 1.0 / std::sqrt(10.0)));
  // The mean as the model fits 0 %.
  EXPECT_DOUBLE_EQ(FitPercent(y, {3, 3, 3, 3, 3}), 0.0);
}

TEST(Compare, TruthFitsItsOwnNoiseFreeLogExactly) {
  const Parameters truth = testing::WornRigTruth();
  testing::TestLogOptions lo;
  lo.duration = 2.0;
  lo.rtol = 1e-11;
  lo.atol_scale = 1e-6;  // 1e-4 Pa, 1e-14 m: the fit needs 1e-8 relative
  lo.with_vp = true;     // an exact initial velocity for the free run
  lo.with_xs = true;
  const Log log = testing::MakeClosedLoopLog(truth, lo);
  CompareOptions o;
  o.rtol = 1e-11;
  o.atol_fraction = 1e-6;
  const CompareResult r = Compare(log, {truth, Parameters()}, o);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.channels.size(), 4u);  // x_p, p1, p2, x_s
  ASSERT_EQ(r.runs.size(), 2u);
  EXPECT_EQ(r.num_segments, 20);
  for (const CompareRun& run : r.runs[0]) {
    for (const ChannelFit& f : run.channels) {
      EXPECT_NEAR(f.fit_percent, 100.0, 1e-6)
          << ToString(run.mode) << " " << f.name;
    }
  }
  // The nominal set on the worn rig's log: its free run drifts, and even
  // re-initialised every 0.1 s its pressures are visibly off.
  const CompareRun& nominal_segments = r.runs[1][1];
  EXPECT_LT(nominal_segments.channels[1].fit_percent, 99.0);
  EXPECT_GT(nominal_segments.channels[1].rms, 1e4);  // Pa
}

TEST(Compare, TableAndTracesNameEveryRun) {
  const Parameters truth = testing::WornRigTruth();
  testing::TestLogOptions lo;
  lo.duration = 0.3;
  const Log log = testing::MakeClosedLoopLog(truth, lo);
  const CompareResult r = Compare(log, {truth}, CompareOptions());
  const std::string table = FormatCompareTable(r, {"truth.toml"});
  EXPECT_NE(table.find("truth.toml  free-run  x_p"), std::string::npos)
      << table;
  EXPECT_NE(table.find("segments  p2"), std::string::npos) << table;
  const std::string csv = FormatCompareCsv(log, r);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t,x_p,p1,p2,x_p_free_1,p1_free_1,p2_free_1,x_p_segments_1,"
            "p1_segments_1,p2_segments_1");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 302);
}

}  // namespace
}  // namespace hsd
