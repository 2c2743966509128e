// The SIGINT/SIGTERM handling thread of the hsd command line; see
// interrupt.h.
#include "interrupt.h"

#include <signal.h>
#include <spawn.h>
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

[[noreturn]] void WaitForTheEnd() {
  for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
}

// Sends the children sig, and SIGKILL to those still running after 1 s.
// The main thread may reap a child first (its WaitChild then waits for the
// end): ECHILD counts as gone.
void StopChildren(int sig, std::vector<pid_t> children) {
  for (const pid_t pid : children) ::kill(pid, sig);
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
  StopChildren(sig, children);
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
    const char* p = line.data();
    std::size_t left = line.size();
    while (left > 0) {
      const ssize_t n = ::write(STDERR_FILENO, p, left);
      if (n <= 0 && errno != EINTR) break;
      if (n > 0) {
        p += n;
        left -= static_cast<std::size_t>(n);
      }
    }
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
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The child must not inherit the blocked mask: it handles its own
  // interrupts.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  const sigset_t defaults = InterruptSignals();
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr,
                           POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  State& s = TheState();
  pid_t pid = -1;
  int rc = 0;
  {
    // Under the lock: an interrupt stops every child it can see, so the
    // child is listed before the handling thread can look.
    std::lock_guard<std::mutex> lock(s.mutex);
    if (!g_interrupted) {
      rc = posix_spawn(&pid, argv[0], nullptr, &attr, argv.data(), environ);
      if (rc == 0) s.children.push_back(pid);
    }
  }
  posix_spawnattr_destroy(&attr);
  WaitIfInterrupted();
  if (rc != 0) {
    *error = std::strerror(rc);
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
