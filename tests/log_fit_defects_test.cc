// Log defects the fit must not take for physics, on small closed-loop logs
// made in the test: end-stop contact is left out of the fit unless asked
// (and then the friction estimate keeps the truth inside its interval), and
// a load force applied but not logged is named by the force balance of hsd
// check, with its margin, while the same log with the force logged passes.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/pid.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/log_check.h"
#include "hsd/model/signal_spec.h"
#include "identify_test_util.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

// A closed-loop log of truth on reference (1 kHz, noisy at the rig's
// sensor levels), with the load force of force_spec logged as 'force'.
Log ForcedLog(const Parameters& truth, const std::string& reference,
              const std::string& force_spec, double duration) {
  PidController pid(PidGains{});
  ClosedLoopOptions cl;
  cl.duration = duration;
  cl.simulator.rtol = 1e-10;
  for (double& a : cl.simulator.atol) a *= 1e-3;
  SignalContext ctx;
  ctx.duration = duration;
  const auto ref = ParseSignalSpec(reference, ctx);
  const auto force = ParseSignalSpec(force_spec, ctx);
  ClosedLoopTrajectory tr;
  const SimulationSummary s =
      RunClosedLoop(truth, pid, *ref, force.get(), cl, &tr);
  if (!s.ok()) throw std::runtime_error("test log: " + s.message);
  // The log starts once the loop has taken the piston to the reference,
  // as a rig log starts mid-run.
  std::size_t k0 = 0;
  while (tr.plant.t[k0] < 0.2) ++k0;
  Log log = testing::TrajectoryLog(tr, k0);
  testing::PutTrajectoryChannel(&log, Channel::kForce, k0, tr.plant.t.size(),
                                [&](std::size_t k) { return tr.force[k]; });
  testing::AddNoise(&log, testing::kSigmaX, testing::kSigmaP, 11);
  return log;
}

const LogCheckItem& Item(const LogCheckSummary& s, const std::string& topic) {
  for (const LogCheckItem& i : s.items) {
    if (i.topic == topic) return i;
  }
  throw std::runtime_error("no item " + topic);
}

// A rig whose end stop is softer than the model's (2e7 N/m against the
// parameter file's 1e9), driven into it by a square reference beyond the
// stroke.
TEST(EndStopContactInTheFit, IsLeftOutUnlessAskedAndFrictionStaysUnbiased) {
  Parameters truth = testing::WornRigTruth();
  truth.Set(Param::kStopStiffness, 2e7);
  Parameters start = truth;
  start.Set(Param::kStopStiffness, 1e9);
  const Log log = testing::WornRigLog(
      1.5, 7, "square:amplitude=0.08,frequency=0.8,offset=0.13");
  const double stroke = truth[Param::kStroke];
  int contact = 0;
  for (const double x : log.get(Channel::kXp)) {
    contact += x < 5e-4 || x > stroke - 5e-4;
  }
  ASSERT_GT(contact, 300);  // about a third of the log at the stop

  IdentifyOptions o = testing::GivenNoiseOptions();
  o.free = {Param::kViscousFriction, Param::kCoulombFriction,
            Param::kStictionFriction, Param::kStribeckVelocity,
            Param::kSealCoefficient};
  // By default no segment holds a contact sample; with the flag they do.
  const auto covers_contact = [&](const internal::ShootingProblem& p) {
    for (int j = 0; j < p.num_segments(); ++j) {
      const auto [k0, k1] = p.segment(j);
      for (int k = k0; k <= k1; ++k) {
        if (p.end_stops().contact[static_cast<std::size_t>(k)]) return true;
      }
    }
    return false;
  };
  const internal::ShootingProblem left_out(start, log, {}, o);
  EXPECT_EQ(left_out.end_stops().count, contact);
  EXPECT_FALSE(covers_contact(left_out));
  IdentifyOptions fit = o;
  fit.fit_end_stops = true;
  const internal::ShootingProblem kept(start, log, {}, fit);
  EXPECT_EQ(kept.end_stops().count, contact);
  EXPECT_TRUE(covers_contact(kept));
  EXPECT_GT(kept.num_residuals(), left_out.num_residuals());

  const IdentifySummary s = Identify(start, log, o);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.end_stop_samples, contact);
  ASSERT_FALSE(s.notes.empty());
  EXPECT_EQ(s.notes[0].rfind(std::to_string(contact) +
                                 " samples in end-stop contact (x_p within "
                                 "0.0005 m of 0 or cylinder.stroke; ",
                             0),
            0u)
      << s.notes[0];
  EXPECT_NE(s.notes[0].find(") are left out of the fit, so the stop force "
                            "does not go into friction (--fit-end-stops "
                            "fits them)"),
            std::string::npos)
      << s.notes[0];
  // Fitted (with the default free set), the contact pulls the Stribeck
  // velocity, the seal coefficient, the bulk modulus and the leakages
  // outside their intervals: the model's stop holds the piston 80 um short
  // of where the rig's does.
  for (const ParameterEstimate& e : s.estimates) {
    EXPECT_LE(e.lower95, truth[e.param]) << Spec(e.param).key;
    EXPECT_GE(e.upper95, truth[e.param]) << Spec(e.param).key;
  }
  EXPECT_LT(s.reduced_chi2, 1.5);
}

// The force balance, with the load force logged and with it left out.
TEST(LoadForceFinding, AnUnloggedForceBeyondTwiceTheFrictionIsNamed) {
  const Parameters truth = testing::WornRigTruth();
  // The friction the parameter file allows at rest: Coulomb, stiction and
  // the seal term at the pressures of the hold (docs/model.md section 2).
  const double seal = truth[Param::kSealCoefficient] * std::numbers::pi *
                      truth[Param::kBore] * truth[Param::kSealLength] / 2;
  // A force below the friction bound stays within twice the bound even
  // with all the friction adding to it; one above three times the bound
  // exceeds twice the bound even with all the friction against it.
  for (const double level : {1500.0, 300.0}) {
    SCOPED_TRACE(level);
    // A smooth push and pull of peak level from 0.4 to 1.4 s.
    Log log = ForcedLog(
        truth, "constant:value=0.1",
        "sine:amplitude=" + std::to_string(level) + ",frequency=1,start=0.4",
        1.6);
    const LogCheckItem logged = Item(CheckLog(log, truth), "force balance");
    EXPECT_EQ(logged.verdict, Verdict::kOk) << logged.message;
    EXPECT_EQ(logged.message,
              "A1 p1 - A2 p2 - m a matches the logged load force within the "
              "friction the parameter file allows");

    double sum_max = 0;
    for (std::size_t k = 0; k < log.get(Channel::kT).size(); ++k) {
      sum_max = std::max(sum_max,
                         log.get(Channel::kP1)[k] + log.get(Channel::kP2)[k]);
    }
    const double bound = truth[Param::kCoulombFriction] +
                         truth[Param::kStictionFriction] + seal * sum_max;
    log.channels[Index(Channel::kForce)].present = false;
    const LogCheckItem missing = Item(CheckLog(log, truth), "force balance");
    if (level < 1000) {
      ASSERT_LT(level, bound);
      EXPECT_EQ(missing.verdict, Verdict::kOk) << missing.message;
      continue;
    }
    ASSERT_GT(level, 3 * bound);
    ASSERT_EQ(missing.verdict, Verdict::kWarning) << missing.message;
    const std::string head = "likely missing load force: at ";
    ASSERT_EQ(missing.message.rfind(head, 0), 0u) << missing.message;
    // The samples named lie in the force step, and the largest difference
    // is the step, give or take the friction.
    const std::size_t by = missing.message.find("by up to ");
    ASSERT_NE(by, std::string::npos) << missing.message;
    const double worst = std::stod(missing.message.substr(by + 9));
    EXPECT_NEAR(worst, level, bound) << missing.message;
    const std::size_t open = missing.message.find('(');
    const double first = std::stod(missing.message.substr(open + 1));
    EXPECT_GE(first, 0.4) << missing.message;
    EXPECT_LT(first, 1.4) << missing.message;
  }
}

}  // namespace
}  // namespace hsd
