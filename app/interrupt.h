// SIGINT and SIGTERM for every hsd command. The signals are blocked in
// every thread and taken by one handling thread (sigwait), so the cleanup
// runs outside a signal handler: it stops the child processes, removes the
// temporary files of atomic writes in progress (hsd::AbandonAtomicWrites),
// runs the command's own cleanup, prints one line saying what was kept
// ("hsd CMD: interrupted; ...") and exits with 130 (SIGINT) or 143
// (SIGTERM) at once, whatever the solver threads are doing.
#ifndef HSD_APP_INTERRUPT_H_
#define HSD_APP_INTERRUPT_H_

#include <sys/types.h>

#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace hsd::app {

// Exit codes of an interrupted command (128 + the signal's number).
constexpr int kExitSigint = 130;
constexpr int kExitSigterm = 143;

// Blocks SIGINT and SIGTERM and starts the handling thread. Call it first
// in main, before any other thread starts (threads inherit the mask); the
// command's name for the line is argv[1].
void InstallInterruptHandling(int argc, char** argv);

// True once an interrupt is being handled.
bool Interrupted();

// Writes text to stderr in one piece, under the lock the interrupt's line
// takes: lines from the fit's threads never split one another or the
// interrupt's line, and once an interrupt is being handled nothing more is
// written, so its line is the last. Every stderr write of hsd goes here.
void PrintToStderr(std::string_view text);

// Returns at once unless an interrupt is being handled; then never returns
// (the handling thread ends the process). Called where a failure could be
// the interrupt's doing, so that no error line follows the interrupt's.
void WaitIfInterrupted();

// The command's own cleanup on an interrupt, for its scope: fn runs on the
// handling thread after the children are stopped and the temporary files
// removed, and returns what was kept, the end of the one line. One at a
// time.
class OnInterrupt {
 public:
  explicit OnInterrupt(std::function<std::string()> fn);
  ~OnInterrupt();
  OnInterrupt(const OnInterrupt&) = delete;
  OnInterrupt& operator=(const OnInterrupt&) = delete;
};

// Starts args[0] with args (PATH is not searched), its signal mask
// cleared and SIGINT ignored: an interrupt sends it SIGTERM, and SIGKILL
// after 1 s, so a terminal's Ctrl-C reaches it through hsd, also while it
// starts up. Returns the child's pid, or -1 with the reason in *error.
pid_t SpawnChild(const std::vector<std::string>& args, std::string* error);

// Waits for a child of SpawnChild and returns its wait status; an
// interrupt makes it wait for the process to end instead.
int WaitChild(pid_t pid);

}  // namespace hsd::app

#endif  // HSD_APP_INTERRUPT_H_
