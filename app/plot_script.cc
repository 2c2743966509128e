// RunPlotScript: the plotting script of hsd bode and hsd profile --plot.
#include "plot_script.h"

#include <sys/wait.h>

#include <stdexcept>

#include "calibrate.h"
#include "interrupt.h"

namespace hsd::app {

void RunPlotScript(const std::string& kind,
                   const std::vector<std::string>& args) {
  const std::string python = calibrate::PlotPython();
  const std::string script = calibrate::PlotScript();
  std::vector<std::string> argv = {python, script, kind};
  argv.insert(argv.end(), args.begin(), args.end());
  std::string error;
  const pid_t pid = SpawnChild(argv, &error);
  if (pid < 0) throw std::runtime_error("cannot run " + python + ": " + error);
  const int status = WaitChild(pid);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(
        script + " " + kind + " failed (" +
        (WIFEXITED(status) ? "exit code " + std::to_string(WEXITSTATUS(status))
                           : std::string("killed by a signal")) +
        ")");
  }
}

}  // namespace hsd::app
