// Registration of the subcommands and their option structs.
#ifndef HSD_APP_COMMANDS_H_
#define HSD_APP_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace hsd::app {

// One entry per subcommand: the CLI11 subcommand and the function that runs
// it after parsing (returning the exit code).
struct Commands {
  std::vector<std::pair<CLI::App*, std::function<int()>>> entries;
};

void RegisterCommands(CLI::App& app, Commands* commands);

// Adds the subcommand name with its description and a fresh Options, which
// run gets after parsing; returns the subcommand and the Options for the
// command's option flags.
template <typename Options>
std::pair<CLI::App*, Options*> AddCommand(
    CLI::App& app, Commands* commands, const std::string& name,
    std::function<int(const Options&)> run, const std::string& description) {
  auto options = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(name, description);
  commands->entries.emplace_back(
      sub, [options, run = std::move(run)] { return run(*options); });
  return {sub, options.get()};
}

// Parses argv into app and runs the selected subcommand; returns the exit
// code. Parse errors are printed in the tool's style, "hsd <command>:
// error: ...", with a "did you mean" for an unknown subcommand or option
// (exit code 2); an exception a command lets through is printed the same
// way and mapped by ExitCodeFor.
int ParseAndRun(CLI::App& app, const Commands& commands, int argc, char** argv);

// Each subcommand file defines one of these.
void AddSimulateCommand(CLI::App& app, Commands* commands);
void AddParamsCommand(CLI::App& app, Commands* commands);
void AddVerifyCommand(CLI::App& app, Commands* commands);
void AddTuneCommand(CLI::App& app, Commands* commands);
void AddGenerateCommand(CLI::App& app, Commands* commands);
void AddIdentifyCommand(CLI::App& app, Commands* commands);
void AddCompareCommand(CLI::App& app, Commands* commands);
void AddCalibrateCommand(CLI::App& app, Commands* commands);
void AddCheckCommand(CLI::App& app, Commands* commands);
void AddExportCommand(CLI::App& app, Commands* commands);
void AddBodeCommand(CLI::App& app, Commands* commands);
void AddProfileCommand(CLI::App& app, Commands* commands);

}  // namespace hsd::app

#endif  // HSD_APP_COMMANDS_H_
