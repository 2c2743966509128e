// hsd export: a parameter file (with its calibration) and a gains file as
// flat JSON, CSV, a MATLAB script or a MAT-file
// (hsd/controller/export.h).
#include <iostream>

#include "cli_common.h"
#include "commands.h"
#include "hsd/controller/controller.h"
#include "hsd/controller/export.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "export";

struct ExportCliOptions {
  std::string params;
  std::string gains;
  std::string controller = std::string(LinearizingFamily().name);
  std::string report;
  std::string format = "json";
  std::string out;
};

int RunExport(const ExportCliOptions& c) {
  std::string text;
  RunStage(kCmd, kExitBadInput, [&] {
    OutputPlan plan;
    plan.Input("--params", c.params);
    plan.Input("--gains", c.gains);
    plan.Input("--report", c.report);
    plan.Output("--out", c.out);
    plan.Check();
    if (c.format == "mat" && c.out.empty()) {
      throw InputError("--format mat writes a binary file: give --out");
    }
    text = FormatExport(
        ReadExportTable(c.params, c.gains, c.controller, c.report), c.format);
  });
  if (c.out.empty()) {
    std::cout << text;
    return kExitOk;
  }
  WriteOutput(kCmd, c.out, text);
  return kExitOk;
}

}  // namespace

Command ExportCommand() {
  return MakeCommand<ExportCliOptions>(
      kCmd, RunExport,
      "Write a parameter file (its fitted values' std from the "
      "[identification] table, with --report the correlation and "
      "covariance) and a gains file flat, for tools without a TOML reader: "
      "json (json.load, MATLAB jsondecode), csv (pandas.read_csv; one row "
      "per key), m (a MATLAB script building the struct hsd) or mat (a "
      "MATLAB Level 5 MAT-file holding that struct: load, "
      "scipy.io.loadmat).",
      ExitCodesHelp("the output could not be written"),
      [](CLI::App* sub, ExportCliOptions* o) {
        AddInputFileOption(sub, "--params", &o->params, "Parameter file (TOML)")
            ->required();
        AddInputFileOption(sub, "--gains", &o->gains, "Gains file (TOML)");
        sub->add_option(
               "--controller", o->controller,
               "Controller family of --gains: " + ControllerFamilyNames())
            ->capture_default_str();
        AddInputFileOption(
            sub, "--report", &o->report,
            "identify's report.json of --params, for the "
            "correlation and covariance of the fitted parameters");
        sub->add_option("--format", o->format, "json, csv, m or mat")
            ->capture_default_str()
            ->check(CLI::IsMember({"json", "csv", "m", "mat"}));
        sub->add_option("--out", o->out,
                        "Output file; default: standard output");
      });
}

}  // namespace hsd::app
