// The SIGINT/SIGTERM handling thread of the hsd command line; see
// interrupt.h.
#include "interrupt.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "hsd/model/atomic_file.h"

extern char** environ;

namespace hsd::app {
namespace {

using std::chrono::steady_clock;

// Allocated once and never freed: the handling thread may use it while the
// main thread runs the static destructors on its way out.
struct State {
  std::mutex mutex;  // guards everything below
  std::string command;
  std::vector<pid_t> children;
  std::function<std::string()> cleanup;
};
State& TheState() {
  static State* state = new State;
  return *state;
}
std::atomic<bool> g_interrupted{false};
// Guards stderr; the handling thread takes it and never lets go.
std::mutex g_stderr_mutex;

void WriteAll(int fd, std::string_view text) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

[[noreturn]] void WaitForTheEnd() {
  for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
}

// Sends the children SIGTERM (they ignore SIGINT), and SIGKILL to those
// still running after 1 s. The main thread may reap a child first (its
// WaitChild then waits for the end): ECHILD counts as gone.
void StopChildren(std::vector<pid_t> children) {
  for (const pid_t pid : children) ::kill(pid, SIGTERM);
  for (bool last : {false, true}) {
    const auto deadline = steady_clock::now() + std::chrono::seconds(1);
    while (!children.empty() && steady_clock::now() < deadline) {
      std::erase_if(children, [](pid_t pid) {
        const pid_t r = ::waitpid(pid, nullptr, WNOHANG);
        return r == pid || (r < 0 && errno == ECHILD);
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (last || children.empty()) break;
    for (const pid_t pid : children) ::kill(pid, SIGKILL);
  }
}

// What was kept when the command has no cleanup of its own: the outputs
// whose temporary files were removed are as they were.
std::string KeptFiles(const std::vector<std::string>& targets) {
  if (targets.empty()) {
    return "no file was being written (the files written before are "
           "complete)";
  }
  std::string list;
  for (const std::string& t : targets) {
    list += (list.empty() ? "'" : ", '") + t + "'";
  }
  return list + (targets.size() == 1 ? " is" : " are") +
         " as before the run (the temporary file removed)";
}

[[noreturn]] void Handle(int sig) {
  g_interrupted = true;
  State& s = TheState();
  std::vector<pid_t> children;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    children = s.children;
  }
  StopChildren(children);
  const std::vector<std::string> targets = AbandonAtomicWrites();
  std::string line;
  {
    // Held to the end: the scope of an OnInterrupt cannot close while its
    // cleanup runs.
    std::lock_guard<std::mutex> lock(s.mutex);
    std::string kept;
    if (s.cleanup) {
      try {
        kept = s.cleanup();
      } catch (const std::exception& e) {
        kept = std::string("cleanup failed: ") + e.what();
      }
    } else {
      kept = KeptFiles(targets);
    }
    line = "hsd" + (s.command.empty() ? "" : " " + s.command) +
           ": interrupted; " + kept + "\n";
    g_stderr_mutex.lock();
    WriteAll(STDERR_FILENO, line);
    ::_exit(sig == SIGINT ? kExitSigint : kExitSigterm);
  }
}

sigset_t InterruptSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

void InstallInterruptHandling(int argc, char** argv) {
  if (argc > 1 && argv[1][0] != '-') TheState().command = argv[1];
  const sigset_t set = InterruptSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread([set] {
    int sig = 0;
    while (sigwait(&set, &sig) != 0) {
    }
    Handle(sig);
  }).detach();
}

bool Interrupted() { return g_interrupted; }

void PrintToStderr(std::string_view text) {
  std::lock_guard<std::mutex> lock(g_stderr_mutex);
  if (!g_interrupted) WriteAll(STDERR_FILENO, text);
}

void WaitIfInterrupted() {
  if (g_interrupted) WaitForTheEnd();
}

OnInterrupt::OnInterrupt(std::function<std::string()> fn) {
  State& s = TheState();
  std::lock_guard<std::mutex> lock(s.mutex);
  s.cleanup = std::move(fn);
}

OnInterrupt::~OnInterrupt() {
  State& s = TheState();
  std::lock_guard<std::mutex> lock(s.mutex);
  s.cleanup = nullptr;
}

pid_t SpawnChild(const std::vector<std::string>& args, std::string* error) {
  // Everything the child needs is built before fork: only async-signal-safe
  // calls between fork and exec.
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  int report[2];  // the child's exec errno; closed by a successful exec
  if (::pipe2(report, O_CLOEXEC) != 0) {
    *error = std::strerror(errno);
    return -1;
  }
  State& s = TheState();
  pid_t pid = -1;
  int err = 0;
  {
    // Under the lock: an interrupt stops every child it can see, so the
    // child is listed before the handling thread can look.
    std::lock_guard<std::mutex> lock(s.mutex);
    if (!g_interrupted) {
      pid = ::fork();
      if (pid == 0) {
        // SIGINT ignored: a terminal's Ctrl-C reaches the child through
        // this process (as SIGTERM), also while its interpreter starts.
        struct sigaction ignore {};
        ignore.sa_handler = SIG_IGN;
        ::sigaction(SIGINT, &ignore, nullptr);
        sigset_t none;
        sigemptyset(&none);
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        ::execve(argv[0], argv.data(), environ);
        const int e = errno;
        [[maybe_unused]] const ssize_t n = ::write(report[1], &e, sizeof e);
        ::_exit(127);
      }
      if (pid < 0) err = errno;
      if (pid > 0) s.children.push_back(pid);
    }
  }
  ::close(report[1]);
  if (pid > 0) {
    int e = 0;
    ssize_t n;
    while ((n = ::read(report[0], &e, sizeof e)) < 0 && errno == EINTR) {
    }
    if (n == static_cast<ssize_t>(sizeof e)) {
      ::waitpid(pid, nullptr, 0);
      std::lock_guard<std::mutex> lock(s.mutex);
      std::erase(s.children, pid);
      pid = -1;
      err = e;
    }
  }
  ::close(report[0]);
  WaitIfInterrupted();
  if (pid < 0) {
    *error = std::strerror(err);
    return -1;
  }
  return pid;
}

int WaitChild(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno == EINTR) continue;
    const int err = errno;
    WaitIfInterrupted();
    throw std::runtime_error(std::string("waiting for a child process: ") +
                             std::strerror(err));
  }
  {
    State& s = TheState();
    std::lock_guard<std::mutex> lock(s.mutex);
    std::erase(s.children, pid);
  }
  WaitIfInterrupted();
  return status;
}

}  // namespace hsd::app
