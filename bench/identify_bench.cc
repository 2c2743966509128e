// Identification speed (issue 15): `hsd identify`'s work on
// datasets/rig_a/train.csv from datasets/nominal.toml at default settings
// (threads: the available cores), wall and CPU time against the floor of
// 3 s wall on 2 cores (goal 2 s); and the CVODES forward-sensitivity
// Jacobian against Ceres' numeric (central difference) one on one thread
// (issue 4: at least 3x faster). Both report iterations, Jacobian and
// residual evaluations and segment integrations.
// HSD_BENCH_SECONDS=T uses only the first T seconds of the log;
// HSD_BENCH_FREE=K fits only the first K parameters of the default free
// set; HSD_BENCH_SEGMENT=S sets the segment length [s] (the cost model of
// README's performance section).
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/model/log.h"
#include "hsd/model/param_file.h"

namespace {

struct Run {
  hsd::IdentifySummary summary;
  double wall = 0;  // [s]
  double cpu = 0;   // process CPU time [s]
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

double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Run Identify(const hsd::Log& log, hsd::JacobianMode mode, int threads) {
  const hsd::Parameters start = hsd::LoadParameterFile(
      std::string(HSD_SOURCE_DIR) + "/datasets/nominal.toml");
  hsd::IdentifyOptions o;
  o.jacobian = mode;
  o.num_threads = threads;
  if (const char* k = std::getenv("HSD_BENCH_FREE")) {
    o.free = hsd::DefaultFreeParameters();
    o.free.resize(
        std::min(o.free.size(), static_cast<std::size_t>(std::atoi(k))));
  }
  if (const char* seg = std::getenv("HSD_BENCH_SEGMENT")) {
    o.segment_length = std::atof(seg);
  }
  Run r;
  const double cpu0 = CpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  r.summary = hsd::Identify(start, log, o);
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
               .count();
  r.cpu = CpuSeconds() - cpu0;
  return r;
}

void Report(benchmark::State& state, const std::string& prefix, const Run& r) {
  state.counters[prefix + "wall_s"] = r.wall;
  state.counters[prefix + "cpu_s"] = r.cpu;
  state.counters[prefix + "iterations"] = r.summary.iterations;
  state.counters[prefix + "jacobian_evals"] =
      static_cast<double>(r.summary.jacobian_evaluations);
  state.counters[prefix + "residual_evals"] =
      static_cast<double>(r.summary.residual_evaluations);
  state.counters[prefix + "integrations"] =
      static_cast<double>(r.summary.segment_integrations);
  state.counters[prefix + "final_cost"] = r.summary.final_cost;
}

// The figure of issue 15: default settings, threads the available cores
// (as `hsd identify`'s --threads default), floor 3 s wall on 2 cores.
void BM_IdentifyRigA(benchmark::State& state) {
  const hsd::Log log = TrainLog();
  const int threads =
      std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  Run run;
  for (auto _ : state) {
    run = Identify(log, hsd::JacobianMode::kSensitivity, threads);
    if (!run.summary.ok()) state.SkipWithError(run.summary.message.c_str());
  }
  state.counters["samples"] = log.num_rows;
  state.counters["segments"] = run.summary.num_segments;
  state.counters["free"] = static_cast<double>(run.summary.estimates.size());
  state.counters["threads"] = threads;
  Report(state, "", run);
  state.counters["floor_wall_s"] = 3.0;
  state.counters["goal_wall_s"] = 2.0;
  state.counters["floor_met"] = run.wall <= 3.0 ? 1 : 0;
}
BENCHMARK(BM_IdentifyRigA)->Unit(benchmark::kSecond)->Iterations(1);

// Issue 4: the sensitivity Jacobian at least 3x faster than the numeric
// one, both on one thread.
void BM_IdentifyRigASensitivityVsNumeric(benchmark::State& state) {
  const hsd::Log log = TrainLog();
  Run sens, numeric;
  for (auto _ : state) {
    sens = Identify(log, hsd::JacobianMode::kSensitivity, 1);
    if (!sens.summary.ok()) state.SkipWithError(sens.summary.message.c_str());
    numeric = Identify(log, hsd::JacobianMode::kNumeric, 1);
    if (!numeric.summary.ok()) {
      state.SkipWithError(numeric.summary.message.c_str());
    }
  }
  state.counters["samples"] = log.num_rows;
  Report(state, "sens_", sens);
  Report(state, "numeric_", numeric);
  state.counters["numeric_over_sens"] = numeric.wall / sens.wall;
  state.counters["floor_numeric_over_sens"] = 3.0;
}
BENCHMARK(BM_IdentifyRigASensitivityVsNumeric)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

// Whether the default run reaches the optimum on realistic P-loop logs
// (issue 13): the reduced chi-square and wall time of the default run and
// of Ceres' tolerances alone (decrease_tolerance 0), per log, against the
// spread sqrt(2 / dof) of a fit that explains the data. HSD_BENCH_LOGS=
// "a.csv:b.csv" replaces the logs (default: rig_a's train and validate
// logs, the P loop of datasets/README.md with the rig's noise).
void BM_IdentifyReachesItsNoise(benchmark::State& state) {
  std::vector<std::string> paths;
  if (const char* env = std::getenv("HSD_BENCH_LOGS")) {
    std::string list = env;
    for (std::size_t at = 0; at <= list.size();) {
      const std::size_t colon = std::min(list.find(':', at), list.size());
      if (colon > at) paths.push_back(list.substr(at, colon - at));
      at = colon + 1;
    }
  } else {
    for (const char* name : {"train", "validate"}) {
      paths.push_back(std::string(HSD_SOURCE_DIR) + "/datasets/rig_a/" + name +
                      ".csv");
    }
  }
  const hsd::Parameters start = hsd::LoadParameterFile(
      std::string(HSD_SOURCE_DIR) + "/datasets/nominal.toml");
  for (auto _ : state) {
    for (std::size_t i = 0; i < paths.size(); ++i) {
      const hsd::Log log = hsd::ReadLog(paths[i]);
      for (const bool statistical : {false, true}) {
        hsd::IdentifyOptions o;
        o.num_threads = 1;
        if (!statistical) o.decrease_tolerance = 0;
        const auto t0 = std::chrono::steady_clock::now();
        const hsd::IdentifySummary s = hsd::Identify(start, log, o);
        const double wall =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                .count();
        const std::string p = "log" + std::to_string(i) +
                              (statistical ? "_default_" : "_ceres_only_");
        state.counters[p + "chi2"] = s.reduced_chi2;
        state.counters[p + "wall_s"] = wall;
        state.counters[p + "iterations"] = s.iterations;
        state.counters[p + "restarts"] = s.restarts;
        const double dof = s.num_residuals - s.num_unknowns;
        state.counters["log" + std::to_string(i) + "_spread"] =
            std::sqrt(2.0 / dof);
      }
    }
  }
}
BENCHMARK(BM_IdentifyReachesItsNoise)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
