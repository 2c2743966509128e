#include "hsd/model/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "hsd/model/internal/text.h"
#include "hsd/model/spool.h"
#include "hsd/model/sundials_raii.h"

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

constexpr auto Num = internal::Sig9;  // hsd/model/internal/text.h

// The piston positions at which a chamber volume, V1 = V01 + A1 x_p or
// V2 = V02 + A2 (L - x_p), reaches zero. Beyond them the model means
// nothing (a negative volume flips the sign of dp/dt, and the pressure runs
// away or, worse, settles at a finite wrong value), so the right-hand side
// refuses such states and a run that is driven there fails with a reason
// instead of returning numbers.
class ChamberLimits {
 public:
  explicit ChamberLimits(const Parameters& p)
      : v01_(p[Param::kDeadVolume1]),
        v02_(p[Param::kDeadVolume2]),
        a1_(p[Param::kPistonArea]),
        a2_(p[Param::kAreaRatio] * p[Param::kPistonArea]),
        stroke_(p[Param::kStroke]),
        supply_(p[Param::kSupplyPressure]),
        lo_(-p[Param::kDeadVolume1] / p[Param::kPistonArea]),
        hi_(p[Param::kStroke] +
            p[Param::kDeadVolume2] /
                (p[Param::kAreaRatio] * p[Param::kPistonArea])) {}

  // Empty when x_p leaves both chambers a positive volume.
  bool Inside(double xp) const { return xp > lo_ && xp < hi_; }
  std::string Why(double xp) const {
    const bool cap = xp <= lo_;
    return std::string(cap ? "the cap-side chamber volume V1 = V01 + A1 x_p"
                           : "the rod-side chamber volume V2 = V02 + A2 (L - "
                             "x_p)") +
           " is not positive at x_p = " + Num(xp) + " m (limit " +
           Num(cap ? lo_ : hi_) +
           " m): the load has crushed the oil column through the end stop; "
           "cylinder.stop_stiffness or the dead volume is too small for this "
           "run";
  }

  // What the last good state [x_p, v_p, p1, p2, ...] says about a failure
  // that the right-hand side did not refuse: a chamber squeezed to a
  // sliver of its dead volume, or a pressure far outside the supply range,
  // is the model leaving its validity; empty when neither.
  std::string Diagnose(const double* x) const {
    const double v1 = v01_ + a1_ * x[kXp];
    const double v2 = v02_ + a2_ * (stroke_ - x[kXp]);
    std::string why;
    if (v1 < 0.01 * v01_ || v2 < 0.01 * v02_) {
      const bool cap = v1 < 0.01 * v01_;
      why = std::string(cap ? "the cap-side chamber is squeezed to V1 = "
                            : "the rod-side chamber is squeezed to V2 = ") +
            Num(cap ? v1 : v2) +
            " m^3 (below 1 % of its dead volume) at x_p = " + Num(x[kXp]) +
            " m: the load drives the piston through the end stop; "
            "cylinder.stop_stiffness or the dead volume is too small for this "
            "run";
    }
    for (const int i : {kP1, kP2}) {
      if (std::abs(x[i]) > 100 * supply_) {
        why += std::string(why.empty() ? "" : "; ") + (i == kP1 ? "p1" : "p2") +
               " = " + Num(x[i]) + " Pa, over 100 times the supply pressure";
        break;
      }
    }
    return why.empty() ? "" : ": " + why;
  }

 private:
  double v01_, v02_, a1_, a2_, stroke_, supply_;
  double lo_, hi_;
};

}  // namespace

bool SimulatorOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  if (!(rtol > 0 && rtol < 1)) {
    return fail("rtol = " + Num(rtol) + " must lie in (0, 1)");
  }
  static constexpr const char* kNames[kNumStates] = {"x_p", "v_p", "p1",
                                                     "p2",  "x_s", "v_s"};
  for (int i = 0; i < kNumStates; ++i) {
    if (!(atol[i] > 0 && std::isfinite(atol[i]))) {
      return fail(std::string("atol of ") + kNames[i] + " = " + Num(atol[i]) +
                  " must be positive and finite");
    }
  }
  if (!(max_step >= 0 && std::isfinite(max_step))) {
    return fail("max_step = " + Num(max_step) + " must be >= 0 and finite");
  }
  if (max_steps <= 0) {
    return fail("max_steps = " + std::to_string(max_steps) +
                " must be positive");
  }
  return true;
}

std::string ToString(SimulationStatus status) {
  switch (status) {
    case SimulationStatus::kSuccess:
      return "success";
    case SimulationStatus::kSolverFailure:
      return "solver failure";
    case SimulationStatus::kEndStop:
      return "end stop reached";
    case SimulationStatus::kInvalidInput:
      return "invalid input";
  }
  return "unknown";
}

std::string SimulationSummary::BriefReport() const {
  std::ostringstream os;
  os << "simulation: " << ToString(status) << ", t_end " << Num(t_end) << " s, "
     << steps << " steps, " << rhs_evals << " rhs evals, " << jac_evals
     << " jacobian evals, " << restarts << " restarts, " << Num(wall_time)
     << " s wall";
  if (end_stop_contact) {
    os << "; piston touched an end stop first at t = "
       << Num(first_contact_time) << " s";
  }
  if (!message.empty()) os << "; " << message;
  return os.str();
}

void Trajectory::Clear() {
  t.clear();
  x.clear();
  u.clear();
  accel.clear();
}

std::string FormatTrajectoryCsv(const Trajectory& tr) {
  std::string out = "t,u,x_p,v_p,a_p,p1,p2,x_s,v_s\n";
  out.reserve(out.size() + tr.t.size() * 120);
  char buf[320];
  for (std::size_t k = 0; k < tr.t.size(); ++k) {
    const State& x = tr.x[k];
    const int n = std::snprintf(
        buf, sizeof buf,
        "%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n", tr.t[k],
        tr.u[k], x[kXp], x[kVp], tr.accel[k], x[kP1], x[kP2], x[kXs], x[kVs]);
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

std::vector<double> UniformTimes(double t0, double t_end, double dt) {
  if (!(dt > 0) || !(t_end >= t0) || !std::isfinite(t_end) ||
      !std::isfinite(t0)) {
    throw std::invalid_argument("output times need dt > 0 and t_end >= t0");
  }
  const auto n = static_cast<std::size_t>(std::floor((t_end - t0) / dt + 1e-6));
  std::vector<double> t(n + 1);
  // Multiplying instead of accumulating keeps the grid free of drift.
  for (std::size_t k = 0; k <= n; ++k) t[k] = t0 + static_cast<double>(k) * dt;
  return t;
}

// The closed-loop path: with the coil voltage held over each sample, the
// spool has a closed form (ExactSpool), so only the four hydraulic states
// are integrated, and the integrator is not restarted when the voltage
// changes: the spool position it sees is continuously differentiable across
// samples, unlike the spool acceleration the six-state system would see.
// The integrator is restarted only when the load force jumps.
class HeldInputIntegrator {
 public:
  static constexpr int kN = 4;

  HeldInputIntegrator(const Parameters& params, const SimulatorOptions& o)
      : params_(params),
        options_(o),
        limits_(params),
        spool_(params),
        y_(kN, ctx_.get()),
        atol_(kN, ctx_.get()),
        jac_matrix_(kN, ctx_.get()),
        solver_(kN, ctx_.get()),
        mem_(ctx_.get()) {
    for (int i = 0; i < kN; ++i) {
      y_.data()[i] = 0;
      atol_.data()[i] = o.atol[i];
    }
    sundials::UseSmallVectorOps(y_.get());
    void* m = mem_.get();
    sundials::Check(CVodeInit(m, &Rhs, 0.0, y_.get()), "CVodeInit");
    sundials::Check(CVodeSetUserData(m, this), "CVodeSetUserData");
    sundials::Check(CVodeSVtolerances(m, o.rtol, atol_.get()),
                    "CVodeSVtolerances");
    sundials::Check(CVodeSetLinearSolver(m, solver_.get(), jac_matrix_.get()),
                    "CVodeSetLinearSolver");
    sundials::Check(CVodeSetJacFn(m, &Jac), "CVodeSetJacFn");
    sundials::Check(CVodeSetMaxNumSteps(m, o.max_steps), "CVodeSetMaxNumSteps");
    if (o.max_step > 0) {
      sundials::Check(CVodeSetMaxStep(m, o.max_step), "CVodeSetMaxStep");
    }
    sundials::Check(CVodeSetErrHandlerFn(m, &ErrorHandler, this),
                    "CVodeSetErrHandlerFn");
    sundials::Check(CVodeRootInit(m, 2, &Roots), "CVodeRootInit");
    int directions[2] = {-1, 1};
    sundials::Check(CVodeSetRootDirection(m, directions),
                    "CVodeSetRootDirection");
  }

  void Invalidate() { fresh_ = false; }

  // Advances the state x from t to t1 with the input held; fills the
  // counters of this interval into *s. Returns false on failure.
  bool Advance(double t, double t1, const DriveInput& in, State* x,
               SimulationSummary* s) {
    void* m = mem_.get();
    if (!fresh_ || in.force != input_.force || t != t_now_) {
      for (int i = 0; i < kN; ++i) y_.data()[i] = (*x)[i];
      sundials::Check(CVodeReInit(m, t, y_.get()), "CVodeReInit");
      AddCounters(&base_);
      fresh_ = true;
      ++s->restarts;
    }
    spool0_ = {(*x)[kXs], (*x)[kVs]};
    input_ = in;
    t_hold_ = t;
    sundials::Check(CVodeSetStopTime(m, t1), "CVodeSetStopTime");
    const Counters before = Totals();
    double t_now = t;
    while (t_now < t1) {
      realtype t_ret = t_now;
      last_error_.clear();
      chamber_note_.clear();
      const int flag = CVode(m, t1, y_.get(), &t_ret, CV_NORMAL);
      if (flag < 0) {
        fresh_ = false;
        realtype t_fail = t_now;
        CVodeGetCurrentTime(m, &t_fail);
        s->status = SimulationStatus::kSolverFailure;
        s->solver_flag = flag;
        s->t_end = t_fail;
        s->message = "CVODES failed at t = " + Num(t_fail) + " s with " +
                     sundials::FlagName(flag) +
                     (last_error_.empty() ? "" : " (" + last_error_ + ")") +
                     (chamber_note_.empty() ? limits_.Diagnose(y_.data())
                                            : ": " + chamber_note_);
        return Finish(before, s);
      }
      t_now = t_ret;
      if (flag == CV_ROOT_RETURN) {
        if (!s->end_stop_contact) {
          s->end_stop_contact = true;
          s->first_contact_time = t_ret;
        }
        if (options_.end_stop == EndStopPolicy::kError) {
          int found[2] = {0, 0};
          CVodeGetRootInfo(m, found);
          fresh_ = false;
          s->status = SimulationStatus::kEndStop;
          s->t_end = t_ret;
          s->message = std::string("piston reached the end stop at x_p = ") +
                       (found[0] != 0 ? "0" : Num(params_[Param::kStroke])) +
                       " m at t = " + Num(t_ret) + " s";
          for (int i = 0; i < kN; ++i) (*x)[i] = y_.data()[i];
          const SpoolState sp = SpoolAt(t_ret);
          (*x)[kXs] = sp.x;
          (*x)[kVs] = sp.v;
          return Finish(before, s);
        }
      }
    }
    t_now_ = t1;
    for (int i = 0; i < kN; ++i) (*x)[i] = y_.data()[i];
    const SpoolState sp = SpoolAt(t1);
    (*x)[kXs] = sp.x;
    (*x)[kVs] = sp.v;
    s->t_end = t1;
    return Finish(before, s);
  }

 private:
  struct Counters {
    long steps = 0, rhs = 0, jac = 0, etf = 0;
  };

  void AddCounters(Counters* c) const {
    long v = 0;
    void* m = mem_.get();
    if (CVodeGetNumSteps(m, &v) == CV_SUCCESS) c->steps += v;
    if (CVodeGetNumRhsEvals(m, &v) == CV_SUCCESS) c->rhs += v;
    if (CVodeGetNumJacEvals(m, &v) == CV_SUCCESS) c->jac += v;
    if (CVodeGetNumErrTestFails(m, &v) == CV_SUCCESS) c->etf += v;
  }
  Counters Totals() const {
    Counters c = base_;
    AddCounters(&c);
    return c;
  }
  bool Finish(const Counters& before, SimulationSummary* s) const {
    const Counters after = Totals();
    s->steps += after.steps - before.steps;
    s->rhs_evals += after.rhs - before.rhs;
    s->jac_evals += after.jac - before.jac;
    s->error_test_failures += after.etf - before.etf;
    return s->ok();
  }

  SpoolState SpoolAt(double t) const {
    if (options_.ideal_spool) return {spool_.StaticPosition(input_.u), 0.0};
    return spool_.Propagate(spool0_, input_.u, std::max(0.0, t - t_hold_));
  }

  void FullState(double t, const double* y, double* x) const {
    for (int i = 0; i < kN; ++i) x[i] = y[i];
    const SpoolState sp = SpoolAt(t);
    x[kXs] = sp.x;
    x[kVs] = sp.v;
  }

  static int Rhs(realtype t, N_Vector yv, N_Vector ydot, void* data) {
    auto* self = static_cast<HeldInputIntegrator*>(data);
    double x[kNumStates], dx[kNumStates];
    self->FullState(t, NV_DATA_S(yv), x);
    if (!self->limits_.Inside(x[kXp])) {
      self->chamber_note_ = self->limits_.Why(x[kXp]);
      return 1;  // recoverable: a smaller step may stay inside
    }
    DriveModel::Derivatives<double>(self->params_.values(), x, self->input_.u,
                                    self->input_.force, dx, nullptr);
    double* out = NV_DATA_S(ydot);
    for (int i = 0; i < kN; ++i) {
      if (!std::isfinite(dx[i])) return 1;
      out[i] = dx[i];
    }
    return 0;
  }

  static int Jac(realtype t, N_Vector yv, N_Vector, SUNMatrix jm, void* data,
                 N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<HeldInputIntegrator*>(data);
    double x[kNumStates];
    self->FullState(t, NV_DATA_S(yv), x);
    Jacobian j;
    DriveModel::StateJacobian(self->params_.values(), x, self->input_.u,
                              self->input_.force, &j);
    for (int r = 0; r < kN; ++r) {
      for (int c = 0; c < kN; ++c) {
        if (!std::isfinite(j[r][c])) return 1;
        SM_ELEMENT_D(jm, r, c) = j[r][c];
      }
    }
    return 0;
  }

  static int Roots(realtype, N_Vector yv, realtype* g, void* data) {
    auto* self = static_cast<HeldInputIntegrator*>(data);
    const double xp = NV_DATA_S(yv)[kXp];
    g[0] = xp;
    g[1] = xp - self->params_[Param::kStroke];
    return 0;
  }

  static void ErrorHandler(int, const char* module, const char* function,
                           char* msg, void* data) {
    auto* self = static_cast<HeldInputIntegrator*>(data);
    self->last_error_ = std::string(module) + "::" + function + ": " + msg;
  }

  const Parameters& params_;
  SimulatorOptions options_;
  ChamberLimits limits_;
  ExactSpool spool_;
  sundials::Context ctx_;
  sundials::Vector y_;
  sundials::Vector atol_;
  sundials::DenseMatrix jac_matrix_;
  sundials::SmallDenseLinearSolver solver_;
  sundials::CvodeMemory mem_;
  bool fresh_ = false;  // does the CVODES history belong to this run?
  double t_now_ = 0;
  DriveInput input_;
  SpoolState spool0_;
  double t_hold_ = 0;
  Counters base_;
  std::string last_error_;
  std::string chamber_note_;  // why the right-hand side refused a state
};

struct Simulator::Impl {
  Parameters params;
  SimulatorOptions options;
  ChamberLimits limits;
  sundials::Context ctx;
  sundials::Vector y;
  sundials::Vector atol;
  sundials::DenseMatrix jac_matrix;
  sundials::SmallDenseLinearSolver solver;
  sundials::CvodeMemory mem;
  sundials::Vector interp;                    // interpolated output state
  std::unique_ptr<HeldInputIntegrator> held;  // made on first AdvanceTo
  State held_state{};  // state of the held-input path at t_current

  // What drives the right-hand side now: either signals or a constant input.
  const Signal* u_signal = nullptr;
  const Signal* force_signal = nullptr;
  double segment_end = kInf;  // the next breakpoint of the signals
  DriveInput constant_input;
  // The last InputAt result (see there); NaN when invalid.
  mutable double cached_t = std::numeric_limits<double>::quiet_NaN();
  mutable double cached_segment_end = 0;
  mutable DriveInput cached_input;
  double t_current = 0;
  std::string last_error;
  std::string chamber_note;  // why the right-hand side refused a state

  // Counters of completed (re-initialised) integration pieces.
  long steps = 0, rhs_evals = 0, jac_evals = 0, err_fails = 0;
  long restarts = 0;

  Impl(const Parameters& p, const SimulatorOptions& o)
      : params(p),
        options(o),
        limits(p),
        y(kNumStates, ctx.get()),
        atol(kNumStates, ctx.get()),
        jac_matrix(kNumStates, ctx.get()),
        solver(kNumStates, ctx.get()),
        mem(ctx.get()),
        interp(kNumStates, ctx.get()) {
    for (int i = 0; i < kNumStates; ++i) {
      y.data()[i] = 0;
      atol.data()[i] = options.atol[i];
    }
    sundials::UseSmallVectorOps(y.get());
    // CVodeGetDky combines the history vectors with the output vector's
    // own operations, once per output.
    sundials::UseSmallVectorOps(interp.get());
    void* m = mem.get();
    sundials::Check(CVodeInit(m, &Impl::Rhs, 0.0, y.get()), "CVodeInit");
    sundials::Check(CVodeSetUserData(m, this), "CVodeSetUserData");
    sundials::Check(CVodeSVtolerances(m, options.rtol, atol.get()),
                    "CVodeSVtolerances");
    sundials::Check(CVodeSetLinearSolver(m, solver.get(), jac_matrix.get()),
                    "CVodeSetLinearSolver");
    sundials::Check(CVodeSetJacFn(m, &Impl::Jac), "CVodeSetJacFn");
    sundials::Check(CVodeSetMaxNumSteps(m, options.max_steps),
                    "CVodeSetMaxNumSteps");
    if (options.max_step > 0) {
      sundials::Check(CVodeSetMaxStep(m, options.max_step), "CVodeSetMaxStep");
    }
    sundials::Check(CVodeSetErrHandlerFn(m, &Impl::ErrorHandler, this),
                    "CVodeSetErrHandlerFn");
    sundials::Check(CVodeRootInit(m, 2, &Impl::Roots), "CVodeRootInit");
    // Roots only when x_p falls through 0 or through L.
    int directions[2] = {-1, 1};
    sundials::Check(CVodeSetRootDirection(m, directions),
                    "CVodeSetRootDirection");
  }

  DriveInput InputAt(double t) const {
    if (u_signal == nullptr) return constant_input;
    // Newton iterations evaluate the right-hand side several times at the
    // same t; a signal such as a multisine is worth evaluating once.
    if (t == cached_t && segment_end == cached_segment_end) return cached_input;
    // Inside a segment the inputs are their values on [start, segment_end);
    // at segment_end itself the left limit still belongs to this segment.
    const bool at_end = t >= segment_end;
    DriveInput in;
    in.u = at_end ? u_signal->LeftValue(segment_end) : u_signal->Value(t);
    if (force_signal != nullptr) {
      in.force = at_end ? force_signal->LeftValue(segment_end)
                        : force_signal->Value(t);
    } else {
      in.force = params[Param::kLoadForce];
    }
    cached_t = t;
    cached_segment_end = segment_end;
    cached_input = in;
    return in;
  }
  void ClearInputCache() {
    cached_t = std::numeric_limits<double>::quiet_NaN();
  }

  // With an ideal spool the spool states are not integrated: they are the
  // static response to the applied voltage.
  void ApplyIdealSpool(const DriveInput& in, double* x) const {
    const double u = DriveModel::SaturatedVoltage(params.values(), in.u);
    x[kXs] =
        0.3 * params[Param::kForceGain] * u / params[Param::kSpringStiffness];
    x[kVs] = 0.0;
  }

  static int Rhs(realtype t, N_Vector yv, N_Vector ydot, void* data) {
    auto* self = static_cast<Impl*>(data);
    double x[kNumStates];
    const double* y = NV_DATA_S(yv);
    for (int i = 0; i < kNumStates; ++i) x[i] = y[i];
    double* dx = NV_DATA_S(ydot);
    if (!self->limits.Inside(x[kXp])) {
      self->chamber_note = self->limits.Why(x[kXp]);
      return 1;  // recoverable: a smaller step may stay inside
    }
    const DriveInput in = self->InputAt(t);
    if (self->options.ideal_spool) self->ApplyIdealSpool(in, x);
    DriveModel::Derivatives<double>(self->params.values(), x, in.u, in.force,
                                    dx, nullptr);
    if (self->options.ideal_spool) dx[kXs] = dx[kVs] = 0.0;
    for (int i = 0; i < kNumStates; ++i) {
      // A recoverable error: CVODES retries with a smaller step.
      if (!std::isfinite(dx[i])) return 1;
    }
    return 0;
  }

  static int Jac(realtype t, N_Vector yv, N_Vector /*fy*/, SUNMatrix jm,
                 void* data, N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(data);
    const DriveInput in = self->InputAt(t);
    double x[kNumStates];
    const double* y = NV_DATA_S(yv);
    for (int i = 0; i < kNumStates; ++i) x[i] = y[i];
    if (self->options.ideal_spool) self->ApplyIdealSpool(in, x);
    Jacobian j;
    DriveModel::StateJacobian(self->params.values(), x, in.u, in.force, &j);
    if (self->options.ideal_spool) {
      // The spool states are inputs now, not unknowns.
      for (int r = 0; r < kNumStates; ++r) j[r][kXs] = j[r][kVs] = 0.0;
      j[kXs].fill(0.0);
      j[kVs].fill(0.0);
    }
    for (int r = 0; r < kNumStates; ++r) {
      for (int c = 0; c < kNumStates; ++c) {
        if (!std::isfinite(j[r][c])) return 1;
        SM_ELEMENT_D(jm, r, c) = j[r][c];
      }
    }
    return 0;
  }

  static int Roots(realtype /*t*/, N_Vector yv, realtype* g, void* data) {
    auto* self = static_cast<Impl*>(data);
    const double xp = NV_DATA_S(yv)[kXp];
    g[0] = xp;
    g[1] = xp - self->params[Param::kStroke];
    return 0;
  }

  static void ErrorHandler(int /*code*/, const char* module,
                           const char* function, char* msg, void* data) {
    auto* self = static_cast<Impl*>(data);
    self->last_error = std::string(module) + "::" + function + ": " + msg;
  }

  void AccumulateCounters() {
    long v = 0;
    void* m = mem.get();
    if (CVodeGetNumSteps(m, &v) == CV_SUCCESS) steps += v;
    if (CVodeGetNumRhsEvals(m, &v) == CV_SUCCESS) rhs_evals += v;
    if (CVodeGetNumJacEvals(m, &v) == CV_SUCCESS) jac_evals += v;
    if (CVodeGetNumErrTestFails(m, &v) == CV_SUCCESS) err_fails += v;
  }

  void ReInit(double t, const double* x) {
    AccumulateCounters();
    for (int i = 0; i < kNumStates; ++i) y.data()[i] = x[i];
    sundials::Check(CVodeReInit(mem.get(), t, y.get()), "CVodeReInit");
    t_current = t;
    ++restarts;
  }

  void ResetCounters() {
    steps = rhs_evals = jac_evals = err_fails = restarts = 0;
  }

  // Totals since ResetCounters: the finished pieces plus the current one.
  void FillCounters(SimulationSummary* s) const {
    long v = 0;
    void* m = mem.get();
    s->steps = steps + (CVodeGetNumSteps(m, &v) == CV_SUCCESS ? v : 0);
    s->rhs_evals =
        rhs_evals + (CVodeGetNumRhsEvals(m, &v) == CV_SUCCESS ? v : 0);
    s->jac_evals =
        jac_evals + (CVodeGetNumJacEvals(m, &v) == CV_SUCCESS ? v : 0);
    s->error_test_failures =
        err_fails + (CVodeGetNumErrTestFails(m, &v) == CV_SUCCESS ? v : 0);
    s->restarts = restarts;
  }

  // Handles the return of one CVode call; false (summary filled) on failure.
  bool HandleFlag(int flag, double t_ret, SimulationSummary* s) {
    void* m = mem.get();
    if (flag < 0) {
      s->status = SimulationStatus::kSolverFailure;
      s->solver_flag = flag;
      realtype t_fail = t_current;
      CVodeGetCurrentTime(m, &t_fail);
      s->t_end = t_fail;
      s->message = "CVODES failed at t = " + Num(t_fail) + " s with " +
                   sundials::FlagName(flag) +
                   (last_error.empty() ? "" : " (" + last_error + ")") +
                   (chamber_note.empty() ? limits.Diagnose(y.data())
                                         : ": " + chamber_note);
      return false;
    }
    if (flag == CV_ROOT_RETURN) {
      if (!s->end_stop_contact) {
        s->end_stop_contact = true;
        s->first_contact_time = t_ret;
      }
      if (options.end_stop == EndStopPolicy::kError) {
        int found[2] = {0, 0};
        CVodeGetRootInfo(m, found);
        s->status = SimulationStatus::kEndStop;
        s->t_end = t_ret;
        s->message = std::string("piston reached the end stop at x_p = ") +
                     (found[0] != 0 ? "0" : Num(params[Param::kStroke])) +
                     " m at t = " + Num(t_ret) + " s";
        return false;
      }
    }
    return true;
  }

  // Integrates exactly to t_target (the stop time or before it). y holds
  // the state at t_target afterwards.
  bool IntegrateTo(double t_target, SimulationSummary* s) {
    while (t_current < t_target) {
      realtype t_ret = t_current;
      last_error.clear();
      chamber_note.clear();
      const int flag = CVode(mem.get(), t_target, y.get(), &t_ret, CV_NORMAL);
      if (!HandleFlag(flag, t_ret, s)) return false;
      t_current = t_ret;
    }
    return true;
  }

  // Takes internal steps until the integrator has passed t_out (< the stop
  // time) and interpolates the state there into *x. Cheaper than a CV_NORMAL
  // call per output when outputs are denser than the steps.
  bool InterpolateAt(double t_out, double* x, SimulationSummary* s) {
    void* m = mem.get();
    realtype t_internal = t_current;
    CVodeGetCurrentTime(m, &t_internal);
    // CV_ONE_STEP calls never hit CVODES' own per-call step limit, so the
    // max_steps budget between two outputs is enforced here.
    long steps_taken = 0;
    while (t_internal < t_out) {
      if (++steps_taken > options.max_steps) {
        last_error =
            "more than max_steps = " + std::to_string(options.max_steps) +
            " internal steps before the output at t = " + Num(t_out) + " s";
        return HandleFlag(CV_TOO_MUCH_WORK, t_internal, s);
      }
      realtype t_ret = t_internal;
      last_error.clear();
      chamber_note.clear();
      const int flag = CVode(m, t_out, y.get(), &t_ret, CV_ONE_STEP);
      if (!HandleFlag(flag, t_ret, s)) return false;
      CVodeGetCurrentTime(m, &t_internal);
    }
    sundials::Vector& tmp = interp;
    const int flag = CVodeGetDky(m, t_out, 0, tmp.get());
    if (flag != CV_SUCCESS) return HandleFlag(flag, t_out, s);
    for (int i = 0; i < kNumStates; ++i) x[i] = tmp.data()[i];
    return true;
  }
};

Simulator::Simulator(const Parameters& params,
                     const SimulatorOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid simulator options: " + error);
  }
  if (!params.IsValid(&error)) throw std::invalid_argument(error);
  impl_ = std::make_unique<Impl>(params, options);
}

Simulator::~Simulator() = default;

const Parameters& Simulator::params() const { return impl_->params; }

void Simulator::Reset(double t0, const State& x0) {
  impl_->ReInit(t0, x0.data());
  impl_->ResetCounters();
  impl_->held_state = x0;
  if (impl_->held) impl_->held->Invalidate();
}

SimulationSummary Simulator::AdvanceTo(double t1, const DriveInput& input,
                                       State* x) {
  Impl& im = *impl_;
  SimulationSummary s;
  const auto start = std::chrono::steady_clock::now();
  auto finish = [&]() {
    s.wall_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    return s;
  };
  if (!(t1 >= im.t_current) || !std::isfinite(t1)) {
    s.status = SimulationStatus::kInvalidInput;
    s.message =
        "AdvanceTo: t1 = " + Num(t1) + " lies before t = " + Num(im.t_current);
    return finish();
  }
  if (im.options.exact_spool_hold) {
    if (!im.held) {
      im.held = std::make_unique<HeldInputIntegrator>(im.params, im.options);
    }
    State xs = im.held_state;
    if (im.held->Advance(im.t_current, t1, input, &xs, &s)) {
      im.t_current = t1;
    }
    im.held_state = xs;
    *x = xs;
    return finish();
  }
  // Six-state path: a new constant input is a discontinuity of the spool
  // acceleration, so the BDF history is restarted.
  double xnow[kNumStates];
  for (int i = 0; i < kNumStates; ++i) xnow[i] = im.y.data()[i];
  im.u_signal = nullptr;
  im.force_signal = nullptr;
  im.constant_input = input;
  im.segment_end = t1;
  im.ReInit(im.t_current, xnow);
  im.ResetCounters();  // the summary counts this interval only
  sundials::Check(CVodeSetStopTime(im.mem.get(), t1), "CVodeSetStopTime");
  if (im.IntegrateTo(t1, &s)) s.t_end = t1;
  for (int i = 0; i < kNumStates; ++i) (*x)[i] = im.y.data()[i];
  if (im.options.ideal_spool) im.ApplyIdealSpool(input, x->data());
  im.FillCounters(&s);
  s.restarts = 1;
  return finish();
}

SimulationSummary Simulator::Run(const Signal& u, const Signal* force,
                                 double t0, const State& x0,
                                 std::span<const double> times,
                                 Trajectory* out) {
  Impl& im = *impl_;
  SimulationSummary s;
  const auto start = std::chrono::steady_clock::now();
  out->Clear();
  auto finish = [&]() {
    im.FillCounters(&s);
    s.wall_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    im.u_signal = nullptr;
    im.force_signal = nullptr;
    return s;
  };
  for (std::size_t k = 0; k < times.size(); ++k) {
    if (!std::isfinite(times[k]) || times[k] < t0 ||
        (k > 0 && times[k] < times[k - 1])) {
      s.status = SimulationStatus::kInvalidInput;
      s.message = "output time " + std::to_string(k) + " (" + Num(times[k]) +
                  " s) is not finite, before t0 or out of order";
      return finish();
    }
  }
  for (int i = 0; i < kNumStates; ++i) {
    if (!std::isfinite(x0[i])) {
      s.status = SimulationStatus::kInvalidInput;
      s.message =
          "initial state component " + std::to_string(i) + " is not finite";
      return finish();
    }
  }
  im.u_signal = &u;
  im.force_signal = force;
  im.ClearInputCache();
  im.ReInit(t0, x0.data());
  im.ResetCounters();

  auto next_break = [&](double t) {
    double b = u.NextBreak(t);
    if (force != nullptr) b = std::min(b, force->NextBreak(t));
    return b;
  };
  // CVODES keeps an old stop time across CVodeReInit, so one is always set:
  // the next breakpoint, or the last output time when there is none.
  const double t_last = times.empty() ? t0 : times.back();
  auto set_segment = [&](double t) {
    im.segment_end = next_break(t);
    const double stop = std::min(im.segment_end, t_last);
    if (stop > t) {
      sundials::Check(CVodeSetStopTime(im.mem.get(), stop), "CVodeSetStopTime");
    }
  };
  auto record = [&](double t, State x) {
    DriveInput in;
    in.u = u.Value(t);
    in.force =
        force != nullptr ? force->Value(t) : im.params[Param::kLoadForce];
    if (im.options.ideal_spool) im.ApplyIdealSpool(in, x.data());
    State dx;
    DriveModel::Derivatives<double>(im.params.values(), x.data(), in.u,
                                    in.force, dx.data(), nullptr);
    out->t.push_back(t);
    out->x.push_back(x);
    out->u.push_back(DriveModel::SaturatedVoltage(im.params.values(), in.u));
    out->accel.push_back(dx[kVp]);
  };

  set_segment(t0);
  out->t.reserve(times.size());
  out->x.reserve(times.size());
  out->u.reserve(times.size());
  out->accel.reserve(times.size());
  for (const double t_out : times) {
    // Cross every breakpoint before t_out, restarting the BDF history there.
    while (im.segment_end <= t_out) {
      if (!im.IntegrateTo(im.segment_end, &s)) return finish();
      double xb[kNumStates];
      for (int i = 0; i < kNumStates; ++i) xb[i] = im.y.data()[i];
      const double t_break = im.segment_end;
      im.ReInit(t_break, xb);
      set_segment(t_break);
    }
    State x;
    if (t_out == im.t_current) {
      for (int i = 0; i < kNumStates; ++i) x[i] = im.y.data()[i];
    } else if (!im.InterpolateAt(t_out, x.data(), &s)) {
      return finish();
    }
    record(t_out, x);
  }
  s.t_end = times.empty() ? t0 : times.back();
  return finish();
}

}  // namespace hsd
