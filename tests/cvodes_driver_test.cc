// CvodesDriver (the one CVODES driver of the simulator and of the shooting
// segments) on small systems with closed-form solutions: the block-diagonal
// Newton solve, the end-stop roots, the failure text (SUNDIALS' messages in
// it, none on stderr), refusals and the counters.
#include "hsd/model/internal/cvodes_driver.h"

#include <cvodes/cvodes.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace hsd::internal {
namespace {

// A time as the driver prints it in messages.
std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

bool EndsWith(const std::string& text, const std::string& tail) {
  return text.size() >= tail.size() &&
         text.compare(text.size() - tail.size(), tail.size(), tail) == 0;
}

// y' = A y with A = [[0, 1], [-w^2, -2 zeta w]], repeated over `blocks`
// independent 2-element blocks: a damped oscillator per block, whose
// Jacobian is the one 2 x 2 block A. Optionally refuses every state with
// y_0 > limit, through the driver.
class Oscillators final : public CvodesSystem {
 public:
  static constexpr double kW = 20.0;    // [rad/s]
  static constexpr double kZeta = 0.1;  // [-]

  explicit Oscillators(int blocks) : blocks_(blocks) {}

  int Rhs(double, const double* y, double* ydot) override {
    ++rhs_calls;
    if (driver != nullptr && y[0] > limit) {
      driver->Refuse("y_0 is above the limit");
      return 1;
    }
    for (int b = 0; b < blocks_; ++b) {
      const double* x = y + 2 * b;
      ydot[2 * b] = x[1];
      ydot[2 * b + 1] = -kW * kW * x[0] - 2 * kZeta * kW * x[1];
    }
    return 0;
  }
  int Jacobian(double, const double*, double* jac) override {
    jac[0] = 0;  // column-major: d f_0 / d y_0
    jac[1] = -kW * kW;
    jac[2] = 1;
    jac[3] = -2 * kZeta * kW;
    return 0;
  }
  std::string Diagnose(const double*) const override {
    return ": the oscillator says why";
  }

  // The closed-form y_0 of one block from y_0(0) = a, y_1(0) = b.
  static double Position(double t, double a, double b) {
    const double wd = kW * std::sqrt(1 - kZeta * kZeta);
    const double s = kZeta * kW;
    return std::exp(-s * t) *
           (a * std::cos(wd * t) + (b + s * a) / wd * std::sin(wd * t));
  }

  CvodesDriver* driver = nullptr;
  double limit = INFINITY;
  long rhs_calls = 0;

 private:
  int blocks_;
};

// Starts one oscillator block at (y0, y1) at t = 0, to stop at t_stop.
void Start(CvodesDriver* driver, double y0, double y1, double t_stop) {
  driver->y()[0] = y0;
  driver->y()[1] = y1;
  driver->Restart(0.0);
  driver->SetStopTime(t_stop);
}

CvodesSettings Tight(int n, int block) {
  CvodesSettings s;
  s.rtol = 1e-10;
  s.atol.assign(static_cast<std::size_t>(n), 1e-12);
  s.block = block;
  s.max_steps = 100000;
  return s;
}

// Three blocks share the 2 x 2 Newton matrix: each must come out as its own
// closed form, which it does only if the solve applies the factors to every
// block. rtol 1e-10 over 0.5 s (about 1.6 periods) keeps the global error
// near 1e-9 of the unit amplitude; 1e-7 is asserted.
TEST(CvodesDriver, BlockDiagonalNewtonSolvesEveryBlock) {
  Oscillators sys(3);
  CvodesDriver driver(&sys, Tight(6, 2));
  const double a[3] = {1.0, 0.0, -0.5};
  const double b[3] = {0.0, 10.0, 3.0};
  for (int k = 0; k < 3; ++k) {
    driver.y()[2 * k] = a[k];
    driver.y()[2 * k + 1] = b[k];
  }
  driver.Restart(0.0);
  driver.SetStopTime(0.5);
  double t = 0;
  ASSERT_EQ(driver.Advance(0.5, &t), CvodesStatus::kSuccess);
  EXPECT_EQ(t, 0.5);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(driver.y()[2 * k], Oscillators::Position(0.5, a[k], b[k]), 1e-7)
        << "block " << k;
  }
  const CvodesCounters c = driver.Totals();
  EXPECT_GT(c.steps, 0);
  EXPECT_GE(c.rhs_evals, c.steps);
  EXPECT_GT(c.jac_evals, 0);
  EXPECT_EQ(c.restarts, 1);
}

// The dense case (block = n) and the interpolating output: CV_ONE_STEP up to
// 0.3 s, then the state at 0.3 s from CVODES' polynomial, to the same 1e-7.
TEST(CvodesDriver, DenseSolveAndInterpolation) {
  Oscillators sys(1);
  CvodesDriver driver(&sys, Tight(2, 0));
  Start(&driver, 1.0, 0.0, 1.0);
  double t = 0;
  while (driver.CurrentTime() < 0.3) {
    ASSERT_EQ(driver.Step(0.3, &t), CvodesStatus::kSuccess);
  }
  double y[2];
  ASSERT_TRUE(driver.Interpolate(0.3, y));
  EXPECT_NEAR(y[0], Oscillators::Position(0.3, 1.0, 0.0), 1e-7);
  // Outside the last step there is no polynomial: a failure with its flag.
  EXPECT_FALSE(driver.Interpolate(5.0, y));
  EXPECT_EQ(driver.failure_flag(), CV_BAD_T);
}

// From y_0 = 0.1 at 15 /s the swing peaks near 0.67: with stroke L = 0.5
// the rising root comes first, at the closed-form crossing, and the message
// names L.
TEST(CvodesDriver, EndStopRootsFindTheCrossing) {
  Oscillators sys(1);
  CvodesSettings s = Tight(2, 0);
  s.end_stop_stroke = 0.5;
  CvodesDriver driver(&sys, s);
  Start(&driver, 0.1, 15.0, 1.0);
  double t = 0;
  ASSERT_EQ(driver.Advance(1.0, &t), CvodesStatus::kEndStop);
  // At the root y_0 = L to CVODES' root tolerance (~1e-14 s of time here).
  EXPECT_NEAR(driver.y()[0], 0.5, 1e-9);
  EXPECT_NEAR(Oscillators::Position(t, 0.1, 15.0), 0.5, 1e-7);
  EXPECT_EQ(
      driver.EndStopMessage(t),
      "piston reached the end stop at x_p = 0.5 m at t = " + Num(t) + " s");
}

// A failure is one line: the name, the time reached, the flag, SUNDIALS'
// own message in parentheses and the system's diagnosis; SUNDIALS prints
// nothing itself.
TEST(CvodesDriver, FailureTextCarriesSundialsMessageAndNothingIsPrinted) {
  Oscillators sys(1);
  CvodesSettings s = Tight(2, 0);
  s.max_steps = 3;
  s.name = "CVODE";
  CvodesDriver driver(&sys, s);
  Start(&driver, 1.0, 0.0, 1.0);
  double t = 0;
  testing::internal::CaptureStderr();
  const CvodesStatus status = driver.Advance(1.0, &t);
  const std::string printed = testing::internal::GetCapturedStderr();
  ASSERT_EQ(status, CvodesStatus::kFailure);
  EXPECT_EQ(printed, "");
  EXPECT_EQ(driver.failure_flag(), CV_TOO_MUCH_WORK);
  const std::string m = driver.FailureMessage();
  const std::string head = "CVODE failed at t = " + Num(driver.CurrentTime()) +
                           " s with CV_TOO_MUCH_WORK (CVODES::CVode: ";
  EXPECT_EQ(m.rfind(head, 0), 0u) << m;
  EXPECT_TRUE(EndsWith(m, "): the oscillator says why")) << m;
  EXPECT_EQ(driver.Totals().steps, 3);

  // A caller-detected budget overrun reads alike, with the caller's reason.
  driver.FailTooMuchWork("too many one-step calls");
  EXPECT_EQ(driver.FailureMessage(),
            "CVODE failed at t = " + Num(driver.CurrentTime()) +
                " s with CV_TOO_MUCH_WORK (too many one-step calls): the "
                "oscillator says why");
}

// A right-hand side that refuses every state past y_0 = 0.5 stops the run
// on the way to the peak (about 0.67): the refusal, not the diagnosis, ends
// the message.
TEST(CvodesDriver, RefusalEndsTheFailureMessage) {
  Oscillators sys(1);
  CvodesDriver driver(&sys, Tight(2, 0));
  sys.driver = &driver;
  sys.limit = 0.5;
  Start(&driver, 0.1, 15.0, 1.0);
  double t = 0;
  ASSERT_EQ(driver.Advance(1.0, &t), CvodesStatus::kFailure);
  const std::string m = driver.FailureMessage();
  EXPECT_TRUE(EndsWith(m, ": y_0 is above the limit")) << m;
  // It failed after the crossing time of 0.5, not at the start.
  EXPECT_GT(driver.CurrentTime(), 0.0);
  EXPECT_LT(Oscillators::Position(driver.CurrentTime(), 0.1, 15.0), 0.5 + 1e-6);
}

// Counters add up over restarts; ResetCounters starts them again from the
// last restart.
TEST(CvodesDriver, CountersSpanRestarts) {
  Oscillators sys(1);
  CvodesDriver driver(&sys, Tight(2, 0));
  Start(&driver, 1.0, 0.0, 0.1);
  double t = 0;
  ASSERT_EQ(driver.Advance(0.1, &t), CvodesStatus::kSuccess);
  const CvodesCounters first = driver.Totals();
  driver.Restart(0.1);
  driver.SetStopTime(0.2);
  ASSERT_EQ(driver.Advance(0.2, &t), CvodesStatus::kSuccess);
  const CvodesCounters both = driver.Totals();
  EXPECT_GT(both.steps, first.steps);
  EXPECT_EQ(both.rhs_evals, sys.rhs_calls);
  EXPECT_EQ(both.restarts, 2);
  // The simulator resets right after a restart: the counts start there.
  driver.Restart(0.2);
  driver.ResetCounters();
  EXPECT_EQ(driver.Totals().restarts, 0);
  EXPECT_EQ(driver.Totals().steps, 0);
  EXPECT_EQ(driver.Totals().rhs_evals, 0);
}

}  // namespace
}  // namespace hsd::internal
