// CvodesDriver: the CVODES set-up, the callbacks that forward to the
// CvodesSystem, the failure text and the counters.
#include "hsd/model/internal/cvodes_driver.h"

#include <cstdio>
#include <stdexcept>
#include <utility>

#include "hsd/model/internal/text.h"
#include "sundials_raii.h"

namespace hsd::internal {
namespace {

constexpr auto Num = Sig9;  // hsd/model/internal/text.h

// Adds CVODES' counts since its last (re-)initialisation to *c.
void AddCounts(void* mem, CvodesCounters* c) {
  long v = 0;
  if (CVodeGetNumSteps(mem, &v) == CV_SUCCESS) c->steps += v;
  if (CVodeGetNumRhsEvals(mem, &v) == CV_SUCCESS) c->rhs_evals += v;
  if (CVodeGetNumJacEvals(mem, &v) == CV_SUCCESS) c->jac_evals += v;
  if (CVodeGetNumErrTestFails(mem, &v) == CV_SUCCESS) {
    c->error_test_failures += v;
  }
}

}  // namespace

struct CvodesDriver::Impl {
  CvodesSystem* system;
  std::string name;
  double stroke;
  int n;
  int block;
  SundialsContext ctx;
  SerialVector y;
  SerialVector atol;
  SerialVector dky;  // CVodeGetDky's output: it has the small operations too
  DenseMatrix matrix;
  BlockDenseLinearSolver solver;
  CvodeMemory mem;
  int failure_flag = 0;
  std::string last_error;  // SUNDIALS' last message, through ErrorHandler
  std::string refusal;     // why the right-hand side refused a state
  CvodesCounters base;     // the counts of finished pieces

  Impl(CvodesSystem* sys, const CvodesSettings& s)
      : system(sys),
        name(s.name),
        stroke(s.end_stop_stroke),
        n(static_cast<int>(s.atol.size())),
        block(s.block > 0 ? s.block : n),
        y(n, ctx.get()),
        atol(n, ctx.get()),
        dky(n, ctx.get()),
        matrix(block, ctx.get()),
        solver(block, ctx.get()),
        mem(ctx.get()) {
    for (int i = 0; i < n; ++i) {
      y.data()[i] = 0;
      atol.data()[i] = s.atol[static_cast<std::size_t>(i)];
    }
    void* m = mem.get();
    // First, so that every later message reaches the handler.
    Check(CVodeSetErrHandlerFn(m, &ErrorHandler, this), "CVodeSetErrHandlerFn");
    Check(CVodeInit(m, &Rhs, 0.0, y.get()), "CVodeInit");
    Check(CVodeSetUserData(m, this), "CVodeSetUserData");
    Check(CVodeSVtolerances(m, s.rtol, atol.get()), "CVodeSVtolerances");
    Check(CVodeSetLinearSolver(m, solver.get(), matrix.get()),
          "CVodeSetLinearSolver");
    Check(CVodeSetJacFn(m, &Jac), "CVodeSetJacFn");
    Check(CVodeSetMaxNumSteps(m, s.max_steps), "CVodeSetMaxNumSteps");
    if (s.max_step > 0) {
      Check(CVodeSetMaxStep(m, s.max_step), "CVodeSetMaxStep");
    }
    if (stroke > 0) {
      Check(CVodeRootInit(m, 2, &Roots), "CVodeRootInit");
      // Roots only when x_p falls through 0 or rises through L.
      int directions[2] = {-1, 1};
      Check(CVodeSetRootDirection(m, directions), "CVodeSetRootDirection");
    }
  }

  // Set-up calls fail only on programming errors (bad arguments).
  void Check(int flag, const char* call) const {
    if (flag < 0) {
      throw std::runtime_error(
          std::string(call) + " failed with " + CvodeFlagName(flag) +
          (last_error.empty() ? "" : " (" + last_error + ")"));
    }
  }

  CvodesStatus Call(double t_out, double* t, int task) {
    last_error.clear();
    refusal.clear();
    const int flag = CVode(mem.get(), t_out, y.get(), t, task);
    if (flag < 0) {
      failure_flag = flag;
      return CvodesStatus::kFailure;
    }
    return flag == CV_ROOT_RETURN ? CvodesStatus::kEndStop
                                  : CvodesStatus::kSuccess;
  }

  static int Rhs(realtype t, N_Vector yv, N_Vector ydot, void* data) {
    return static_cast<Impl*>(data)->system->Rhs(t, NV_DATA_S(yv),
                                                 NV_DATA_S(ydot));
  }

  static int Jac(realtype t, N_Vector yv, N_Vector /*fy*/, SUNMatrix jm,
                 void* data, N_Vector, N_Vector, N_Vector) {
    return static_cast<Impl*>(data)->system->Jacobian(t, NV_DATA_S(yv),
                                                      SM_DATA_D(jm));
  }

  static int Roots(realtype /*t*/, N_Vector yv, realtype* g, void* data) {
    const double xp = NV_DATA_S(yv)[0];
    g[0] = xp;
    g[1] = xp - static_cast<Impl*>(data)->stroke;
    return 0;
  }

  static void ErrorHandler(int /*code*/, const char* module,
                           const char* function, char* msg, void* data) {
    static_cast<Impl*>(data)->last_error =
        std::string(module) + "::" + function + ": " + msg;
  }
};

CvodesDriver::CvodesDriver(CvodesSystem* system, const CvodesSettings& settings)
    : impl_(std::make_unique<Impl>(system, settings)) {}

CvodesDriver::~CvodesDriver() = default;

double* CvodesDriver::y() { return impl_->y.data(); }
const double* CvodesDriver::y() const { return impl_->y.data(); }

void CvodesDriver::Restart(double t) {
  Impl& im = *impl_;
  AddCounts(im.mem.get(), &im.base);
  ++im.base.restarts;
  im.Check(CVodeReInit(im.mem.get(), t, im.y.get()), "CVodeReInit");
}

void CvodesDriver::SetStopTime(double t) {
  impl_->Check(CVodeSetStopTime(impl_->mem.get(), t), "CVodeSetStopTime");
}

CvodesStatus CvodesDriver::Advance(double t_out, double* t) {
  return impl_->Call(t_out, t, CV_NORMAL);
}

CvodesStatus CvodesDriver::Step(double t_out, double* t) {
  return impl_->Call(t_out, t, CV_ONE_STEP);
}

bool CvodesDriver::Interpolate(double t, double* out) {
  Impl& im = *impl_;
  const int flag = CVodeGetDky(im.mem.get(), t, 0, im.dky.get());
  if (flag != CV_SUCCESS) {
    im.failure_flag = flag;
    return false;
  }
  for (int i = 0; i < im.n; ++i) out[i] = im.dky.data()[i];
  return true;
}

double CvodesDriver::CurrentTime() const {
  realtype t = 0;
  CVodeGetCurrentTime(impl_->mem.get(), &t);
  return t;
}

void CvodesDriver::Refuse(std::string why) { impl_->refusal = std::move(why); }

void CvodesDriver::FailTooMuchWork(std::string why) {
  impl_->failure_flag = CV_TOO_MUCH_WORK;
  impl_->last_error = std::move(why);
}

int CvodesDriver::failure_flag() const { return impl_->failure_flag; }

std::string CvodesDriver::FailureMessage() const {
  const Impl& im = *impl_;
  return im.name + " failed at t = " + Num(CurrentTime()) + " s with " +
         CvodeFlagName(im.failure_flag) +
         (im.last_error.empty() ? "" : " (" + im.last_error + ")") +
         (im.refusal.empty() ? im.system->Diagnose(im.y.data())
                             : ": " + im.refusal);
}

std::string CvodesDriver::EndStopMessage(double t) const {
  int found[2] = {0, 0};
  CVodeGetRootInfo(impl_->mem.get(), found);
  return std::string("piston reached the end stop at x_p = ") +
         (found[0] != 0 ? "0" : Num(impl_->stroke)) + " m at t = " + Num(t) +
         " s";
}

CvodesCounters CvodesDriver::Totals() const {
  CvodesCounters c = impl_->base;
  AddCounts(impl_->mem.get(), &c);
  return c;
}

void CvodesDriver::ResetCounters() { impl_->base = {}; }

}  // namespace hsd::internal
