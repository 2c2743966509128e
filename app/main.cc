// The hsd command line: parses arguments and files into option structs and
// calls the libraries. No physics or numerics live here.
#include <CLI/CLI.hpp>
#include <string>

#include "commands.h"
#include "interrupt.h"

int main(int argc, char** argv) {
  hsd::app::InstallInterruptHandling(argc, argv);
  CLI::App app{
      "hsd: identification and tuning toolkit for hydraulic servo drives.\n"
      "Simulate the valve-cylinder drive, emulate rig logs, identify its\n"
      "friction, leakage and bulk modulus, and tune its controller.\n"
      "All files are SI unless a --column mapping says otherwise.\n"
      "Exit codes of every command: 0 ok, 1 the run failed, 2 bad input;\n"
      "3 is reserved for a calibration verdict \"not to be used\"."};
  app.set_version_flag("--version", std::string("hsd ") + HSD_VERSION);
  app.require_subcommand(1);
  app.fallthrough(false);

  hsd::app::Commands commands;
  hsd::app::RegisterCommands(app, &commands);
  return hsd::app::ParseAndRun(app, commands, argc, argv);
}
