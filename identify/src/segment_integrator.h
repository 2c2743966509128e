// CVODE integration of the four hydraulic states over one shooting
// segment, with the spool taken from its exact trajectory, and optionally
// the forward sensitivities with respect to the free parameters (theta) and
// the segment's (scaled) initial state, integrated with the states as one
// system. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_SEGMENT_INTEGRATOR_H_
#define HSD_IDENTIFY_SRC_SEGMENT_INTEGRATOR_H_

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "hsd/identify/parameter_space.h"
#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"
#include "hsd/model/spool.h"

namespace hsd::internal {

inline constexpr int kNumHydraulic = 4;  // x_p, v_p, p1, p2

// What every segment of one log shares; read-only while Ceres runs, so one
// copy serves all threads.
struct HydraulicLog {
  std::vector<double> t;                   // sample times [s]
  std::unique_ptr<SampledSignal> u;        // logged coil voltage [V]
  std::unique_ptr<SpoolTrajectory> spool;  // exact ZOH spool, refers to *u
  std::vector<double> force;  // load force per sample [N]; empty: constant
  double constant_force = 0;  // [N]
  ParamVector<double> base;   // start parameters (the fixed ones matter)
  std::vector<FreeParameter> free;

  double ForceAt(int k) const {
    return force.empty() ? constant_force : force[static_cast<size_t>(k)];
  }
};

struct IntegratorTolerances {
  double rtol = 1e-7;
  std::array<double, kNumHydraulic> atol = {1e-9, 1e-8, 10.0, 10.0};
  long max_steps = 20000;
  bool sensitivity_error_control = true;
};

class SegmentIntegrator {
 public:
  // state_scale: the scales of the segment-state unknowns, which set the
  // initial sensitivities ds/dz = diag(state_scale). max_intervals: the
  // longest segment in sample intervals.
  SegmentIntegrator(const HydraulicLog& log,
                    const std::array<double, kNumHydraulic>& state_scale,
                    const IntegratorTolerances& tolerances, int max_intervals);
  ~SegmentIntegrator();
  SegmentIntegrator(const SegmentIntegrator&) = delete;
  SegmentIntegrator& operator=(const SegmentIntegrator&) = delete;

  // Integrates from sample k0 to sample k1 > k0 starting from x0 [SI] with
  // the free parameters at theta, recording the states (and, when
  // sensitivities, their derivatives) at every sample in between. false
  // with *error on a CVODES failure or a non-finite input.
  bool Run(const double* theta, const double* x0, int k0, int k1,
           bool sensitivities, std::string* error);

  // Sensitivity columns: the free parameters, then the 4 scaled states.
  int num_sens() const { return num_sens_; }
  // The 4 states at sample k0 + i of the last Run.
  const double* State(int i) const { return &states_[4 * i]; }
  // d state / d column at sample k0 + i of the last Run (4 values).
  const double* Sens(int i, int column) const {
    return &sens_[4 * (i * num_sens_ + column)];
  }

 private:
  struct Impl;
  struct System;
  std::unique_ptr<Impl> impl_;
  int num_sens_;
  std::vector<double> states_;
  std::vector<double> sens_;
};

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_SEGMENT_INTEGRATOR_H_
