// The cost functions of a shooting segment (segment_cost.h).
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
                         int k0, int k1, bool last, ShootingCounters* counters,
                         std::shared_ptr<SegmentEnd> end)
    : log_(log),
      layout_(layout),
      k0_(k0),
      k1_(k1),
      last_(last),
      counters_(counters),
      theta_column_(SensitivityColumns(log.free)),
      end_(last ? nullptr : std::move(end)) {
  const bool joined_rows = !last_ && end_ == nullptr;
  set_num_residuals(NumResiduals(layout, k0, k1, last) -
                    (last_ || joined_rows ? 0 : kNumHydraulic));
  mutable_parameter_block_sizes()->push_back(static_cast<int>(log.free.size()));
  mutable_parameter_block_sizes()->push_back(kNumHydraulic);
  if (joined_rows) mutable_parameter_block_sizes()->push_back(kNumHydraulic);
}

bool SegmentCost::Evaluate(double const* const* parameters, double* residuals,
                           double** jacobians) const {
  const bool joined_rows = !last_ && end_ == nullptr;
  const double* theta = parameters[0];
  const double* z = parameters[1];
  const double* z_next = joined_rows ? parameters[2] : nullptr;
  double* j_theta = jacobians != nullptr ? jacobians[0] : nullptr;
  double* j_z = jacobians != nullptr ? jacobians[1] : nullptr;
  double* j_next = jacobians != nullptr && joined_rows ? jacobians[2] : nullptr;
  const bool sens = j_theta != nullptr || j_z != nullptr;
  const int nt = num_theta();
  const int rows = num_residuals();
  // The memo holds theta, z and z_next in that order.
  const bool memo = jacobians == nullptr;
  const auto nts = static_cast<std::size_t>(nt);
  const std::size_t nu =
      nts + static_cast<std::size_t>((joined_rows ? 2 : 1) * kNumHydraulic);
  auto same = [&](const double* v, std::size_t at, std::size_t n) {
    return std::equal(v, v + n, memo_unknowns_.begin() + at);
  };
  if (memo && memo_unknowns_.size() == nu && same(theta, 0, nts) &&
      same(z, nts, kNumHydraulic) &&
      (!joined_rows || same(z_next, nts + kNumHydraulic, kNumHydraulic))) {
    std::copy(memo_residuals_.begin(), memo_residuals_.end(), residuals);
    return true;
  }
  SegmentEndValues end;
  if (!Compute(theta, z, z_next, residuals, j_theta, j_z, j_next, sens,
               end_ != nullptr ? &end : nullptr)) {
    return false;
  }
  if (end_ != nullptr) {
    const std::lock_guard<std::mutex> lock(end_->mutex);
    end_->values = std::move(end);
    end_->valid = true;
  }
  if (memo) {
    memo_unknowns_.assign(theta, theta + nt);
    memo_unknowns_.insert(memo_unknowns_.end(), z, z + kNumHydraulic);
    if (joined_rows) {
      memo_unknowns_.insert(memo_unknowns_.end(), z_next,
                            z_next + kNumHydraulic);
    }
    memo_residuals_.assign(residuals, residuals + rows);
  }
  return true;
}

bool SegmentCost::EndValuesAt(const double* theta, const double* z,
                              bool sensitivities, SegmentEndValues* out) const {
  const auto rows = static_cast<std::size_t>(num_residuals());
  std::vector<double> residuals(rows), j_theta, j_z;
  if (sensitivities) {
    j_theta.resize(rows * static_cast<std::size_t>(num_theta()));
    j_z.resize(rows * kNumHydraulic);
  }
  return Compute(theta, z, nullptr, residuals.data(),
                 sensitivities ? j_theta.data() : nullptr,
                 sensitivities ? j_z.data() : nullptr, nullptr, sensitivities,
                 out);
}

bool SegmentCost::Compute(const double* theta, const double* z,
                          const double* z_next, double* residuals,
                          double* j_theta, double* j_z, double* j_next,
                          bool sens, SegmentEndValues* end_out) const {
  // Nothing may escape into Ceres: a failed evaluation is a rejected step.
  try {
    const std::array<double, kNumHydraulic>& scale = layout_.state_scale;
    double x0[kNumHydraulic];
    for (int r = 0; r < kNumHydraulic; ++r) x0[r] = z[r] * scale[r];
    const int nt = num_theta();
    const int nc = static_cast<int>(layout_.sigma.size());
    const int rows = num_residuals();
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
      if (!last_ && k == k1_ && end_out != nullptr) {
        end_out->unknowns.assign(theta, theta + nt);
        end_out->unknowns.insert(end_out->unknowns.end(), z, z + kNumHydraulic);
        end_out->sensitivities = sens;
        std::copy(state, state + kNumHydraulic, end_out->state.begin());
        end_out->ds.clear();
        if (sens) {
          const int columns = integrator->num_sens();
          end_out->ds.resize(static_cast<std::size_t>(columns) * kNumHydraulic);
          for (int c = 0; c < columns; ++c) {
            std::copy(sens_of(c), sens_of(c) + kNumHydraulic,
                      end_out->ds.begin() + kNumHydraulic * c);
          }
        }
      } else if (!last_ && k == k1_ && z_next != nullptr) {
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
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

ContinuityCost::ContinuityCost(const SegmentCost* segment,
                               const ResidualLayout& layout,
                               std::shared_ptr<SegmentEnd> end)
    : segment_(segment), layout_(layout), end_(std::move(end)) {
  set_num_residuals(kNumHydraulic);
  mutable_parameter_block_sizes()->push_back(segment->num_theta());
  mutable_parameter_block_sizes()->push_back(kNumHydraulic);
  mutable_parameter_block_sizes()->push_back(kNumHydraulic);
}

bool ContinuityCost::Evaluate(double const* const* parameters,
                              double* residuals, double** jacobians) const {
  const double* theta = parameters[0];
  const double* z = parameters[1];
  const double* z_next = parameters[2];
  double* j_theta = jacobians != nullptr ? jacobians[0] : nullptr;
  double* j_z = jacobians != nullptr ? jacobians[1] : nullptr;
  double* j_next = jacobians != nullptr ? jacobians[2] : nullptr;
  const bool sens = j_theta != nullptr || j_z != nullptr;
  const int nt = segment_->num_theta();
  auto matches = [&](const SegmentEndValues& v) {
    return v.sensitivities == sens &&
           v.unknowns.size() == static_cast<std::size_t>(nt + kNumHydraulic) &&
           std::equal(theta, theta + nt, v.unknowns.begin()) &&
           std::equal(z, z + kNumHydraulic, v.unknowns.begin() + nt);
  };
  SegmentEndValues v;
  {
    const std::lock_guard<std::mutex> lock(end_->mutex);
    if (end_->valid && matches(end_->values)) v = end_->values;
  }
  if (!matches(v)) {
    if (!segment_->EndValuesAt(theta, z, sens, &v)) return false;
    const std::lock_guard<std::mutex> lock(end_->mutex);
    end_->values = v;
    end_->valid = true;
  }
  const std::array<double, kNumHydraulic>& scale = layout_.state_scale;
  const double w = layout_.continuity_weight;
  const std::vector<int>& theta_column = segment_->theta_column();
  const int state_column =
      static_cast<int>(v.ds.size()) / kNumHydraulic - kNumHydraulic;
  auto ds = [&](int column, int s) {
    return v.ds[static_cast<std::size_t>(kNumHydraulic * column + s)];
  };
  for (int s = 0; s < kNumHydraulic; ++s) {
    const double f = w / scale[s];
    residuals[s] = f * v.state[s] - w * z_next[s];
    if (!std::isfinite(residuals[s])) return false;
    if (j_theta != nullptr) {
      for (int col = 0; col < nt; ++col) {
        const int sc = theta_column[col];
        j_theta[s * nt + col] = sc < 0 ? 0.0 : f * ds(sc, s);
      }
    }
    if (j_z != nullptr) {
      for (int m = 0; m < kNumHydraulic; ++m) {
        j_z[s * kNumHydraulic + m] = f * ds(state_column + m, s);
      }
    }
    if (j_next != nullptr) {
      for (int m = 0; m < kNumHydraulic; ++m) {
        j_next[s * kNumHydraulic + m] = m == s ? -w : 0.0;
      }
    }
  }
  return true;
}

std::pair<std::unique_ptr<SegmentCost>, std::unique_ptr<ContinuityCost>>
SeparateSegmentCosts(const HydraulicLog& log, const ResidualLayout& layout,
                     int k0, int k1, ShootingCounters* counters) {
  auto end = std::make_shared<SegmentEnd>();
  auto segment = std::make_unique<SegmentCost>(log, layout, k0, k1,
                                               /*last=*/false, counters, end);
  auto continuity =
      std::make_unique<ContinuityCost>(segment.get(), layout, std::move(end));
  return {std::move(segment), std::move(continuity)};
}

}  // namespace hsd::internal
