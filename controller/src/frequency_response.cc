// Frequency responses of the linearised drive and loop, and Welch's
// estimate from a log (hsd/controller/frequency_response.h).
#include "hsd/controller/frequency_response.h"

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "hsd/controller/pid.h"

namespace hsd {
namespace {

using Complex = std::complex<double>;
constexpr double kPi = std::numbers::pi;

// Solves (j w I - A) z = b for the n x n system a (complex entries).
Eigen::VectorXcd Solve(const Eigen::MatrixXcd& a, const Eigen::VectorXcd& b,
                       double w) {
  const Eigen::MatrixXcd m =
      Complex(0, w) * Eigen::MatrixXcd::Identity(a.rows(), a.cols()) - a;
  return m.partialPivLu().solve(b);
}

Eigen::MatrixXcd DriveMatrix(const LinearizedDrive& d) {
  Eigen::MatrixXcd a(kNumStates, kNumStates);
  for (int i = 0; i < kNumStates; ++i) {
    for (int j = 0; j < kNumStates; ++j) a(i, j) = d.a[i][j];
  }
  return a;
}

}  // namespace

LinearizedDrive LinearizeDrive(const Parameters& params,
                               const OperatingPoint& point) {
  LinearizedDrive d;
  d.params = params;
  if (!std::isnan(point.mass)) d.params.Set(Param::kLoadMass, point.mass);
  // At rest the smoothed dry friction is a damper of slope F_c / v_s,
  // orders above critical damping, where on the rig it is a breakaway
  // threshold, not a linear element: as in the linearising controller's
  // own model (docs/model.md section 4.1), only the viscous part is kept.
  for (const Param p : {Param::kCoulombFriction, Param::kStictionFriction,
                        Param::kSealCoefficient}) {
    d.params.Set(p, 0.0);
  }
  const auto init = d.params.InitialState();
  for (int i = 0; i < kNumStates; ++i) d.x[i] = init[i];
  if (!std::isnan(point.position)) {
    const double stroke = d.params[Param::kStroke];
    if (!(point.position >= 0 && point.position <= stroke)) {
      throw std::invalid_argument("the position must lie in [0, stroke = " +
                                  std::to_string(stroke) + " m]");
    }
    d.x[kXp] = point.position;
  }
  d.x[kVp] = 0;
  d.x[kXs] = 0;
  d.x[kVs] = 0;
  const DriveModel model(d.params);
  DriveInput in;
  in.force = d.params[Param::kLoadForce];
  model.StateJacobian(d.x, in, &d.a);
  // The right-hand side is affine in u inside the saturation: a central
  // difference of 1 V is exact.
  State up, um;
  in.u = 1.0;
  model.Derivatives(d.x, in, &up);
  in.u = -1.0;
  model.Derivatives(d.x, in, &um);
  for (int i = 0; i < kNumStates; ++i) d.b[i] = (up[i] - um[i]) / 2.0;

  // The piston and chamber block: the spool's rows do not depend on them.
  Eigen::Matrix4d h;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) h(i, j) = d.a[i][j];
  }
  const Eigen::Vector4cd lambda =
      Eigen::EigenSolver<Eigen::Matrix4d>(h).eigenvalues();
  double best_imag = 0;
  for (int i = 0; i < 4; ++i) {
    if (lambda[i].imag() > best_imag) {
      best_imag = lambda[i].imag();
      d.natural_frequency = std::abs(lambda[i]);
      d.damping = -lambda[i].real() / std::abs(lambda[i]);
    }
  }
  d.formula_natural_frequency = d.params.HydraulicNaturalFrequency(d.x[kXp]);
  return d;
}

std::complex<double> OpenLoopResponse(const LinearizedDrive& d, int state,
                                      double f) {
  Eigen::VectorXcd b(kNumStates);
  for (int i = 0; i < kNumStates; ++i) b[i] = d.b[i];
  return Solve(DriveMatrix(d), b, 2 * kPi * f)[state];
}

LinearizedLoop LinearizeLoop(const LinearizedDrive& drive,
                             const GainSet& gains) {
  const bool linearizing = &gains.family() == &LinearizingFamily();
  if (!linearizing && &gains.family() != &PidFamily()) {
    throw std::invalid_argument(
        "the closed loop is linearised for the linearizing and pid "
        "controllers only, not the " +
        std::string(gains.family().name) + " one");
  }
  LinearizedLoop l;
  l.drive = drive;
  const std::unique_ptr<Controller> c = MakeController(drive.params, gains);
  l.sample_time = c->SampleTime();
  // The first update after a reset: the integral is zero, so the law is a
  // function of the state and the reference alone.
  auto law = [&](const State& x, double ref) {
    c->Reset();
    return c->Update(0.0, x, ref);
  };
  const double ref = drive.x[kXp];
  // Steps well inside each state's range and far above rounding.
  const State step = {1e-6, 1e-5, 1e2, 1e2, 1e-9, 1e-6};
  for (int j = 0; j < kNumStates; ++j) {
    State xp = drive.x, xm = drive.x;
    xp[j] += step[j];
    xm[j] -= step[j];
    l.k[j] = (law(xp, ref) - law(xm, ref)) / (2 * step[j]);
  }
  l.k_ref = (law(drive.x, ref + 1e-6) - law(drive.x, ref - 1e-6)) / 2e-6;
  if (linearizing) {
    // w = ... + k_s e + k_i I (docs/model.md section 4.1): I enters as e
    // does, scaled by k_i / k_s.
    const double k_s = gains[gains.IndexOf("k_s")];
    const double k_i = gains[gains.IndexOf("k_i")];
    l.k_integral = k_s > 0 ? l.k_ref * k_i / k_s : 0.0;
  } else {
    // u = kp e + ki I - kd v_p (pid.h), unsaturated at rest.
    l.k_integral = gains[kRowPidKi];
  }
  return l;
}

ClosedLoopPoint ClosedLoopResponse(const LinearizedLoop& l, double f) {
  const double w = 2 * kPi * f;
  const Complex hold = std::exp(Complex(0, -w * l.sample_time / 2));
  const int n = kNumStates + 1;  // the states and the integral of e
  Eigen::MatrixXcd a = Eigen::MatrixXcd::Zero(n, n);
  Eigen::VectorXcd b = Eigen::VectorXcd::Zero(n);
  for (int i = 0; i < kNumStates; ++i) {
    for (int j = 0; j < kNumStates; ++j) {
      a(i, j) = l.drive.a[i][j] + l.drive.b[i] * hold * l.k[j];
    }
    a(i, kNumStates) = l.drive.b[i] * hold * l.k_integral;
    b[i] = l.drive.b[i] * hold * l.k_ref;
  }
  a(kNumStates, kXp) = -1.0;
  b[kNumStates] = 1.0;
  ClosedLoopPoint p;
  p.t = Solve(a, b, w)[kXp];
  p.s = 1.0 - p.t;
  return p;
}

double Bandwidth(const LinearizedLoop& l, double f_min, double f_max) {
  const std::vector<double> f = LogFrequencies(f_min, f_max, 400);
  const double limit = 1 / std::sqrt(2.0);
  double prev = std::abs(ClosedLoopResponse(l, f[0]).t);
  if (prev < limit) return f[0];
  for (std::size_t k = 1; k < f.size(); ++k) {
    const double m = std::abs(ClosedLoopResponse(l, f[k]).t);
    if (m < limit) {
      const double s =
          (std::log(prev) - std::log(limit)) / (std::log(prev) - std::log(m));
      return std::exp(std::log(f[k - 1]) +
                      s * (std::log(f[k]) - std::log(f[k - 1])));
    }
    prev = m;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

SpectralEstimate EstimateResponse(const std::vector<double>& t,
                                  const std::vector<double>& u,
                                  const std::vector<double>& y, int segment) {
  const std::size_t n = t.size();
  if (segment < 8 || u.size() != n || y.size() != n ||
      n < static_cast<std::size_t>(segment)) {
    throw std::invalid_argument(
        "the log has fewer samples than one segment of " +
        std::to_string(segment));
  }
  const double dt = (t.back() - t.front()) / static_cast<double>(n - 1);
  for (std::size_t k = 1; k < n; ++k) {
    if (std::abs(t[k] - t[k - 1] - dt) > 0.01 * dt) {
      throw std::invalid_argument(
          "the spectral estimate needs uniformly sampled t (within 1 %)");
    }
  }
  const int m = segment;
  const int bins = m / 2;
  std::vector<double> window(m);
  for (int i = 0; i < m; ++i) {
    window[i] = 0.5 - 0.5 * std::cos(2 * kPi * i / m);
  }
  std::vector<Complex> twiddle(m);
  for (int i = 0; i < m; ++i) twiddle[i] = std::polar(1.0, -2 * kPi * i / m);
  std::vector<double> puu(bins, 0), pyy(bins, 0);
  std::vector<Complex> puy(bins, 0);
  // Each segment without its least-squares line, then windowed.
  auto prepare = [&](const std::vector<double>& x, std::size_t start) {
    double sx = 0, sxx = 0, sy = 0, sxy = 0;
    for (int i = 0; i < m; ++i) {
      sx += i;
      sxx += double(i) * i;
      sy += x[start + i];
      sxy += i * x[start + i];
    }
    const double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    const double mean = (sy - slope * sx) / m;
    std::vector<double> out(m);
    for (int i = 0; i < m; ++i) {
      out[i] = (x[start + i] - mean - slope * i) * window[i];
    }
    return out;
  };
  for (std::size_t start = 0; start + m <= n; start += m / 2) {
    const std::vector<double> us = prepare(u, start);
    const std::vector<double> ys = prepare(y, start);
    for (int k = 1; k <= bins; ++k) {
      Complex fu = 0, fy = 0;
      for (int i = 0; i < m; ++i) {
        const Complex w = twiddle[(static_cast<long>(k) * i) % m];
        fu += us[i] * w;
        fy += ys[i] * w;
      }
      puu[k - 1] += std::norm(fu);
      pyy[k - 1] += std::norm(fy);
      puy[k - 1] += std::conj(fu) * fy;
    }
  }
  SpectralEstimate e;
  for (int k = 1; k <= bins; ++k) {
    e.f.push_back(k / (m * dt));
    e.h.push_back(puy[k - 1] / puu[k - 1]);
    e.coherence.push_back(std::norm(puy[k - 1]) / (puu[k - 1] * pyy[k - 1]));
  }
  return e;
}

std::vector<double> LogFrequencies(double f_min, double f_max, int n) {
  if (!(f_min > 0) || !(f_max > f_min) || n < 2) {
    throw std::invalid_argument(
        "the frequency grid needs 0 < f_min < f_max and 2 or more points");
  }
  std::vector<double> f(n);
  for (int k = 0; k < n; ++k) {
    f[k] = f_min * std::pow(f_max / f_min, k / double(n - 1));
  }
  return f;
}

}  // namespace hsd
