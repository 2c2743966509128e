// The statistics of the mismatch diagnostics (docs/model.md section 5): the
// correlations with their bands, the residual maps with standard errors
// from the effective sample size, and the Bonferroni threshold every test
// of one diagnosis shares. The rules that name causes are in
// diagnostics_rules.cc.
#include "hsd/identify/diagnostics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "diagnostics_internal.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/internal/text.h"

namespace hsd {
namespace {

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The residual with its mean removed, 0 where it is missing, and the count
// of finite samples.
struct Centred {
  std::vector<double> e;
  std::vector<char> finite;
  long n = 0;
  double mean = 0, std = 0;
};

Centred Centre(const std::vector<double>& r,
               const std::vector<ModelOutput>& model) {
  Centred c;
  c.e.assign(r.size(), 0.0);
  c.finite.assign(r.size(), 0);
  double sum = 0;
  for (std::size_t k = 0; k < r.size(); ++k) {
    bool ok = std::isfinite(r[k]);
    for (const double v : model[k]) ok = ok && std::isfinite(v);
    if (!ok) continue;
    c.finite[k] = 1;
    sum += r[k];
    ++c.n;
  }
  if (c.n == 0) return c;
  c.mean = sum / static_cast<double>(c.n);
  double ss = 0;
  for (std::size_t k = 0; k < r.size(); ++k) {
    if (!c.finite[k]) continue;
    c.e[k] = r[k] - c.mean;
    ss += c.e[k] * c.e[k];
  }
  c.std = std::sqrt(ss / static_cast<double>(c.n));
  return c;
}

// sum_t a_t b_{t+lag} over the overlap (lag may be negative).
double LaggedProduct(const std::vector<double>& a, const std::vector<double>& b,
                     int lag) {
  const long n = static_cast<long>(a.size());
  double s = 0;
  for (long t = std::max(0L, -static_cast<long>(lag)); t < n && t + lag < n;
       ++t) {
    s += a[static_cast<std::size_t>(t)] * b[static_cast<std::size_t>(t + lag)];
  }
  return s;
}

// The biased autocorrelation at lags 0..max_lag, as MATLAB's resid.
std::vector<double> Autocorrelation(const std::vector<double>& e, int max_lag) {
  std::vector<double> rho(static_cast<std::size_t>(max_lag) + 1, 0.0);
  const double r0 = LaggedProduct(e, e, 0);
  if (!(r0 > 0)) return rho;
  for (int k = 0; k <= max_lag; ++k) {
    rho[static_cast<std::size_t>(k)] = LaggedProduct(e, e, k) / r0;
  }
  return rho;
}

}  // namespace

namespace internal {

double IntegratedAutocorrelationTime(const std::vector<double>& e, long n) {
  // Sokal's automatic window: the smallest W with W >= 5 tau(W), so the
  // sum stops before the noise of the far lags dominates it.
  const double r0 = LaggedProduct(e, e, 0);
  if (!(r0 > 0) || n < 10) return 1.0;
  const long w_max = std::min<long>(n / 5, 2000);
  double tau = 1.0;
  for (long w = 1; w <= w_max; ++w) {
    tau += 2.0 * LaggedProduct(e, e, static_cast<int>(w)) / r0;
    if (static_cast<double>(w) >= 5.0 * tau) break;
  }
  return std::max(1.0, tau);
}

}  // namespace internal

namespace {

// Bin edges at quantiles of the sorted values (duplicates merged).
std::vector<double> QuantileEdges(std::vector<double> v, int bins) {
  std::vector<double> edges;
  if (v.empty() || bins < 1) return edges;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  for (int i = 0; i <= bins; ++i) {
    const std::size_t k = std::min(n - 1, static_cast<std::size_t>(i) * n /
                                              static_cast<std::size_t>(bins));
    const double edge = i == bins ? v.back() : v[k];
    if (edges.empty() || edge > edges.back()) edges.push_back(edge);
  }
  if (edges.size() == 1) edges.push_back(edges[0]);
  return edges;
}

// The map of the residual e over x with the given bins: bin b holds the
// samples with edges[b] <= x < edges[b + 1] (the last bin includes its
// upper edge).
ResidualMap MakeMap(const std::string& variable, QuantityKind kind,
                    const std::vector<double>& x, const Centred& c,
                    const std::vector<double>& edges, double threshold,
                    const DiagnosticsOptions& o) {
  ResidualMap map;
  map.variable = variable;
  map.unit = std::string(SiUnit(kind).name);
  if (edges.size() < 2) return map;
  const std::size_t nb = edges.size() - 1;
  std::vector<int> bin_of(x.size(), -1);
  std::vector<double> sum(nb, 0), sum2(nb, 0), xsum(nb, 0);
  std::vector<long> count(nb, 0);
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!c.finite[k] || !std::isfinite(x[k])) continue;
    if (x[k] < edges.front() || x[k] > edges.back()) continue;
    auto it = std::upper_bound(edges.begin(), edges.end(), x[k]);
    std::size_t b = static_cast<std::size_t>(it - edges.begin());
    b = b == 0 ? 0 : std::min(b - 1, nb - 1);
    bin_of[k] = static_cast<int>(b);
    sum[b] += c.e[k];
    sum2[b] += c.e[k] * c.e[k];
    xsum[b] += x[k];
    ++count[b];
  }
  // The autocorrelation time of what the bin means leave: under no
  // structure it is the residual's own, and a real pattern does not
  // inflate it (a slowly varying pattern would otherwise hide itself).
  std::vector<double> rest(x.size(), 0.0);
  long used = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (bin_of[k] < 0) continue;
    const auto b = static_cast<std::size_t>(bin_of[k]);
    rest[k] = c.e[k] - sum[b] / static_cast<double>(count[b]);
    ++used;
  }
  map.autocorrelation_time =
      internal::IntegratedAutocorrelationTime(rest, used);
  double between = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    if (count[b] > 0)
      between += sum[b] * sum[b] / static_cast<double>(count[b]);
  }
  const double total = static_cast<double>(c.n) * c.std * c.std;
  map.explained = total > 0 ? between / total : 0.0;
  double sw = 0, swx = 0, swy = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    ResidualBin bin;
    bin.lower = edges[b];
    bin.upper = edges[b + 1];
    bin.samples = count[b];
    if (count[b] > 0) {
      const double n = static_cast<double>(count[b]);
      bin.center = xsum[b] / n;
      bin.mean = sum[b] / n;
      const double var = std::max(0.0, sum2[b] / n - bin.mean * bin.mean);
      bin.effective_samples = n / map.autocorrelation_time;
      bin.standard_error = std::sqrt(var / bin.effective_samples);
      bin.tested = bin.effective_samples >= o.min_effective_samples &&
                   bin.standard_error > 0;
      bin.significant = bin.tested &&
                        std::abs(bin.mean) > threshold * bin.standard_error &&
                        std::abs(bin.mean) > o.min_effect * c.std;
    } else {
      bin.center = 0.5 * (bin.lower + bin.upper);
    }
    if (bin.tested) {
      const double w = 1.0 / (bin.standard_error * bin.standard_error);
      sw += w;
      swx += w * bin.center;
      swy += w * bin.mean;
    }
    map.bins.push_back(bin);
  }
  if (sw > 0) {
    const double xm = swx / sw, ym = swy / sw;
    double sxx = 0, sxy = 0;
    int tested = 0;
    for (const ResidualBin& b : map.bins) {
      if (!b.tested) continue;
      const double w = 1.0 / (b.standard_error * b.standard_error);
      sxx += w * (b.center - xm) * (b.center - xm);
      sxy += w * (b.center - xm) * (b.mean - ym);
      ++tested;
    }
    if (tested >= 3 && sxx > 0) {
      map.slope = sxy / sxx;
      map.slope_z = map.slope * std::sqrt(sxx);
    }
  }
  return map;
}

// Quantile edges on each side of zero, zero an edge between them.
std::vector<double> SignedEdges(const std::vector<double>& x, const Centred& c,
                                int per_side) {
  std::vector<double> neg, pos;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!c.finite[k] || !std::isfinite(x[k])) continue;
    (x[k] < 0 ? neg : pos).push_back(x[k]);
  }
  std::vector<double> edges = QuantileEdges(neg, per_side);
  if (!edges.empty()) edges.back() = 0.0;
  std::vector<double> right = QuantileEdges(pos, per_side);
  if (!right.empty()) right.front() = 0.0;
  for (const double e : right) {
    if (edges.empty() || e > edges.back()) edges.push_back(e);
  }
  return edges;
}

std::vector<double> FiniteValues(const std::vector<double>& x,
                                 const Centred& c) {
  std::vector<double> v;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (c.finite[k] && std::isfinite(x[k])) v.push_back(x[k]);
  }
  return v;
}

// The tests one channel contributes to the Bonferroni split: one per bin
// and slope of each map, the mean, Ljung-Box (when it can be a finding),
// each tested lag of u and the two spool-map contrasts.
int TestsPerChannel(const DiagnosticsOptions& o) {
  const int lags =
      std::max(0, o.max_lag - std::max(o.min_cross_lag, -o.max_lag) + 1);
  const int maps =
      2 * (2 * o.bins_per_side + 1) + 2 * (o.bins + 1) + (o.time_windows + 1);
  // + 2: the air and sag rate regressions of a chamber pressure.
  return 1 + (o.whiteness_finding ? 1 : 0) + lags + maps + 2 + 2;
}

double MedianSpacing(const std::vector<double>& t) {
  std::vector<double> d;
  for (std::size_t k = 1; k < t.size(); ++k) d.push_back(t[k] - t[k - 1]);
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2),
                   d.end());
  return d[d.size() / 2];
}

}  // namespace

bool DiagnosticsOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (max_lag < 1) {
    return fail("max_lag = " + std::to_string(max_lag) +
                " must be at least 1 sample");
  }
  if (!(band_confidence > 0 && band_confidence < 1)) {
    return fail("band_confidence = " + Num(band_confidence) +
                " must lie in (0, 1)");
  }
  if (!(family_level > 0 && family_level < 1)) {
    return fail("family_level = " + Num(family_level) + " must lie in (0, 1)");
  }
  if (min_cross_lag < -max_lag || min_cross_lag > max_lag) {
    return fail("min_cross_lag = " + std::to_string(min_cross_lag) +
                " must lie in [-max_lag, max_lag]");
  }
  if (bins_per_side < 1 || bins < 2 || time_windows < 2) {
    return fail("bins_per_side = " + std::to_string(bins_per_side) +
                ", bins = " + std::to_string(bins) + ", time_windows = " +
                std::to_string(time_windows) + " must be at least 1, 2, 2");
  }
  if (!(min_effective_samples >= 2) || !std::isfinite(min_effective_samples)) {
    return fail("min_effective_samples = " + Num(min_effective_samples) +
                " must be at least 2");
  }
  if (!(min_effect >= 0) || !std::isfinite(min_effect)) {
    return fail("min_effect = " + Num(min_effect) + " must not be negative");
  }
  if (!(attribution_fraction >= 0 && attribution_fraction <= 1)) {
    return fail("attribution_fraction = " + Num(attribution_fraction) +
                " must lie in [0, 1]");
  }
  if (!(min_correlation >= 0 && min_correlation < 1)) {
    return fail("min_correlation = " + Num(min_correlation) +
                " must lie in [0, 1)");
  }
  return true;
}

std::vector<double> SupplyDraw(const Parameters& params,
                               const std::vector<ModelOutput>& model) {
  const DriveModel drive(params);
  std::vector<double> q(model.size(), kNaN);
  for (std::size_t k = 0; k < model.size(); ++k) {
    const ModelOutput& m = model[k];
    bool ok = true;
    for (const double v : m) ok = ok && std::isfinite(v);
    if (!ok) continue;
    const State x = {m[kXp], m[kVp], m[kP1], m[kP2], m[kXs], 0.0};
    const DriveTerms<double> terms = drive.Terms(x, DriveInput{});
    q[k] = std::max(0.0, m[kXs] >= 0 ? terms.q1 : -terms.q2);
  }
  return q;
}

double ChiSquareSurvival(double x, double dof) {
  // Q(a, x) of the regularised incomplete gamma function, a = dof / 2, by
  // its series below a + 1 and its continued fraction above (Numerical
  // Recipes, section 6.2).
  if (!(x > 0)) return 1.0;
  const double a = 0.5 * dof, z = 0.5 * x;
  const double log_prefix = a * std::log(z) - z - std::lgamma(a);
  if (z < a + 1) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000 && std::abs(term) > 1e-16 * std::abs(sum); ++n) {
      term *= z / (a + n);
      sum += term;
    }
    return std::clamp(1.0 - sum * std::exp(log_prefix), 0.0, 1.0);
  }
  const double tiny = 1e-300;
  double b = z + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return std::clamp(std::exp(log_prefix) * h, 0.0, 1.0);
}

double NormalQuantile(double p) {
  if (!(p > 0 && p < 1)) {
    throw std::invalid_argument("NormalQuantile: p = " + Num(p) +
                                " must lie in (0, 1)");
  }
  // Newton on 0.5 erfc(-z / sqrt 2) = p from a logistic start; the
  // derivative is the normal density, and a few steps reach double
  // precision in the tails that Bonferroni needs.
  double z = std::log(p / (1 - p)) / 1.702;
  for (int i = 0; i < 60; ++i) {
    const double cdf = 0.5 * std::erfc(-z / std::sqrt(2.0));
    const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI);
    if (!(pdf > 0)) break;
    const double step = (cdf - p) / pdf;
    z -= std::clamp(step, -1.0, 1.0);
    if (std::abs(step) < 1e-14 * std::max(1.0, std::abs(z))) break;
  }
  return z;
}

MismatchDiagnostics DiagnoseResiduals(const ResidualTrace& trace,
                                      const Parameters& params,
                                      const DiagnosticsOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) {
    throw std::invalid_argument("invalid diagnostics options: " + error);
  }
  const std::size_t n = trace.t.size();
  if (trace.u.size() != n || trace.model.size() != n) {
    throw std::invalid_argument(
        "diagnostics: t, u and the model trajectory differ in length");
  }
  for (const ResidualTrace::Channel& ch : trace.channels) {
    if (ch.residual.size() != n) {
      throw std::invalid_argument("diagnostics: the residual of channel '" +
                                  ch.name + "' differs in length from t");
    }
  }
  MismatchDiagnostics d;
  d.max_lag = o.max_lag;
  d.family_level = o.family_level;
  d.sample_time = MedianSpacing(trace.t);
  d.band_z = NormalQuantile(0.5 + 0.5 * o.band_confidence);
  d.num_tests = std::max<int>(
      1, static_cast<int>(trace.channels.size()) * TestsPerChannel(o));
  d.threshold = NormalQuantile(1.0 - o.family_level / (2.0 * d.num_tests));
  const long min_samples = 4L * o.max_lag + 10;

  const std::vector<double> draw = SupplyDraw(params, trace.model);
  std::vector<double> xs(n), vp(n), time(trace.t);
  for (std::size_t k = 0; k < n; ++k) {
    xs[k] = trace.model[k][kXs];
    vp[k] = trace.model[k][kVp];
  }
  for (const ResidualTrace::Channel& ch : trace.channels) {
    const Centred c = Centre(ch.residual, trace.model);
    if (c.n < min_samples) {
      d.message = "channel '" + ch.name + "' has " + std::to_string(c.n) +
                  " finite residuals, fewer than the " +
                  std::to_string(min_samples) + " the diagnosis needs";
      d.channels.clear();
      return d;
    }
    ChannelDiagnostics cd;
    cd.name = ch.name;
    cd.kind = ch.kind;
    cd.samples = c.n;
    cd.mean = c.mean;
    cd.std = c.std;
    const double nn = static_cast<double>(c.n);
    cd.autocorrelation_time = internal::IntegratedAutocorrelationTime(c.e, c.n);
    cd.mean_standard_error = c.std * std::sqrt(cd.autocorrelation_time / nn);
    cd.autocorrelation = Autocorrelation(c.e, o.max_lag);
    cd.autocorrelation_band = d.band_z / std::sqrt(nn);
    double q = 0;
    int outside = 0;
    for (int k = 1; k <= o.max_lag; ++k) {
      const double r = cd.autocorrelation[static_cast<std::size_t>(k)];
      q += r * r / (nn - k);
      if (std::abs(r) > cd.autocorrelation_band) ++outside;
    }
    cd.ljung_box = nn * (nn + 2) * q;
    cd.ljung_box_p = ChiSquareSurvival(cd.ljung_box, o.max_lag);
    cd.fraction_outside_band = static_cast<double>(outside) / o.max_lag;

    // u over the residual's samples, centred there.
    std::vector<double> u(n, 0.0);
    double usum = 0;
    long ucount = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (c.finite[k] && std::isfinite(trace.u[k]))
        usum += trace.u[k], ++ucount;
    }
    const double umean = ucount > 0 ? usum / static_cast<double>(ucount) : 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (c.finite[k] && std::isfinite(trace.u[k])) u[k] = trace.u[k] - umean;
    }
    const std::vector<double> rho_u = Autocorrelation(u, o.max_lag);
    const double norm =
        std::sqrt(LaggedProduct(c.e, c.e, 0) * LaggedProduct(u, u, 0));
    cd.cross_correlation.assign(2 * static_cast<std::size_t>(o.max_lag) + 1,
                                0.0);
    for (int k = -o.max_lag; k <= o.max_lag; ++k) {
      cd.cross_correlation[static_cast<std::size_t>(k + o.max_lag)] =
          norm > 0 ? LaggedProduct(u, c.e, k) / norm : 0.0;
    }
    double p_sum = 1.0;
    for (int k = 1; k <= o.max_lag; ++k) {
      const auto i = static_cast<std::size_t>(k);
      p_sum += 2.0 * cd.autocorrelation[i] * rho_u[i];
    }
    cd.cross_correlation_band = d.band_z * std::sqrt(std::max(1.0, p_sum) / nn);

    // The map pressure: the channel's own chamber, else their mean.
    std::vector<double> pressure(n);
    for (std::size_t k = 0; k < n; ++k) {
      const ModelOutput& m = trace.model[k];
      pressure[k] = ch.state == kP1   ? m[kP1]
                    : ch.state == kP2 ? m[kP2]
                                      : 0.5 * (m[kP1] + m[kP2]);
    }
    std::vector<double> t_edges;
    {
      const std::vector<double> tv = FiniteValues(time, c);
      t_edges = QuantileEdges(tv, o.time_windows);
    }
    cd.maps.push_back(MakeMap("x_s", QuantityKind::kLength, xs, c,
                              SignedEdges(xs, c, o.bins_per_side), d.threshold,
                              o));
    cd.maps.push_back(MakeMap("v_p", QuantityKind::kVelocity, vp, c,
                              SignedEdges(vp, c, o.bins_per_side), d.threshold,
                              o));
    cd.maps.push_back(MakeMap("pressure", QuantityKind::kPressure, pressure, c,
                              QuantileEdges(FiniteValues(pressure, c), o.bins),
                              d.threshold, o));
    ResidualMap draw_map =
        MakeMap("supply_draw", QuantityKind::kDimensionless, draw, c,
                QuantileEdges(FiniteValues(draw, c), o.bins), d.threshold, o);
    draw_map.unit = "m^3/s";
    cd.maps.push_back(std::move(draw_map));
    cd.maps.push_back(
        MakeMap("t", QuantityKind::kTime, time, c, t_edges, d.threshold, o));
    // Only for a model restarted in segments: over one run from the first
    // sample a start error accumulates like a rate error.
    if ((ch.state == kP1 || ch.state == kP2) && !trace.segment_starts.empty()) {
      const internal::RateFit rf =
          internal::FitRates(c.e, c.finite,
                             internal::ChamberRateRegressors(
                                 trace, params, ch.state == kP1 ? 1 : 2));
      cd.rates_ok = rf.ok;
      cd.air_coefficient = rf.air;
      cd.air_z = rf.air_z;
      cd.air_amplitude = rf.air_amplitude;
      cd.sag_coefficient = rf.sag;
      cd.sag_z = rf.sag_z;
      cd.sag_amplitude = rf.sag_amplitude;
    }
    d.channels.push_back(std::move(cd));
  }
  d.ok = true;
  d.findings = internal::DiagnosticFindings(d, o);
  return d;
}

}  // namespace hsd
