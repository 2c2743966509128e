// Internal to the hsd libraries, not public API: it may change without
// notice. The one CVODES driver of the toolkit, used by the simulator's
// six-state and held-input paths and by identification's shooting segments.
//
// It integrates y' = f(t, y), y in R^n, with CVODES' BDF method and a
// modified Newton iteration whose matrix I - gamma J is taken
// block-diagonal, diag(J_b, ..., J_b) with one m x m block J_b (m = n for
// a plain dense solve); the solve is an LU with partial pivoting of that
// block. The error test is the weighted RMS norm with rtol and one atol per
// equation. Optionally two root functions find the end stops of the
// piston, g_0 = y_0 (as y_0 falls through 0) and g_1 = y_0 - L (as y_0
// rises through L), with y_0 = x_p (docs/model.md section 2).
//
// The driver owns every SUNDIALS handle (context, vectors, matrix, linear
// solver, CVODES memory), checks every flag, turns a failed CVODES call into
// one message naming the time, the flag and SUNDIALS' own explanation (its
// error handler keeps SUNDIALS from printing to stderr), and counts steps,
// evaluations and restarts over re-initialisations.
#ifndef HSD_MODEL_INTERNAL_CVODES_DRIVER_H_
#define HSD_MODEL_INTERNAL_CVODES_DRIVER_H_

#include <memory>
#include <string>
#include <vector>

namespace hsd::internal {

// The equations a CvodesDriver integrates. Callbacks return 0 on success
// and > 0 for a recoverable failure (CVODES retries with a smaller step).
class CvodesSystem {
 public:
  virtual ~CvodesSystem() = default;
  // ydot = f(t, y), n values.
  virtual int Rhs(double t, const double* y, double* ydot) = 0;
  // The leading m x m block of df/dy at (t, y), column-major into jac.
  virtual int Jacobian(double t, const double* y, double* jac) = 0;
  // What the last state y says about a failure the right-hand side did not
  // refuse: empty, or ": " and the reason.
  virtual std::string Diagnose(const double* /*y*/) const { return ""; }
};

struct CvodesSettings {
  // Relative tolerance [-].
  double rtol = 1e-6;
  // Absolute tolerance per equation [unit of the equation]; its size is
  // the size n of the system.
  std::vector<double> atol;
  // Size m of the repeated Newton block [-]; 0 means m = n (dense).
  int block = 0;
  // Most internal steps per CV_NORMAL call [-].
  long max_steps = 500;
  // Largest internal step [s]; 0 leaves it to CVODES.
  double max_step = 0;
  // Stroke L [m] of the end-stop root functions; 0: no root functions.
  double end_stop_stroke = 0;
  // The solver's name at the head of a failure message.
  std::string name = "CVODES";
};

// What one call of CVODES returned.
enum class CvodesStatus {
  kSuccess,  // reached the requested or the stop time, or took a step
  kEndStop,  // an end-stop root was found: the state is at the root
  kFailure,  // CVODES failed: see FailureMessage
};

// Counts over re-initialisations, since the Restart before the last
// ResetCounters.
struct CvodesCounters {
  long steps = 0;
  long rhs_evals = 0;
  long jac_evals = 0;
  long error_test_failures = 0;
  long restarts = 0;  // Restart calls
};

class CvodesDriver {
 public:
  // system must outlive the driver. Throws std::runtime_error (naming the
  // call) when SUNDIALS refuses the set-up: a programming error, never one
  // of user data.
  CvodesDriver(CvodesSystem* system, const CvodesSettings& settings);
  ~CvodesDriver();
  CvodesDriver(const CvodesDriver&) = delete;
  CvodesDriver& operator=(const CvodesDriver&) = delete;

  // The n values CVODES integrates: set them before Restart, read them
  // after Advance or Step.
  double* y();
  const double* y() const;

  // Restarts the BDF history at t from y(); counts a restart.
  void Restart(double t);
  // CVODES does not step past t; kept across Restart.
  void SetStopTime(double t);

  // Integrates to t_out (CV_NORMAL); *t is the time reached.
  CvodesStatus Advance(double t_out, double* t);
  // Takes one internal step towards t_out (CV_ONE_STEP); *t is the time
  // reached.
  CvodesStatus Step(double t_out, double* t);
  // The state at t from CVODES' interpolating polynomial, n values into
  // out; false (see FailureMessage) when t lies outside the last step.
  bool Interpolate(double t, double* out);
  // The time CVODES has integrated to.
  double CurrentTime() const;

  // Called from CvodesSystem::Rhs when it refuses a state: the reason ends
  // the failure message should the step fail.
  void Refuse(std::string why);
  // Records a CV_TOO_MUCH_WORK failure that the caller detected (a step
  // budget over several CV_ONE_STEP calls), with its reason.
  void FailTooMuchWork(std::string why);

  // The CVODES flag of the last failure.
  int failure_flag() const;
  // "<name> failed at t = <t> s with <FLAG> (<SUNDIALS' message>)" and the
  // reason the right-hand side refused the last state, or the system's
  // diagnosis of it.
  std::string FailureMessage() const;
  // After kEndStop: "piston reached the end stop at x_p = <0 or L> m at
  // t = <t> s".
  std::string EndStopMessage(double t) const;

  CvodesCounters Totals() const;
  // Counting starts again from the last Restart (call it right after one).
  void ResetCounters();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_CVODES_DRIVER_H_
