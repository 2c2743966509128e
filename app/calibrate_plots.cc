// hsd calibrate's plots stage: tools/plot.py run as a child process on the
// staging folder (stopped on an interrupt), and the pictures it lists.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calibrate.h"
#include "cli_common.h"
#include "interrupt.h"

namespace hsd::app::calibrate {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Exit code of tools/plot.py when matplotlib (or pandas) is missing: the
// pictures are skipped, the run is not failed.
constexpr int kPlotLibraryMissing = 3;

// The interpreter and script of the pictures: HSD_PYTHON and
// HSD_PLOT_SCRIPT override the defaults (Debian's python3 and the source
// tree's tools/plot.py).
std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

}  // namespace

void Calibration::StagePlots() {
  const std::string python = EnvOr("HSD_PYTHON", "/usr/bin/python3");
  const std::string script = EnvOr("HSD_PLOT_SCRIPT", HSD_PLOT_SCRIPT_DEFAULT);
  if (!fs::exists(python)) {
    plots_note_ = "no pictures: " + python +
                  " is missing (install python3 and python3-matplotlib)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  if (!fs::exists(script)) {
    plots_note_ = "no pictures: the plotting script " + script +
                  " is missing (set HSD_PLOT_SCRIPT to tools/plot.py)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  std::string error;
  const pid_t pid = SpawnChild(
      {python, script, "calibrate", folder_->staging().string()}, &error);
  if (pid < 0) {
    throw StageFailure("cannot run " + python + ": " + error, kExitRunFailed);
  }
  const int status = WaitChild(pid);
  if (WIFEXITED(status) && WEXITSTATUS(status) == kPlotLibraryMissing) {
    plots_note_ =
        "no pictures: matplotlib or pandas is missing (install "
        "python3-matplotlib and python3-pandas)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw StageFailure(
        script + " failed (" +
            (WIFEXITED(status)
                 ? "exit code " + std::to_string(WEXITSTATUS(status))
                 : std::string("killed by a signal")) +
            ")",
        kExitRunFailed);
  }
  // The script lists what it drew in plots.json next to the PNGs.
  std::ifstream in(StagedPath("plots.json"));
  json listed = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!listed.is_array()) {
    throw StageFailure(script + " did not list its pictures in plots.json",
                       kExitRunFailed);
  }
  report_["files"]["plots"] = listed;
  for (const auto& f : listed)
    Progress("wrote " + OutPath(f.get<std::string>()));
}

}  // namespace hsd::app::calibrate
