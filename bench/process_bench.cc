// Whole-process speed of the commands users run (issue 15), each timed as
// a user would time it: the hsd executable from start to exit, reading and
// writing its files included. The minimum over HSD_BENCH_REPEATS runs
// (default 3) is the figure: on a shared machine the others measure the
// neighbours. Each benchmark prints its figure and floor:
//  - BM_ReplayLoggedInput: hsd simulate --input on a 60 s log at 1 kHz (the
//    P-loop log of hsd generate, its u changing at nearly every sample),
//    real-time factor, floor 500x (goal 1000x), and the same from the
//    process's CPU time (the guide when other jobs share the cores); the
//    integrator's restarts, which must be 0;
//  - BM_IdentifyRigA: hsd identify on datasets/rig_a/train.csv from
//    datasets/nominal.toml with the default settings (threads: the cores),
//    wall time, floor 3 s (goal 2 s), and its CPU time;
//  - BM_PeakRss: the peak resident memory of hsd identify (two iterations,
//    enough for every stage of a fit to run: the Jacobian, the predicted-
//    decrease check, the covariance, the diagnostics) and of hsd simulate
//    --input on generated logs of 20, 60 and 200 s at 1 kHz; the bytes per
//    sample between 20 and 200 s (the slope), floor at most 1 KB (the
//    reliability issue), and how far the 60 s figure lies from the line
//    through the other two (0 for linear growth).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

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
#include <vector>

extern char** environ;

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

// User plus system CPU time [s] of the waited-for children so far.
double ChildrenCpu() {
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  auto seconds = [](const timeval& t) { return t.tv_sec + 1e-6 * t.tv_usec; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

// Runs command through the shell; its wall time [s] and, in *cpu, its CPU
// time [s] (the shell's included, a few ms): on a shared machine the wall
// time measures the neighbours too. Throws on a non-zero exit.
double Timed(const std::string& command, double* cpu = nullptr) {
  const double cpu0 = ChildrenCpu();
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(command.c_str());
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  if (rc != 0) throw std::runtime_error("failed: " + command);
  if (cpu != nullptr) *cpu = ChildrenCpu() - cpu0;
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
  double best_cpu = best;
  for (auto _ : state) {
    for (int r = 0; r < Repeats(); ++r) {
      double cpu = 0;
      best = std::min(best, Timed(kHsd + " simulate --input " + log +
                                      " --out " + out + " 2>" + err,
                                  &cpu));
      best_cpu = std::min(best_cpu, cpu);
    }
  }
  const std::string summary = ReadFile(err);
  const double restarts = CountBefore(summary, " restarts");
  const double steps = CountBefore(summary, " steps");
  state.counters["wall_s"] = best;
  state.counters["real_time_factor"] = kDuration / best;
  state.counters["cpu_s"] = best_cpu;
  state.counters["cpu_real_time_factor"] = kDuration / best_cpu;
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
  double best_cpu = best;
  for (auto _ : state) {
    for (int r = 0; r < Repeats(); ++r) {
      double cpu = 0;
      best = std::min(best, Timed(command, &cpu));
      best_cpu = std::min(best_cpu, cpu);
    }
  }
  state.counters["wall_s"] = best;
  state.counters["cpu_s"] = best_cpu;
  state.counters["floor_wall_s"] = 3;
  state.counters["goal_wall_s"] = 2;
  state.counters["floor_met"] = best <= 3 ? 1 : 0;
}
BENCHMARK(BM_IdentifyRigA)->Unit(benchmark::kSecond)->Iterations(1);

// Runs kHsd with args, its output to /dev/null; its peak resident set
// [bytes] from wait4 (posix_spawn, not a shell, so the figure is hsd's
// own). Throws on a non-zero exit.
double PeakRss(const std::vector<std::string>& args) {
  std::vector<std::string> all = {kHsd};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned =
      posix_spawn(&pid, kHsd.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) throw std::runtime_error("cannot start " + kHsd);
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) ||
      WEXITSTATUS(status) != 0) {
    throw std::runtime_error("failed: hsd " + args.front());
  }
  return static_cast<double>(usage.ru_maxrss) * 1024.0;  // ru_maxrss: KiB
}

void BM_PeakRss(benchmark::State& state) {
  const auto dir = Scratch();
  const std::vector<double> seconds = {20, 60, 200};
  std::vector<double> identify, simulate, samples;
  for (auto _ : state) {
    for (const double s : seconds) {
      const std::string tag = std::to_string(static_cast<int>(s));
      const std::string log = (dir / ("rss" + tag + ".csv")).string();
      if (!std::filesystem::exists(log)) {
        Timed(kHsd +
              " generate --excitation "
              "'multisine:amplitude=0.03,f_min=0.2,f_max=5,count=8,offset=0.1'"
              " --duration " +
              tag + " --quiet --out " + log + " 2>/dev/null");
      }
      samples.push_back(s * 1000 + 1);
      identify.push_back(
          PeakRss({"identify", "--quiet", "--data", log, "--max-iterations",
                   "2", "--out", (dir / "rss.toml").string()}));
      simulate.push_back(PeakRss({"simulate", "--input", log, "--out",
                                  (dir / "rss_sim.csv").string()}));
    }
  }
  auto report = [&](const std::string& name, const std::vector<double>& rss) {
    const double slope = (rss[2] - rss[0]) / (samples[2] - samples[0]);
    const double line = rss[0] + slope * (samples[1] - samples[0]);
    state.counters[name + "_20s_MB"] = rss[0] / 1e6;
    state.counters[name + "_200s_MB"] = rss[2] / 1e6;
    state.counters[name + "_bytes_per_sample"] = slope;
    state.counters[name + "_60s_off_line"] = (rss[1] - line) / rss[1];
  };
  report("identify", identify);
  report("simulate", simulate);
  state.counters["floor_bytes_per_sample"] = 1024;
}
BENCHMARK(BM_PeakRss)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
