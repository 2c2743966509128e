#include "hsd/controller/margins.h"

#include <array>
#include <cmath>
#include <complex>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"

namespace hsd {
namespace {

using Complex = std::complex<double>;
using Vector = std::array<Complex, kNumStates>;
constexpr double kPi = std::numbers::pi;
// Long enough for the pressures to settle at rest.
constexpr double kRestDuration = 0.5;

// (M)^-1 b by Gaussian elimination with partial pivoting.
Vector Solve(std::array<Vector, kNumStates> m, Vector b) {
  for (int c = 0; c < kNumStates; ++c) {
    int pivot = c;
    for (int r = c + 1; r < kNumStates; ++r) {
      if (std::abs(m[r][c]) > std::abs(m[pivot][c])) pivot = r;
    }
    std::swap(m[c], m[pivot]);
    std::swap(b[c], b[pivot]);
    for (int r = c + 1; r < kNumStates; ++r) {
      const Complex f = m[r][c] / m[c][c];
      for (int k = c; k < kNumStates; ++k) m[r][k] -= f * m[c][k];
      b[r] -= f * b[c];
    }
  }
  Vector x{};
  for (int r = kNumStates - 1; r >= 0; --r) {
    Complex s = b[r];
    for (int k = r + 1; k < kNumStates; ++k) s -= m[r][k] * x[k];
    x[r] = s / m[r][r];
  }
  return x;
}

// phase moved by whole turns to within half a turn of last, so that the
// sweep's phase is continuous.
double Unwrap(double phase, double last) {
  while (phase - last > kPi) phase -= 2 * kPi;
  while (phase - last < -kPi) phase += 2 * kPi;
  return phase;
}

}  // namespace

bool MarginOptions::IsValid(std::string* error) const {
  if (!(min_frequency > 0) || !(max_frequency > min_frequency) ||
      !std::isfinite(max_frequency) || points < 10) {
    if (error != nullptr) {
      *error = "margins: need 0 < min_frequency < max_frequency, points >= 10";
    }
    return false;
  }
  return true;
}

LoopMargins ComputeMargins(const Parameters& plant, const Parameters& model,
                           const GainSet& gains, const MarginOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  if (!plant.IsValid(&error)) throw std::invalid_argument(error);
  LoopMargins out;
  const double position = std::isnan(options.position)
                              ? plant[Param::kInitialPosition]
                              : options.position;
  // At rest at the position under the design's own loop.
  Parameters at = plant;
  at.Set(Param::kInitialPosition, position);
  std::unique_ptr<Controller> controller = MakeController(model, gains);
  SignalContext context;
  context.duration = kRestDuration;
  const auto ref =
      ParseSignalSpec("constant:value=" + FormatNumber(position), context);
  ClosedLoopOptions loop;
  loop.sample_time = controller->SampleTime();
  loop.duration = kRestDuration;
  ClosedLoopTrajectory tr;
  const SimulationSummary sim =
      RunClosedLoop(at, *controller, *ref, nullptr, loop, &tr);
  if (!sim.ok() || tr.plant.x.empty()) {
    out.message = "the run at rest failed: " + sim.message;
    return out;
  }
  const State x0 = tr.plant.x.back();
  const double u0 = tr.plant.u.back();
  const double force = tr.force.empty() ? 0.0 : tr.force.back();

  // The plant: A and the input column b, without the dry friction, which
  // has no derivative at rest (its smoothing's slope would stand for a
  // stuck piston); the linearising law treats it the same way.
  at.Set(Param::kCoulombFriction, 0.0);
  at.Set(Param::kStictionFriction, 0.0);
  at.Set(Param::kSealCoefficient, 0.0);
  Jacobian a{};
  DriveModel::StateJacobian(at.values(), x0.data(), u0, force, &a);
  const DriveModel drive(at);
  std::array<double, kNumStates> b{};
  {
    const double h = 1e-4;
    State up, down;
    drive.Derivatives(x0, {u0 + h, force}, &up);
    drive.Derivatives(x0, {u0 - h, force}, &down);
    for (int i = 0; i < kNumStates; ++i) b[i] = (up[i] - down[i]) / (2 * h);
  }
  // The controller: du/dx_j and du/dx_ref, each on a fresh law.
  const double steps[kNumStates] = {1e-7, 1e-6, 1e2, 1e2, 1e-9, 1e-7};
  auto output = [&](const State& x, double x_ref) {
    controller->Reset();
    return controller->Update(0.0, x, x_ref);
  };
  std::array<double, kNumStates> k{};
  for (int j = 0; j < kNumStates; ++j) {
    State p = x0, m = x0;
    p[j] += steps[j];
    m[j] -= steps[j];
    k[j] = (output(p, x0[kXp]) - output(m, x0[kXp])) / (2 * steps[j]);
  }
  const double k_r =
      (output(x0, x0[kXp] + steps[kXp]) - output(x0, x0[kXp] - steps[kXp])) /
      (2 * steps[kXp]);
  // Inner feedback: the position-error term removed from du/dx_p.
  std::array<double, kNumStates> k_in = k;
  k_in[kXp] += k_r;

  const double half_sample = 0.5 * controller->SampleTime();
  double last_mag = 0, last_w = 0, last_phase = 0, last_phase_o = 0;
  double last_mag_o = 0;
  for (int i = 0; i < options.points; ++i) {
    const double w = options.min_frequency *
                     std::pow(options.max_frequency / options.min_frequency,
                              static_cast<double>(i) / (options.points - 1));
    const Complex delay = std::exp(Complex(0, -w * half_sample));
    std::array<Vector, kNumStates> m{};
    Vector rhs{};
    for (int r = 0; r < kNumStates; ++r) {
      for (int c = 0; c < kNumStates; ++c) m[r][c] = -a[r][c];
      m[r][r] += Complex(0, w);
      rhs[r] = b[r];
    }
    // G = (jw - A)^-1 b: the states per unit of u.
    const Vector g = Solve(m, rhs);
    Complex kg = 0, kin_g = 0;
    for (int j = 0; j < kNumStates; ++j) {
      kg += k[j] * g[j];
      kin_g += k_in[j] * g[j];
    }
    // Broken at the valve input, negative-feedback convention.
    const Complex l = -kg * delay;
    // Broken at the position error: k_r x_p / e with the inner loop closed.
    const Complex lo = k_r * g[kXp] * delay / (1.0 - kin_g * delay);
    const double mag = std::abs(l), mag_o = std::abs(lo);
    const double phase = i == 0 ? std::arg(l) : Unwrap(std::arg(l), last_phase);
    const double phase_o =
        i == 0 ? std::arg(lo) : Unwrap(std::arg(lo), last_phase_o);
    if (i > 0) {
      // Gain crossover: |L| through 1, interpolated in log |L|.
      if ((last_mag - 1) * (mag - 1) <= 0 && last_mag != mag) {
        const double f =
            std::log(last_mag) / (std::log(last_mag) - std::log(mag));
        const double wc = last_w * std::pow(w / last_w, f);
        const double ph = last_phase + f * (phase - last_phase);
        // The lag a delay must add to bring the phase to -180 deg (mod
        // 360): a delay only ever adds lag.
        const double pm =
            std::fmod(std::fmod(ph + kPi, 2 * kPi) + 2 * kPi, 2 * kPi);
        const double dm = pm / wc;
        if (dm < out.delay_margin) {
          out.delay_margin = dm;
          out.crossover = wc;
          out.phase_margin = pm * 180 / kPi;
        }
      }
      // Phase crossover of the outer loop: its phase through -180 deg (mod
      // 360), the first one.
      const double n0 = std::floor((last_phase_o + kPi) / (2 * kPi));
      const double n1 = std::floor((phase_o + kPi) / (2 * kPi));
      if (n0 != n1 && std::isinf(out.gain_margin)) {
        const double level = 2 * kPi * std::max(n0, n1) - kPi;
        const double f = (level - last_phase_o) / (phase_o - last_phase_o);
        const double m_at =
            std::exp(std::log(last_mag_o) +
                     f * (std::log(mag_o) - std::log(last_mag_o)));
        out.gain_margin = 1.0 / m_at;
      }
    }
    last_mag = mag;
    last_mag_o = mag_o;
    last_w = w;
    last_phase = phase;
    last_phase_o = phase_o;
  }
  out.ok = true;
  return out;
}

}  // namespace hsd
