// Identification on logs with a gap: the run after a long gap starts once
// the spool, simulated through the gap on the interpolated u, has settled,
// so the 95 % intervals keep their coverage for gaps of 10 ms to 0.5 s.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "identify_test_util.h"

namespace hsd {
namespace {

// log without the rows with t0 <= t < t1.
Log WithGap(const Log& full, double t0, double t1) {
  const std::vector<double>& t = full.get(Channel::kT);
  std::vector<bool> keep(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) keep[k] = t[k] < t0 || t[k] >= t1;
  return testing::KeepRows(full, keep);
}

TEST(IdentifyGap, NinetyFivePercentIntervalsCoverTheTruthAcrossAGap) {
  // One noise-free run, 10 noise draws and gap lengths, each fit
  // warm-started at the truth as in Identify.NinetyFivePercentIntervals...
  const Parameters truth = testing::WornRigTruth();
  const Log clean = testing::WornRigLog(1.5);
  IdentifyOptions o = testing::GivenNoiseOptions();
  o.staged_start = false;
  const double gaps[] = {0.01, 0.05, 0.2, 0.5, 0.02, 0.1, 0.3, 0.5, 0.05, 0.2};
  int inside = 0, total = 0;
  for (int seed = 1; seed <= 10; ++seed) {
    Log log = WithGap(clean, 0.4, 0.4 + gaps[seed - 1]);
    testing::AddNoise(&log, testing::kSigmaX, testing::kSigmaP, 2000 + seed);
    const IdentifySummary s = Identify(truth, log, o);
    ASSERT_TRUE(s.ok()) << s.message;
    for (const ParameterEstimate& e : s.estimates) {
      ++total;
      if (e.lower95 <= truth[e.param] && truth[e.param] <= e.upper95) ++inside;
    }
  }
  ASSERT_EQ(total, 10 * static_cast<int>(DefaultFreeParameters().size()));
  RecordProperty("inside", inside);
  // Nominal 95 % of the intervals; with 8 free parameters 77 of 80 were
  // measured, and 31 when the run after a gap started at once on the spool
  // state the interpolated u left. At least 80 % as the gap-free test
  // requires.
  EXPECT_GE(inside, (4 * total) / 5) << inside << " of " << total;
}

}  // namespace
}  // namespace hsd
