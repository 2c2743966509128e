// The shooting problem of several logs fitted together: each log keeps its
// own problem (segments, noise levels, state scales, start set), and one
// theta holds the parameters they share and those fitted per log. Internal
// to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_MULTI_LOG_PROBLEM_H_
#define HSD_IDENTIFY_SRC_MULTI_LOG_PROBLEM_H_

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "shooting_problem.h"

namespace hsd::internal {

// Segments, samples and segment states are those of the logs in order;
// the sample index k of a log becomes k plus the samples of the logs
// before it. Where a single set is asked for (start, ParametersAt,
// channels, state_scale, measured), it is the first log's.
class MultiLogProblem final : public ShootingProblem {
 public:
  // logs: one problem per log, each built with its own free list, which
  // must equal the entries of free its columns name (columns[i][q]: the
  // index in free of log i's q-th free parameter).
  MultiLogProblem(std::vector<std::unique_ptr<ShootingProblem>> logs,
                  std::vector<FreeParameter> free,
                  std::vector<std::vector<int>> columns);

  int num_logs() const { return static_cast<int>(logs_.size()); }
  const ShootingProblem& log(int i) const { return *logs_[i]; }
  // Log i's theta from the problem's theta.
  std::vector<double> LogTheta(int i, const double* theta) const;
  // Log i's segment states within the problem's states.
  const double* LogStates(int i, const double* states) const;
  // Log i's parameter set at the problem's theta.
  Parameters LogParametersAt(int i, const double* theta) const;

  int num_theta() const override;
  int num_segments() const override;
  int num_samples() const override;
  int num_residuals() const override;
  int num_finite_residuals() const override;
  const std::vector<FreeParameter>& free() const override;
  const std::vector<OutputChannel>& channels() const override;
  bool sigma_estimated(int channel) const override;
  const std::vector<double>& measured(int channel) const override;
  const Parameters& start() const override;
  const std::array<double, 4>& state_scale() const override;
  double time(int k) const override;
  std::pair<int, int> segment(int j) const override;
  const EndStopSamples& end_stops() const override;
  std::vector<double> StartTheta() const override;
  std::vector<double> StartStates() const override;
  Parameters ParametersAt(const double* theta) const override;
  void AddResidualBlocks(ceres::Problem* problem, double* theta, double* states,
                         JacobianMode mode, ShootingCounters* counters,
                         bool separate_continuity = false,
                         bool compress = false) const override;
  bool Simulate(const double* theta, const double* states,
                std::vector<ModelOutput>* x, std::string* error) const override;
  // Pooled over the logs: samples, mean, RMS, std and largest |residual|
  // of all residuals of a channel; sigma the RMS of the logs' sigmas and
  // fit % the mean of the logs' weighted by their samples. A channel the
  // first log lacks is left out.
  bool ResidualStatistics(const double* theta, const double* states,
                          std::vector<ChannelResidualStats>* stats,
                          std::string* error) const override;

 private:
  // The log holding problem-wide sample k, and k within it.
  std::pair<int, int> LogOfSample(int k) const;

  std::vector<std::unique_ptr<ShootingProblem>> logs_;
  std::vector<FreeParameter> free_;
  std::vector<std::vector<int>> columns_;
  std::vector<bool> identity_;  // columns_[i] is 0, 1, ... num_theta - 1
  std::vector<int> first_segment_, first_sample_;
  EndStopSamples end_stops_;
};

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_MULTI_LOG_PROBLEM_H_
