#include "commands.h"

#include "cli_common.h"

namespace hsd::app {

void RegisterCommands(CLI::App& app, Commands* commands) {
  AddSimulateCommand(app, commands);
  AddParamsCommand(app, commands);
  AddVerifyCommand(app, commands);
  AddTuneCommand(app, commands);
  AddGenerateCommand(app, commands);
  AddIdentifyCommand(app, commands);
  AddCompareCommand(app, commands);
  AddCalibrateCommand(app, commands);
}

int RunSelected(const CLI::App& /*app*/, const Commands& commands) {
  for (const auto& [sub, run] : commands.entries) {
    if (sub->parsed()) return run();
  }
  return kExitBadInput;
}

}  // namespace hsd::app
