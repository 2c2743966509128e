// CSV speed (issue 15): rows per second of the simulation output writer
// (FormatTrajectoryCsv, 9 numbers a row in shortest round-trip form) and
// of the log reader (ReadLog on a rig log t,u,x_p,p1,p2 as hsd generate
// writes it), on 60000 rows. No floor of their own: they are the reading
// and writing inside the whole-process replay figure of process_bench.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "hsd/model/log.h"
#include "hsd/model/simulator.h"

namespace {

constexpr int kRows = 60000;

hsd::Trajectory MakeTrajectory() {
  hsd::Trajectory tr;
  for (int k = 0; k < kRows; ++k) {
    const double t = 1e-3 * k;
    tr.t.push_back(t);
    tr.u.push_back(1.5 * std::sin(3 * t) + 1e-4 * (k % 7));
    tr.x.push_back({0.05 + 0.03 * std::sin(t), 0.03 * std::cos(t),
                    3e6 + 1e5 * std::sin(7 * t), 4e6 - 1e5 * std::sin(5 * t),
                    1e-4 * std::sin(11 * t), 1e-3 * std::cos(11 * t)});
    tr.accel.push_back(-0.03 * std::sin(t));
    tr.supply.push_back(8e6);
  }
  return tr;
}

void BM_WriteTrajectoryCsv(benchmark::State& state) {
  const hsd::Trajectory tr = MakeTrajectory();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string csv = hsd::FormatTrajectoryCsv(tr);
    bytes = csv.size();
    benchmark::DoNotOptimize(csv.data());
  }
  state.counters["rows_per_s"] = benchmark::Counter(
      static_cast<double>(kRows) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_WriteTrajectoryCsv)->Unit(benchmark::kMillisecond);

void BM_ReadLog(benchmark::State& state) {
  const auto path =
      std::filesystem::temp_directory_path() / "hsd_csv_bench_log.csv";
  {
    std::ofstream out(path);
    out << "t,u,x_p,p1,p2\n";
    char buf[128];
    for (int k = 0; k < kRows; ++k) {
      std::snprintf(buf, sizeof buf, "%.3f,%.4f,%.6f,%.0f,%.0f\n", 1e-3 * k,
                    1.5 * std::sin(3e-3 * k), 0.05 + 0.03 * std::sin(1e-3 * k),
                    3e6 + 1e5 * std::sin(7e-3 * k),
                    4e6 - 1e5 * std::sin(5e-3 * k));
      out << buf;
    }
  }
  for (auto _ : state) {
    const hsd::Log log = hsd::ReadLog(path.string());
    benchmark::DoNotOptimize(log.num_rows);
  }
  state.counters["rows_per_s"] = benchmark::Counter(
      static_cast<double>(kRows) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadLog)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
