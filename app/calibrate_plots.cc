// hsd calibrate's plots stage: the plotting script (tools/plot.py, installed
// as <prefix>/share/hsd/plot.py) run as a child process on the staging
// folder (stopped on an interrupt), and the pictures it lists.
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

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

// "A", "A nor B", "A, B nor C": the places looked in.
std::string Neither(const std::vector<std::string>& paths) {
  std::string s;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    s += (i == 0 ? "" : i + 1 == paths.size() ? " nor " : ", ") + paths[i];
  }
  return s;
}

}  // namespace

std::string PlotPython() { return EnvOr("HSD_PYTHON", "/usr/bin/python3"); }

std::vector<std::string> PlotScriptCandidates() {
  const std::string set = EnvOr("HSD_PLOT_SCRIPT", "");
  if (!set.empty()) return {set};
  std::vector<std::string> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(
        (exe.parent_path() / HSD_PLOT_SCRIPT_FROM_BINDIR).lexically_normal());
  }
  candidates.push_back(HSD_PLOT_SCRIPT_SOURCE);
  return candidates;
}

std::string PlotScript() {
  const std::vector<std::string> candidates = PlotScriptCandidates();
  for (const std::string& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c;
  }
  return candidates.front();
}

void Calibration::StagePlots() {
  const std::string python = PlotPython();
  const std::string script = PlotScript();
  if (!fs::exists(python)) {
    plots_note_ = "no pictures: " + python +
                  " is missing (install python3 and python3-matplotlib)";
    PrintWarning(kCmd, plots_note_);
    return;
  }
  if (!fs::exists(script)) {
    const std::vector<std::string> looked = PlotScriptCandidates();
    plots_note_ =
        !EnvOr("HSD_PLOT_SCRIPT", "").empty()
            ? "no pictures: the plotting script " + script +
                  " (HSD_PLOT_SCRIPT) is missing"
            : "no pictures: the plotting script is missing: neither " +
                  Neither(looked) +
                  " exists (install hsd with cmake --install, or set "
                  "HSD_PLOT_SCRIPT to a copy of tools/plot.py)";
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
