// The Ceres cost function of one shooting segment: output-error residuals of
// the measured channels at the segment's samples and the continuity defect
// to the next segment's state. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_SEGMENT_COST_H_
#define HSD_IDENTIFY_SRC_SEGMENT_COST_H_

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <array>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "hsd/identify/output_channel.h"
#include "segment_integrator.h"
#include "shooting_problem.h"

namespace hsd::internal {

// Integrators lent to the cost functions for one evaluation each: as many
// as evaluate at once (Ceres' threads and the parallel starts), not one per
// segment, whose CVODES memory would grow with the log's length. Every Run
// re-initialises CVODES, so which integrator a segment gets does not change
// its result.
class IntegratorPool {
 public:
  IntegratorPool(const HydraulicLog& log,
                 const std::array<double, kNumHydraulic>& state_scale,
                 const IntegratorTolerances& tolerances)
      : log_(log), scale_(state_scale), tolerances_(tolerances) {}

  // An integrator, returned to the pool when the lease ends.
  class Lease {
   public:
    Lease(IntegratorPool* pool, std::unique_ptr<SegmentIntegrator> integrator)
        : pool_(pool), integrator_(std::move(integrator)) {}
    ~Lease() { pool_->Return(std::move(integrator_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    SegmentIntegrator& operator*() const { return *integrator_; }
    SegmentIntegrator* operator->() const { return integrator_.get(); }

   private:
    IntegratorPool* pool_;
    std::unique_ptr<SegmentIntegrator> integrator_;
  };

  Lease Acquire();

 private:
  void Return(std::unique_ptr<SegmentIntegrator> integrator);

  const HydraulicLog& log_;
  std::array<double, kNumHydraulic> scale_;
  IntegratorTolerances tolerances_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<SegmentIntegrator>> idle_;
};

// What the residuals of every segment share (owned by the ShootingProblem).
struct ResidualLayout {
  // Measured channels in residual order: the ModelOutput entry that
  // predicts each (kXp .. kXs), or -1 when predicted holds its channel.
  std::vector<int> state_of_channel;
  std::vector<const OutputChannel*> predicted;  // per channel, or nullptr
  const Parameters* parameters = nullptr;       // what predict reads
  std::vector<double> sigma;                    // per channel [SI]
  // Per channel, its sensor offset (OutputChannel::offset): the theta index
  // when it is fitted, else -1 and offset_value [SI] (0 without offset).
  std::vector<int> offset_column;
  std::vector<double> offset_value;
  std::vector<const std::vector<double>*> y;  // per channel, per sample [SI]
  std::vector<double> spool_x;                // model x_s per sample [m]
  std::array<double, kNumHydraulic> state_scale{};
  double continuity_weight = 1;
  // Robust loss of the measurement residuals; nullptr: plain squares.
  std::unique_ptr<ceres::LossFunction> loss_function;
  IntegratorTolerances tolerances;
  // Set once the fields above are; shared by every cost function.
  std::unique_ptr<IntegratorPool> integrators;
};

// A joined segment's state at its last sample and its sensitivities, as
// its measurement block (SegmentCost with a SegmentEnd) leaves them for its
// continuity block (ContinuityCost) when the continuity rows are a residual
// block of their own.
struct SegmentEndValues {
  std::vector<double> unknowns;  // theta, then z_j, of that integration
  bool sensitivities = false;    // integrated with them
  std::array<double, kNumHydraulic> state{};  // [SI]
  // d state[s] / d sensitivity column c at ds[kNumHydraulic c + s].
  std::vector<double> ds;
};
struct SegmentEnd {
  std::mutex mutex;
  bool valid = false;
  SegmentEndValues values;
};

// Residuals of the samples k0 .. k_last (k1 - 1, or k1 for the last
// segment) for every channel, then, unless last or end is given, 4
// continuity residuals w (x(t_k1) / scale - z_next). Parameter blocks:
// theta, z_j and, unless last or end is given, z_{j+1}. With end (a
// joined segment whose continuity rows are a ContinuityCost), each
// integration leaves its end state there.
class SegmentCost final : public ceres::CostFunction {
 public:
  SegmentCost(const HydraulicLog& log, const ResidualLayout& layout, int k0,
              int k1, bool last, ShootingCounters* counters,
              std::shared_ptr<SegmentEnd> end = nullptr);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  static int NumResiduals(const ResidualLayout& layout, int k0, int k1,
                          bool last);

  // Integrates at (theta, z) with or without sensitivities and returns the
  // end state in *out (for a ContinuityCost whose SegmentEnd holds another
  // integration); never answers from the memo.
  bool EndValuesAt(const double* theta, const double* z, bool sensitivities,
                   SegmentEndValues* out) const;

  int num_theta() const { return static_cast<int>(theta_column_.size()); }
  // The sensitivity column of each theta entry (-1: none).
  const std::vector<int>& theta_column() const { return theta_column_; }

 private:
  // The rows of Evaluate (j_next only for the joined rows) and, when
  // end_out is given, the end state.
  bool Compute(const double* theta, const double* z, const double* z_next,
               double* residuals, double* j_theta, double* j_z, double* j_next,
               bool sensitivities, SegmentEndValues* end_out) const;

  const HydraulicLog& log_;
  const ResidualLayout& layout_;
  int k0_, k1_;
  bool last_;
  ShootingCounters* counters_;
  std::vector<int> theta_column_;  // SensitivityColumns(log.free)
  std::shared_ptr<SegmentEnd> end_;
  // The unknowns and residuals of the last residual-only evaluation: with
  // bounds, Ceres' projected line search evaluates the full step and then
  // the same candidate again, which is answered from here. Ceres
  // evaluates a block from one thread at a time.
  mutable std::vector<double> memo_unknowns_, memo_residuals_;
};

// The 4 continuity residuals w (x(t_k1) / scale - z_next) of a joined
// segment as a residual block of their own, on theta, z_j and z_{j+1}:
// the segment's measurement rows then carry no columns of z_{j+1}, a
// quarter of a joined block's. The end state comes from the measurement
// block's integration at the same unknowns (added before it, so Ceres
// evaluates it first); when that holds another point or mode, this block
// integrates the segment itself. The residuals and derivatives are those
// of the joined block, bit for bit.
class ContinuityCost final : public ceres::CostFunction {
 public:
  ContinuityCost(const SegmentCost* segment, const ResidualLayout& layout,
                 std::shared_ptr<SegmentEnd> end);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const SegmentCost* segment_;
  const ResidualLayout& layout_;
  std::shared_ptr<SegmentEnd> end_;
};

// A joined segment's measurement block and its continuity block, sharing
// one SegmentEnd.
std::pair<std::unique_ptr<SegmentCost>, std::unique_ptr<ContinuityCost>>
SeparateSegmentCosts(const HydraulicLog& log, const ResidualLayout& layout,
                     int k0, int k1, ShootingCounters* counters);

// The residual functor of the numeric Jacobian: the same residuals without
// sensitivities, so the two Jacobians differ only in how they are made.
class SegmentResidualFunctor {
 public:
  explicit SegmentResidualFunctor(std::unique_ptr<SegmentCost> cost)
      : cost_(std::move(cost)) {}
  bool operator()(double const* const* parameters, double* residuals) const {
    return cost_->Evaluate(parameters, residuals, nullptr);
  }

 private:
  std::unique_ptr<SegmentCost> cost_;
};

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_SEGMENT_COST_H_
