// Supply sag in identification (docs/model.md section 8): a logged supply
// pressure p_s drives the valve's supply port, and supply.sag_resistance can
// be fitted through the sag state of each shooting segment. Logs of the worn
// rig with a sagging supply, noisy at the rig's sensor levels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "hsd/identify/compare.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/log_check.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/model/signal.h"
#include "hsd/model/simulator.h"
#include "hsd/model/state_checks.h"
#include "identify_test_util.h"

namespace hsd {
namespace {

using testing::kSigmaP;
using testing::kSigmaX;

// The worn rig whose supply loses drop [Pa] at the valve's full flow, with
// the lag t_sag [s].
Parameters SagTruth(double drop, double t_sag = 0.05) {
  Parameters p = testing::WornRigTruth();
  p.Set(Param::kSagTimeConstant, t_sag);
  const double q_full =
      NoLoadSpeed(p) * p[Param::kPistonArea] * p[Param::kAreaRatio];
  p.Set(Param::kSagResistance, drop / q_full);
  return p;
}

// A noisy P-loop log of truth over duration [s] with p_s logged, its
// transducer as noisy as p1's.
Log SagLog(const Parameters& truth, double duration, std::uint64_t seed) {
  testing::TestLogOptions lo;
  lo.duration = duration;
  lo.with_ps = true;
  Log log = testing::MakeClosedLoopLog(truth, lo);
  testing::AddNoise(&log, kSigmaX, kSigmaP, seed);
  testing::NormalSource normal(seed + 1000);
  for (double& v : log.channels[Index(Channel::kPs)].values) {
    v += kSigmaP * normal.Next();
  }
  return log;
}

Log WithoutSupply(Log log) {
  log.channels[Index(Channel::kPs)] = LogChannel{};
  return log;
}

using testing::FindFinding;
constexpr auto Findings = testing::FindingMessages;

// 40 bar at full flow: the P loop on the rich reference draws a fraction
// of it, a sag of a few bar, tens of the pressure noise.
constexpr double kDrop = 40e5;

TEST(SupplyIdentify, LoggedSupplyRecoversTheDefaultFreeParameters) {
  const Parameters truth = SagTruth(kDrop);
  const Log log = SagLog(truth, 2.0, 21);
  ASSERT_GT(*std::min_element(log.get(Channel::kPs).begin(),
                              log.get(Channel::kPs).end()),
            0.0);
  // Sag not modelled (the nominal start has R_sag = 0): the logged p_s
  // stands in for it.
  const IdentifySummary s = Identify(Parameters(), log, IdentifyOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  for (const ParameterEstimate& e : s.estimates) {
    ASSERT_TRUE(std::isfinite(e.std)) << Spec(e.param).key;
    // Ten parameters: 3 std each, as the fit of the log without sag.
    EXPECT_LT(std::abs(e.estimate - truth[e.param]), 3 * e.std)
        << Spec(e.param).key << " " << e.estimate << " +- " << e.std;
  }
  EXPECT_EQ(FindFinding(s.diagnostics, "supply_sag"), nullptr)
      << Findings(s.diagnostics);
}

TEST(SupplyIdentify, FreedSagRecoversTheResistance) {
  const Parameters truth = SagTruth(kDrop, 0.005);
  testing::TestLogOptions lo;
  lo.duration = 1.0;
  Log log = testing::MakeClosedLoopLog(truth, lo);
  testing::AddNoise(&log, kSigmaX, kSigmaP, 21);
  IdentifyOptions o;
  o.free = DefaultFreeParameters();
  o.free.push_back(Param::kSagResistance);
  // The lag is known (a pump's data sheet); the stiff supply is the start.
  Parameters start;
  start.Set(Param::kSagTimeConstant, truth[Param::kSagTimeConstant]);
  const IdentifySummary s = Identify(start, log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  const ParameterEstimate* sag = nullptr;
  for (const ParameterEstimate& e : s.estimates) {
    if (e.param == Param::kSagResistance) sag = &e;
  }
  ASSERT_NE(sag, nullptr);
  // Measured: 7.981e8 in [7.952e8, 8.010e8] for the truth 7.958e8. With
  // the lag held at 0.05 s instead, R_sag comes out 4 % high.
  EXPECT_LE(sag->lower95, truth[Param::kSagResistance]);
  EXPECT_GE(sag->upper95, truth[Param::kSagResistance]);
  // Seen: the interval excludes the stiff supply.
  EXPECT_GT(sag->lower95, 0.0);
  EXPECT_FALSE(sag->negligible);
  EXPECT_EQ(FindFinding(s.diagnostics, "supply_sag"), nullptr)
      << Findings(s.diagnostics);
}

TEST(SupplyCheck, ALoggedSupplyIsReported) {
  const Log log = SagLog(SagTruth(kDrop), 0.3, 4);
  auto message = [](const LogCheckSummary& c) {
    for (const LogCheckItem& item : c.items) {
      if (item.topic == "supply pressure") return item.message;
    }
    return std::string("none");
  };
  EXPECT_EQ(message(CheckLog(log, Parameters())),
            "logged (column 'p_s'): it drives the valve's supply port");
  EXPECT_EQ(message(CheckLog(WithoutSupply(log), Parameters())),
            "not logged: the constant supply.pressure 8e+06 Pa is assumed");
}

// Replay (hsd simulate --input): the sag state of one run, given as the
// supply signal of a stiff-supply model, reproduces that run.
TEST(SupplyReplay, ALoggedSupplyStandsInForTheSagState) {
  Parameters sag;
  sag.Set(Param::kSagResistance, 2e9);  // 4 bar at 2e-4 m^3/s
  const std::vector<double> times = UniformTimes(0.0, 0.3, 1e-3);
  const SampledSignal u(std::vector<double>{0.0, 0.1, 0.2},
                        std::vector<double>{2.0, -1.5, 1.0});
  State x0;
  const auto init = sag.InitialState();
  for (int i = 0; i < kNumStates; ++i) x0[i] = init[i];
  Trajectory truth;
  ASSERT_TRUE(Simulator(sag, SimulatorOptions())
                  .Run(u, nullptr, 0.0, x0, times, &truth)
                  .ok());
  const double ps0 = sag[Param::kSupplyPressure];
  const double lowest =
      *std::min_element(truth.supply.begin(), truth.supply.end());
  ASSERT_LT(lowest, ps0 - 2e5);
  // Linear between the 1 ms samples, as the log reader's p_s is taken.
  const std::vector<double> t = truth.t, ps = truth.supply;
  const FunctionSignal supply(
      [t, ps](double time) { return InterpolateLinear(t, ps, time); }, t);
  Trajectory replay, stiff;
  const Parameters nominal;
  ASSERT_TRUE(Simulator(nominal, SimulatorOptions())
                  .Run(u, nullptr, &supply, 0.0, x0, times, &replay)
                  .ok());
  ASSERT_TRUE(Simulator(nominal, SimulatorOptions())
                  .Run(u, nullptr, 0.0, x0, times, &stiff)
                  .ok());
  double replay_error = 0, stiff_error = 0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    EXPECT_EQ(replay.supply[k], truth.supply[k]);
    replay_error =
        std::max(replay_error, std::abs(replay.x[k][kXp] - truth.x[k][kXp]));
    stiff_error =
        std::max(stiff_error, std::abs(stiff.x[k][kXp] - truth.x[k][kXp]));
  }
  // The stiff supply moves the piston faster by the sag; the replay is off
  // by the linear interpolation of p_s only.
  EXPECT_GT(stiff_error, 1e-4);
  EXPECT_LT(replay_error, 0.05 * stiff_error);
}

// The small instrumented cover of the logged-p_s path: one parameter of a
// short log.
TEST(SupplyIdentify, LoggedSupplyGivesTheBulkModulusOfAShortLog) {
  const Parameters truth = SagTruth(kDrop);
  const Log log = SagLog(truth, 0.3, 5);
  IdentifyOptions o;
  o.free = {Param::kBulkModulus};
  const IdentifySummary s = Identify(Parameters(), log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.estimates.size(), 1u);
  const ParameterEstimate& e = s.estimates[0];
  EXPECT_LT(std::abs(e.estimate - truth[Param::kBulkModulus]), 3 * e.std)
      << e.estimate << " +- " << e.std;
}

TEST(SupplyIdentify, SagCannotBeFittedWithALoggedSupply) {
  const Log log = SagLog(SagTruth(kDrop), 0.3, 4);
  IdentifyOptions o;
  o.free = {Param::kBulkModulus, Param::kSagResistance};
  try {
    static_cast<void>(Identify(Parameters(), log, o));
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "supply.sag_resistance and supply.sag_time_constant cannot "
                 "be fitted with a logged p_s, which replaces the supply "
                 "model; leave them fixed or do not map p_s");
  }
}

}  // namespace
}  // namespace hsd
