// The CLI's shared error contract: no command overwrites one of its inputs
// or writes one output over another (however the path is spelt), output
// folders are checked before any work, CLI11's own errors read like the
// tool's with a "did you mean", every command documents its exit codes, and
// one mapping turns failures into exit codes.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "hsd/model/log.h"
#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

namespace fs = std::filesystem;
using testing::ExpectHsdError;
using testing::Quote;
using testing::ReadFile;
using testing::RunHsd;
using testing::TempDir;
using testing::WriteFile;

// Stands for a rig log: the commands must refuse before reading it.
constexpr const char* kLog = "t,u,x_p,p1,p2\n0,0,0.1,1e5,1e5\n";

class CliErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    log_ = dir_.File("run.csv");
    WriteFile(log_, kLog);
    params_ = dir_.File("truth.toml");
    WriteFile(params_, ReadFile(testing::SourcePath("datasets/nominal.toml")));
  }

  // The command exits 2 with exactly "hsd CMD: error: MESSAGE\n", prints
  // nothing on stdout, and every file of keep still holds its bytes.
  void ExpectRefused(const std::string& args, const std::string& message,
                     const std::vector<std::string>& keep) {
    std::vector<std::string> before;
    for (const std::string& k : keep) before.push_back(ReadFile(k));
    const std::string cmd = args.substr(0, args.find(' '));
    const testing::CommandResult r = RunHsd(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_EQ(r.err, "hsd " + cmd + ": error: " + message + "\n") << args;
    EXPECT_EQ(r.out, "") << args;
    for (std::size_t i = 0; i < keep.size(); ++i) {
      EXPECT_EQ(ReadFile(keep[i]), before[i]) << keep[i] << " after " << args;
    }
  }

  TempDir dir_;
  std::string log_;
  std::string params_;
};

std::string Same(const std::string& out_flag, const std::string& out,
                 const std::string& in_flag, const std::string& in) {
  return out_flag + " '" + out + "' is the same file as " + in_flag + " '" +
         in + "'; nothing was written";
}

TEST_F(CliErrors, IdentifyRefusesToWriteOverItsData) {
  ExpectRefused("identify --data " + Quote(log_) + " --out " + Quote(log_),
                Same("--out", log_, "--data", log_), {log_});
  const std::string out = dir_.File("cal.toml");
  ExpectRefused("identify --data " + Quote(log_) + " --out " + Quote(out) +
                    " --report " + Quote(log_),
                Same("--report", log_, "--data", log_), {log_});
  EXPECT_FALSE(fs::exists(out));
  ExpectRefused("identify --params " + Quote(params_) + " --data " +
                    Quote(log_) + " --out " + Quote(params_),
                Same("--out", params_, "--params", params_), {params_, log_});
  ExpectRefused("identify --data " + Quote(log_) + " --out " + Quote(out) +
                    " --report " + Quote(out),
                Same("--report", out, "--out", out), {log_});
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliErrors, ASymlinkOrADotDotSpellingIsTheSameFile) {
  const std::string link = dir_.File("link.csv");
  fs::create_symlink(log_, link);
  ExpectRefused("identify --data " + Quote(log_) + " --out " + Quote(link),
                Same("--out", link, "--data", log_), {log_});
  fs::create_directory(dir_.path() / "sub");
  const std::string dotdot = dir_.File("sub/../run.csv");
  ExpectRefused("simulate --input " + Quote(log_) + " --out " + Quote(dotdot),
                Same("--out", dotdot, "--input", log_), {log_});
  const std::string hard = dir_.File("hard.csv");
  fs::create_hard_link(log_, hard);
  ExpectRefused("simulate --input " + Quote(hard) + " --out " + Quote(log_),
                Same("--out", log_, "--input", hard), {log_});
}

TEST_F(CliErrors, EveryCommandRefusesToWriteOverAnInput) {
  ExpectRefused("compare --data " + Quote(log_) + " --params " +
                    Quote(params_) + " --out " + Quote(log_),
                Same("--out", log_, "--data", log_), {log_, params_});
  ExpectRefused("compare --data " + Quote(log_) + " --params " +
                    Quote(params_) + " --out " + Quote(params_),
                Same("--out", params_, "--params", params_), {log_, params_});
  ExpectRefused("simulate --input " + Quote(log_) + " --out " + Quote(log_),
                Same("--out", log_, "--input", log_), {log_});
  ExpectRefused("simulate --params " + Quote(params_) +
                    " --signal step --out " + Quote(params_),
                Same("--out", params_, "--params", params_), {params_});
  ExpectRefused("generate --params " + Quote(params_) +
                    " --excitation constant:value=0.1 --duration 0.1 --out " +
                    Quote(params_),
                Same("--out", params_, "--params", params_), {params_});
  // The sidecar OUT.meta.json is an output too.
  const std::string meta = dir_.File("log.csv.meta.json");
  WriteFile(meta, "{}\n");
  ExpectRefused("generate --params " + Quote(meta) +
                    " --excitation constant:value=0.1 --duration 0.1 --out " +
                    Quote(dir_.File("log.csv")),
                Same("--out's sidecar", meta, "--params", meta), {meta});
  ExpectRefused("tune --params " + Quote(params_) + " --out " + Quote(params_),
                Same("--out", params_, "--params", params_), {params_});
  const std::string gains = dir_.File("gains.toml");
  WriteFile(gains, "[controller]\n");
  ExpectRefused("verify --plant " + Quote(params_) + " --gains " +
                    Quote(gains) + " --out " + Quote(gains),
                Same("--out", gains, "--gains", gains), {gains, params_});
  ExpectRefused(
      "verify --plant " + Quote(params_) + " --report " + Quote(params_),
      Same("--report", params_, "--plant", params_), {params_});
  ExpectRefused(
      "params --check " + Quote(params_) + " --write " + Quote(params_),
      Same("--write", params_, "--check", params_), {params_});
}

TEST_F(CliErrors, CalibrateRefusesAnInputInsideItsOutputFolder) {
  const fs::path out = dir_.path() / "out";
  fs::create_directory(out);
  // An earlier calibrate's folder: one that calibrate may replace.
  WriteFile((out / "report.json").string(), "{\"tool\": \"hsd calibrate\"}\n");
  const std::string train = (out / "train.csv").string();
  WriteFile(train, kLog);
  ExpectRefused("calibrate --data " + Quote(train) + " --validate " +
                    Quote(log_) + " --out " + Quote(out.string()),
                "--data '" + train + "' is inside '" + out.string() + "' or '" +
                    out.string() +
                    ".prev', which this run replaces; copy it out of there "
                    "first",
                {train, log_});
  EXPECT_EQ(std::distance(fs::directory_iterator(out), {}), 2);
}

TEST_F(CliErrors, AMissingOutputFolderIsBadInputBeforeAnyWork) {
  const std::string missing = dir_.File("nowhere");
  const std::string out = dir_.File("cal.toml");
  ExpectRefused("identify --data " + Quote(log_) + " --out " +
                    Quote(missing + "/cal.toml"),
                "--out '" + missing + "/cal.toml': the folder '" + missing +
                    "' does not exist; nothing was written",
                {log_});
  // With --report in a missing folder, --out is not written either.
  ExpectRefused("identify --data " + Quote(log_) + " --out " + Quote(out) +
                    " --report " + Quote(missing + "/r.json"),
                "--report '" + missing + "/r.json': the folder '" + missing +
                    "' does not exist; nothing was written",
                {log_});
  EXPECT_FALSE(fs::exists(out));
  ExpectRefused(
      "simulate --signal step --out " + Quote(dir_.path().string()),
      "--out '" + dir_.path().string() + "' is a folder; nothing was written",
      {});
  ExpectRefused("tune --out " + Quote(missing + "/g.toml"),
                "--out '" + missing + "/g.toml': the folder '" + missing +
                    "' does not exist; nothing was written",
                {});
  // Refused up front: stderr is the one error line, so no fit and no
  // tuning started (each prints progress lines).
}

TEST(CliParseErrors, UnknownOptionsAndCommandsSuggestTheNearest) {
  ExpectHsdError("identify --data x.csv --out y.toml --treads 2",
                 "hsd identify: error: unknown option '--treads' (did you "
                 "mean '--threads'?); see hsd identify --help\n");
  ExpectHsdError("simulate --signal step --out y.csv --rtol=1e-7 --qiet",
                 "hsd simulate: error: unknown option '--qiet' (did you mean "
                 "'--quiet'?); see hsd simulate --help\n");
  EXPECT_EQ(ExpectHsdError("idenitfy --help",
                           "hsd: error: unknown command 'idenitfy' (did you "
                           "mean 'identify'?); the commands: simulate, "
                           "params, verify, tune, generate, identify, "
                           "compare, calibrate, check, export, bode, profile\n")
                .out,
            "");
  ExpectHsdError("frobnicate",
                 "hsd: error: unknown command 'frobnicate'; the commands: "
                 "simulate, params, verify, tune, generate, identify, "
                 "compare, calibrate, check, export, bode, profile\n");
}

TEST(CliParseErrors, CliElevenErrorsReadLikeTheTools) {
  struct Case {
    std::string args;
    std::string err;
  };
  const std::vector<Case> cases = {
      {"identify --data x.csv --out y.toml --starts 0",
       "hsd identify: error: --starts: must be a whole number in [1, "
       "10000], got '0'; see hsd identify --help\n"},
      {"simulate --signal step --out y.csv --rate 0",
       "hsd simulate: error: --rate: must be a positive number, got '0'; "
       "see hsd simulate --help\n"},
      {"identify --data x.csv --out y.toml --threads -1",
       "hsd identify: error: --threads: must be a whole number in [0, "
       "4096], got '-1'; see hsd identify --help\n"},
      {"simulate --signal step --out y.csv --rtol 2",
       "hsd simulate: error: --rtol: must be a number in (0, 1), got '2'; "
       "see hsd simulate --help\n"},
      {"simulate --signal step",
       "hsd simulate: error: --out is required; see hsd simulate --help\n"},
      {"", "hsd: error: A subcommand is required; see hsd --help\n"},
  };
  for (const Case& c : cases) {
    const auto r = RunHsd(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args;
    EXPECT_EQ(r.err, c.err) << c.args;
  }
}

TEST(CliHelp, EveryCommandDocumentsItsExitCodesAndSharedOptions) {
  for (const char* cmd :
       {"simulate", "params", "verify", "tune", "generate", "identify",
        "compare", "calibrate", "export", "bode"}) {
    const auto r = RunHsd(std::string(cmd) + " --help");
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Exit codes: 0 ok, 1 "), std::string::npos) << cmd;
    EXPECT_NE(r.out.find(", 2 bad input (arguments, input files, an output "
                         "that is an input or lies in a missing or read-only "
                         "folder; nothing is written)"),
              std::string::npos)
        << cmd;
  }
  // One --threads default everywhere: the available cores.
  const std::string cores = std::to_string(app::DefaultThreads());
  for (const char* cmd : {"identify", "tune", "calibrate"}) {
    const auto r = RunHsd(std::string(cmd) + " --help");
    EXPECT_NE(r.out.find("the available cores, here " + cores),
              std::string::npos)
        << cmd;
  }
  // --rtol gives its default and the reason for it.
  struct Rtol {
    const char* cmd;
    const char* text;
  };
  for (const Rtol& c :
       {Rtol{"simulate", "default 1e-06: "},
        Rtol{"identify", "default 1e-07: "}, Rtol{"compare", "default 1e-08: "},
        Rtol{"generate", "default 1e-09: "}, Rtol{"tune", "default 1e-06: "},
        Rtol{"verify", "default 1e-06: "}}) {
    const auto r = RunHsd(std::string(c.cmd) + " --help");
    EXPECT_NE(r.out.find(c.text), std::string::npos) << c.cmd;
  }
}

TEST(ExitCodes, OneMappingForEveryFailure) {
  EXPECT_EQ(app::ExitCodeFor(InputError("x")), app::kExitBadInput);
  EXPECT_EQ(app::ExitCodeFor(LogError("log.csv", 3, "u", "not a number")),
            app::kExitBadInput);
  EXPECT_EQ(app::ExitCodeFor(ParamFileError("p.toml", 2, 0, "k", "bad")),
            app::kExitBadInput);
  EXPECT_EQ(app::ExitCodeFor(std::invalid_argument("rtol")),
            app::kExitBadInput);
  EXPECT_EQ(app::ExitCodeFor(CLI::RequiredError("--out")), app::kExitBadInput);
  EXPECT_EQ(app::ExitCodeFor(std::runtime_error("CVODES failed")),
            app::kExitRunFailed);
  EXPECT_EQ(app::ExitCodeFor(std::bad_alloc()), app::kExitRunFailed);
  EXPECT_EQ(app::kExitOk, 0);
  EXPECT_EQ(app::kExitNotToBeUsed, 3);
}

}  // namespace
}  // namespace hsd
