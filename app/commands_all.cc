// The full list of subcommands, which hsd-full registers (and which pulls
// every command, with the fitting libraries, into the program).
#include "commands.h"

namespace hsd::app {

void RegisterCommands(CLI::App& app, Commands* commands) {
  const Command calibrate{"calibrate", "", "", AddCalibrateCommand};
  for (const Command& c :
       {SimulateCommand(), ParamsCommand(), VerifyCommand(), TuneCommand(),
        GenerateCommand(), IdentifyCommand(), CompareCommand(), calibrate,
        CheckCommand(), ExportCommand(), BodeCommand(), ProfileCommand()}) {
    c.add(app, commands);
  }
}

}  // namespace hsd::app
