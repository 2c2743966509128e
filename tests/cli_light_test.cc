// The hsd executable and hsd-full (app/main_light.cc): hsd links none of
// the fitting libraries, runs its light commands itself and hands every
// other command line to hsd-full with the same output and exit code.
#include <gtest/gtest.h>

#include <string>

#include "test_util.h"

namespace hsd::testing {
namespace {

const std::string kHsd = HSD_BINARY;
const std::string kFull = kHsd.substr(0, kHsd.rfind('/') + 1) + "hsd-full";

TEST(CliLight, LinksNoneOfTheFittingLibraries) {
  const CommandResult dynamic = RunShell("objdump -p " + Quote(kHsd));
  if (dynamic.exit_code != 0) GTEST_SKIP() << "no objdump";
  EXPECT_NE(dynamic.out.find("NEEDED"), std::string::npos);
  for (const char* lib : {"libglog", "libcholmod", "liblapack", "libceres",
                          "libcrypto", "libgfortran"}) {
    EXPECT_EQ(dynamic.out.find(lib), std::string::npos) << lib;
  }
}

// hsd's result for args is hsd-full's, run as hsd would have run it (the
// same argv[0]).
void ExpectHsdFullResult(const std::string& args) {
  const CommandResult light = RunShell(Quote(kHsd) + " " + args);
  const CommandResult full = RunShell("bash -c 'exec -a \"$0\" \"$1\" " + args +
                                      "' " + Quote(kHsd) + " " + Quote(kFull));
  EXPECT_EQ(light.exit_code, full.exit_code) << args;
  EXPECT_EQ(light.out, full.out) << args;
  EXPECT_EQ(light.err, full.err) << args;
}

TEST(CliLight, OtherCommandLinesRunInHsdFull) {
  for (const std::string args :
       {"identify --help", "--version", "--help", "identfy", "bode --rat 1"}) {
    ExpectHsdFullResult(args);
  }
  EXPECT_EQ(RunShell(Quote(kHsd) + " identfy").exit_code, 2);
}

TEST(CliLight, LightCommandsMatchHsdFull) {
  for (const std::string args :
       {"simulate --help", "params --help", "tune --help", "generate --help",
        "export --help", "simulate --inpt x", "params --list"}) {
    ExpectHsdFullResult(args);
  }
}

}  // namespace
}  // namespace hsd::testing
