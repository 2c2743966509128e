// Identification speed (issue 4): the default free set on
// datasets/rig_a/train.csv from datasets/nominal.toml, one thread, with the
// CVODES forward-sensitivity Jacobian and with Ceres' numeric (central
// difference) Jacobian. Reports wall time, iterations, Jacobian
// evaluations, segment integrations and the time ratio.
// Floors (issue 4): under 10 s wall on one core for the sensitivity path,
// and at least 3x faster than the numeric path.
// HSD_BENCH_SECONDS=T uses only the first T seconds of the log.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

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
