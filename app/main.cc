// hsd-full: the hsd command line with every subcommand, fitting ones
// included; the hsd executable (main_light.cc) hands it the command lines
// it does not run itself. No physics or numerics live here.
#include "commands.h"

int main(int argc, char** argv) {
  return hsd::app::Main(argc, argv, hsd::app::RegisterCommands);
}
