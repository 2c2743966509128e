#include "segment_integrator.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "hsd/model/drive_model.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/sundials_raii.h"

namespace hsd::internal_identify {
namespace {

// Free-parameter derivatives are carried in chunks of this many parameters:
// the default set (8) takes one pass of the right-hand side.
constexpr int kChunk = 8;
using Jet = ceres::Jet<double, kChunk>;

constexpr auto Num = internal::Sig9;  // hsd/model/internal/text.h

// In-place LU with partial pivoting of the column-major 4 x 4 matrix d;
// false when it is singular.
bool LuFactor4(double* d, int* pivots) {
  auto at = [d](int i, int j) -> double& { return d[j * 4 + i]; };
  for (int k = 0; k < 4; ++k) {
    int p = k;
    double best = std::abs(at(k, k));
    for (int i = k + 1; i < 4; ++i) {
      if (std::abs(at(i, k)) > best) best = std::abs(at(i, k)), p = i;
    }
    pivots[k] = p;
    if (best == 0) return false;
    if (p != k) {
      for (int j = 0; j < 4; ++j) std::swap(at(k, j), at(p, j));
    }
    const double inv = 1.0 / at(k, k);
    for (int i = k + 1; i < 4; ++i) {
      const double l = at(i, k) * inv;
      at(i, k) = l;
      for (int j = k + 1; j < 4; ++j) at(i, j) -= l * at(k, j);
    }
  }
  return true;
}

// Solves in place with the factors of LuFactor4.
void LuSolve4(const double* d, const int* pivots, double* x) {
  for (int k = 0; k < 4; ++k) {
    if (pivots[k] != k) std::swap(x[k], x[pivots[k]]);
  }
  for (int i = 1; i < 4; ++i) {
    for (int j = 0; j < i; ++j) x[i] -= d[j * 4 + i] * x[j];
  }
  for (int i = 3; i >= 0; --i) {
    for (int j = i + 1; j < 4; ++j) x[i] -= d[j * 4 + i] * x[j];
    x[i] /= d[i * 4 + i];
  }
}

// The Newton systems of the states augmented with their sensitivities,
// (I - gamma F_y) dy = b, with F_y approximated by its block diagonal
// diag(J, ..., J): the sensitivity rows also depend on the states (through
// d(J s)/dx), but dropping that lower block only slows the modified Newton
// iteration a little, as in CVODES' simultaneous corrector, while every
// block shares one 4 x 4 factorisation. CVODES hands the solver the 4 x 4
// matrix I - gamma J that the Jacobian function fills; the solve applies
// its factors to each 4-element block of the right-hand side.
struct BlockSolverContent {
  int pivots[4] = {0, 1, 2, 3};
  sunindextype last_flag = 0;
};

BlockSolverContent* Content(SUNLinearSolver s) {
  return static_cast<BlockSolverContent*>(s->content);
}
SUNLinearSolver_Type BlockGetType(SUNLinearSolver) {
  return SUNLINEARSOLVER_DIRECT;
}
SUNLinearSolver_ID BlockGetId(SUNLinearSolver) {
  return SUNLINEARSOLVER_CUSTOM;
}
int BlockInitialize(SUNLinearSolver s) {
  Content(s)->last_flag = 0;
  return SUNLS_SUCCESS;
}
int BlockSetup(SUNLinearSolver s, SUNMatrix a) {
  BlockSolverContent* c = Content(s);
  if (!LuFactor4(SM_DATA_D(a), c->pivots)) {
    c->last_flag = 1;
    return SUNLS_LUFACT_FAIL;  // recoverable: CVODES retries
  }
  c->last_flag = 0;
  return SUNLS_SUCCESS;
}
int BlockSolve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b,
               realtype) {
  const double* d = SM_DATA_D(a);
  const int* pivots = Content(s)->pivots;
  const sunindextype n = NV_LENGTH_S(x);
  double* xd = NV_DATA_S(x);
  const double* bd = NV_DATA_S(b);
  if (xd != bd) std::copy(bd, bd + n, xd);
  for (sunindextype k = 0; k < n; k += kNumHydraulic) {
    LuSolve4(d, pivots, xd + k);
  }
  return SUNLS_SUCCESS;
}
sunindextype BlockLastFlag(SUNLinearSolver s) { return Content(s)->last_flag; }
int BlockFree(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete Content(s);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

class BlockLinearSolver {
 public:
  explicit BlockLinearSolver(SUNContext ctx) : ls_(SUNLinSolNewEmpty(ctx)) {
    if (ls_ == nullptr) throw std::runtime_error("SUNLinSolNewEmpty failed");
    ls_->ops->gettype = BlockGetType;
    ls_->ops->getid = BlockGetId;
    ls_->ops->initialize = BlockInitialize;
    ls_->ops->setup = BlockSetup;
    ls_->ops->solve = BlockSolve;
    ls_->ops->lastflag = BlockLastFlag;
    ls_->ops->free = BlockFree;
    ls_->content = new BlockSolverContent;
  }
  ~BlockLinearSolver() { SUNLinSolFree(ls_); }
  BlockLinearSolver(const BlockLinearSolver&) = delete;
  BlockLinearSolver& operator=(const BlockLinearSolver&) = delete;
  SUNLinearSolver get() const { return ls_; }

 private:
  SUNLinearSolver ls_;
};

}  // namespace

// One CVODE integrator of the 4 hydraulic states, or of the states and
// their ns sensitivity columns as one system of 4 (1 + ns) equations:
//   x' = f(x; theta),  s_c' = J(x) s_c + df/dtheta_c (zero for the state
//   columns),
// the forward sensitivity equations with J the analytic state Jacobian and
// df/dtheta the dual part of the one right-hand side evaluated with dual
// parameters. Integrating them as one system (rather than through the
// CVODES sensitivity module) keeps every vector operation on one
// contiguous array: with 12 sensitivity vectors of 4 elements, the module
// spent most of its time in per-vector calls (measured: 85 % of a Jacobian
// pass, the model itself 11 %). The error test covers the sensitivities
// with the states' tolerances, as CVodeSensEEtolerances with unit scales
// does.
struct SegmentIntegrator::System {
  SegmentIntegrator::Impl* owner;
  int ns;
  int n;
  sundials::Vector y;
  sundials::Vector atol;
  sundials::DenseMatrix matrix;
  BlockLinearSolver solver;
  sundials::CvodeMemory mem;
  bool initialised = false;

  System(SegmentIntegrator::Impl* o, int num_sens, SUNContext ctx)
      : owner(o),
        ns(num_sens),
        n(kNumHydraulic * (1 + num_sens)),
        y(n, ctx),
        atol(n, ctx),
        matrix(kNumHydraulic, ctx),
        solver(ctx),
        mem(ctx) {
    sundials::UseSmallVectorOps(y.get());
    sundials::UseSmallVectorOps(atol.get());
    for (int i = 0; i < n; ++i) y.data()[i] = 0;
  }
};

struct SegmentIntegrator::Impl {
  const HydraulicLog& log;
  std::array<double, kNumHydraulic> scale;
  IntegratorTolerances tol;
  int n_theta;
  int ns;
  sundials::Context ctx;
  std::optional<System> plain;      // states only
  std::optional<System> augmented;  // states and sensitivities
  System* active = nullptr;

  // The parameters of the current run, as doubles and as one dual-number
  // vector per chunk of free parameters (each seeded with dp/dtheta).
  ParamVector<double> p;
  std::vector<ParamVector<Jet>> p_jet;
  double force_now = 0;
  std::string last_error;

  Impl(const HydraulicLog& l, const std::array<double, kNumHydraulic>& s,
       const IntegratorTolerances& t)
      : log(l),
        scale(s),
        tol(t),
        n_theta(static_cast<int>(l.free.size())),
        ns(n_theta + kNumHydraulic) {
    p_jet.resize(static_cast<std::size_t>((n_theta + kChunk - 1) / kChunk));
  }

  // The six-state vector at t: the hydraulic states and the exact spool.
  void FullState(double t, const double* yv, double* x) const {
    for (int i = 0; i < kNumHydraulic; ++i) x[i] = yv[i];
    const SpoolState s = log.spool->At(t);
    x[kXs] = s.x;
    x[kVs] = s.v;
  }

  // The hydraulic rows do not read u (only the spool rows do, and the spool
  // comes from its exact trajectory), so u is passed as 0.
  static int Rhs(realtype t, N_Vector yv, N_Vector ydot, void* data) {
    auto* sys = static_cast<System*>(data);
    Impl* self = sys->owner;
    const double* in = N_VGetArrayPointer(yv);
    double* out = N_VGetArrayPointer(ydot);
    double x[kNumStates];
    self->FullState(t, in, x);
    if (sys->ns == 0) {
      double dx[kNumStates];
      DriveModel::Derivatives<double>(self->p, x, 0.0, self->force_now, dx,
                                      nullptr);
      for (int i = 0; i < kNumHydraulic; ++i) out[i] = dx[i];
    } else {
      Jacobian j;
      DriveModel::StateJacobian(self->p, x, 0.0, self->force_now, &j);
      for (int c = 0; c < sys->ns; ++c) {
        const double* s = in + kNumHydraulic * (c + 1);
        double* ds = out + kNumHydraulic * (c + 1);
        for (int r = 0; r < kNumHydraulic; ++r) {
          double acc = 0;
          for (int k = 0; k < kNumHydraulic; ++k) acc += j[r][k] * s[k];
          ds[r] = acc;
        }
      }
      Jet xj[kNumStates], dxj[kNumStates];
      for (int i = 0; i < kNumStates; ++i) xj[i] = Jet(x[i]);
      for (std::size_t chunk = 0; chunk < self->p_jet.size(); ++chunk) {
        DriveModel::Derivatives<Jet>(self->p_jet[chunk], xj, 0.0,
                                     self->force_now, dxj, nullptr);
        const int first = static_cast<int>(chunk) * kChunk;
        const int count = std::min(kChunk, self->n_theta - first);
        for (int i = 0; i < count; ++i) {
          double* ds = out + kNumHydraulic * (first + i + 1);
          for (int r = 0; r < kNumHydraulic; ++r) ds[r] += dxj[r].v[i];
        }
      }
      // The value part is the double right-hand side, operation for
      // operation; without free parameters there is no dual pass.
      if (self->p_jet.empty()) {
        double dx[kNumStates];
        DriveModel::Derivatives<double>(self->p, x, 0.0, self->force_now, dx,
                                        nullptr);
        for (int i = 0; i < kNumHydraulic; ++i) out[i] = dx[i];
      } else {
        for (int i = 0; i < kNumHydraulic; ++i) out[i] = dxj[i].a;
      }
    }
    for (int i = 0; i < sys->n; ++i) {
      if (!std::isfinite(out[i])) return 1;
    }
    return 0;
  }

  static int Jac(realtype t, N_Vector yv, N_Vector, SUNMatrix jm, void* data,
                 N_Vector, N_Vector, N_Vector) {
    Impl* self = static_cast<System*>(data)->owner;
    double x[kNumStates];
    self->FullState(t, N_VGetArrayPointer(yv), x);
    Jacobian j;
    DriveModel::StateJacobian(self->p, x, 0.0, self->force_now, &j);
    for (int r = 0; r < kNumHydraulic; ++r) {
      for (int c = 0; c < kNumHydraulic; ++c) {
        if (!std::isfinite(j[r][c])) return 1;
        SM_ELEMENT_D(jm, r, c) = j[r][c];
      }
    }
    return 0;
  }

  static void ErrorHandler(int, const char* module, const char* function,
                           char* msg, void* data) {
    auto* self = static_cast<Impl*>(data);
    self->last_error = std::string(module) + "::" + function + ": " + msg;
  }

  void SetParameters(const double* theta) {
    p = log.base;
    for (int i = 0; i < n_theta; ++i) {
      p[Index(log.free[i].param)] = log.free[i].FromTheta(theta[i]);
    }
    for (std::size_t chunk = 0; chunk < p_jet.size(); ++chunk) {
      ParamVector<Jet>& pj = p_jet[chunk];
      for (int k = 0; k < kNumParams; ++k) pj[k] = Jet(p[k]);
      const int first = static_cast<int>(chunk) * kChunk;
      const int count = std::min(kChunk, n_theta - first);
      for (int i = 0; i < count; ++i) {
        const FreeParameter& f = log.free[first + i];
        pj[Index(f.param)].v[i] = f.Derivative(theta[first + i]);
      }
    }
  }

  System& Select(bool sensitivities) {
    std::optional<System>& slot = sensitivities ? augmented : plain;
    if (!slot) slot.emplace(this, sensitivities ? ns : 0, ctx.get());
    System& s = *slot;
    if (!s.initialised) {
      void* m = s.mem.get();
      for (int i = 0; i < s.n; ++i) {
        // Sensitivity rows take the tolerance of their state row: unit
        // parameter scales, as CVodeSensEEtolerances. Without sensitivity
        // error control their weight in the error norm is nil, so the
        // states alone choose the steps.
        s.atol.data()[i] = i < kNumHydraulic || tol.sensitivity_error_control
                               ? tol.atol[i % kNumHydraulic]
                               : 1e300;
      }
      sundials::Check(CVodeInit(m, &Rhs, 0.0, s.y.get()), "CVodeInit");
      sundials::Check(CVodeSetUserData(m, &s), "CVodeSetUserData");
      sundials::Check(CVodeSVtolerances(m, tol.rtol, s.atol.get()),
                      "CVodeSVtolerances");
      sundials::Check(CVodeSetLinearSolver(m, s.solver.get(), s.matrix.get()),
                      "CVodeSetLinearSolver");
      sundials::Check(CVodeSetJacFn(m, &Jac), "CVodeSetJacFn");
      sundials::Check(CVodeSetMaxNumSteps(m, tol.max_steps),
                      "CVodeSetMaxNumSteps");
      sundials::Check(CVodeSetErrHandlerFn(m, &ErrorHandler, this),
                      "CVodeSetErrHandlerFn");
      s.initialised = true;
    }
    return s;
  }

  // (Re)starts the active system at t from its current y.
  void Restart(double t, double t_stop) {
    void* m = active->mem.get();
    sundials::Check(CVodeReInit(m, t, active->y.get()), "CVodeReInit");
    // CVODE keeps an old stop time across CVodeReInit: always set one.
    sundials::Check(CVodeSetStopTime(m, t_stop), "CVodeSetStopTime");
  }
};

SegmentIntegrator::SegmentIntegrator(
    const HydraulicLog& log,
    const std::array<double, kNumHydraulic>& state_scale,
    const IntegratorTolerances& tolerances, int max_intervals)
    : impl_(std::make_unique<Impl>(log, state_scale, tolerances)),
      num_sens_(impl_->ns) {
  states_.resize(static_cast<std::size_t>(4 * (max_intervals + 1)));
  sens_.resize(static_cast<std::size_t>(4 * num_sens_ * (max_intervals + 1)));
}

SegmentIntegrator::~SegmentIntegrator() = default;

bool SegmentIntegrator::Run(const double* theta, const double* x0, int k0,
                            int k1, bool sensitivities, std::string* error) {
  Impl& im = *impl_;
  const HydraulicLog& log = im.log;
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  const int n = k1 - k0;
  if (n < 1 || static_cast<std::size_t>(4 * (n + 1)) > states_.size()) {
    return fail("segment " + std::to_string(k0) + ".." + std::to_string(k1) +
                " does not fit the integrator");
  }
  for (int i = 0; i < im.n_theta; ++i) {
    if (!std::isfinite(theta[i])) return fail("a parameter is not finite");
  }
  for (int i = 0; i < kNumHydraulic; ++i) {
    if (!std::isfinite(x0[i])) return fail("a segment state is not finite");
  }
  im.SetParameters(theta);
  System& sys = im.Select(sensitivities);
  im.active = &sys;
  double* y = sys.y.data();

  for (int i = 0; i < kNumHydraulic; ++i) {
    y[i] = x0[i];
    states_[static_cast<std::size_t>(i)] = x0[i];
  }
  // ds/dtheta = 0 and ds/dz = diag(state_scale) at the segment start.
  for (int c = 0; c < sys.ns; ++c) {
    double* s = y + kNumHydraulic * (c + 1);
    for (int r = 0; r < kNumHydraulic; ++r) {
      s[r] = (c - im.n_theta == r) ? im.scale[r] : 0.0;
      sens_[static_cast<std::size_t>(4 * c + r)] = s[r];
    }
  }

  // The load force is held between samples like u; where it changes, the
  // right-hand side jumps, and the integration restarts there.
  auto next_change = [&](int k) {
    if (log.force.empty()) return k1;
    for (int j = k + 1; j < k1; ++j) {
      if (log.ForceAt(j) != log.ForceAt(j - 1)) return j;
    }
    return k1;
  };
  im.force_now = log.ForceAt(k0);
  int stop = next_change(k0);
  im.Restart(log.t[k0], log.t[stop]);
  void* m = sys.mem.get();
  for (int k = k0 + 1; k <= k1; ++k) {
    realtype t_ret = log.t[k - 1];
    im.last_error.clear();
    const int flag = CVode(m, log.t[k], sys.y.get(), &t_ret, CV_NORMAL);
    if (flag < 0) {
      realtype t_fail = t_ret;
      CVodeGetCurrentTime(m, &t_fail);
      return fail("CVODE failed at t = " + Num(t_fail) + " s with " +
                  sundials::FlagName(flag) +
                  (im.last_error.empty() ? "" : " (" + im.last_error + ")"));
    }
    const int i = k - k0;
    for (int r = 0; r < kNumHydraulic; ++r) {
      states_[static_cast<std::size_t>(4 * i + r)] = y[r];
    }
    if (sensitivities) {
      std::copy(y + kNumHydraulic, y + sys.n,
                sens_.begin() + static_cast<std::ptrdiff_t>(4 * i * sys.ns));
    }
    if (k == stop && k < k1) {
      im.force_now = log.ForceAt(k);
      stop = next_change(k);
      im.Restart(log.t[k], log.t[stop]);
    }
  }
  return true;
}

}  // namespace hsd::internal_identify
