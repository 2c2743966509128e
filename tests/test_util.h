// Helpers shared by the tests: temporary folders, running the hsd binary,
// reading whole files, killing hsd at random moments.
#ifndef HSD_TESTS_TEST_UTIL_H_
#define HSD_TESTS_TEST_UTIL_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace hsd::testing {

// A fresh, empty folder removed when the object goes out of scope.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const {
    return (path_ / name).string();
  }
  // Writes content to the file name in the folder; returns its path.
  std::string Write(const std::string& name, const std::string& content) const;

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs the hsd executable with the given argument string (shell syntax) and
// captures its exit code and both output streams.
// The message of the exception of type E that f throws, or no_throw when
// it throws none.
template <typename E = std::invalid_argument>
std::string ThrownMessage(const std::function<void()>& f,
                          const std::string& no_throw = "(no exception)") {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return no_throw;
}

CommandResult RunHsd(const std::string& args);

// Runs a shell command line (an installed hsd, cmake) the same way.
CommandResult RunShell(const std::string& command);

// Runs hsd with args and checks (with gtest assertions, traced with args)
// that it exits with the given code and exactly err on stderr; returns the
// result for further checks.
CommandResult ExpectHsdError(const std::string& args, const std::string& err,
                             int exit_code = 2);

// path in single quotes, for the shell-syntax argument string of RunHsd.
inline std::string Quote(const std::string& path) { return "'" + path + "'"; }

std::string ReadFile(const std::string& path);
// Every file under dir: its path relative to dir -> its bytes.
std::map<std::string, std::string> FolderSnapshot(const std::string& dir);
void WriteFile(const std::string& path, const std::string& content);

// One output path of a command under a kill test, with the check of a
// complete file: complete(path, &why) returns true when the file at path is
// complete and loadable, else false with the reason in *why.
struct KillOutput {
  std::string path;
  std::function<bool(const std::string& path, std::string* why)> complete;
};

// What the kills of KillRepeatedly did, per output path.
struct KillTally {
  int runs = 0;
  int killed = 0;  // runs the SIGKILL ended (the others had finished)
  std::vector<int> absent, kept, complete;  // per output, in order
};

// Outputs are never half-written: runs `hsd args...` (args already split,
// without the binary) `runs` times and checks (with gtest assertions) that
// every output path is then absent (only if it was absent before), holds its
// previous bytes, or is complete. First it runs the command once to the end,
// to time it and to check the validators: each must accept that complete
// output and reject it cut in half and without its last line. Every fifth
// run is left to finish (it re-times the command: the kill delays scale
// with the mean of those wall times); the others are killed with SIGKILL
// after a random delay, uniform over [0, 1.3 x the run time] in two rounds
// of three and within 10 % of the run's end (when the outputs are written)
// in the third. Rounds seed the outputs with previous content in turn:
// none, all, only the first.
KillTally KillRepeatedly(const std::vector<std::string>& args,
                         const std::vector<KillOutput>& outputs, int runs,
                         std::uint64_t seed = 12345);

// Starts hsd with args (output streams to /dev/null), kills it with
// SIGKILL after delay [s] unless it finishes first, and reaps it. Returns
// true when the kill ended it; else *exit_code is its exit code and
// *duration its wall time [s].
bool RunAndKill(const std::vector<std::string>& args, double delay,
                int* exit_code, double* duration);

// A running hsd (stdout to /dev/null, stderr kept, in a process group of
// its own: kill(-pid(), sig) signals it and its children), for the tests
// that signal it at a given moment; killed with SIGKILL and reaped at the end
// of its scope if still running.
class HsdProcess {
 public:
  explicit HsdProcess(const std::vector<std::string>& args);
  ~HsdProcess();
  HsdProcess(const HsdProcess&) = delete;
  HsdProcess& operator=(const HsdProcess&) = delete;
  int pid() const { return pid_; }
  // Waits until its stderr holds text: false after timeout [s] or when it
  // ended first.
  bool WaitForStderr(const std::string& text, double timeout);
  void Signal(int sig);
  // Waits up to timeout [s] for its end: the exit code, 128 + the signal's
  // number when a signal ended it, -1 when it still runs.
  int Wait(double timeout);
  std::string err() const;

 private:
  TempDir dir_;
  int pid_ = -1;
  int status_ = 0;  // the wait status once reaped
  bool reaped_ = false;
};

// Sets (or, with no value, unsets) an environment variable for its scope;
// the hsd processes started meanwhile inherit it.
class ScopedEnv {
 public:
  explicit ScopedEnv(const char* name, const char* value = nullptr);
  ScopedEnv(const char* name, const std::string& value)
      : ScopedEnv(name, value.c_str()) {}
  ~ScopedEnv();
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

// Whether /usr/bin/python3 has matplotlib and pandas, which hsd
// calibrate's pictures need.
bool HavePlotting();

// Path of a file in the source tree, e.g. SourcePath("datasets/nominal.toml").
std::string SourcePath(const std::string& relative);

}  // namespace hsd::testing

#endif  // HSD_TESTS_TEST_UTIL_H_
