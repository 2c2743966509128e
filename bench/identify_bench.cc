// Identification speed (issue 4): the default free set on
// datasets/rig_a/train.csv from datasets/nominal.toml, one thread, with the
// CVODES forward-sensitivity Jacobian and with Ceres' numeric (central
// difference) Jacobian. Reports wall time, iterations, Jacobian
// evaluations, segment integrations and the time ratio.
// Floors (issue 4): under 10 s wall on one core for the sensitivity path,
// and at least 3x faster than the numeric path.
// HSD_BENCH_SECONDS=T uses only the first T seconds of the log.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "hsd/identify/identify.h"
#include "hsd/model/log.h"
#include "hsd/model/param_file.h"

namespace {

struct Run {
  hsd::IdentifySummary summary;
  double wall = 0;
};

hsd::Log TrainLog() {
  hsd::Log log =
      hsd::ReadLog(std::string(HSD_SOURCE_DIR) + "/datasets/rig_a/train.csv");
  if (const char* s = std::getenv("HSD_BENCH_SECONDS")) {
    const double t_end = std::atof(s);
    std::size_t n = 0;
    const std::vector<double>& t = log.get(hsd::Channel::kT);
    while (n < t.size() && t[n] <= t.front() + t_end) ++n;
    for (hsd::LogChannel& c : log.channels) {
      if (c.present) c.values.resize(n);
    }
    log.num_rows = static_cast<int>(n);
  }
  return log;
}

Run Identify(const hsd::Log& log, hsd::JacobianMode mode) {
  const hsd::Parameters start = hsd::LoadParameterFile(
      std::string(HSD_SOURCE_DIR) + "/datasets/nominal.toml");
  hsd::IdentifyOptions o;
  o.jacobian = mode;
  o.num_threads = 1;
  Run r;
  const auto t0 = std::chrono::steady_clock::now();
  r.summary = hsd::Identify(start, log, o);
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
               .count();
  return r;
}

void Report(benchmark::State& state, const std::string& prefix, const Run& r) {
  state.counters[prefix + "wall_s"] = r.wall;
  state.counters[prefix + "iterations"] = r.summary.iterations;
  state.counters[prefix + "jacobian_evals"] =
      static_cast<double>(r.summary.jacobian_evaluations);
  state.counters[prefix + "residual_evals"] =
      static_cast<double>(r.summary.residual_evaluations);
  state.counters[prefix + "integrations"] =
      static_cast<double>(r.summary.segment_integrations);
  state.counters[prefix + "final_cost"] = r.summary.final_cost;
}

void BM_IdentifyRigA(benchmark::State& state) {
  const hsd::Log log = TrainLog();
  Run sens, numeric;
  for (auto _ : state) {
    sens = Identify(log, hsd::JacobianMode::kSensitivity);
    if (!sens.summary.ok()) state.SkipWithError(sens.summary.message.c_str());
    numeric = Identify(log, hsd::JacobianMode::kNumeric);
    if (!numeric.summary.ok()) {
      state.SkipWithError(numeric.summary.message.c_str());
    }
  }
  state.counters["samples"] = log.num_rows;
  Report(state, "sens_", sens);
  Report(state, "numeric_", numeric);
  state.counters["numeric_over_sens"] = numeric.wall / sens.wall;
}
BENCHMARK(BM_IdentifyRigA)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
