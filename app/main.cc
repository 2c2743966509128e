// The hsd command line: parses arguments and files into option structs and
// calls the libraries. No physics or numerics live here.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "cli_common.h"
#include "commands.h"
#include "interrupt.h"

int main(int argc, char** argv) {
  hsd::app::InstallInterruptHandling(argc, argv);
  CLI::App app{
      "hsd: identification and tuning toolkit for hydraulic servo drives.\n"
      "Simulate the valve-cylinder drive, emulate rig logs, identify its\n"
      "friction, leakage and bulk modulus, and tune its controller.\n"
      "All files are SI unless a --column mapping says otherwise."};
  app.set_version_flag("--version", std::string("hsd ") + HSD_VERSION);
  app.require_subcommand(1);
  app.fallthrough(false);

  hsd::app::Commands commands;
  hsd::app::RegisterCommands(app, &commands);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : hsd::app::kExitBadInput;
  }
  return hsd::app::RunSelected(app, commands);
}
