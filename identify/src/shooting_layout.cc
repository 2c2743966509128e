// The data side of the multiple-shooting problem: segment layout, noise
// levels and data-based start states (see shooting_layout.h).
#include "shooting_layout.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "end_stops.h"
#include "hsd/identify/identify.h"

namespace hsd {

double EstimateNoiseSigma(const std::vector<double>& y) {
  std::vector<double> d;
  d.reserve(y.size());
  for (std::size_t k = 3; k < y.size(); ++k) {
    const double v = y[k] - 3 * y[k - 1] + 3 * y[k - 2] - y[k - 3];
    if (std::isfinite(v)) d.push_back(v);
  }
  if (d.empty()) return 0;
  const double center = internal::Median(d);
  std::vector<double> dev(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) dev[i] = std::abs(d[i] - center);
  const double mad = internal::Median(dev);
  if (mad > 0) return 1.482602218505602 * mad / std::sqrt(20.0);
  double ss = 0;
  for (const double v : d) ss += v * v;
  return std::sqrt(ss / static_cast<double>(d.size()) / 20.0);
}

namespace internal {
namespace {

// A gap longer than this many median intervals leaves the spool in an
// unknown state: the run after it starts once the spool has settled. Over
// shorter gaps (a row or two lost) the interpolated u is close to the
// true one.
constexpr double kSettleGapFactor = 4.0;

}  // namespace

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double SpoolSettlingTime(const Parameters& p) {
  const double m = p[Param::kSpoolMass];
  const double sigma = p[Param::kSpoolDamping] / (2 * m);
  const double omega2 = p[Param::kSpringStiffness] / m;
  const double rate = sigma * sigma > omega2
                          ? sigma - std::sqrt(sigma * sigma - omega2)
                          : sigma;
  return rate > 0 ? std::log(1e4) / rate
                  : std::numeric_limits<double>::infinity();
}

// The true input over a gap is unknown, and holding the last value over the
// whole gap is a worse guess than the line (in closed loop u moves every
// sample). Only the spool sees u.
std::unique_ptr<SampledSignal> GapFilledInput(const std::vector<double>& t,
                                              const std::vector<double>& u,
                                              double dt, double gap) {
  std::vector<double> tt, uu;
  tt.reserve(t.size());
  uu.reserve(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (k > 0 && t[k] - t[k - 1] > gap) {
      const double span = t[k] - t[k - 1];
      const int missing = static_cast<int>(std::lround(span / dt)) - 1;
      for (int i = 1; i <= missing; ++i) {
        const double f = static_cast<double>(i) / (missing + 1);
        tt.push_back(t[k - 1] + f * span);
        uu.push_back(u[k - 1] + f * (u[k] - u[k - 1]));
      }
    }
    tt.push_back(t[k]);
    uu.push_back(u[k]);
  }
  return std::make_unique<SampledSignal>(tt, uu);
}

SegmentLayout CutSegments(const std::vector<double>& t, double dt,
                          int per_segment, bool single_segment, double settle,
                          const std::vector<bool>* contact) {
  const int n = static_cast<int>(t.size());
  const double gap = kGapFactor * dt;
  SegmentLayout out;
  std::vector<std::pair<int, int>> runs;
  int r0 = 0;
  for (int k = 1; k < n; ++k) {
    if (!single_segment && t[k] - t[k - 1] > gap) {
      runs.emplace_back(r0, k - 1);
      r0 = k;
      // The spool crosses a long gap on the interpolated u and leaves it in
      // a wrong state, unlike the hydraulic states, which each segment
      // estimates: the run starts once that error has decayed.
      if (t[k] - t[k - 1] > kSettleGapFactor * dt) {
        while (r0 + 1 < n && t[r0] - t[k] < settle &&
               t[r0 + 1] - t[r0] <= gap) {
          ++r0;
        }
      }
    }
  }
  runs.emplace_back(r0, n - 1);
  if (contact != nullptr) runs = WithoutContact(runs, *contact);
  out.covered.assign(static_cast<std::size_t>(n), false);
  for (const auto& [a, b] : runs) {
    const int intervals = b - a;
    if (intervals < 2) continue;  // not enough for a segment
    const int pieces = std::max(1, intervals / per_segment);
    for (int i = 0; i < pieces; ++i) {
      const int k0 = a + i * per_segment;
      const int k1 = i == pieces - 1 ? b : k0 + per_segment;
      out.segments.emplace_back(k0, k1);
      out.joined.push_back(i < pieces - 1);
      for (int k = k0; k <= k1; ++k) {
        out.covered[static_cast<std::size_t>(k)] = true;
      }
    }
  }
  return out;
}

double EstimateVelocity(const std::vector<double>& t,
                        const std::vector<double>& x_p,
                        const std::vector<double>& v_p, int k0, int window) {
  if (!v_p.empty() && std::isfinite(v_p[static_cast<std::size_t>(k0)])) {
    return v_p[static_cast<std::size_t>(k0)];
  }
  // Local quadratic least squares through the window around k0.
  const int n = static_cast<int>(x_p.size());
  const int w = std::min(window, n);
  int lo = std::max(0, k0 - w / 2);
  const int hi = std::min(n - 1, lo + w - 1);
  lo = std::max(0, hi - w + 1);
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  const double t0 = t[static_cast<std::size_t>(k0)];
  const double x0 = x_p[static_cast<std::size_t>(k0)];
  for (int k = lo; k <= hi; ++k) {
    const double xv = x_p[static_cast<std::size_t>(k)];
    if (!std::isfinite(xv)) continue;
    const double tau = t[static_cast<std::size_t>(k)] - t0;
    const Eigen::Vector3d phi(1.0, tau, tau * tau);
    a += phi * phi.transpose();
    b += phi * (xv - x0);
  }
  const Eigen::Vector3d c = a.ldlt().solve(b);
  return std::isfinite(c[1]) ? c[1] : 0.0;
}

}  // namespace internal
}  // namespace hsd
