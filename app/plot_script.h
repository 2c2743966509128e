// The pictures of single commands (hsd bode --plot, hsd profile --plot):
// the plotting script (calibrate::PlotScript, tools/plot.py) run as a
// child process with one of its subcommands, stopped on an interrupt.
#ifndef HSD_APP_PLOT_SCRIPT_H_
#define HSD_APP_PLOT_SCRIPT_H_

#include <string>
#include <vector>

namespace hsd::app {

// Runs `PlotPython() PlotScript() kind args...` and waits for it; throws
// std::runtime_error "cannot run PYTHON: why" when it cannot start and
// "SCRIPT KIND failed (exit code N)" (or "killed by a signal") when it
// does not draw (the script says why on stderr).
void RunPlotScript(const std::string& kind,
                   const std::vector<std::string>& args);

}  // namespace hsd::app

#endif  // HSD_APP_PLOT_SCRIPT_H_
