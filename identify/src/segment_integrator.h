// CVODE integration of the four hydraulic states over one shooting
// segment, with the spool taken from its exact trajectory, and optionally
// the forward sensitivities with respect to the free parameters (theta) and
// the segment's (scaled) initial state, integrated with the states as one
// system. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_SEGMENT_INTEGRATOR_H_
#define HSD_IDENTIFY_SRC_SEGMENT_INTEGRATOR_H_

#include <array>
#include <functional>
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

  // The logged supply pressure p_s per sample [Pa]; empty: not logged. It
  // replaces the supply model (docs/model.md section 8).
  std::vector<double> supply;
  // Does each segment integrate the sag state p_s (supply.sag_resistance > 0
  // or free, and no logged p_s)?
  bool sag = false;
  // With the sag state: the measured chamber pressures per sample, the
  // start's sensor offsets removed [Pa] (NaN where missing), whose flow
  // history gives each segment's start of p_s; a sample interval above gap
  // [s] ends that history.
  std::vector<double> p1, p2;
  double gap = 0;

  double ForceAt(int k) const {
    return force.empty() ? constant_force : force[static_cast<size_t>(k)];
  }
  // The logged p_s at t [Pa], linear between samples: p_s is a measured
  // continuous pressure, unlike u, which the controller holds.
  double SupplyAt(double t) const;
};

// Per free parameter its sensitivity column in a SegmentIntegrator's
// output, or -1 for one that enters only the measurement equation (a
// sensor offset), whose state sensitivities are zero.
std::vector<int> SensitivityColumns(const std::vector<FreeParameter>& free);

struct IntegratorTolerances {
  double rtol = 1e-7;
  std::array<double, kNumHydraulic> atol = {1e-9, 1e-8, 10.0, 10.0};
  long max_steps = 20000;
  bool sensitivity_error_control = true;
};

// What a Run hands over at each sample k0 + i, i = 0 .. k1 - k0: the 4
// states [SI] (and the sag state after them) and, with sensitivities, the
// num_sens() columns of block() derivatives each (column c at
// sens + block() c), else nullptr. The pointers
// are valid during the call only: nothing of a segment's trajectory is
// kept, so that memory does not grow with the log's length.
using SampleVisitor =
    std::function<void(int i, const double* state, const double* sens)>;

class SegmentIntegrator {
 public:
  // state_scale: the scales of the segment-state unknowns, which set the
  // initial sensitivities ds/dz = diag(state_scale).
  SegmentIntegrator(const HydraulicLog& log,
                    const std::array<double, kNumHydraulic>& state_scale,
                    const IntegratorTolerances& tolerances);
  ~SegmentIntegrator();
  SegmentIntegrator(const SegmentIntegrator&) = delete;
  SegmentIntegrator& operator=(const SegmentIntegrator&) = delete;

  // Integrates from sample k0 to sample k1 > k0 starting from x0 [SI] with
  // the free parameters at theta, calling visit at every sample in between
  // (k0 and k1 included), in order. false with *error on a CVODES failure
  // or a non-finite input.
  bool Run(const double* theta, const double* x0, int k0, int k1,
           bool sensitivities, const SampleVisitor& visit, std::string* error);

  // Sensitivity columns: the free parameters that enter the dynamics (see
  // SensitivityColumns), then the 4 scaled states.
  int num_sens() const { return num_sens_; }
  // Entries per column of what Run hands over: the 4 states, and p_s [Pa]
  // after them when the segment integrates the sag state.
  int block() const { return block_; }

 private:
  struct Impl;
  struct System;
  std::unique_ptr<Impl> impl_;
  int num_sens_;
  int block_;
};

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_SEGMENT_INTEGRATOR_H_
