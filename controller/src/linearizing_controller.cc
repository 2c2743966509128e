#include "hsd/controller/linearizing_controller.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "hsd/model/param_file.h"

namespace hsd {
namespace {

// Spool openings used to read g off y''': any d > 0 gives the same slope,
// since y''' is affine in x_s within a valve branch. 1e-4 m is a tenth of
// the spool's stroke at 10 V, so nothing is near a rounding limit.
constexpr double kProbeOpening = 1e-4;

// The fields in the order of the family's rows.
constexpr double LinearizingGains::*kFields[] = {
    &LinearizingGains::a0,    &LinearizingGains::a1,
    &LinearizingGains::a2,    &LinearizingGains::k_s,
    &LinearizingGains::k_i,   &LinearizingGains::sample_time,
    &LinearizingGains::g_min,
};
static_assert(std::size(kFields) == kNumLinearizingGains);

// Whole numbers in full ("2000", not "2e3"): products of gains read as
// people compute them by hand.
std::string Num(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  return FormatNumber(v);
}

}  // namespace

LinearizingGains LinearizingGains::FromParameters(const Parameters& p) {
  LinearizingGains g;
  for (std::size_t i = 0; i < kNumLinearizingGains; ++i) {
    g.*kFields[i] = p.controller_gains()[i];
  }
  return g;
}

void LinearizingGains::ToParameters(Parameters* p) const {
  for (std::size_t i = 0; i < kNumLinearizingGains; ++i) {
    p->SetControllerGain(i, this->*kFields[i]);
  }
}

LinearizingGains LinearizingGains::FromGainSet(const GainSet& gains) {
  gains.RequireFamily(LinearizingFamily(), "linearizing");
  LinearizingGains g;
  for (std::size_t i = 0; i < kNumLinearizingGains; ++i) {
    g.*kFields[i] = gains[i];
  }
  return g;
}

GainSet LinearizingGains::ToGainSet() const {
  std::vector<double> values;
  for (const auto field : kFields) values.push_back(this->*field);
  return GainSet(LinearizingFamily(), std::move(values));
}

bool LinearizingGains::IsValid(std::string* error) const {
  return ToGainSet().IsValid(error);
}

LinearizingGains TriplePoleGains(double lambda, const LinearizingGains& base) {
  LinearizingGains g = base;
  g.a0 = 0;
  g.a1 = 3 * lambda * lambda;
  g.a2 = 3 * lambda;
  g.k_s = lambda * lambda * lambda;
  return g;
}

bool IsHurwitz(const LinearizingGains& g, std::string* why) {
  auto fail = [&](const std::string& msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  const double c = g.a0 + g.k_s;
  if (!(g.a2 > 0)) return fail("a2 = " + Num(g.a2) + " is not > 0");
  if (!(g.a1 > 0)) return fail("a1 = " + Num(g.a1) + " is not > 0");
  if (!(c > 0)) return fail("a0 + k_s = " + Num(c) + " is not > 0");
  if (!(g.a2 * g.a1 > c)) {
    return fail("a2 a1 = " + Num(g.a2 * g.a1) +
                " is not > a0 + k_s = " + Num(c));
  }
  if (g.k_i > 0) {
    const double lhs = g.a2 * g.a1 * c;
    const double rhs = c * c + g.a2 * g.a2 * g.k_i;
    if (!(lhs > rhs)) {
      return fail("with k_i > 0, a2 a1 (a0 + k_s) = " + Num(lhs) +
                  " is not > (a0 + k_s)^2 + a2^2 k_i = " + Num(rhs));
    }
  }
  return true;
}

LinearizingController::LinearizingController(const Parameters& model,
                                             const LinearizingGains& gains)
    : gains_(gains) {
  std::string error;
  if (!gains_.IsValid(&error)) {
    throw std::invalid_argument("invalid controller gains: " + error);
  }
  if (!model.IsValid(&error)) {
    throw std::invalid_argument("invalid controller model: " + error);
  }
  // The paper's f and g leave dry friction out (it is a disturbance to the
  // linearisation); with these three terms at zero, y''' from the model's
  // own derivatives is exactly docs/model.md's f + g x_s.
  Parameters p = model;
  p.Set(Param::kCoulombFriction, 0.0);
  p.Set(Param::kStictionFriction, 0.0);
  p.Set(Param::kSealCoefficient, 0.0);
  // f and g are taken in the effective opening x_e (docs/model.md section
  // 8): the model's valve without its dead zone, which Update inverts. The
  // direction gains and the air's E_eff stay in the model's derivatives.
  overlap_ = p[Param::kValveOverlap];
  p.Set(Param::kValveOverlap, 0.0);
  model_ = p.values();
  u_per_xs_ = p[Param::kSpringStiffness] /
              (physics::kCoilForceFactor * p[Param::kForceGain]);
  u_max_ = p[Param::kMaxVoltage];
}

void LinearizingController::Reset() {
  integral_ = 0;
  saturated_ = false;
}

double LinearizingController::Jerk(const State& x, double xs) const {
  State s = x;
  s[kXs] = xs;
  s[kVs] = 0;
  const double force = model_[Index(Param::kLoadForce)];
  State dx;
  DriveModel::Derivatives<double>(model_, s.data(), 0.0, force, dx.data(),
                                  nullptr);
  Jacobian jac;
  DriveModel::StateJacobian(model_, s.data(), 0.0, force, &jac);
  double jerk = 0;
  for (int j = 0; j < kNumStates; ++j) jerk += jac[kVp][j] * dx[j];
  return jerk;
}

Linearization LinearizingController::Linearize(const State& x) const {
  Linearization lin;
  lin.f = Jerk(x, 0.0);
  lin.g_pos = (Jerk(x, kProbeOpening) - lin.f) / kProbeOpening;
  lin.g_neg = (Jerk(x, -kProbeOpening) - lin.f) / -kProbeOpening;
  State s = x;
  s[kXs] = 0;
  State dx;
  DriveModel::Derivatives<double>(model_, s.data(), 0.0,
                                  model_[Index(Param::kLoadForce)], dx.data(),
                                  nullptr);
  lin.accel = dx[kVp];
  return lin;
}

double LinearizingController::Update(double /*t*/, const State& x,
                                     double x_ref) {
  const Linearization lin = Linearize(x);
  const double e = x_ref - x[kXp];
  const double w = -gains_.a0 * x[kXp] - gains_.a1 * x[kVp] -
                   gains_.a2 * lin.accel + gains_.k_s * e +
                   gains_.k_i * integral_;
  const double num = w - lin.f;
  // Both g's are positive away from p_s and p_t, so the sign of the
  // numerator decides which metering edges open.
  const double g = num >= 0 ? lin.g_pos : lin.g_neg;
  const double xe = num / std::max(g, gains_.g_min);
  // The dead-zone inverse x_s* = x_e* + sign(x_e*) overlap.
  double xs = xe;
  if (overlap_ > 0.0 && xe != 0.0) xs += xe > 0.0 ? overlap_ : -overlap_;
  const double raw = xs * u_per_xs_;
  // A state the model cannot evaluate (NaN) must not reach the valve.
  const double u = std::isnan(raw) ? 0.0 : std::clamp(raw, -u_max_, u_max_);
  saturated_ = u != raw;
  if (!saturated_) integral_ += e * gains_.sample_time;
  return u;
}

namespace {

std::unique_ptr<Controller> MakeLinearizing(const Parameters& model,
                                            const GainSet& gains) {
  return std::make_unique<LinearizingController>(
      model, LinearizingGains::FromGainSet(gains));
}

GainSet LinearizingStart(const Parameters& model) {
  return LinearizingGains::FromParameters(model).ToGainSet();
}

bool LinearizingStable(const GainSet& gains, std::string* why) {
  return IsHurwitz(LinearizingGains::FromGainSet(gains), why);
}

}  // namespace

const ControllerFamily& LinearizingFamily() {
  static const ControllerFamily family{
      "linearizing",
      "the linearising controller",
      ControllerSectionTable(),
      kRowSampleTime,
      "# Gains of the linearising controller (docs/model.md section 4).\n"
      "# [controller] holds the controller.* keys of the parameter table.\n",
      &MakeLinearizing,
      &LinearizingStart,
      "the model's controller.* keys",
      &LinearizingStable};
  return family;
}

}  // namespace hsd
