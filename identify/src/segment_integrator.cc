#include "segment_integrator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "drive_model_jet.h"
#include "hsd/model/sundials_raii.h"

namespace hsd::internal_identify {
namespace {

constexpr int kChunk = kJetSize;
using Jet = ParamJet;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The plain-loop vector operations for the state vector; the sensitivity
// vectors are cloned from it and inherit them.
const sundials::Vector& SmallOps(const sundials::Vector& v) {
  sundials::UseSmallVectorOps(v.get());
  return v;
}

}  // namespace

struct SegmentIntegrator::Impl {
  const HydraulicLog& log;
  std::array<double, kNumHydraulic> scale;
  IntegratorTolerances tol;
  int n_theta;
  int ns;
  sundials::Context ctx;
  sundials::Vector y;
  sundials::Vector atol;
  sundials::DenseMatrix matrix;
  sundials::SmallDenseLinearSolver solver;
  sundials::CvodeMemory mem;
  sundials::VectorArray ys;
  bool initialised = false;
  bool sens_initialised = false;
  bool sens_on = false;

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
        ns(n_theta + kNumHydraulic),
        y(kNumHydraulic, ctx.get()),
        atol(kNumHydraulic, ctx.get()),
        matrix(kNumHydraulic, ctx.get()),
        solver(kNumHydraulic, ctx.get()),
        mem(ctx.get()),
        ys(ns, SmallOps(y)) {
    for (int i = 0; i < kNumHydraulic; ++i) {
      y.data()[i] = 0;
      atol.data()[i] = tol.atol[i];
    }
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
    auto* self = static_cast<Impl*>(data);
    double x[kNumStates], dx[kNumStates];
    self->FullState(t, N_VGetArrayPointer(yv), x);
    DriveModel::Derivatives<double>(self->p, x, 0.0, self->force_now, dx,
                                    nullptr);
    double* out = N_VGetArrayPointer(ydot);
    for (int i = 0; i < kNumHydraulic; ++i) {
      if (!std::isfinite(dx[i])) return 1;
      out[i] = dx[i];
    }
    return 0;
  }

  static int Jac(realtype t, N_Vector yv, N_Vector, SUNMatrix jm, void* data,
                 N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(data);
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

  // s_i' = J s_i + df/dtheta_i: J is the analytic state Jacobian, df/dtheta
  // the dual part of the right-hand side evaluated with dual parameters.
  static int SensRhs(int ns, realtype t, N_Vector yv, N_Vector, N_Vector* ys,
                     N_Vector* ysdot, void* data, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(data);
    double x[kNumStates];
    self->FullState(t, N_VGetArrayPointer(yv), x);
    Jacobian j;
    DriveModel::StateJacobian(self->p, x, 0.0, self->force_now, &j);
    for (int i = 0; i < ns; ++i) {
      const double* s = N_VGetArrayPointer(ys[i]);
      double* out = N_VGetArrayPointer(ysdot[i]);
      for (int r = 0; r < kNumHydraulic; ++r) {
        double acc = 0;
        for (int c = 0; c < kNumHydraulic; ++c) acc += j[r][c] * s[c];
        out[r] = acc;
      }
    }
    Jet xj[kNumStates], dxj[kNumStates];
    for (int i = 0; i < kNumStates; ++i) xj[i] = Jet(x[i]);
    for (std::size_t chunk = 0; chunk < self->p_jet.size(); ++chunk) {
      DriveModel::Derivatives<Jet>(self->p_jet[chunk], xj, 0.0, self->force_now,
                                   dxj, nullptr);
      const int first = static_cast<int>(chunk) * kChunk;
      const int count = std::min(kChunk, self->n_theta - first);
      for (int i = 0; i < count; ++i) {
        double* out = N_VGetArrayPointer(ysdot[first + i]);
        for (int r = 0; r < kNumHydraulic; ++r) out[r] += dxj[r].v[i];
      }
    }
    for (int i = 0; i < ns; ++i) {
      const double* out = N_VGetArrayPointer(ysdot[i]);
      for (int r = 0; r < kNumHydraulic; ++r) {
        if (!std::isfinite(out[r])) return 1;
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

  void Setup() {
    void* m = mem.get();
    sundials::Check(CVodeInit(m, &Rhs, 0.0, y.get()), "CVodeInit");
    sundials::Check(CVodeSetUserData(m, this), "CVodeSetUserData");
    sundials::Check(CVodeSVtolerances(m, tol.rtol, atol.get()),
                    "CVodeSVtolerances");
    sundials::Check(CVodeSetLinearSolver(m, solver.get(), matrix.get()),
                    "CVodeSetLinearSolver");
    sundials::Check(CVodeSetJacFn(m, &Jac), "CVodeSetJacFn");
    sundials::Check(CVodeSetMaxNumSteps(m, tol.max_steps),
                    "CVodeSetMaxNumSteps");
    sundials::Check(CVodeSetErrHandlerFn(m, &ErrorHandler, this),
                    "CVodeSetErrHandlerFn");
    initialised = true;
  }

  // (Re)starts the integration at t from the current y (and ys).
  void Restart(double t, bool sensitivities, double t_stop) {
    void* m = mem.get();
    sundials::Check(CVodeReInit(m, t, y.get()), "CVodeReInit");
    if (sensitivities) {
      if (!sens_initialised) {
        sundials::Check(CVodeSensInit(m, ns, CV_STAGGERED, &SensRhs, ys.get()),
                        "CVodeSensInit");
        sundials::Check(CVodeSensEEtolerances(m), "CVodeSensEEtolerances");
        sundials::Check(
            CVodeSetSensErrCon(
                m, tol.sensitivity_error_control ? SUNTRUE : SUNFALSE),
            "CVodeSetSensErrCon");
        sens_initialised = true;
      } else {
        sundials::Check(CVodeSensReInit(m, CV_STAGGERED, ys.get()),
                        "CVodeSensReInit");
      }
      sens_on = true;
    } else if (sens_on) {
      sundials::Check(CVodeSensToggleOff(m), "CVodeSensToggleOff");
      sens_on = false;
    }
    // CVODES keeps an old stop time across CVodeReInit: always set one.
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
  if (!im.initialised) im.Setup();
  im.SetParameters(theta);

  for (int i = 0; i < kNumHydraulic; ++i) {
    im.y.data()[i] = x0[i];
    states_[static_cast<std::size_t>(i)] = x0[i];
  }
  if (sensitivities) {
    for (int c = 0; c < im.ns; ++c) {
      double* s = im.ys.data(c);
      for (int r = 0; r < kNumHydraulic; ++r) {
        s[r] = (c - im.n_theta == r) ? im.scale[r] : 0.0;
        sens_[static_cast<std::size_t>(4 * c + r)] = s[r];
      }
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
  im.Restart(log.t[k0], sensitivities, log.t[stop]);
  void* m = im.mem.get();
  for (int k = k0 + 1; k <= k1; ++k) {
    realtype t_ret = log.t[k - 1];
    im.last_error.clear();
    const int flag = CVode(m, log.t[k], im.y.get(), &t_ret, CV_NORMAL);
    if (flag < 0) {
      realtype t_fail = t_ret;
      CVodeGetCurrentTime(m, &t_fail);
      return fail("CVODES failed at t = " + Num(t_fail) + " s with " +
                  sundials::FlagName(flag) +
                  (im.last_error.empty() ? "" : " (" + im.last_error + ")"));
    }
    const int i = k - k0;
    for (int r = 0; r < kNumHydraulic; ++r) {
      states_[static_cast<std::size_t>(4 * i + r)] = im.y.data()[r];
    }
    if (sensitivities) {
      const int sflag = CVodeGetSens(m, &t_ret, im.ys.get());
      if (sflag != CV_SUCCESS) {
        return fail("CVodeGetSens failed with " + sundials::FlagName(sflag));
      }
      for (int c = 0; c < im.ns; ++c) {
        const double* s = im.ys.data(c);
        for (int r = 0; r < kNumHydraulic; ++r) {
          sens_[static_cast<std::size_t>(4 * (i * im.ns + c) + r)] = s[r];
        }
      }
    }
    if (k == stop && k < k1) {
      im.force_now = log.ForceAt(k);
      stop = next_change(k);
      im.Restart(log.t[k], sensitivities, log.t[stop]);
    }
  }
  return true;
}

}  // namespace hsd::internal_identify
