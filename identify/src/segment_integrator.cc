// SegmentIntegrator: one shooting segment of the four hydraulic states,
// and optionally their forward sensitivities, on CvodesDriver.
//
// The system of 4 (1 + ns) equations, for the states x = [x_p, v_p, p1, p2]
// with the spool from its exact trajectory and ns sensitivity columns s_c:
//   x' = f(x; theta),  s_c' = J(x) s_c + df/dtheta_c (zero for the state
//   columns),
// with J the analytic state Jacobian and df/dtheta the dual part of the one
// right-hand side evaluated with dual parameters (docs/model.md section 2).
// Tolerances: IntegratorTolerances' rtol and atol per state; each
// sensitivity row takes the atol of its state row, or none without
// sensitivity error control.
//
// The Newton systems (I - gamma F_y) dy = b take F_y block-diagonal,
// diag(J, ..., J): the sensitivity rows also depend on the states (through
// d(J s)/dx), but dropping that lower block only slows the modified Newton
// iteration a little, as in CVODES' simultaneous corrector, while every
// block shares one 4 x 4 factorisation (CvodesSettings::block = 4).
#include "segment_integrator.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "hsd/model/drive_model.h"
#include "hsd/model/internal/cvodes_driver.h"

namespace hsd::internal {
namespace {

// Free-parameter derivatives are carried in chunks of this many parameters:
// the default set (8) takes one pass of the right-hand side.
constexpr int kChunk = 8;
using Jet = ceres::Jet<double, kChunk>;

}  // namespace

// One integrator of the states (ns = 0) or of the states and their ns
// sensitivity columns. Integrating them as one system (rather than through
// the CVODES sensitivity module) keeps every vector operation on one
// contiguous array: with 12 sensitivity vectors of 4 elements, the module
// spent most of its time in per-vector calls (measured: 85 % of a Jacobian
// pass, the model itself 11 %). The error test covers the sensitivities
// with the states' tolerances, as CVodeSensEEtolerances with unit scales
// does.
struct SegmentIntegrator::System final : internal::CvodesSystem {
  SegmentIntegrator::Impl* owner;
  int ns;
  int n;
  internal::CvodesDriver driver;

  System(SegmentIntegrator::Impl* o, int num_sens);

  int Rhs(double t, const double* y, double* ydot) override;
  int Jacobian(double t, const double* y, double* jac) override;
};

struct SegmentIntegrator::Impl {
  const HydraulicLog& log;
  std::array<double, kNumHydraulic> scale;
  IntegratorTolerances tol;
  int n_theta;
  int ns;
  std::optional<System> plain;      // states only
  std::optional<System> augmented;  // states and sensitivities
  System* active = nullptr;

  // The parameters of the current run, as doubles and as one dual-number
  // vector per chunk of free parameters (each seeded with dp/dtheta).
  ParamVector<double> p;
  std::vector<ParamVector<Jet>> p_jet;
  double force_now = 0;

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
    if (!slot) slot.emplace(this, sensitivities ? ns : 0);
    return *slot;
  }

  // (Re)starts the active system at t from its current y.
  void Restart(double t, double t_stop) {
    active->driver.Restart(t);
    // CVODE keeps an old stop time across CVodeReInit: always set one.
    active->driver.SetStopTime(t_stop);
  }
};

namespace {

internal::CvodesSettings Settings(const IntegratorTolerances& tol,
                                  int num_sens) {
  internal::CvodesSettings s;
  s.name = "CVODE";
  s.rtol = tol.rtol;
  s.atol.resize(static_cast<std::size_t>(kNumHydraulic * (1 + num_sens)));
  for (std::size_t i = 0; i < s.atol.size(); ++i) {
    // Sensitivity rows take the tolerance of their state row: unit
    // parameter scales, as CVodeSensEEtolerances. Without sensitivity
    // error control their weight in the error norm is nil, so the states
    // alone choose the steps.
    s.atol[i] = i < kNumHydraulic || tol.sensitivity_error_control
                    ? tol.atol[i % kNumHydraulic]
                    : 1e300;
  }
  s.block = kNumHydraulic;  // the block-diagonal Newton matrix
  s.max_steps = tol.max_steps;
  return s;
}

}  // namespace

SegmentIntegrator::System::System(SegmentIntegrator::Impl* o, int num_sens)
    : owner(o),
      ns(num_sens),
      n(kNumHydraulic * (1 + num_sens)),
      driver(this, Settings(o->tol, num_sens)) {}

// The hydraulic rows do not read u (only the spool rows do, and the spool
// comes from its exact trajectory), so u is passed as 0.
int SegmentIntegrator::System::Rhs(double t, const double* in, double* out) {
  const Impl* self = owner;
  double x[kNumStates];
  self->FullState(t, in, x);
  if (ns == 0) {
    double dx[kNumStates];
    DriveModel::Derivatives<double>(self->p, x, 0.0, self->force_now, dx,
                                    nullptr);
    for (int i = 0; i < kNumHydraulic; ++i) out[i] = dx[i];
  } else {
    hsd::Jacobian j;
    DriveModel::StateJacobian(self->p, x, 0.0, self->force_now, &j);
    for (int c = 0; c < ns; ++c) {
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
      DriveModel::Derivatives<Jet>(self->p_jet[chunk], xj, 0.0, self->force_now,
                                   dxj, nullptr);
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
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(out[i])) return 1;
  }
  return 0;
}

int SegmentIntegrator::System::Jacobian(double t, const double* y,
                                        double* jac) {
  const Impl* self = owner;
  double x[kNumStates];
  self->FullState(t, y, x);
  hsd::Jacobian j;
  DriveModel::StateJacobian(self->p, x, 0.0, self->force_now, &j);
  for (int r = 0; r < kNumHydraulic; ++r) {
    for (int c = 0; c < kNumHydraulic; ++c) {
      if (!std::isfinite(j[r][c])) return 1;
      jac[c * kNumHydraulic + r] = j[r][c];
    }
  }
  return 0;
}

SegmentIntegrator::SegmentIntegrator(
    const HydraulicLog& log,
    const std::array<double, kNumHydraulic>& state_scale,
    const IntegratorTolerances& tolerances)
    : impl_(std::make_unique<Impl>(log, state_scale, tolerances)),
      num_sens_(impl_->ns) {}

SegmentIntegrator::~SegmentIntegrator() = default;

bool SegmentIntegrator::Run(const double* theta, const double* x0, int k0,
                            int k1, bool sensitivities,
                            const SampleVisitor& visit, std::string* error) {
  Impl& im = *impl_;
  const HydraulicLog& log = im.log;
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  const int n = k1 - k0;
  if (n < 1) {
    return fail("segment " + std::to_string(k0) + ".." + std::to_string(k1) +
                " has no sample interval");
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
  double* y = sys.driver.y();

  for (int i = 0; i < kNumHydraulic; ++i) y[i] = x0[i];
  // ds/dtheta = 0 and ds/dz = diag(state_scale) at the segment start.
  for (int c = 0; c < sys.ns; ++c) {
    double* s = y + kNumHydraulic * (c + 1);
    for (int r = 0; r < kNumHydraulic; ++r) {
      s[r] = (c - im.n_theta == r) ? im.scale[r] : 0.0;
    }
  }
  const double* sens = sensitivities ? y + kNumHydraulic : nullptr;
  visit(0, y, sens);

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
  for (int k = k0 + 1; k <= k1; ++k) {
    double t_ret = log.t[k - 1];
    if (sys.driver.Advance(log.t[k], &t_ret) ==
        internal::CvodesStatus::kFailure) {
      return fail(sys.driver.FailureMessage());
    }
    visit(k - k0, y, sens);
    if (k == stop && k < k1) {
      im.force_now = log.ForceAt(k);
      stop = next_change(k);
      im.Restart(log.t[k], log.t[stop]);
    }
  }
  return true;
}

}  // namespace hsd::internal
