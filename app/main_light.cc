// hsd: the command line. The light commands (IsLightCommand) run here, in
// a program that links none of the fitting libraries; every other command
// line, and the top-level help, version and errors, is run by hsd-full
// beside this executable, which replaces this process (same pid, signals
// and exit code). No physics or numerics live here.
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstring>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "interrupt.h"

namespace {

// hsd-full in the directory of this executable.
std::string FullProgram() {
  char self[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return "hsd-full";
  const std::string path(self, static_cast<std::size_t>(n));
  const std::size_t slash = path.rfind('/');
  return (slash == std::string::npos ? std::string()
                                     : path.substr(0, slash + 1)) +
         "hsd-full";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && hsd::app::IsLightCommand(argv[1])) {
    return hsd::app::Main(argc, argv, hsd::app::RegisterLightCommands);
  }
  const std::string full = FullProgram();
  ::execv(full.c_str(), argv);
  hsd::app::PrintToStderr("hsd: error: cannot run " + full + ": " +
                          std::strerror(errno) + "\n");
  return hsd::app::kExitRunFailed;
}
