// Whole-process speed of the commands users run (issue 15), each timed as
// a user would time it: the hsd executable from start to exit, reading and
// writing its files included. The minimum over HSD_BENCH_REPEATS runs
// (default 3) is the figure: on a shared machine the others measure the
// neighbours. Each benchmark prints its figure and floor:
//  - BM_ReplayLoggedInput: hsd simulate --input on a 60 s log at 1 kHz (the
//    P-loop log of hsd generate, its u changing at nearly every sample),
//    real-time factor, floor 500x (goal 1000x); the integrator's restarts,
//    which must be 0;
//  - BM_IdentifyRigA: hsd identify on datasets/rig_a/train.csv from
//    datasets/nominal.toml with the default settings (threads: the cores),
//    wall time, floor 3 s (goal 2 s).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>

namespace {

const std::string kHsd = HSD_BINARY;
const std::string kSource = HSD_SOURCE_DIR;

int Repeats() {
  const char* s = std::getenv("HSD_BENCH_REPEATS");
  return s != nullptr ? std::max(1, std::atoi(s)) : 3;
}

std::filesystem::path Scratch() {
  const auto dir = std::filesystem::temp_directory_path() / "hsd_process_bench";
  std::filesystem::create_directories(dir);
  return dir;
}

// Runs command through the shell; its wall time [s]. Throws on a non-zero
// exit.
double Timed(const std::string& command) {
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(command.c_str());
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  if (rc != 0) throw std::runtime_error("failed: " + command);
  return wall;
}

std::string ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The number in front of word in the summary line ("47001 steps"); -1 when
// the word is missing.
double CountBefore(const std::string& summary, const std::string& word) {
  const std::size_t end = summary.find(word);
  if (end == std::string::npos) return -1;
  std::size_t begin = end;
  while (begin > 0 &&
         std::isdigit(static_cast<unsigned char>(summary[begin - 1]))) {
    --begin;
  }
  return begin == end ? -1 : std::stod(summary.substr(begin, end - begin));
}

void BM_ReplayLoggedInput(benchmark::State& state) {
  constexpr double kDuration = 60.0;
  const auto dir = Scratch();
  const std::string log = (dir / "log60.csv").string();
  const std::string out = (dir / "replay.csv").string();
  const std::string err = (dir / "replay.err").string();
  if (!std::filesystem::exists(log)) {
    Timed(kHsd +
          " generate --excitation "
          "'multisine:amplitude=0.03,f_min=0.2,f_max=5,count=8,offset=0.1' "
          "--duration 60 --quiet --out " +
          log + " 2>/dev/null");
  }
  double best = std::numeric_limits<double>::infinity();
  for (auto _ : state) {
    for (int r = 0; r < Repeats(); ++r) {
      best = std::min(best, Timed(kHsd + " simulate --input " + log +
                                  " --out " + out + " 2>" + err));
    }
  }
  const std::string summary = ReadFile(err);
  const double restarts = CountBefore(summary, " restarts");
  const double steps = CountBefore(summary, " steps");
  state.counters["wall_s"] = best;
  state.counters["real_time_factor"] = kDuration / best;
  state.counters["floor_real_time_factor"] = 500;
  state.counters["restarts"] = restarts;
  state.counters["steps"] = steps;
}
BENCHMARK(BM_ReplayLoggedInput)->Unit(benchmark::kSecond)->Iterations(1);

void BM_IdentifyRigA(benchmark::State& state) {
  const auto dir = Scratch();
  const std::string command = kHsd + " identify --quiet --params " + kSource +
                              "/datasets/nominal.toml --data " + kSource +
                              "/datasets/rig_a/train.csv --out " +
                              (dir / "rig_a.toml").string() + " 2>/dev/null";
  double best = std::numeric_limits<double>::infinity();
  for (auto _ : state) {
    for (int r = 0; r < Repeats(); ++r) best = std::min(best, Timed(command));
  }
  state.counters["wall_s"] = best;
  state.counters["floor_wall_s"] = 3;
}
BENCHMARK(BM_IdentifyRigA)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
