// Pressure-sensor offsets (docs/model.md section 8) in identification and
// comparison: a log whose pressures carry offsets is fitted with the
// default free set and gives them back within their intervals, a log
// without offsets has them reported as negligible, and the offsets of a
// parameter file enter only the prediction of compare.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "identify_test_util.h"

namespace hsd {
namespace {

using testing::WornRigTruth;

// 0.3 bar: the offset of the emulated rig, 15 noise levels of the
// pressures (2e4 Pa) and far inside the +-20 bar range.
constexpr double kOffset = 0.3e5;

// The pressures as a sensor with these offsets logs them: the measurement
// equation of docs/model.md section 8 (logged = true + offset).
void AddOffsets(Log* log, double p1_offset, double p2_offset) {
  for (double& v : log->channels[Index(Channel::kP1)].values) v += p1_offset;
  for (double& v : log->channels[Index(Channel::kP2)].values) v += p2_offset;
}

const ParameterEstimate* Find(const IdentifySummary& s, Param p) {
  for (const ParameterEstimate& e : s.estimates) {
    if (e.param == p) return &e;
  }
  return nullptr;
}

std::string Notes(const IdentifySummary& s) {
  std::string all;
  for (const std::string& n : s.notes) all += n + "\n";
  return all;
}

TEST(SensorOffset, OffsetsAreInTheDefaultFreeSet) {
  const std::vector<Param> free = DefaultFreeParameters();
  EXPECT_NE(std::find(free.begin(), free.end(), Param::kSensorP1Offset),
            free.end());
  EXPECT_NE(std::find(free.begin(), free.end(), Param::kSensorP2Offset),
            free.end());
  double off = 1;
  EXPECT_TRUE(IsExtension(Param::kSensorP1Offset, &off));
  EXPECT_EQ(off, 0.0);
  EXPECT_FALSE(IsExtension(Param::kBulkModulus, nullptr));
  // Off at 0 with no nominal of its own: theta in units of a tenth of the
  // +-20 bar bound.
  const std::vector<FreeParameter> f =
      MakeFreeParameters(Parameters(), {Param::kSensorP2Offset}, {}, nullptr);
  EXPECT_DOUBLE_EQ(f[0].lower, -2e6);
  EXPECT_DOUBLE_EQ(f[0].upper, 2e6);
  EXPECT_DOUBLE_EQ(f[0].ref, 2e5);
}

TEST(SensorOffset, LogWithOffsetsGivesThemBackWithinTheirIntervals) {
  const Parameters truth = WornRigTruth();
  Log log = testing::WornRigLog(2.0, 21);
  AddOffsets(&log, kOffset, -kOffset);
  const IdentifySummary s =
      Identify(Parameters(), log, testing::GivenNoiseOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.estimates.size(), 10u);
  for (const ParameterEstimate& e : s.estimates) {
    const std::string key(Spec(e.param).key);
    ASSERT_TRUE(std::isfinite(e.std)) << key;
    EXPECT_FALSE(e.negligible) << key;
    if (e.param == Param::kSensorP1Offset ||
        e.param == Param::kSensorP2Offset) {
      const double want =
          e.param == Param::kSensorP1Offset ? kOffset : -kOffset;
      EXPECT_LE(e.lower95, want) << key << " = " << e.estimate;
      EXPECT_GE(e.upper95, want) << key << " = " << e.estimate;
      continue;
    }
    // Ten 95 % intervals all cover the truth only 60 % of the time: the
    // others within 3 std (99.7 %), as the other identification tests.
    EXPECT_LT(std::abs(e.estimate - truth[e.param]), 3 * e.std)
        << key << " = " << e.estimate;
  }
  // A 0.3 bar offset is many of its standard deviations: not negligible.
  EXPECT_LT(Find(s, Param::kSensorP1Offset)->std, 0.1 * kOffset);
  EXPECT_EQ(Notes(s).find("negligible"), std::string::npos) << Notes(s);
  // The residual means no longer carry the offsets.
  for (const ChannelResidualStats& c : s.channels) {
    EXPECT_LT(std::abs(c.mean), 0.2 * c.sigma) << c.name;
  }
  EXPECT_NEAR(s.reduced_chi2, 1.0, 0.1);
}

TEST(SensorOffset, LogWithoutOffsetsReportsThemNegligible) {
  Log log = testing::WornRigLog(2.0, 21);
  const IdentifySummary s =
      Identify(Parameters(), log, testing::GivenNoiseOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  const std::string notes = Notes(s);
  for (const Param p : {Param::kSensorP1Offset, Param::kSensorP2Offset}) {
    const ParameterEstimate& e = *Find(s, p);
    EXPECT_TRUE(e.negligible) << Spec(p).key << " = " << e.estimate;
    const std::string key(Spec(p).key);
    const std::size_t at = notes.find(key + " = ");
    ASSERT_NE(at, std::string::npos) << notes;
    const std::string line = notes.substr(at, notes.find('\n', at) - at);
    EXPECT_NE(line.find(" Pa +- "), std::string::npos) << line;
    EXPECT_NE(line.find("(95 %): negligible, its interval contains its off "
                        "value 0"),
              std::string::npos)
        << line;
  }
  EXPECT_NE(s.BriefReport().find("[negligible]"), std::string::npos);
  // The other parameters are no extension of section 8.
  for (const ParameterEstimate& e : s.estimates) {
    if (!IsExtension(e.param, nullptr)) {
      EXPECT_FALSE(e.negligible) << Spec(e.param).key;
    }
  }
}

TEST(SensorOffset, CompareAddsTheFileOffsetsToThePredictionOnly) {
  // The truth with its offsets predicts the offset log as well as the
  // truth without them predicts the clean log: the offsets move what the
  // sensor shows, not the plant.
  const Parameters truth = WornRigTruth();
  const Log clean = testing::WornRigLog(0.5);
  Log shifted = clean;
  AddOffsets(&shifted, kOffset, -kOffset);
  Parameters with = truth;
  with.Set(Param::kSensorP1Offset, kOffset);
  with.Set(Param::kSensorP2Offset, -kOffset);
  CompareOptions o;
  for (OutputChannel& c : o.channels) c.noise_sigma = 1.0;
  const CompareResult a = Compare(clean, {truth}, o);
  const CompareResult b = Compare(shifted, {with}, o);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(a.runs[0].size(), b.runs[0].size());
  for (std::size_t m = 0; m < a.runs[0].size(); ++m) {
    for (std::size_t c = 0; c < a.runs[0][m].channels.size(); ++c) {
      // Exact but for the rounding of adding and removing 3e4 Pa.
      EXPECT_NEAR(a.runs[0][m].channels[c].rms, b.runs[0][m].channels[c].rms,
                  1e-6 * (1 + a.runs[0][m].channels[c].rms))
          << a.runs[0][m].channels[c].name;
    }
  }
  // Without the offsets in the file, p1 and p2 are off by them.
  const CompareResult bad = Compare(shifted, {truth}, o);
  ASSERT_TRUE(bad.ok());
  for (const ChannelFit& f : bad.runs[0][0].channels) {
    if (f.name == "p1" || f.name == "p2") {
      EXPECT_GT(f.rms, 0.9 * kOffset) << f.name;
    }
  }
}

}  // namespace
}  // namespace hsd
