// SegmentIntegrator: one shooting segment of the four hydraulic states,
// and optionally their forward sensitivities, on CvodesDriver.
//
// The system of 4 (1 + ns) equations, for the states x = [x_p, v_p, p1, p2]
// with the spool from its exact trajectory and ns sensitivity columns s_c,
// one per free parameter that enters the dynamics (not the sensor offsets:
// SensitivityColumns) and one per scaled start state:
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
//
// The supply port sees p_s0 (supply.pressure), the logged p_s when the log
// has one, or the sag state of docs/model.md section 8: then every block
// holds a fifth row, p_s with dp_s/dt = (p_s0 - R_sag Q_P - p_s) / T_sag,
// started from the flow drawn before the segment (or quasi-steady at the
// log's start; see SupplyStart), and the Newton blocks are 5 x 5.
#include "segment_integrator.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "hsd/model/drive_model.h"
#include "hsd/model/internal/cvodes_driver.h"
#include "hsd/model/signal.h"

namespace hsd::internal {
namespace {

// The theta indices of the free parameters that have a sensitivity column.
std::vector<int> DynamicColumns(const std::vector<FreeParameter>& free) {
  std::vector<int> out;
  const std::vector<int> column = SensitivityColumns(free);
  for (std::size_t i = 0; i < column.size(); ++i) {
    if (column[i] >= 0) out.push_back(static_cast<int>(i));
  }
  return out;
}

// Free-parameter derivatives are carried in chunks of this many parameters:
// the default set (8) takes one pass of the right-hand side.
constexpr int kChunk = 8;
using Jet = ceres::Jet<double, kChunk>;

// The parameters as constants of another scalar type.
template <typename T>
ParamVector<T> Constant(const ParamVector<double>& p) {
  ParamVector<T> out;
  for (int k = 0; k < kNumParams; ++k) out[k] = T(p[k]);
  return out;
}

// dp_s/dt of the sagging supply at p_s = ps with the hydraulic states x
// and the spool at xs (docs/model.md section 8).
template <typename T>
T SupplyRate(const ParamVector<T>& p, const T* x, double xs, const T& ps) {
  const physics::ServoValve<T> valve(p);
  const physics::Supply<T> supply(p);
  const T spool(xs);
  const physics::ValveFlows<T> q = valve.Flows(x[kP1], x[kP2], spool, ps);
  return supply.PressureRate(ps, physics::ServoValve<T>::SupplyFlow(q, spool));
}

// The sag state at sample k0, filtered from sample first on from the flow
// that the measured pressures and the spool drew (docs/model.md section
// 8): one exact step of dp_s/dt = (p_s0 - R_sag Q_P - p_s) / T_sag per
// sample interval with Q_P held, from the quasi-steady p_s0 - R_sag Q_P at
// p_s0 at sample first.
template <typename T>
T LaggedSupply(const ParamVector<T>& p, const HydraulicLog& log, int first,
               int k0) {
  const T t_sag = p[Index(Param::kSagTimeConstant)];
  auto rate = [&](int k, const T& ps) {
    const auto i = static_cast<std::size_t>(k);
    const T x[kNumHydraulic] = {T(0), T(0), T(log.p1[i]), T(log.p2[i])};
    return SupplyRate<T>(p, x, log.spool->At(log.t[i]).x, ps);
  };
  const T nominal = p[Index(Param::kSupplyPressure)];
  T ps = nominal + t_sag * rate(first, nominal);
  for (int k = first; k < k0; ++k) {
    const double dt = log.t[static_cast<std::size_t>(k) + 1] -
                      log.t[static_cast<std::size_t>(k)];
    using std::exp;
    ps += (1.0 - exp(-dt / t_sag)) * t_sag * rate(k, ps);
  }
  return ps;
}

}  // namespace

// The pressure-sensor offsets enter only the measurement equation
// (docs/model.md section 8): their state sensitivities are zero, and a
// column for each would cost a dual pass of the model and a Newton block.
std::vector<int> SensitivityColumns(const std::vector<FreeParameter>& free) {
  std::vector<int> out;
  int next = 0;
  for (const FreeParameter& f : free) {
    const bool measurement_only =
        f.param == Param::kSensorP1Offset || f.param == Param::kSensorP2Offset;
    out.push_back(measurement_only ? -1 : next++);
  }
  return out;
}

double HydraulicLog::SupplyAt(double time) const {
  return InterpolateLinear(t, supply, time);
}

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
  // The free parameters that have a sensitivity column, in theta order.
  std::vector<int> dynamic;
  int n_dyn;
  int ns;
  int nb;                       // rows per block: 4, or 5 with the sag state
  std::optional<System> plain;  // states only
  std::optional<System> augmented;  // states and sensitivities
  System* active = nullptr;

  // The parameters of the current run, as doubles and as one dual-number
  // vector per chunk of free parameters (each seeded with dp/dtheta).
  ParamVector<double> p;
  std::vector<ParamVector<Jet>> p_jet;
  // The parts built from p and from each p_jet.
  std::optional<DriveParts<double>> parts;
  std::vector<DriveParts<Jet>> parts_jet;
  double force_now = 0;

  Impl(const HydraulicLog& l, const std::array<double, kNumHydraulic>& s,
       const IntegratorTolerances& t)
      : log(l),
        scale(s),
        tol(t),
        n_theta(static_cast<int>(l.free.size())),
        dynamic(DynamicColumns(l.free)),
        n_dyn(static_cast<int>(dynamic.size())),
        ns(n_dyn + kNumHydraulic),
        nb(kNumHydraulic + (l.sag ? 1 : 0)) {
    p_jet.resize(static_cast<std::size_t>((n_dyn + kChunk - 1) / kChunk));
  }

  // The supply pressure at the valve at t with the integrated vector y.
  double SupplyNow(double t, const double* y) const {
    if (!log.supply.empty()) return log.SupplyAt(t);
    return log.sag ? y[kNumHydraulic] : parts->valve.supply_pressure();
  }

  // The sag state's start at sample k0: filtered from the measured flow
  // before k0 (LaggedSupply), else the quasi-steady p_s that the
  // segment's start state x0 draws, the root of dp_s/dt = 0 in
  // [p_s0 - R_sag Q_P(p_s0), p_s0] (Q_P grows with p_s), and into sens
  // (num_sens entries) its derivatives with respect to theta and the scaled
  // states by the implicit function theorem.
  double SupplyStart(const double* x0, int k0, double* sens) const;

  // The six-state vector at t: the hydraulic states and the exact spool.
  // The Newton iterations of a step evaluate at one t: the spool there is
  // kept, not propagated again.
  void FullState(double t, const double* yv, double* x) const {
    for (int i = 0; i < kNumHydraulic; ++i) x[i] = yv[i];
    if (!(t == spool_t)) {
      spool_now = log.spool->At(t);
      spool_t = t;
    }
    x[kXs] = spool_now.x;
    x[kVs] = spool_now.v;
  }
  mutable double spool_t = std::numeric_limits<double>::quiet_NaN();
  mutable SpoolState spool_now{};

  void SetParameters(const double* theta) {
    p = log.base;
    for (int i = 0; i < n_theta; ++i) {
      p[Index(log.free[i].param)] = log.free[i].FromTheta(theta[i]);
    }
    for (std::size_t chunk = 0; chunk < p_jet.size(); ++chunk) {
      ParamVector<Jet>& pj = p_jet[chunk];
      for (int k = 0; k < kNumParams; ++k) pj[k] = Jet(p[k]);
      const int first = static_cast<int>(chunk) * kChunk;
      const int count = std::min(kChunk, n_dyn - first);
      for (int i = 0; i < count; ++i) {
        const int q = dynamic[static_cast<std::size_t>(first + i)];
        const FreeParameter& f = log.free[static_cast<std::size_t>(q)];
        pj[Index(f.param)].v[i] = f.Derivative(theta[q]);
      }
    }
    parts.emplace(p);
    parts_jet.clear();
    for (const ParamVector<Jet>& pj : p_jet) parts_jet.emplace_back(pj);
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

internal::CvodesSettings Settings(const IntegratorTolerances& tol, int nb,
                                  int num_sens) {
  internal::CvodesSettings s;
  s.name = "CVODE";
  s.rtol = tol.rtol;
  s.atol.resize(static_cast<std::size_t>(nb * (1 + num_sens)));
  const auto unb = static_cast<std::size_t>(nb);
  for (std::size_t i = 0; i < s.atol.size(); ++i) {
    // Sensitivity rows take the tolerance of their state row: unit
    // parameter scales, as CVodeSensEEtolerances. Without sensitivity
    // error control their weight in the error norm is nil, so the states
    // alone choose the steps. The sag state takes that of p1.
    const std::size_t row = i % unb;
    s.atol[i] = i < unb || tol.sensitivity_error_control
                    ? tol.atol[row < kNumHydraulic ? row : std::size_t{kP1}]
                    : 1e300;
  }
  s.block = nb;  // the block-diagonal Newton matrix
  s.max_steps = tol.max_steps;
  return s;
}

}  // namespace

SegmentIntegrator::System::System(SegmentIntegrator::Impl* o, int num_sens)
    : owner(o),
      ns(num_sens),
      n(o->nb * (1 + num_sens)),
      driver(this, Settings(o->tol, o->nb, num_sens)) {}

// The hydraulic rows do not read u (only the spool rows do, and the spool
// comes from its exact trajectory), so u is passed as 0.
int SegmentIntegrator::System::Rhs(double t, const double* in, double* out) {
  const Impl* self = owner;
  const DriveParts<double>& parts = *self->parts;
  const bool sag = self->log.sag;
  const int nb = self->nb;
  double x[kNumStates];
  self->FullState(t, in, x);
  const double ps = self->SupplyNow(t, in);
  // The value rows: the states' right-hand side and the sag state's rate.
  auto values = [&]() {
    double dx[kNumStates];
    DriveTerms<double> terms;
    DriveModel::Derivatives<double>(parts, x, 0.0, self->force_now, ps, dx,
                                    sag ? &terms : nullptr);
    for (int i = 0; i < kNumHydraulic; ++i) out[i] = dx[i];
    if (sag)
      out[kNumHydraulic] = parts.supply.PressureRate(ps, terms.supply_flow);
  };
  if (ns == 0) {
    values();
  } else {
    hsd::Jacobian j;
    SupplyCoupling sc;
    DriveModel::StateJacobian(parts, x, 0.0, self->force_now, ps, &j,
                              sag ? &sc : nullptr);
    for (int c = 0; c < ns; ++c) {
      const double* s = in + nb * (c + 1);
      double* ds = out + nb * (c + 1);
      for (int r = 0; r < kNumHydraulic; ++r) {
        double acc = 0;
        for (int k = 0; k < kNumHydraulic; ++k) acc += j[r][k] * s[k];
        if (sag) acc += sc.column[r] * s[kNumHydraulic];
        ds[r] = acc;
      }
      if (sag) {
        double acc = 0;
        for (int k = 0; k < kNumHydraulic; ++k) acc += sc.row[k] * s[k];
        ds[kNumHydraulic] = acc + sc.diagonal * s[kNumHydraulic];
      }
    }
    Jet xj[kNumStates], dxj[kNumStates];
    for (int i = 0; i < kNumStates; ++i) xj[i] = Jet(x[i]);
    Jet rate;
    for (std::size_t chunk = 0; chunk < self->p_jet.size(); ++chunk) {
      const DriveParts<Jet>& pj = self->parts_jet[chunk];
      // The stiff supply's p_s0 may be free; a logged or integrated p_s is
      // data or a state here, whose sensitivity the rows above carry.
      const Jet psj = !self->log.supply.empty() || sag
                          ? Jet(ps)
                          : pj.valve.supply_pressure();
      DriveTerms<Jet> tj;
      DriveModel::Derivatives<Jet>(pj, xj, 0.0, self->force_now, psj, dxj,
                                   sag ? &tj : nullptr);
      if (sag) rate = pj.supply.PressureRate(psj, tj.supply_flow);
      const int first = static_cast<int>(chunk) * kChunk;
      const int count = std::min(kChunk, self->n_dyn - first);
      for (int i = 0; i < count; ++i) {
        double* ds = out + nb * (first + i + 1);
        for (int r = 0; r < kNumHydraulic; ++r) ds[r] += dxj[r].v[i];
        if (sag) ds[kNumHydraulic] += rate.v[i];
      }
    }
    // The value part is the double right-hand side, operation for
    // operation; without free parameters there is no dual pass.
    if (self->p_jet.empty()) {
      values();
    } else {
      for (int i = 0; i < kNumHydraulic; ++i) out[i] = dxj[i].a;
      if (sag) out[kNumHydraulic] = rate.a;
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
  const bool sag = self->log.sag;
  const int nb = self->nb;
  double x[kNumStates];
  self->FullState(t, y, x);
  hsd::Jacobian j;
  SupplyCoupling sc;
  DriveModel::StateJacobian(*self->parts, x, 0.0, self->force_now,
                            self->SupplyNow(t, y), &j, sag ? &sc : nullptr);
  for (int r = 0; r < kNumHydraulic; ++r) {
    for (int c = 0; c < kNumHydraulic; ++c) {
      if (!std::isfinite(j[r][c])) return 1;
      jac[c * nb + r] = j[r][c];
    }
  }
  if (sag) {
    constexpr int q = kNumHydraulic;
    for (int i = 0; i < kNumHydraulic; ++i) {
      jac[q * nb + i] = sc.column[i];
      jac[i * nb + q] = sc.row[i];
    }
    jac[q * nb + q] = sc.diagonal;
    for (int i = 0; i < nb * nb; ++i) {
      if (!std::isfinite(jac[i])) return 1;
    }
  }
  return 0;
}

double SegmentIntegrator::Impl::SupplyStart(const double* x0, int k0,
                                            double* sens) const {
  // The supply's lag remembers the flow drawn before the segment: filtered
  // over the 6 T_sag before k0 (within the run of regular samples with both
  // pressures measured), p_s at k0 no longer depends on the segment state.
  // A quasi-steady start at x0 instead misses the lag and biases R_sag
  // towards 0, as an error in a regressor does.
  int first = k0;
  {
    const double t_sag = p[Index(Param::kSagTimeConstant)];
    const auto i0 = static_cast<std::size_t>(k0);
    while (first > 0 &&
           log.t[i0] - log.t[static_cast<std::size_t>(first) - 1] <=
               6 * t_sag) {
      const auto i = static_cast<std::size_t>(first) - 1;
      if (!(log.t[i + 1] - log.t[i] <= log.gap) || !std::isfinite(log.p1[i]) ||
          !std::isfinite(log.p2[i])) {
        break;
      }
      --first;
    }
  }
  if (first < k0) {
    if (sens != nullptr) {
      for (std::size_t chunk = 0; chunk < p_jet.size(); ++chunk) {
        const Jet ps = LaggedSupply<Jet>(p_jet[chunk], log, first, k0);
        const int begin = static_cast<int>(chunk) * kChunk;
        const int count = std::min(kChunk, n_dyn - begin);
        for (int i = 0; i < count; ++i) sens[begin + i] = ps.v[i];
      }
      for (int m = 0; m < kNumHydraulic; ++m) sens[n_dyn + m] = 0;
    }
    return LaggedSupply<double>(p, log, first, k0);
  }
  using Jet1 = ceres::Jet<double, 1>;
  using Jet4 = ceres::Jet<double, kNumHydraulic>;
  const double xs = log.spool->At(log.t[static_cast<std::size_t>(k0)]).x;
  const ParamVector<Jet1> p1 = Constant<Jet1>(p);
  Jet1 x1[kNumHydraulic];
  for (int i = 0; i < kNumHydraulic; ++i) x1[i] = Jet1(x0[i]);
  auto rate = [&](double ps) {
    return SupplyRate<Jet1>(p1, x1, xs, Jet1(ps, 0));
  };
  const double nominal = parts->valve.supply_pressure();
  const double t_sag = p[Index(Param::kSagTimeConstant)];
  // The rate is p_s0 - R_sag max(Q_P, 0) - p_s over T_sag: decreasing in
  // p_s, so the root is bracketed and a safeguarded Newton finds it.
  double hi = nominal;
  double lo = nominal + t_sag * std::min(0.0, rate(nominal).a);
  double ps = nominal;
  Jet1 r = rate(ps);
  for (int it = 0; it < 100 && r.a != 0.0; ++it) {
    if (r.a > 0)
      lo = ps;
    else
      hi = ps;
    double next = ps - r.a / r.v[0];
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - ps) <= 1e-12 * nominal) {
      ps = next;
      break;
    }
    ps = next;
    r = rate(ps);
  }
  r = rate(ps);
  const double d_ps = r.v[0];  // < 0: -(1 + R_sag dQ_P/dp_s) / T_sag
  if (sens != nullptr) {
    for (std::size_t chunk = 0; chunk < p_jet.size(); ++chunk) {
      Jet xj[kNumHydraulic];
      for (int i = 0; i < kNumHydraulic; ++i) xj[i] = Jet(x0[i]);
      const Jet rj = SupplyRate<Jet>(p_jet[chunk], xj, xs, Jet(ps));
      const int first = static_cast<int>(chunk) * kChunk;
      const int count = std::min(kChunk, n_dyn - first);
      for (int i = 0; i < count; ++i) sens[first + i] = -rj.v[i] / d_ps;
    }
    const ParamVector<Jet4> p4 = Constant<Jet4>(p);
    Jet4 x4[kNumHydraulic];
    for (int i = 0; i < kNumHydraulic; ++i) x4[i] = Jet4(x0[i], i);
    const Jet4 r4 = SupplyRate<Jet4>(p4, x4, xs, Jet4(ps));
    for (int m = 0; m < kNumHydraulic; ++m) {
      sens[n_dyn + m] = -r4.v[m] / d_ps * scale[m];
    }
  }
  return ps;
}

SegmentIntegrator::SegmentIntegrator(
    const HydraulicLog& log,
    const std::array<double, kNumHydraulic>& state_scale,
    const IntegratorTolerances& tolerances)
    : impl_(std::make_unique<Impl>(log, state_scale, tolerances)),
      num_sens_(impl_->ns),
      block_(impl_->nb) {}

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

  const int nb = im.nb;
  for (int i = 0; i < kNumHydraulic; ++i) y[i] = x0[i];
  std::vector<double> supply_sens;
  if (log.sag) {
    if (sys.ns > 0) supply_sens.resize(static_cast<std::size_t>(sys.ns));
    y[kNumHydraulic] =
        im.SupplyStart(x0, k0, sys.ns > 0 ? supply_sens.data() : nullptr);
  }
  // ds/dtheta = 0 and ds/dz = diag(state_scale) at the segment start; the
  // sag state's from its quasi-steady start.
  for (int c = 0; c < sys.ns; ++c) {
    double* s = y + nb * (c + 1);
    for (int r = 0; r < kNumHydraulic; ++r) {
      s[r] = (c - im.n_dyn == r) ? im.scale[r] : 0.0;
    }
    if (log.sag) s[kNumHydraulic] = supply_sens[static_cast<std::size_t>(c)];
  }
  const double* sens = sensitivities ? y + nb : nullptr;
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
