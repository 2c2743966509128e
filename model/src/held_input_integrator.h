// The simulator's closed-loop path, private to hsd_model: Simulator::AdvanceTo
// with SimulatorOptions::exact_spool_hold.
//
// With the coil voltage u held over each sample, the spool is linear and
// driven by u alone, so its state has a closed form (ExactSpool, spool.h),
// and CVODES integrates only the four hydraulic states
//   y = [x_p, v_p, p1, p2],  y' = f(y, x_s(t), v_s(t), F)
// (docs/model.md section 2), with the tolerances of SimulatorOptions, and
// the supply pressure y[4] after them when the supply sags (docs/model.md
// section 8); that state lives here across calls. The
// integrator is not restarted when u changes: the spool position it sees
// is continuously differentiable across samples, unlike the spool
// acceleration the six-state system would see. It restarts only when the
// load force F jumps or the caller moves the state.
//
// Simulator::Run under a zero-order-hold voltage (a SampledSignal, such as
// a logged u) comes here too: the spool then follows its exact trajectory
// over the whole run (SpoolTrajectory), so CVODES steps across the samples
// of u, which only bend the hydraulic input, and outputs are interpolated;
// a logged supply pressure, linear between its samples, only bends it too.
#ifndef HSD_MODEL_SRC_HELD_INPUT_INTEGRATOR_H_
#define HSD_MODEL_SRC_HELD_INPUT_INTEGRATOR_H_

#include <functional>
#include <span>
#include <string>

#include "hsd/model/drive_model.h"
#include "hsd/model/internal/cvodes_driver.h"
#include "hsd/model/parameters.h"
#include "hsd/model/simulator.h"
#include "hsd/model/spool.h"
#include "simulator_internal.h"

namespace hsd::internal {

class HeldInputIntegrator final : public CvodesSystem {
 public:
  static constexpr int kN = 4;

  // params must outlive this object.
  HeldInputIntegrator(const Parameters& params, const SimulatorOptions& o);

  // The next Advance restarts from its state argument; restart_supply also
  // starts a sagging supply again at p_s0.
  void Invalidate(bool restart_supply) {
    fresh_ = false;
    if (restart_supply) supply_ = parts_.valve.supply_pressure();
  }
  // The supply pressure at the valve after the last Advance [Pa].
  double supply_pressure() const { return supply_; }

  // Advances the state x from t to t1 with the input held; adds the
  // counters of this interval to *s. Returns false on failure, or at an end
  // stop under EndStopPolicy::kError (*x then holds the state there).
  bool Advance(double t, double t1, const DriveInput& in, State* x,
               SimulationSummary* s);

  // The state and supply pressure [Pa] at one output time of Run.
  using Recorder = std::function<void(double t, const State& x, double supply)>;
  // Simulator::Run from x0 at t0 under the held voltage u, the load force
  // force (nullptr: the constant load.force) and the supply pressure
  // supply at the valve (nullptr: the supply model), calling record at
  // each of times (checked by the caller). Without an ideal spool only.
  // Fills the counters of *s; restarts counts the jumps of force and of
  // supply.
  bool Run(const SampledSignal& u, const SampledSignal* force,
           const Signal* supply, double t0, const State& x0,
           std::span<const double> times, const Recorder& record,
           SimulationSummary* s);

  int Rhs(double t, const double* y, double* ydot) override;
  int Jacobian(double t, const double* y, double* jac) override;
  std::string Diagnose(const double* y) const override {
    return limits_.Diagnose(y);
  }

 private:
  SpoolState SpoolAt(double t) const;
  // The six-state vector at t: the hydraulic states y and the spool.
  void FullState(double t, const double* y, double* x) const;
  bool Finish(const CvodesCounters& before, SimulationSummary* s) const;

  // The supply pressure the valve sees at t with the vector y.
  double SupplyAt(double t, const double* y) const;
  // Is the supply pressure an input (the state, if any, rests)?
  bool SupplyGiven() const {
    return run_supply_ != nullptr || input_.has_supply_pressure();
  }

  const Parameters& params_;
  SimulatorOptions options_;
  DriveParts<double> parts_;
  bool sags_;      // does y carry the supply pressure?
  int n_;          // kN, or kN + 1 with the supply state
  double supply_;  // the supply pressure between Advance calls [Pa]
  ChamberLimits limits_;
  ExactSpool spool_;
  CvodesDriver driver_;
  bool fresh_ = false;  // does the CVODES history belong to this run?
  double t_now_ = 0;
  DriveInput input_;
  SpoolState spool0_;
  double t_hold_ = 0;
  // The spool over the whole input during Run; nullptr otherwise.
  const SpoolTrajectory* run_spool_ = nullptr;
  // The sample of run_spool_ the right-hand side last evaluated: the next
  // evaluation is nearly always in it or the one after.
  mutable std::size_t spool_hint_ = 0;
  // The supply pressure during Run (nullptr: the model's), and its next
  // break ahead of the integration.
  const Signal* run_supply_ = nullptr;
  double supply_stop_ = 0;
};

}  // namespace hsd::internal

#endif  // HSD_MODEL_SRC_HELD_INPUT_INTEGRATOR_H_
