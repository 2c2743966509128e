// hsd params: the parameter reference (generated from the one table), a
// template file, and a checker for parameter files.
#include <iostream>

#include "cli_common.h"
#include "commands.h"
#include "hsd/model/param_file.h"

namespace hsd::app {
namespace {

struct ParamsOptions {
  std::string check;      // file to validate
  std::string write;      // file to write the nominal set to
  bool markdown = false;  // print the Markdown reference
};

int RunParams(const ParamsOptions& o) {
  try {
    OutputPlan::Check({{"--check", o.check}}, {{"--write", o.write}});
    if (!o.check.empty()) {
      LoadParameters(o.check, {});
      std::cout << o.check << ": ok\n";
      return kExitOk;
    }
    if (!o.write.empty()) {
      FormatOptions f;
      f.header =
          "hsd parameter file: the nominal set of docs/model.md section 3.";
      SaveParameterFile(o.write, Parameters(), f);
      return kExitOk;
    }
    std::cout << (o.markdown ? ParameterReferenceMarkdown()
                             : ParameterHelpText());
    return kExitOk;
  } catch (const std::exception& e) {
    PrintError("params", e.what());
    return ExitCodeFor(e);
  }
}

void AddParamsCommandOptions(CLI::App* sub, ParamsOptions* o) {
  sub->add_option("--check", o->check,
                  "Validate a parameter file and exit (0 when it is valid)");
  sub->add_option("--write", o->write,
                  "Write the nominal parameter set to this TOML file");
  sub->add_flag("--markdown", o->markdown,
                "Print the reference as a Markdown table");
}

}  // namespace

Command ParamsCommand() {
  return MakeCommand<ParamsOptions>(
      "params", RunParams,
      "List every parameter (key, unit, default, range), check a parameter "
      "file, or write the nominal set as a commented template.",
      ExitCodesHelp("the file could not be written") +
          "\nParameters (TOML key, unit, default, range):\n" +
          ParameterHelpText(),
      AddParamsCommandOptions);
}

}  // namespace hsd::app
