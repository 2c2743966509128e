// Outputs are never half-written: each command is killed with SIGKILL at
// random moments, many times, and every output path must then be absent,
// hold its previous content, or be complete and loadable.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <random>
#include <thread>

#include "hsd/model/log.h"
#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

// Runs hsd with args (already split) and kills it after delay; returns true
// when the kill landed before the process finished by itself.
bool RunAndKill(const std::vector<std::string>& args,
                std::chrono::microseconds delay) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string binary = HSD_BINARY;
    argv.push_back(binary.data());
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    // Silence the child; the test reads files, not streams.
    freopen("/dev/null", "w", stdout);
    freopen("/dev/null", "w", stderr);
    execv(HSD_BINARY, argv.data());
    _exit(127);
  }
  std::this_thread::sleep_for(delay);
  const bool killed = kill(pid, SIGKILL) == 0;
  int status = 0;
  waitpid(pid, &status, 0);
  return killed && WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
}

// A complete simulation CSV: it loads, and it has the last row.
bool CompleteSimulation(const std::string& path, double t_end) {
  LogReadOptions o;
  o.required_channels = {Channel::kT, Channel::kU, Channel::kXp, Channel::kP1,
                         Channel::kP2};
  const Log log = ReadLog(path, o);
  return std::abs(log.get(Channel::kT).back() - t_end) < 1e-9;
}

struct KillCase {
  std::string name;
  std::vector<std::string> args;  // {out} is replaced by the output path
  std::function<bool(const std::string&)> complete;
};

// Wall time of one uninterrupted run [s].
double TimeOneRun(const std::vector<std::string>& args) {
  std::string cmd;
  for (const std::string& a : args) cmd += " '" + a + "'";
  const auto start = std::chrono::steady_clock::now();
  const auto r = testing::RunHsd(cmd);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

void RunKillCase(const KillCase& c, int runs) {
  testing::TempDir dir;
  const std::string out = dir.File("out.csv");
  const std::string previous = "previous content\n";
  std::vector<std::string> timed = c.args;
  for (std::string& a : timed) {
    if (a == "{out}") a = dir.File("timed.csv");
  }
  // Kill anywhere from the start to past the end of a typical run, so that
  // the kills land before, during and after the output is written (the
  // run's length differs between plain and instrumented builds).
  const double run_time = TimeOneRun(timed);
  std::mt19937_64 rng(12345);
  std::uniform_int_distribution<int> delay_us(
      0, static_cast<int>(1.3e6 * run_time));
  int killed = 0, complete = 0, kept = 0;
  for (int r = 0; r < runs; ++r) {
    // Half the runs start with an existing output, half without.
    std::filesystem::remove(out);
    if (r % 2 == 0) testing::WriteFile(out, previous);
    std::vector<std::string> args = c.args;
    for (std::string& a : args) {
      if (a == "{out}") a = out;
    }
    killed += RunAndKill(args, std::chrono::microseconds(delay_us(rng)));
    if (!std::filesystem::exists(out)) {
      EXPECT_NE(r % 2, 0) << "run " << r << " removed the previous output";
      continue;
    }
    const std::string content = testing::ReadFile(out);
    if (content == previous) {
      ++kept;
      continue;
    }
    ASSERT_TRUE(c.complete(out)) << "run " << r << ": a partial output";
    ++complete;
  }
  // The delays must hit both sides of the write for the test to mean
  // anything: some kills land, some runs finish.
  EXPECT_GT(killed, 0);
  EXPECT_GT(complete, 0);
  EXPECT_GT(kept, 0);
}

TEST(Kill, SimulateNeverLeavesAPartialOutput) {
  RunKillCase(
      {"simulate",
       {"simulate", "--signal",
        "multisine:amplitude=1,f_min=0.5,f_max=10,count=10,seed=1",
        "--duration", "20", "--rate", "5000", "--quiet", "--out", "{out}"},
       [](const std::string& p) { return CompleteSimulation(p, 20); }},
      30);
}

}  // namespace
}  // namespace hsd
