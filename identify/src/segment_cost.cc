#include "segment_cost.h"

#include <ceres/loss_function.h>

#include <algorithm>
#include <cmath>
#include <exception>

#include "hsd/model/drive_model.h"

namespace hsd::internal {
namespace {

// sqrt(rho(e^2)) with the sign of e, so that the squared residuals sum to
// the robust cost per sample (a Ceres loss function would act on the whole
// segment's block), and its derivative with respect to e.
void Robustify(const ceres::LossFunction* loss, double e, double* r,
               double* g) {
  if (loss == nullptr) {
    *r = e;
    *g = 1.0;
    return;
  }
  double rho[3];
  loss->Evaluate(e * e, rho);
  const double root = std::sqrt(rho[0]);
  *r = e < 0 ? -root : root;
  *g = root > 0 ? rho[1] * std::abs(e) / root : 1.0;
}

}  // namespace

IntegratorPool::Lease IntegratorPool::Acquire() {
  std::unique_ptr<SegmentIntegrator> integrator;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!idle_.empty()) {
      integrator = std::move(idle_.back());
      idle_.pop_back();
    }
  }
  if (!integrator) {
    integrator = std::make_unique<SegmentIntegrator>(log_, scale_, tolerances_);
  }
  return Lease(this, std::move(integrator));
}

void IntegratorPool::Return(std::unique_ptr<SegmentIntegrator> integrator) {
  const std::lock_guard<std::mutex> lock(mutex_);
  idle_.push_back(std::move(integrator));
}

int SegmentCost::NumResiduals(const ResidualLayout& layout, int k0, int k1,
                              bool last) {
  const int samples = (last ? k1 + 1 : k1) - k0;
  return samples * static_cast<int>(layout.sigma.size()) +
         (last ? 0 : kNumHydraulic);
}

SegmentCost::SegmentCost(const HydraulicLog& log, const ResidualLayout& layout,
                         int k0, int k1, bool last, ShootingCounters* counters)
    : log_(log),
      layout_(layout),
      k0_(k0),
      k1_(k1),
      last_(last),
      counters_(counters),
      theta_column_(SensitivityColumns(log.free)) {
  set_num_residuals(NumResiduals(layout, k0, k1, last));
  mutable_parameter_block_sizes()->push_back(static_cast<int>(log.free.size()));
  mutable_parameter_block_sizes()->push_back(kNumHydraulic);
  if (!last) mutable_parameter_block_sizes()->push_back(kNumHydraulic);
}

bool SegmentCost::Evaluate(double const* const* parameters, double* residuals,
                           double** jacobians) const {
  // Nothing may escape into Ceres: a failed evaluation is a rejected step.
  try {
    const double* theta = parameters[0];
    const double* z = parameters[1];
    const double* z_next = last_ ? nullptr : parameters[2];
    const std::array<double, kNumHydraulic>& scale = layout_.state_scale;
    double x0[kNumHydraulic];
    for (int r = 0; r < kNumHydraulic; ++r) x0[r] = z[r] * scale[r];

    double* j_theta = jacobians != nullptr ? jacobians[0] : nullptr;
    double* j_z = jacobians != nullptr ? jacobians[1] : nullptr;
    double* j_next = jacobians != nullptr && !last_ ? jacobians[2] : nullptr;
    const bool sens = j_theta != nullptr || j_z != nullptr;
    const int nt = static_cast<int>(log_.free.size());
    const int nc = static_cast<int>(layout_.sigma.size());
    const int rows = num_residuals();

    // The memo holds theta, z and z_next in that order.
    const bool memo = jacobians == nullptr;
    const auto nts = static_cast<std::size_t>(nt);
    const std::size_t nu =
        nts + static_cast<std::size_t>((last_ ? 1 : 2) * kNumHydraulic);
    auto same = [&](const double* v, std::size_t at, std::size_t n) {
      return std::equal(v, v + n, memo_unknowns_.begin() + at);
    };
    if (memo && memo_unknowns_.size() == nu && same(theta, 0, nts) &&
        same(z, nts, kNumHydraulic) &&
        (last_ || same(z_next, nts + kNumHydraulic, kNumHydraulic))) {
      std::copy(memo_residuals_.begin(), memo_residuals_.end(), residuals);
      return true;
    }
    if (counters_ != nullptr) ++counters_->integrations;
    if (j_next != nullptr) {
      std::fill(j_next, j_next + rows * kNumHydraulic, 0.0);
    }
    const ceres::LossFunction* loss = layout_.loss_function.get();
    const int k_end = last_ ? k1_ : k1_ - 1;
    const IntegratorPool::Lease integrator = layout_.integrators->Acquire();
    const int block = integrator->block();
    // A sensor offset has no sensitivity column: its only derivative is
    // that of the measurement equation below.
    const std::vector<int>& theta_column = theta_column_;
    const int state_column = integrator->num_sens() - kNumHydraulic;
    // The residual rows of a sample from its states and sensitivities as
    // the integrator reaches it: the trajectory is never stored.
    int row = 0;
    auto at_sample = [&](int i, const double* state, const double* sens_all) {
      auto sens_of = [&](int column) { return sens_all + block * column; };
      const int k = k0_ + i;
      if (k <= k_end) {
        for (int c = 0; c < nc; ++c, ++row) {
          const int s = layout_.state_of_channel[c];
          const double measured = (*layout_.y[c])[static_cast<std::size_t>(k)];
          const double x_s = layout_.spool_x[static_cast<size_t>(k)];
          // d model / d hydraulic state of a predicted channel.
          double gradient[kNumHydraulic] = {0, 0, 0, 0};
          double model = x_s;
          if (s >= 0 && s != kXs) {
            model = state[s];
          } else if (s < 0) {
            const double* x = state;
            model = layout_.predicted[c]->predict({x[0], x[1], x[2], x[3], x_s},
                                                  *layout_.parameters,
                                                  sens ? gradient : nullptr);
          }
          // The offset is part of the measurement, never of the plant.
          const int oc = layout_.offset_column[c];
          model +=
              oc >= 0
                  ? log_.free[static_cast<std::size_t>(oc)].FromTheta(theta[oc])
                  : layout_.offset_value[c];
          double r = 0, g = 0;
          if (std::isfinite(measured)) {
            Robustify(loss, (model - measured) / layout_.sigma[c], &r, &g);
          }
          residuals[row] = r;
          // x_s and missing samples do not depend on the unknowns.
          const double f = s != kXs ? g / layout_.sigma[c] : 0.0;
          auto derivative = [&](int column) {
            if (f == 0 || column < 0) return 0.0;
            const double* ds = sens_of(column);
            if (s >= 0) return f * ds[s];
            double sum = 0;
            for (int q = 0; q < kNumHydraulic; ++q) sum += gradient[q] * ds[q];
            return f * sum;
          };
          if (j_theta != nullptr) {
            for (int col = 0; col < nt; ++col) {
              j_theta[row * nt + col] = derivative(theta_column[col]);
            }
            if (oc >= 0) {
              j_theta[row * nt + oc] +=
                  g / layout_.sigma[c] *
                  log_.free[static_cast<std::size_t>(oc)].Derivative(theta[oc]);
            }
          }
          if (j_z != nullptr) {
            for (int m = 0; m < kNumHydraulic; ++m) {
              j_z[row * kNumHydraulic + m] = derivative(state_column + m);
            }
          }
        }
      }
      if (!last_ && k == k1_) {
        const double w = layout_.continuity_weight;
        for (int s = 0; s < kNumHydraulic; ++s, ++row) {
          const double f = w / scale[s];
          residuals[row] = f * state[s] - w * z_next[s];
          if (j_theta != nullptr) {
            for (int col = 0; col < nt; ++col) {
              const int sc = theta_column[col];
              j_theta[row * nt + col] = sc < 0 ? 0.0 : f * sens_of(sc)[s];
            }
          }
          if (j_z != nullptr) {
            for (int m = 0; m < kNumHydraulic; ++m) {
              j_z[row * kNumHydraulic + m] = f * sens_of(state_column + m)[s];
            }
          }
          if (j_next != nullptr) j_next[row * kNumHydraulic + s] = -w;
        }
      }
    };
    if (!integrator->Run(theta, x0, k0_, k1_, sens, at_sample, nullptr)) {
      return false;
    }
    for (int r = 0; r < rows; ++r) {
      if (!std::isfinite(residuals[r])) return false;
    }
    if (memo) {
      memo_unknowns_.assign(theta, theta + nt);
      memo_unknowns_.insert(memo_unknowns_.end(), z, z + kNumHydraulic);
      if (!last_) {
        memo_unknowns_.insert(memo_unknowns_.end(), z_next,
                              z_next + kNumHydraulic);
      }
      memo_residuals_.assign(residuals, residuals + rows);
    }
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace hsd::internal
