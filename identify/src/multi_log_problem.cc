// Several logs in one shooting problem (multi_log_problem.h): the logs'
// residual blocks on one theta, each log's parameters gathered from it.
#include "multi_log_problem.h"

#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "compressed_cost.h"

namespace hsd::internal {
namespace {

// A segment's cost function on the problem's theta: the log's theta is
// gathered from it, and the log's Jacobian columns scattered into it (the
// parameters of other logs get zero columns).
class GatheredThetaCost final : public ceres::CostFunction {
 public:
  GatheredThetaCost(std::unique_ptr<ceres::CostFunction> inner, int nt,
                    const std::vector<int>* columns)
      : inner_(std::move(inner)), nt_(nt), columns_(columns) {
    set_num_residuals(inner_->num_residuals());
    *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
    (*mutable_parameter_block_sizes())[0] = nt;
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::vector<int>& col = *columns_;
    const int nl = static_cast<int>(col.size());
    const std::size_t blocks = parameter_block_sizes().size();
    std::vector<double> local(static_cast<std::size_t>(nl));
    for (int q = 0; q < nl; ++q) local[q] = parameters[0][col[q]];
    std::vector<const double*> p(parameters, parameters + blocks);
    p[0] = local.data();
    const int rows = num_residuals();
    std::vector<double> j0;
    std::vector<double*> jp;
    if (jacobians != nullptr) {
      jp.assign(jacobians, jacobians + blocks);
      if (jacobians[0] != nullptr) {
        j0.resize(static_cast<std::size_t>(rows) * nl);
        jp[0] = j0.data();
      }
    }
    if (!inner_->Evaluate(p.data(), residuals,
                          jacobians != nullptr ? jp.data() : nullptr)) {
      return false;
    }
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      std::fill(jacobians[0],
                jacobians[0] + static_cast<std::size_t>(rows) * nt_, 0.0);
      for (int r = 0; r < rows; ++r) {
        for (int q = 0; q < nl; ++q) {
          jacobians[0][static_cast<std::size_t>(r) * nt_ + col[q]] =
              j0[static_cast<std::size_t>(r) * nl + q];
        }
      }
    }
    return true;
  }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  int nt_;
  const std::vector<int>* columns_;
};

}  // namespace

MultiLogProblem::MultiLogProblem(
    std::vector<std::unique_ptr<ShootingProblem>> logs,
    std::vector<FreeParameter> free, std::vector<std::vector<int>> columns)
    : logs_(std::move(logs)),
      free_(std::move(free)),
      columns_(std::move(columns)) {
  if (logs_.empty() || columns_.size() != logs_.size()) {
    throw std::invalid_argument("a several-log problem needs a log");
  }
  const int nt = static_cast<int>(free_.size());
  int segments = 0, samples = 0;
  for (std::size_t i = 0; i < logs_.size(); ++i) {
    const std::vector<int>& col = columns_[i];
    bool identity = static_cast<int>(col.size()) == nt;
    for (std::size_t q = 0; q < col.size(); ++q) {
      identity = identity && col[q] == static_cast<int>(q);
    }
    identity_.push_back(identity);
    first_segment_.push_back(segments);
    first_sample_.push_back(samples);
    segments += logs_[i]->num_segments();
    samples += logs_[i]->num_samples();
    const EndStopSamples& e = logs_[i]->end_stops();
    end_stops_.count += e.count;
    end_stops_.distance = e.distance;
    end_stops_.fitted = e.fitted;
    end_stops_.intervals.insert(end_stops_.intervals.end(), e.intervals.begin(),
                                e.intervals.end());
    end_stops_.contact.insert(end_stops_.contact.end(), e.contact.begin(),
                              e.contact.end());
  }
  first_segment_.push_back(segments);
  first_sample_.push_back(samples);
}

std::vector<double> MultiLogProblem::LogTheta(int i,
                                              const double* theta) const {
  std::vector<double> local;
  for (const int c : columns_[static_cast<std::size_t>(i)]) {
    local.push_back(theta[c]);
  }
  return local;
}

const double* MultiLogProblem::LogStates(int i, const double* states) const {
  return states + 4 * first_segment_[static_cast<std::size_t>(i)];
}

Parameters MultiLogProblem::LogParametersAt(int i, const double* theta) const {
  const std::vector<double> local = LogTheta(i, theta);
  return logs_[static_cast<std::size_t>(i)]->ParametersAt(local.data());
}

int MultiLogProblem::num_theta() const {
  return static_cast<int>(free_.size());
}
int MultiLogProblem::num_segments() const { return first_segment_.back(); }
int MultiLogProblem::num_samples() const { return first_sample_.back(); }
int MultiLogProblem::num_residuals() const {
  int n = 0;
  for (const auto& l : logs_) n += l->num_residuals();
  return n;
}
int MultiLogProblem::num_finite_residuals() const {
  int n = 0;
  for (const auto& l : logs_) n += l->num_finite_residuals();
  return n;
}
const std::vector<FreeParameter>& MultiLogProblem::free() const {
  return free_;
}
const std::vector<OutputChannel>& MultiLogProblem::channels() const {
  return logs_[0]->channels();
}
bool MultiLogProblem::sigma_estimated(int channel) const {
  return logs_[0]->sigma_estimated(channel);
}
const std::vector<double>& MultiLogProblem::measured(int channel) const {
  return logs_[0]->measured(channel);
}
const Parameters& MultiLogProblem::start() const { return logs_[0]->start(); }
const std::array<double, 4>& MultiLogProblem::state_scale() const {
  return logs_[0]->state_scale();
}

std::pair<int, int> MultiLogProblem::LogOfSample(int k) const {
  const auto it =
      std::upper_bound(first_sample_.begin(), first_sample_.end(), k);
  const int i = static_cast<int>(it - first_sample_.begin()) - 1;
  return {i, k - first_sample_[static_cast<std::size_t>(i)]};
}

double MultiLogProblem::time(int k) const {
  const auto [i, kk] = LogOfSample(k);
  return logs_[static_cast<std::size_t>(i)]->time(kk);
}

std::pair<int, int> MultiLogProblem::segment(int j) const {
  const auto it =
      std::upper_bound(first_segment_.begin(), first_segment_.end(), j);
  const auto i = static_cast<std::size_t>(it - first_segment_.begin()) - 1;
  const auto [k0, k1] = logs_[i]->segment(j - first_segment_[i]);
  return {k0 + first_sample_[i], k1 + first_sample_[i]};
}

const EndStopSamples& MultiLogProblem::end_stops() const { return end_stops_; }

std::vector<double> MultiLogProblem::StartTheta() const {
  std::vector<double> theta;
  for (const FreeParameter& f : free_) theta.push_back(f.ToTheta(f.start));
  return theta;
}

std::vector<double> MultiLogProblem::StartStates() const {
  std::vector<double> z;
  for (const auto& l : logs_) {
    const std::vector<double> zl = l->StartStates();
    z.insert(z.end(), zl.begin(), zl.end());
  }
  return z;
}

Parameters MultiLogProblem::ParametersAt(const double* theta) const {
  return LogParametersAt(0, theta);
}

void MultiLogProblem::AddResidualBlocks(ceres::Problem* problem, double* theta,
                                        double* states, JacobianMode mode,
                                        ShootingCounters* counters,
                                        bool separate_continuity,
                                        bool compress) const {
  const int nt = num_theta();
  const bool separate =
      separate_continuity && mode == JacobianMode::kSensitivity;
  const bool compressed = compress && mode == JacobianMode::kSensitivity;
  for (std::size_t i = 0; i < logs_.size(); ++i) {
    const ShootingProblem& l = *logs_[i];
    double* z = states + 4 * first_segment_[i];
    auto gathered = [&](std::unique_ptr<ceres::CostFunction> cost) {
      if (identity_[i]) return cost;
      return std::unique_ptr<ceres::CostFunction>(
          std::make_unique<GatheredThetaCost>(std::move(cost), nt,
                                              &columns_[i]));
    };
    std::vector<std::unique_ptr<ceres::CostFunction>> continuity;
    std::vector<int> joints;
    for (int j = 0; j < l.num_segments(); ++j) {
      std::unique_ptr<ceres::CostFunction> cost;
      if (separate) {
        auto costs = l.SeparateSegmentCostFunctions(j, counters);
        cost = std::move(costs.first);
        if (costs.second) {
          continuity.push_back(gathered(std::move(costs.second)));
          joints.push_back(j);
        }
      } else {
        cost = l.SegmentCostFunction(j, mode, counters);
      }
      std::vector<double*> blocks = {theta, z + 4 * j};
      if (!separate && l.joined(j)) blocks.push_back(z + 4 * (j + 1));
      cost = gathered(std::move(cost));
      if (compressed) cost = Compress(std::move(cost));
      problem->AddResidualBlock(cost.release(), nullptr, blocks);
    }
    for (std::size_t c = 0; c < continuity.size(); ++c) {
      const int j = joints[c];
      problem->AddResidualBlock(continuity[c].release(), nullptr, theta,
                                z + 4 * j, z + 4 * (j + 1));
    }
  }
  for (int i = 0; i < nt; ++i) {
    const FreeParameter& f = free_[static_cast<std::size_t>(i)];
    problem->SetParameterLowerBound(theta, i, f.theta_lower());
    problem->SetParameterUpperBound(theta, i, f.theta_upper());
  }
}

bool MultiLogProblem::Simulate(const double* theta, const double* states,
                               std::vector<ModelOutput>* x,
                               std::string* error) const {
  x->clear();
  std::vector<ModelOutput> xl;
  for (std::size_t i = 0; i < logs_.size(); ++i) {
    std::vector<double> local;
    if (theta != nullptr) local = LogTheta(static_cast<int>(i), theta);
    if (!logs_[i]->Simulate(theta != nullptr ? local.data() : nullptr,
                            states + 4 * first_segment_[i], &xl, error)) {
      return false;
    }
    x->insert(x->end(), xl.begin(), xl.end());
  }
  return true;
}

bool MultiLogProblem::ResidualStatistics(
    const double* theta, const double* states,
    std::vector<ChannelResidualStats>* stats, std::string* error) const {
  std::vector<std::vector<ChannelResidualStats>> per_log(logs_.size());
  for (std::size_t i = 0; i < logs_.size(); ++i) {
    std::vector<double> local;
    if (theta != nullptr) local = LogTheta(static_cast<int>(i), theta);
    if (!logs_[i]->ResidualStatistics(theta != nullptr ? local.data() : nullptr,
                                      states + 4 * first_segment_[i],
                                      &per_log[i], error)) {
      return false;
    }
  }
  stats->clear();
  for (const ChannelResidualStats& first : per_log[0]) {
    ChannelResidualStats st;
    st.name = first.name;
    st.kind = first.kind;
    double sum = 0, sum2 = 0, sigma2 = 0, fit = 0;
    for (const auto& log_stats : per_log) {
      for (const ChannelResidualStats& s : log_stats) {
        if (s.name != first.name || s.samples == 0) continue;
        const double n = static_cast<double>(s.samples);
        st.samples += s.samples;
        st.sigma_estimated = st.sigma_estimated || s.sigma_estimated;
        sum += n * s.mean;
        sum2 += n * s.rms * s.rms;
        sigma2 += n * s.sigma * s.sigma;
        fit += n * s.fit_percent;
        st.max_abs = std::max(st.max_abs, s.max_abs);
      }
    }
    if (st.samples > 0) {
      const double n = static_cast<double>(st.samples);
      st.mean = sum / n;
      st.rms = std::sqrt(sum2 / n);
      st.std = std::sqrt(std::max(0.0, sum2 / n - st.mean * st.mean));
      st.sigma = std::sqrt(sigma2 / n);
      st.fit_percent = fit / n;
    } else {
      st.sigma = first.sigma;
    }
    stats->push_back(st);
  }
  return true;
}

}  // namespace hsd::internal
