// Control speed (issues 5 and 15). Floors, on the project's 2-core
// machines, printed with each figure:
//  - BM_ClosedLoopLinearizing: 2 s of the nominal drive under the
//    linearising controller sampled at 1 kHz (zero-order hold), at least
//    500x real time (and the same from the CPU time, the guide when other
//    jobs share the cores);
//  - BM_TuneDefault: a full hsd tune at the default settings (GN_DIRECT_L
//    1000 + LN_BOBYQA 300 evaluations, 3 masses in parallel threads), under
//    5 s wall (its CPU time, all threads, printed beside it);
//  - BM_TuneUncertainty32: hsd tune --uncertainty 32 on the calibrated
//    rig_a model (bench/data/rig_a_calibrated.toml, written by hsd identify
//    on datasets/rig_a/train.csv), the model and 32 draws at 3 masses, 99
//    closed loops per candidate, at the default settings, under 60 s wall.
#include <benchmark/benchmark.h>

#include <ctime>
#include <filesystem>

#include "hsd/controller/tuner.h"
#include "hsd/controller/uncertainty.h"
#include "hsd/controller/verification.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"

namespace {

// CPU time of the whole process, all threads [s]: on a shared machine the
// wall time measures the neighbours too.
double ProcessCpu() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Gains of a default tune of datasets/nominal.toml (rounded): the loop the
// tuner evaluates most, saturating for 7 % of the run.
hsd::LinearizingGains TunedGains() {
  hsd::LinearizingGains g;
  g.a0 = 0;
  g.a1 = 31540;
  g.a2 = 20.84;
  g.k_s = 6.42e5;
  return g;
}

void BM_ClosedLoopLinearizing(benchmark::State& state) {
  constexpr double kDuration = 2.0;
  const hsd::Parameters params;
  hsd::SignalContext context;
  context.duration = kDuration;
  const auto ref = hsd::ParseSignalSpec(
      hsd::DefaultReferences(params, kDuration).front(), context);
  hsd::VerificationOptions options;
  options.duration = kDuration;
  hsd::VerificationRun run;
  const double cpu0 = ProcessCpu();
  for (auto _ : state) {
    run = hsd::RunVerification(params, params, TunedGains(), *ref, options);
    if (!run.simulation.ok()) {
      state.SkipWithError(run.simulation.message.c_str());
    }
    benchmark::DoNotOptimize(run.trajectory.plant.x.back());
  }
  const double cpu = ProcessCpu() - cpu0;
  state.counters["real_time_factor"] =
      benchmark::Counter(kDuration * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  state.counters["cpu_real_time_factor"] =
      kDuration * static_cast<double>(state.iterations()) / cpu;
  state.counters["steps"] = static_cast<double>(run.simulation.steps);
  state.counters["rhs_evals"] = static_cast<double>(run.simulation.rhs_evals);
  state.counters["itae"] = run.figures.run.itae;
  state.counters["floor_real_time_factor"] = 500;
}
BENCHMARK(BM_ClosedLoopLinearizing)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();  // the floor is on wall time

// Tunes model at the default requirements with options, the tune being the
// measurement, and records the counters both tune benchmarks report.
hsd::TuneSummary MeasureTune(benchmark::State& state,
                             const hsd::Parameters& model,
                             const hsd::TunerOptions& options,
                             double floor_wall_s) {
  const hsd::Requirements requirements;
  hsd::TuneSummary summary;
  const double cpu0 = ProcessCpu();
  for (auto _ : state) {
    summary = hsd::Tune(model, requirements, options);
    if (!summary.ok()) state.SkipWithError(summary.message.c_str());
  }
  // Over the iterations (one tune each); the tune's threads included.
  state.counters["cpu_s"] =
      (ProcessCpu() - cpu0) / static_cast<double>(state.iterations());
  state.counters["evaluations"] = summary.evaluations;
  state.counters["cost"] = summary.best.cost;
  state.counters["tune_wall_s"] = summary.wall_time;
  state.counters["floor_wall_s"] = floor_wall_s;
  return summary;
}

void BM_TuneDefault(benchmark::State& state) {
  const hsd::TuneSummary summary =
      MeasureTune(state, hsd::Parameters(), hsd::TunerOptions(), 5);
  state.counters["meets_requirements"] = summary.best.meets_requirements;
}
// One tune is the measurement; repeating it would only cost minutes.
BENCHMARK(BM_TuneDefault)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

void BM_TuneUncertainty32(benchmark::State& state) {
  const std::string path = (std::filesystem::path(__FILE__).parent_path() /
                            "data" / "rig_a_calibrated.toml")
                               .string();
  const hsd::Parameters model = hsd::LoadParameterFile(path);
  const hsd::PlantUncertainty uncertainty =
      hsd::ReadIdentifiedUncertainty(path);
  hsd::DrawOptions draws;
  draws.draws = 32;
  hsd::TunerOptions options;
  options.plants = hsd::DrawPlants(model, uncertainty, draws);
  const hsd::TuneSummary summary = MeasureTune(state, model, options, 60);
  state.counters["evaluations_per_s"] = summary.evaluations / summary.wall_time;
  state.counters["plants"] = summary.best.plants;
  state.counters["plants_meeting"] = summary.best.plants_meeting;
}
BENCHMARK(BM_TuneUncertainty32)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
