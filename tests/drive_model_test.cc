// Physics checks of DriveModel: the state Jacobian composed from the parts'
// hand-derived partials against central differences and against ceres::Jet
// derivatives of the right-hand side, and the derived quantities of
// docs/model.md section 3.
#include "hsd/model/drive_model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "hsd/model/parameters.h"

namespace hsd {
namespace {

// The kinds of state the Jacobian is checked at. Each one exercises a branch
// or a region where a hand derivation is easy to get wrong.
enum class Region {
  kOpenPositive,     // generic state, x_s > 0
  kOpenNegative,     // generic state, x_s < 0
  kEdgePositive,     // x_s > 0, p1 near p_s and/or p2 near p_t (|dp| ~ p_eps)
  kEdgeNegative,     // x_s < 0, p1 near p_t and/or p2 near p_s
  kSlowPiston,       // |v_p| ~ v_eps, where tanh and Stribeck bend hardest
  kContactRetract,   // x_p slightly < 0, contact force active
  kContactExtend,    // x_p slightly > L, contact force active
  kContactSeparate,  // x_p outside the stroke but separating: no force
  kCount
};

const char* RegionName(Region r) {
  // In the order of Region.
  constexpr const char* kNames[] = {
      "open x_s > 0",    "open x_s < 0",
      "dp ~ 0, x_s > 0", "dp ~ 0, x_s < 0",
      "v_p ~ v_eps",     "contact at 0",
      "contact at L",    "outside stroke, separating"};
  static_assert(std::size(kNames) == static_cast<std::size_t>(Region::kCount));
  const auto i = static_cast<std::size_t>(r);
  return i < std::size(kNames) ? kNames[i] : "?";
}

// Magnitude floors of the state components [m, m/s, Pa, Pa, m, m/s]: the
// finite-difference step and the column scale are delta * max(|x_j|, floor_j).
// Each floor is below the smallest value the samples use for that component
// and below the component's nonlinearity scale (p_eps = 1e4 Pa,
// v_eps = 1e-3 m/s), so the step never spans a kink or a bend.
constexpr std::array<double, kNumStates> kFloor = {1e-3, 1e-4, 1e3,
                                                   1e3,  1e-6, 1e-5};

class Sampler {
 public:
  Sampler(const Parameters& p, unsigned seed) : p_(p), rng_(seed) {}

  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  double LogUniform(double lo, double hi) {
    return std::exp(Uniform(std::log(lo), std::log(hi)));
  }
  double Sign() { return Uniform(0, 1) < 0.5 ? -1.0 : 1.0; }

  State Draw(Region region) {
    const double ps = p_[Param::kSupplyPressure];
    const double pt = p_[Param::kTankPressure];
    const double peps = p_[Param::kTransitionPressure];
    const double veps = p_[Param::kSmoothingVelocity];
    const double stroke = p_[Param::kStroke];
    const double kc = p_[Param::kStopStiffness];
    const double cc = p_[Param::kStopDamping];

    State x;
    // Positions stay 1 mm clear of both stops so that no step crosses one.
    x[kXp] = Uniform(1e-3, stroke - 1e-3);
    x[kVp] = Uniform(-0.5, 0.5);
    // Pressures may exceed p_s (hard deceleration) or fall below p_t.
    x[kP1] = Uniform(-0.02 * ps, 1.2 * ps);
    x[kP2] = Uniform(-0.02 * ps, 1.2 * ps);
    // The opening is kept >= 1 um in magnitude: x_s = 0 switches the
    // metering edges and has a kink there.
    x[kXs] = Sign() * LogUniform(1e-6, 1.2e-3);
    x[kVs] = Uniform(-0.05, 0.05);

    auto near_zero_dp = [&]() { return Uniform(-3.0, 3.0) * peps; };
    switch (region) {
      case Region::kOpenPositive:
        x[kXs] = std::abs(x[kXs]);
        break;
      case Region::kOpenNegative:
        x[kXs] = -std::abs(x[kXs]);
        break;
      case Region::kEdgePositive: {
        x[kXs] = std::abs(x[kXs]);
        const double pick = Uniform(0, 3);
        if (pick < 2) x[kP1] = ps - near_zero_dp();
        if (pick >= 1) x[kP2] = pt + near_zero_dp();
        break;
      }
      case Region::kEdgeNegative: {
        x[kXs] = -std::abs(x[kXs]);
        const double pick = Uniform(0, 3);
        if (pick < 2) x[kP1] = pt + near_zero_dp();
        if (pick >= 1) x[kP2] = ps - near_zero_dp();
        break;
      }
      case Region::kSlowPiston:
        x[kVp] = Uniform(-3.0, 3.0) * veps;
        break;
      case Region::kContactRetract:
      case Region::kContactExtend:
      case Region::kContactSeparate: {
        // Penetrations from 1 um (1 kN) to 100 um: at least five times the
        // position step (<= 2e-7 m at L), so no step leaves the contact.
        const double depth = LogUniform(1e-6, 1e-4);
        // The velocity at which the spring-damper force changes sign.
        const double v_switch = kc * depth / cc;
        const bool at_l = region == Region::kContactExtend ||
                          (region == Region::kContactSeparate && Sign() > 0);
        // Active contact keeps at least half the spring force; the
        // separating one is at least twice as fast as v_switch. Either way
        // a velocity step changes the force by far less than the margin.
        const double factor = region == Region::kContactSeparate
                                  ? Uniform(2.0, 4.0)
                                  : Uniform(-3.0, 0.5);
        if (at_l) {
          x[kXp] = stroke + depth;
          x[kVp] = -factor * v_switch;
        } else {
          x[kXp] = -depth;
          x[kVp] = factor * v_switch;
        }
        break;
      }
      case Region::kCount:
        break;
    }
    return x;
  }

 private:
  const Parameters& p_;
  std::mt19937_64 rng_;
};

TEST(DriveModelJacobian, MatchesCentralDifferencesAtRandomStates) {
  // Nominal parameters: leakage k_w1, k_w2 > 0 and every friction term on.
  const Parameters params;
  ASSERT_GT(params[Param::kInternalLeakage], 0);
  ASSERT_GT(params[Param::kExternalLeakage], 0);
  ASSERT_GT(params[Param::kStictionFriction], 0);
  ASSERT_GT(params[Param::kSealCoefficient], 0);
  const DriveModel model(params);
  Sampler sampler(params, 20240611u);

  // Relative step of the central differences. Truncation: the error of a
  // central difference is h^2 f'''/6; the sharpest bend is the orifice root
  // at |dp| ~ p_eps, where it is about (h / p_eps)^2 / 4 of the entry, with
  // h <= 1e-7 * 1.2 p_s ~ 1 Pa: below 1e-8. Rounding: about
  // 1e-16 |f_i| / h_j, i.e. 1e-9 |f_i| relative to the row scale below;
  // |f_i| exceeds the row scale only through the inputs (the coil force
  // 0.3 K_e u in the spool row, F in the piston row), by up to ~200x at the
  // smallest sampled spool states, which is the worst case seen (~1e-7).
  // The tolerance 1e-6 keeps a 10x margin and is still far below any wrong
  // term: the leakage k_w1 p, one of the smallest modelled contributions,
  // is over 1e-3 of its row at MPa pressures even at the largest sampled
  // opening (the test below checks two such terms at a typical state).
  constexpr double kDelta = 1e-7;
  constexpr double kTol = 1e-6;
  constexpr int kPerRegion = 40;  // 8 regions: 320 states

  int checked = 0;
  int failures = 0;
  for (int r = 0; r < static_cast<int>(Region::kCount); ++r) {
    const Region region = static_cast<Region>(r);
    for (int n = 0; n < kPerRegion; ++n) {
      const State x = sampler.Draw(region);
      DriveInput in;
      in.u = sampler.Uniform(-12.0, 12.0);  // includes saturated voltages
      in.force = sampler.Uniform(-3000.0, 3000.0);

      // The contact branch the sample was built for must be the one taken.
      const double stop = model.Terms(x, in).stop_force;
      if (region == Region::kContactRetract) {
        ASSERT_GT(stop, 0.0);
      } else if (region == Region::kContactExtend) {
        ASSERT_LT(stop, 0.0);
      } else if (region == Region::kContactSeparate) {
        ASSERT_EQ(stop, 0.0);
      }

      Jacobian jac;
      model.StateJacobian(x, in, &jac);

      std::array<double, kNumStates> scale;
      for (int j = 0; j < kNumStates; ++j) {
        scale[j] = std::max(std::abs(x[j]), kFloor[j]);
      }
      Jacobian fd;
      for (int j = 0; j < kNumStates; ++j) {
        State xp = x, xm = x;
        xp[j] += kDelta * scale[j];
        xm[j] -= kDelta * scale[j];
        // The representable step, not the intended one.
        const double h2 = xp[j] - xm[j];
        State fp, fm;
        model.Derivatives(xp, in, &fp);
        model.Derivatives(xm, in, &fm);
        for (int i = 0; i < kNumStates; ++i) fd[i][j] = (fp[i] - fm[i]) / h2;
      }

      for (int i = 0; i < kNumStates; ++i) {
        // The row scale: the largest change of f_i for a relative change of
        // one state by its own magnitude.
        double row = 0;
        for (int j = 0; j < kNumStates; ++j) {
          row = std::max(row, std::abs(jac[i][j]) * scale[j]);
        }
        for (int j = 0; j < kNumStates; ++j) {
          ++checked;
          const double tol = kTol * row / scale[j];
          const double err = std::abs(jac[i][j] - fd[i][j]);
          if (!(err <= tol)) {
            ++failures;
            if (failures <= 10) {
              ADD_FAILURE()
                  << RegionName(region) << " sample " << n << ": d f[" << i
                  << "] / d x[" << j << "] analytic " << jac[i][j]
                  << ", central " << fd[i][j] << ", |diff| " << err << " > tol "
                  << tol << "; x = {" << x[0] << ", " << x[1] << ", " << x[2]
                  << ", " << x[3] << ", " << x[4] << ", " << x[5] << "}";
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(checked, 36 * kPerRegion * static_cast<int>(Region::kCount));
  EXPECT_EQ(failures, 0);
}

// The composed Jacobian against the derivative ceres::Jet takes of
// Derivatives itself: both are exact derivatives of the same rounded
// function, so they agree to rounding in the order of the chain rule, about
// 1e-15 of the row scale (largest seen 3e-15). 1e-12 keeps a 300x margin and
// is still a million times below the smallest term the test above shows to
// matter. Unlike central differences, the Jet check also holds on the kinks
// themselves: x_s = 0, dp = 0, v_p = 0 and the stop positions.
TEST(DriveModelJacobian, MatchesJetDerivativesIncludingKinks) {
  using Jet = ceres::Jet<double, kNumStates>;
  Parameters other;
  other.Set(Param::kTankPressure, 3.0e5);
  other.Set(Param::kAreaRatio, 0.5);
  for (const Parameters& params : {Parameters(), other}) {
    const DriveModel model(params);
    ParamVector<Jet> pj;
    for (int k = 0; k < kNumParams; ++k) pj[k] = Jet(params.values()[k]);
    Sampler sampler(params, 77u);
    std::vector<std::pair<State, DriveInput>> states;
    for (int r = 0; r < static_cast<int>(Region::kCount); ++r) {
      for (int n = 0; n < 20; ++n) {
        states.push_back({sampler.Draw(static_cast<Region>(r)),
                          DriveInput{sampler.Uniform(-12.0, 12.0),
                                     sampler.Uniform(-3000.0, 3000.0)}});
      }
    }
    const double ps = params[Param::kSupplyPressure];
    const double pt = params[Param::kTankPressure];
    const double stroke = params[Param::kStroke];
    for (const State& x : std::vector<State>{{0.1, 0.0, ps, pt, 0.0, 0.0},
                                             {0.1, 0.0, pt, ps, -0.0, 0.0},
                                             {0.0, -0.01, ps, pt, 1e-4, 0.0},
                                             {stroke, 0.01, pt, ps, -1e-4, 0},
                                             {0.05, 0.0, 3e6, 4e6, 2e-4, 0}}) {
      states.push_back({x, DriveInput{}});
    }
    for (const auto& [x, in] : states) {
      Jacobian jac;
      model.StateJacobian(x, in, &jac);
      Jet xj[kNumStates], dx[kNumStates];
      for (int i = 0; i < kNumStates; ++i) xj[i] = Jet(x[i], i);
      DriveModel::Derivatives<Jet>(pj, xj, in.u, in.force, dx, nullptr);
      std::array<double, kNumStates> scale;
      for (int j = 0; j < kNumStates; ++j) {
        scale[j] = std::max(std::abs(x[j]), kFloor[j]);
      }
      for (int i = 0; i < kNumStates; ++i) {
        double row = 0;
        for (int j = 0; j < kNumStates; ++j) {
          row = std::max(row, std::abs(dx[i].v[j]) * scale[j]);
        }
        for (int j = 0; j < kNumStates; ++j) {
          EXPECT_LE(std::abs(jac[i][j] - dx[i].v[j]), 1e-12 * row / scale[j])
              << "d f[" << i << "] / d x[" << j << "] composed " << jac[i][j]
              << ", Jet " << dx[i].v[j] << "; x = {" << x[0] << ", " << x[1]
              << ", " << x[2] << ", " << x[3] << ", " << x[4] << ", " << x[5]
              << "}";
        }
      }
    }
  }
}

// The check itself must be sharp enough to see a realistic slip: dropping the
// Stribeck slope, or the leakage of chamber 2, is caught at a typical state.
TEST(DriveModelJacobian, CentralDifferencesSeeSmallTerms) {
  const Parameters params;
  const DriveModel model(params);
  const State x = {0.1, 0.008, 3.0e6, 3.5e6, 2e-4, 0.0};
  const DriveInput in;
  Jacobian jac;
  model.StateJacobian(x, in, &jac);

  // The Stribeck term's slope d(F_tp exp(-(v/v_st)^2))/dv at v = 0.8 v_st:
  // -2 F_tp r exp(-r^2) / v_st with r = 0.8.
  const double r = x[kVp] / params[Param::kStribeckVelocity];
  const double stribeck_slope = -2.0 * params[Param::kStictionFriction] * r *
                                std::exp(-r * r) /
                                params[Param::kStribeckVelocity];
  const double m = params[Param::kLoadMass];
  double row = 0;
  const std::array<double, kNumStates> scale = {0.1,   0.008, 3e6,
                                                3.5e6, 2e-4,  1e-5};
  for (int j = 0; j < kNumStates; ++j) {
    row = std::max(row, std::abs(jac[kVp][j]) * scale[j]);
  }
  // Omitting the term (tanh(8) = 1) would shift d a / d v by
  // |stribeck_slope| / m; it must be far above the tolerance of the random
  // test, 1e-6 * row / scale_v.
  EXPECT_GT(std::abs(stribeck_slope) / m, 1e3 * 1e-6 * row / scale[kVp]);

  // The same for the external leakage in d(dp2/dt)/dp2.
  const double e = params[Param::kBulkModulus];
  const double v2 = params.Volume2(x[kXp]);
  const double leak_term = e / v2 * params[Param::kExternalLeakage];
  row = 0;
  for (int j = 0; j < kNumStates; ++j) {
    row = std::max(row, std::abs(jac[kP2][j]) * scale[j]);
  }
  EXPECT_GT(leak_term, 10 * 1e-6 * row / scale[kP2]);
}

TEST(DriveModelDerived, MatchModelMdValues) {
  const Parameters p;
  // docs/model.md prints five significant digits for K_q, A2 and A_u and four
  // for omega_h: the tolerance is half a unit of the last printed digit.
  EXPECT_NEAR(p.FlowGain(), 5.3315e-4, 0.5e-8);
  EXPECT_NEAR(p.RodArea(), 8.6664e-4, 0.5e-8);
  EXPECT_NEAR(p.SealArea(), 1.2566e-3, 0.5e-7);
  EXPECT_NEAR(p.HydraulicNaturalFrequency(0.1), 157.8, 0.05);

  // The same numbers from the formulas of docs/model.md written out here, so a
  // wrong nominal value and a wrong formula are told apart (1e-12 relative:
  // the same arithmetic in a different order).
  const double a1 = 1.256e-3, a2 = 0.69 * a1;
  const double kq = 0.6 * std::numbers::pi * 6e-3 * std::sqrt(2.0 / 900.0);
  const double v1 = 5e-5 + a1 * 0.1, v2 = 5e-5 + a2 * (0.2 - 0.1);
  const double wh = std::sqrt(172e6 * (a1 * a1 / v1 + a2 * a2 / v2) / 100.0);
  EXPECT_NEAR(p.FlowGain(), kq, 1e-12 * kq);
  EXPECT_NEAR(p.RodArea(), a2, 1e-12 * a2);
  EXPECT_NEAR(p.HydraulicNaturalFrequency(0.1), wh, 1e-12 * wh);
  EXPECT_NEAR(p.Volume1(0.1), v1, 1e-12 * v1);
  EXPECT_NEAR(p.Volume2(0.1), v2, 1e-12 * v2);

  // The model's own K_q, seen through the flow at a known state: x_s > 0,
  // p1 = p_s - 1e6 gives Q1 = K_q x_s s(1e6).
  const DriveModel model(p);
  const State x = {0.1, 0.0, 7.0e6, 1.0e6, 1e-4, 0.0};
  const DriveTerms<double> t = model.Terms(x, DriveInput{});
  const double s = 1e6 / std::pow(1e12 + 1e8, 0.25);
  EXPECT_NEAR(t.q1, kq * 1e-4 * s, 1e-12 * kq * 1e-4 * s);
}

}  // namespace
}  // namespace hsd
