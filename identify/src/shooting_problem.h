// The multiple-shooting least-squares problem of one log, which Identify
// solves and Compare simulates. Internal to hsd_identify; the tests include
// it to compare the two Jacobians and count residuals.
#ifndef HSD_IDENTIFY_SRC_SHOOTING_PROBLEM_H_
#define HSD_IDENTIFY_SRC_SHOOTING_PROBLEM_H_

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "end_stops.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/output_channel.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace ceres {
class CostFunction;
class Problem;
}  // namespace ceres

namespace hsd::internal {

// Counters the cost functions update while Ceres runs (from several
// threads).
struct ShootingCounters {
  // CVODES solves of one segment, with or without sensitivities.
  std::atomic<long> integrations{0};
};

// The segment layout, the residual scales, the data-based start of the
// segment states and the Ceres cost functions of one log. The methods are
// virtual for MultiLogProblem (multi_log_problem.h), which joins the
// problems of several logs.
class ShootingProblem {
 public:
  // Throws std::invalid_argument as Identify does. free may be empty (a
  // problem to simulate only). single_segment: the whole log is one
  // segment (the free run of Compare), whatever options.segment_length.
  ShootingProblem(const Parameters& start, const Log& log,
                  std::vector<FreeParameter> free,
                  const IdentifyOptions& options, bool single_segment = false);
  virtual ~ShootingProblem();
  ShootingProblem(const ShootingProblem&) = delete;
  ShootingProblem& operator=(const ShootingProblem&) = delete;

  virtual int num_theta() const;
  virtual int num_segments() const;
  virtual int num_samples() const;
  virtual int num_residuals() const;
  // Residuals that carry data: finite measurements and continuity defects.
  virtual int num_finite_residuals() const;
  virtual const std::vector<FreeParameter>& free() const;
  // Channels used (those of options.channels the log has), in residual
  // order, with noise_sigma the sigma used.
  virtual const std::vector<OutputChannel>& channels() const;
  // Per channel of channels(): was its sigma estimated from the data?
  virtual bool sigma_estimated(int channel) const;
  // The measurement of a channel of channels() at every sample [SI].
  virtual const std::vector<double>& measured(int channel) const;
  // The start parameter set (the fixed parameters of the predictions).
  virtual const Parameters& start() const;
  // Scales of the segment states [m, m/s, Pa, Pa]: the Ceres unknowns are
  // the states divided by these.
  virtual const std::array<double, 4>& state_scale() const;
  // Time of sample k [s].
  virtual double time(int k) const;
  // First and last sample of segment j (the last is the next one's first).
  virtual std::pair<int, int> segment(int j) const;
  // The samples in end-stop contact, which no segment covers unless
  // options.fit_end_stops (none for a single_segment problem).
  virtual const EndStopSamples& end_stops() const;

  // theta of the start values, and the scaled segment states from the data
  // (x_p, p1, p2 measured, v_p logged or from the local fit), 4 per segment.
  virtual std::vector<double> StartTheta() const;
  virtual std::vector<double> StartStates() const;
  // The full parameter set at theta.
  virtual Parameters ParametersAt(const double* theta) const;

  // Adds one residual block per segment to *problem, with parameter blocks
  // theta (num_theta doubles), the segment's states and the next segment's
  // states (4 doubles each at states + 4 j), and theta's bounds. The arrays
  // must outlive the problem. counters may be nullptr. separate_continuity
  // (sensitivity Jacobians only): each joined segment's continuity rows are
  // a block of their own instead, after all the measurement blocks (which
  // then have no z_{j+1}), with the same residuals and derivatives; the
  // fit's solves use it, whatever reads the blocks' layout does not.
  // compress (sensitivity Jacobians only): each segment's measurement block
  // is a CompressedCost (compressed_cost.h), the same Gauss-Newton content
  // in fewer rows; only for solvers, which read nothing but the cost, its
  // gradient and the normal equations.
  virtual void AddResidualBlocks(ceres::Problem* problem, double* theta,
                                 double* states, JacobianMode mode,
                                 ShootingCounters* counters,
                                 bool separate_continuity = false,
                                 bool compress = false) const;

  // The model output at every sample, integrated segment by segment from
  // the given segment states (x_s from the spool trajectory); NaN where no
  // segment covers a sample. false with *error on a CVODES failure.
  virtual bool Simulate(const double* theta, const double* states,
                        std::vector<ModelOutput>* x, std::string* error) const;
  // Per channel statistics of model - data over the segments at (theta,
  // states). false with *error on a CVODES failure.
  virtual bool ResidualStatistics(const double* theta, const double* states,
                                  std::vector<ChannelResidualStats>* stats,
                                  std::string* error) const;

  // The cost function of segment j's residuals (theta, the segment's
  // states and, when joined(j), the next segment's), as AddResidualBlocks
  // adds it.
  std::unique_ptr<ceres::CostFunction> SegmentCostFunction(
      int j, JacobianMode mode, ShootingCounters* counters) const;
  // Segment j's measurement rows on (theta, z_j) and, when joined(j), its
  // continuity rows on (theta, z_j, z_{j+1}) (else nullptr), sharing one
  // integration; sensitivity Jacobians.
  std::pair<std::unique_ptr<ceres::CostFunction>,
            std::unique_ptr<ceres::CostFunction>>
  SeparateSegmentCostFunctions(int j, ShootingCounters* counters) const;
  // Does segment j end where segment j + 1 starts (a continuity residual)?
  bool joined(int j) const;

 protected:
  ShootingProblem();  // for MultiLogProblem, which holds no log itself

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_SHOOTING_PROBLEM_H_
