// The rate regressions of the mismatch diagnostics (docs/model.md
// section 5.9): a chamber pressure's residual regressed on the
// within-segment integrals of the rate errors that air in the oil and a
// supply sag leave when the model lacks them (docs/model.md section 8).
// Each segment restarts the model from fitted states, so an unmodelled
// rate error accumulates from the segment's start: on a short log with
// correlated residuals this accumulated shape is far more telling than a
// map of bin means.
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "diagnostics_internal.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/model/drive_model.h"

namespace hsd::internal {
namespace {

constexpr double kAtmosphere = 101325;  // p_atm [Pa], docs/model.md 8

// Solves the symmetric positive definite system a x = b in place by
// Cholesky; false if a is singular to working precision.
template <std::size_t N>
bool SolveSpd(std::array<std::array<double, N>, N> a, std::array<double, N>* b,
              std::array<std::array<double, N>, N>* inverse) {
  for (std::size_t j = 0; j < N; ++j) {
    double d = a[j][j];
    for (std::size_t k = 0; k < j; ++k) d -= a[j][k] * a[j][k];
    if (!(d > 1e-12 * std::max(1.0, std::abs(a[j][j])))) return false;
    a[j][j] = std::sqrt(d);
    for (std::size_t i = j + 1; i < N; ++i) {
      double s = a[i][j];
      for (std::size_t k = 0; k < j; ++k) s -= a[i][k] * a[j][k];
      a[i][j] = s / a[j][j];
    }
  }
  auto solve = [&](std::array<double, N>* x) {
    for (std::size_t i = 0; i < N; ++i) {
      for (std::size_t k = 0; k < i; ++k) (*x)[i] -= a[i][k] * (*x)[k];
      (*x)[i] /= a[i][i];
    }
    for (std::size_t i = N; i-- > 0;) {
      for (std::size_t k = i + 1; k < N; ++k) (*x)[i] -= a[k][i] * (*x)[k];
      (*x)[i] /= a[i][i];
    }
  };
  solve(b);
  for (std::size_t c = 0; c < N; ++c) {
    std::array<double, N> e{};
    e[c] = 1;
    solve(&e);
    for (std::size_t r = 0; r < N; ++r) (*inverse)[r][c] = e[r];
  }
  return true;
}

}  // namespace

RateRegressors ChamberRateRegressors(const ResidualTrace& trace,
                                     const Parameters& params, int chamber) {
  const std::size_t n = trace.t.size();
  RateRegressors r;
  r.pressure.assign(n, 0.0);
  r.air.assign(n, 0.0);
  r.sag.assign(n, 0.0);
  r.valid.assign(n, 0);
  const int state = chamber == 1 ? kP1 : kP2;
  const double index = params[Param::kPolytropicIndex];
  const double modulus = params[Param::kBulkModulus];
  const double p_s0 = params[Param::kSupplyPressure];
  const double t_sag = params[Param::kSagTimeConstant];
  // The primitive of (p_atm / p_abs)^(1 + 1/n) over p: the shape of
  // E_ol / E_eff - 1 for a little air, so its coefficient is about
  // air_fraction E_ol / (n p_atm).
  auto air_primitive = [&](double p) {
    const double s =
        std::max(p + kAtmosphere, 0.02 * kAtmosphere) / kAtmosphere;
    return -index * kAtmosphere * std::pow(s, -1.0 / index);
  };
  const DriveModel drive(params);
  std::vector<std::size_t> starts = trace.segment_starts;
  std::sort(starts.begin(), starts.end());
  std::size_t next_start = 0;
  bool running = false;
  double p0 = 0, f0 = 0, sag = 0, lagged = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const ModelOutput& m = trace.model[k];
    bool ok = std::isfinite(trace.t[k]);
    for (const double v : m) ok = ok && std::isfinite(v);
    bool restart = !running;
    while (next_start < starts.size() && starts[next_start] <= k) {
      restart = restart || starts[next_start] == k;
      ++next_start;
    }
    if (!ok) {
      running = false;
      continue;
    }
    const double p = m[static_cast<std::size_t>(state)];
    if (restart) {
      p0 = p;
      f0 = air_primitive(p);
      sag = 0;
      if (!running) lagged = 0;
      running = true;
    } else {
      // The supply's first-order lag runs across segments as the rig's
      // does; the accumulated rate error restarts with each segment.
      const double dt = trace.t[k] - trace.t[k - 1];
      const ModelOutput& mp = trace.model[k - 1];
      const State xp = {mp[kXp], mp[kVp], mp[kP1], mp[kP2], mp[kXs], 0.0};
      const DriveTerms<double> tp = drive.Terms(xp, DriveInput{});
      const double q_p = std::max(0.0, mp[kXs] >= 0 ? tp.q1 : -tp.q2);
      lagged += t_sag > 0 ? (1 - std::exp(-dt / t_sag)) * (q_p - lagged)
                          : q_p - lagged;
      // A supply lower by R lagged takes q_p R lagged / (2 (p_s0 - p_i))
      // from the fed chamber's inflow, so the model's pressure there
      // rises faster by E / V_i times it per unit R.
      const bool fed = chamber == 1 ? mp[kXs] >= 0 : mp[kXs] < 0;
      if (fed) {
        const double pi = mp[static_cast<std::size_t>(state)];
        const double volume = chamber == 1 ? tp.v1 : tp.v2;
        const double drop = std::max(p_s0 - pi, 0.05 * p_s0);
        sag += dt * modulus / volume * q_p * lagged / (2 * drop);
      }
    }
    r.pressure[k] = p - p0;
    r.air[k] = air_primitive(p) - f0;
    r.sag[k] = sag;
    r.valid[k] = 1;
  }
  return r;
}

RateFit FitRates(const std::vector<double>& e, const std::vector<char>& finite,
                 const RateRegressors& r) {
  constexpr std::size_t kN = 4;  // 1, pressure, air, sag
  RateFit fit;
  std::array<std::array<double, kN>, kN> xtx{};
  std::array<double, kN> xty{};
  long n = 0;
  auto row = [&](std::size_t k) {
    return std::array<double, kN>{1.0, r.pressure[k], r.air[k], r.sag[k]};
  };
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (!finite[k] || !r.valid[k]) continue;
    const auto x = row(k);
    for (std::size_t i = 0; i < kN; ++i) {
      xty[i] += x[i] * e[k];
      for (std::size_t j = 0; j < kN; ++j) xtx[i][j] += x[i] * x[j];
    }
    ++n;
  }
  if (n < 10 * static_cast<long>(kN)) return fit;
  // Columns scaled to unit sum of squares, so that the Pa-sized and the
  // R-sized regressors meet the same pivot test.
  std::array<double, kN> scale{};
  for (std::size_t i = 0; i < kN; ++i) {
    scale[i] = xtx[i][i] > 0 ? 1.0 / std::sqrt(xtx[i][i]) : 0.0;
  }
  if (!(scale[2] > 0) || !(scale[3] > 0)) return fit;
  if (!(scale[1] > 0)) scale[1] = 1;  // a constant pressure: column of 0
  std::array<std::array<double, kN>, kN> a{}, inverse{};
  std::array<double, kN> b{};
  for (std::size_t i = 0; i < kN; ++i) {
    b[i] = xty[i] * scale[i];
    for (std::size_t j = 0; j < kN; ++j)
      a[i][j] = xtx[i][j] * scale[i] * scale[j];
    if (a[i][i] == 0) a[i][i] = 1;
  }
  if (!SolveSpd(a, &b, &inverse)) return fit;
  std::vector<double> rest(e.size(), 0.0);
  double ss = 0, spread_air = 0, spread_sag = 0;
  double mean_air = 0, mean_sag = 0;
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (!finite[k] || !r.valid[k]) continue;
    const auto x = row(k);
    double pred = 0;
    for (std::size_t i = 0; i < kN; ++i) pred += x[i] * scale[i] * b[i];
    rest[k] = e[k] - pred;
    ss += rest[k] * rest[k];
    mean_air += x[2];
    mean_sag += x[3];
  }
  mean_air /= static_cast<double>(n);
  mean_sag /= static_cast<double>(n);
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (!finite[k] || !r.valid[k]) continue;
    spread_air += (r.air[k] - mean_air) * (r.air[k] - mean_air);
    spread_sag += (r.sag[k] - mean_sag) * (r.sag[k] - mean_sag);
  }
  // The residual left over is coloured on a misfit: its integrated
  // autocorrelation time counts the effective samples.
  const double tau = IntegratedAutocorrelationTime(rest, n);
  const double sigma2 = ss / static_cast<double>(n - static_cast<long>(kN));
  auto se = [&](std::size_t i) {
    return scale[i] * std::sqrt(std::max(0.0, sigma2 * tau * inverse[i][i]));
  };
  fit.ok = true;
  fit.air = scale[2] * b[2];
  fit.sag = scale[3] * b[3];
  fit.air_z = se(2) > 0 ? fit.air / se(2) : 0.0;
  fit.sag_z = se(3) > 0 ? fit.sag / se(3) : 0.0;
  const double nn = static_cast<double>(n);
  fit.air_amplitude = std::abs(fit.air) * std::sqrt(spread_air / nn);
  fit.sag_amplitude = std::abs(fit.sag) * std::sqrt(spread_sag / nn);
  return fit;
}

}  // namespace hsd::internal
