// The subcommands the hsd executable runs itself: those whose code links
// none of the fitting libraries, so that their start-up maps only the
// model's few shared libraries.
#include <algorithm>
#include <array>

#include "commands.h"

namespace hsd::app {

namespace {

constexpr std::array<std::string_view, 5> kLightCommands = {
    "simulate", "params", "tune", "generate", "export"};

}  // namespace

bool IsLightCommand(std::string_view name) {
  return std::find(kLightCommands.begin(), kLightCommands.end(), name) !=
         kLightCommands.end();
}

void RegisterLightCommands(CLI::App& app, Commands* commands) {
  for (const Command& c : {SimulateCommand(), ParamsCommand(), TuneCommand(),
                           GenerateCommand(), ExportCommand()}) {
    c.add(app, commands);
  }
}

}  // namespace hsd::app
