#include "test_util.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace hsd::testing {

TempDir::TempDir() {
  std::string tmpl =
      (std::filesystem::temp_directory_path() / "hsd_test_XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    throw std::runtime_error("cannot create a temporary folder");
  }
  path_ = tmpl;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::Write(const std::string& name,
                           const std::string& content) const {
  const std::string path = File(name);
  WriteFile(path, content);
  return path;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::map<std::string, std::string> FolderSnapshot(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) {
      files[std::filesystem::relative(e.path(), dir).string()] =
          ReadFile(e.path().string());
    }
  }
  return files;
}

void WriteFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out << content;
}

ScopedEnv::ScopedEnv(const char* name, const char* value) : name_(name) {
  const char* old = getenv(name);
  had_ = old != nullptr;
  if (had_) old_ = old;
  if (value != nullptr) {
    setenv(name, value, 1);
  } else {
    unsetenv(name);
  }
}

ScopedEnv::~ScopedEnv() {
  if (had_) {
    setenv(name_, old_.c_str(), 1);
  } else {
    unsetenv(name_);
  }
}

bool HavePlotting() {
  return std::system(
             "/usr/bin/python3 -c 'import matplotlib, pandas' "
             ">/dev/null 2>&1") == 0;
}

std::string SourcePath(const std::string& relative) {
  return std::string(HSD_SOURCE_DIR) + "/" + relative;
}

CommandResult RunHsd(const std::string& args) {
  return RunShell(std::string("'") + HSD_BINARY + "' " + args);
}

CommandResult RunShell(const std::string& command) {
  TempDir dir;
  const std::string out_path = dir.File("stdout");
  const std::string err_path = dir.File("stderr");
  const std::string cmd = command + " >'" + out_path + "' 2>'" + err_path + "'";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFile(out_path);
  r.err = ReadFile(err_path);
  return r;
}

CommandResult ExpectHsdError(const std::string& args, const std::string& err,
                             int exit_code) {
  SCOPED_TRACE("hsd " + args);
  CommandResult r = RunHsd(args);
  EXPECT_EQ(r.exit_code, exit_code);
  EXPECT_EQ(r.err, err);
  return r;
}

bool RunAndKill(const std::vector<std::string>& args, double delay,
                int* exit_code, double* duration) {
  // Everything the child needs is built before fork: only async-signal-safe
  // calls between fork and exec.
  std::vector<std::string> copy = args;
  std::string binary = HSD_BINARY;
  std::vector<char*> argv = {binary.data()};
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int null = open("/dev/null", O_WRONLY);
    if (null >= 0) {
      dup2(null, STDOUT_FILENO);
      dup2(null, STDERR_FILENO);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (pid < 0) throw std::runtime_error("fork failed");
  const auto start = std::chrono::steady_clock::now();
  const auto deadline =
      start + std::chrono::microseconds(static_cast<long>(delay * 1e6));
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(
        deadline - now, std::chrono::microseconds(200)));
  }
  *duration =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
}

namespace {

std::string Quoted(const std::vector<std::string>& args) {
  std::string cmd;
  for (const std::string& a : args) cmd += " '" + a + "'";
  return cmd;
}

}  // namespace

KillTally KillRepeatedly(const std::vector<std::string>& args,
                         const std::vector<KillOutput>& outputs, int runs,
                         std::uint64_t seed) {
  KillTally tally;
  const std::size_t n = outputs.size();
  tally.absent.assign(n, 0);
  tally.kept.assign(n, 0);
  tally.complete.assign(n, 0);
  for (const KillOutput& o : outputs) std::filesystem::remove(o.path);

  // One uninterrupted run: its wall time, and outputs the validators must
  // accept whole and reject cut short (else the test could not fail).
  const auto start = std::chrono::steady_clock::now();
  const CommandResult r = RunHsd(Quoted(args));
  const double run_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const KillOutput& o : outputs) {
    std::string why;
    const std::string whole = ReadFile(o.path);
    EXPECT_TRUE(o.complete(o.path, &why)) << o.path << ": " << why;
    const std::string cut = o.path + ".cut";
    const std::size_t last_line =
        whole.rfind('\n', whole.empty() ? 0 : whole.size() - 2);
    for (const std::size_t size :
         {whole.size() / 2,
          last_line == std::string::npos ? 0 : last_line + 1}) {
      WriteFile(cut, whole.substr(0, size));
      EXPECT_FALSE(o.complete(cut, &why))
          << o.path << ": the validator accepts the output cut to " << size
          << " of " << whole.size() << " bytes";
    }
    std::filesystem::remove(cut);
  }

  // The run time is re-estimated as the mean wall time of the runs left to
  // finish (the first, then every fifth): on a loaded machine one run alone
  // can be far off, and the runs that beat their kill are the fast ones.
  double time_sum = run_time;
  int timed_runs = 1;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < runs; ++k) {
    const double mean_time = time_sum / timed_runs;
    std::vector<std::string> previous(n);
    for (std::size_t i = 0; i < n; ++i) {
      std::filesystem::remove(outputs[i].path);
      if (k % 3 == 1 || (k % 3 == 2 && i == 0)) {
        previous[i] = "previous content of " + outputs[i].path + "\n";
        WriteFile(outputs[i].path, previous[i]);
      }
    }
    const bool timed = k % 5 == 4;
    const double delay = timed ? 60 + 100 * mean_time
                               : mean_time * (k % 3 == 2 ? 0.9 + 0.2 * unit(rng)
                                                         : 1.3 * unit(rng));
    int exit_code = 0;
    double duration = 0;
    const bool killed = RunAndKill(args, delay, &exit_code, &duration);
    EXPECT_FALSE(timed && killed)
        << "run " << k << " took over " << delay << " s";
    if (!killed) {
      EXPECT_EQ(exit_code, 0) << "run " << k << " finished but failed";
    }
    if (timed) {
      time_sum += duration;
      ++timed_runs;
    }
    tally.killed += killed;
    ++tally.runs;
    for (std::size_t i = 0; i < n; ++i) {
      const std::string& path = outputs[i].path;
      if (!std::filesystem::exists(path)) {
        EXPECT_TRUE(previous[i].empty())
            << "run " << k << " removed the previous " << path;
        EXPECT_TRUE(killed) << "run " << k << " finished without " << path;
        ++tally.absent[i];
        continue;
      }
      if (!previous[i].empty() && ReadFile(path) == previous[i]) {
        EXPECT_TRUE(killed)
            << "run " << k << " finished without writing " << path;
        ++tally.kept[i];
        continue;
      }
      std::string why;
      EXPECT_TRUE(outputs[i].complete(path, &why))
          << "run " << k << " (killed at " << delay << " s of " << mean_time
          << " s): a partial " << path << ": " << why;
      ++tally.complete[i];
    }
  }
  return tally;
}

HsdProcess::HsdProcess(const std::vector<std::string>& args) {
  std::vector<std::string> copy = args;
  std::string binary = HSD_BINARY;
  const std::string err_path = dir_.File("stderr");
  std::vector<char*> argv = {binary.data()};
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    // A process group of its own, as a shell's job: the test can signal
    // hsd and its children together, as Ctrl-C in a terminal does.
    setpgid(0, 0);
    const int null = open("/dev/null", O_WRONLY);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (null >= 0) dup2(null, STDOUT_FILENO);
    if (err >= 0) dup2(err, STDERR_FILENO);
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (pid < 0) throw std::runtime_error("fork failed");
  pid_ = pid;
}

HsdProcess::~HsdProcess() {
  kill(-pid_, SIGKILL);  // and whatever it started
  if (!reaped_) waitpid(pid_, nullptr, 0);
}

std::string HsdProcess::err() const { return ReadFile(dir_.File("stderr")); }

bool HsdProcess::WaitForStderr(const std::string& text, double timeout) {
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::microseconds(static_cast<long>(timeout * 1e6));
  while (std::chrono::steady_clock::now() < end) {
    if (err().find(text) != std::string::npos) return true;
    if (reaped_ || waitpid(pid_, &status_, WNOHANG) != 0) {
      reaped_ = true;
      return err().find(text) != std::string::npos;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

void HsdProcess::Signal(int sig) {
  if (!reaped_) kill(pid_, sig);
}

int HsdProcess::Wait(double timeout) {
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::microseconds(static_cast<long>(timeout * 1e6));
  while (!reaped_ && waitpid(pid_, &status_, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() >= end) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  reaped_ = true;
  if (WIFSIGNALED(status_)) return 128 + WTERMSIG(status_);
  return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
}

}  // namespace hsd::testing
