// Open-loop simulation speed: 10 s of the nominal drive under a multisine
// coil voltage, output at 1 kHz, rtol 1e-6. Reports the real-time factor
// (simulated seconds per wall second), steps and right-hand-side evaluations.
// Floor (issue 2): 1000x real time on one core.
#include <benchmark/benchmark.h>

#include <cmath>

#include "hsd/model/signal_spec.h"
#include "hsd/model/simulator.h"

namespace {

// A 1 V multisine from 0.5 to 10 Hz keeps the open-loop piston inside the
// stroke over 10 s while exciting the hydraulic and spool modes.
constexpr const char* kInput =
    "multisine:amplitude=1,f_min=0.5,f_max=10,count=10,seed=1";
constexpr double kDuration = 10.0;

void BM_SimulateNominalMultisine(benchmark::State& state) {
  const hsd::Parameters params;
  hsd::SimulatorOptions options;
  options.rtol = 1e-6;
  hsd::Simulator sim(params, options);
  hsd::SignalContext context;
  context.duration = kDuration;
  const auto u = hsd::ParseSignalSpec(kInput, context);
  const std::vector<double> times = hsd::UniformTimes(0, kDuration, 1e-3);
  const auto init = params.InitialState();
  hsd::State x0;
  for (int i = 0; i < hsd::kNumStates; ++i) x0[i] = init[i];
  hsd::Trajectory out;
  hsd::SimulationSummary summary;
  for (auto _ : state) {
    summary = sim.Run(*u, nullptr, 0, x0, times, &out);
    if (!summary.ok()) state.SkipWithError(summary.message.c_str());
    benchmark::DoNotOptimize(out.x.back());
  }
  state.counters["real_time_factor"] =
      benchmark::Counter(kDuration * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  state.counters["steps"] = static_cast<double>(summary.steps);
  state.counters["rhs_evals"] = static_cast<double>(summary.rhs_evals);
  state.counters["jac_evals"] = static_cast<double>(summary.jac_evals);
  double lo = 1, hi = 0;
  for (const auto& x : out.x) {
    lo = std::min(lo, x[hsd::kXp]);
    hi = std::max(hi, x[hsd::kXp]);
  }
  state.counters["x_p_min_m"] = lo;
  state.counters["x_p_max_m"] = hi;
}
BENCHMARK(BM_SimulateNominalMultisine)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
