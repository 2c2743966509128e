// Registration of the subcommands and their option structs.
#ifndef HSD_APP_COMMANDS_H_
#define HSD_APP_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace hsd::app {

// One entry per subcommand: the CLI11 subcommand and the function that runs
// it after parsing (returning the exit code).
struct Commands {
  std::vector<std::pair<CLI::App*, std::function<int()>>> entries;
};

// Adds every subcommand to app, in the order "hsd --help" lists them
// (commands_all.cc).
void RegisterCommands(CLI::App& app, Commands* commands);

// The commands that need neither the fitting libraries (Ceres and what it
// loads) nor anything else the others link: the hsd executable runs these
// itself and hands every other command line to hsd-full, whose start-up
// maps those libraries (commands_light.cc).
bool IsLightCommand(std::string_view name);
// Adds the light commands to app, in RegisterCommands' order.
void RegisterLightCommands(CLI::App& app, Commands* commands);

// The whole of main: the interrupt handling, the top-level app with the
// subcommands register_commands adds, then ParseAndRun.
int Main(int argc, char** argv,
         void (*register_commands)(CLI::App& app, Commands* commands));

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

// What a subcommand file declares of its command: the name, the help text
// of "hsd NAME --help" around the option list, and how it registers.
struct Command {
  std::string name;
  std::string description;  // under the usage line; "": add writes its own
  std::string footer;       // after the options: exit codes, lists, examples
  // Creates the subcommand in app and its entry in commands.
  std::function<void(CLI::App& app, Commands* commands)> add;
};

// The Command of an options struct: add_options registers its flags on a
// fresh Options, run runs the command on it after parsing.
template <typename Options>
Command MakeCommand(
    std::string name,
    std::type_identity_t<std::function<int(const Options&)>> run,
    std::string description, std::string footer,
    std::type_identity_t<std::function<void(CLI::App*, Options*)>>
        add_options) {
  Command c{std::move(name), std::move(description), std::move(footer), {}};
  c.add = [name = c.name, description = c.description, footer = c.footer,
           run = std::move(run), add_options = std::move(add_options)](
              CLI::App& app, Commands* commands) {
    const auto [sub, o] =
        AddCommand<Options>(app, commands, name, run, description);
    add_options(sub, o);
    sub->footer(footer);
  };
  return c;
}

// Parses argv into app and runs the selected subcommand; returns the exit
// code. Parse errors are printed in the tool's style, "hsd <command>:
// error: ...", with a "did you mean" for an unknown subcommand or option
// (exit code 2); an exception a command lets through is printed the same
// way and mapped by ExitCodeFor.
int ParseAndRun(CLI::App& app, const Commands& commands, int argc, char** argv);

// Each subcommand file defines one of these.
Command SimulateCommand();
Command ParamsCommand();
Command VerifyCommand();
Command TuneCommand();
Command GenerateCommand();
Command IdentifyCommand();
Command CompareCommand();
Command CheckCommand();
Command ExportCommand();
Command BodeCommand();
Command ProfileCommand();
// hsd calibrate adds its subcommand with AddCommand itself.
void AddCalibrateCommand(CLI::App& app, Commands* commands);

}  // namespace hsd::app

#endif  // HSD_APP_COMMANDS_H_
