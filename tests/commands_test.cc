// MakeCommand, the one registration routine of the subcommands: the
// subcommand gets the descriptor's name, description and footer, the flags
// its options function adds land in the Options its run function gets, and
// the run's return value is the command's exit code.
#include "commands.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cli_common.h"

namespace hsd::app {
namespace {

struct EchoOptions {
  ParamsCli params;
  int count = 3;
};

TEST(MakeCommand, RegistersTheDescriptorAndRunsOnTheParsedOptions) {
  std::vector<EchoOptions> runs;
  const Command echo = MakeCommand<EchoOptions>(
      "echo",
      [&runs](const EchoOptions& o) {
        runs.push_back(o);
        return 7;
      },
      "Echo the options.", "\nExit codes: 7 always.\n",
      [](CLI::App* sub, EchoOptions* o) {
        AddParamsOptions(sub, &o->params, "Parameter file");
        AddDefaultedOption(sub, "--count", &o->count, "How many");
      });
  EXPECT_EQ(echo.name, "echo");
  EXPECT_EQ(echo.description, "Echo the options.");

  CLI::App app{"test"};
  Commands commands;
  echo.add(app, &commands);
  ASSERT_EQ(commands.entries.size(), 1u);
  const CLI::App* sub = commands.entries[0].first;
  EXPECT_EQ(sub->get_name(), "echo");
  EXPECT_EQ(sub->get_description(), "Echo the options.");
  EXPECT_EQ(sub->get_footer(), "\nExit codes: 7 always.\n");
  EXPECT_NE(sub->help().find("Echo the options."), std::string::npos);

  const char* argv[] = {"hsd",   "echo",        "--params", "a.toml",
                        "--set", "load.mass=2", "--set",    "load.force=1"};
  app.parse(static_cast<int>(std::size(argv)), argv);
  EXPECT_EQ(commands.entries[0].second(), 7);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].params.file, "a.toml");
  EXPECT_EQ(runs[0].params.overrides,
            (std::vector<std::string>{"load.mass=2", "load.force=1"}));
  EXPECT_EQ(runs[0].count, 3);
}

TEST(ParamsCli, LoadsTheNominalSetWithTheOverrides) {
  ParamsCli p;
  p.overrides = {"load.mass=42"};
  EXPECT_EQ(LoadParameters(p)[Param::kLoadMass], 42);
  p.overrides = {"load.mass=-1"};
  EXPECT_THROW(LoadParameters(p), std::invalid_argument);
}

}  // namespace
}  // namespace hsd::app
