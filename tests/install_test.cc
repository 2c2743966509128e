// cmake --install into a fresh prefix: PREFIX/bin/hsd and
// PREFIX/share/hsd/plot.py; the installed hsd finds its plotting script
// relative to its own executable (calibrate --help names it) and draws
// calibrate's pictures with it; without the installed copy it falls back
// to the source tree's tools/plot.py.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.h"

namespace hsd::testing {
namespace {

namespace fs = std::filesystem;

bool IsPng(const std::string& path) {
  return ReadFile(path).rfind("\x89PNG\r\n\x1a\n", 0) == 0;
}

TEST(Install, TheInstalledHsdDrawsWithTheInstalledPlotScript) {
  TempDir prefix;
  const auto install =
      RunShell(std::string("'") + HSD_CMAKE_COMMAND + "' --install '" +
               HSD_BUILD_DIR + "' --prefix " + Quote(prefix.path()));
  ASSERT_EQ(install.exit_code, 0) << install.out << install.err;
  const std::string hsd = prefix.File("bin/hsd");
  const std::string script = prefix.File("share/hsd/plot.py");
  ASSERT_EQ(::access(hsd.c_str(), X_OK), 0) << install.out;
  ASSERT_EQ(ReadFile(script), ReadFile(SourcePath("tools/plot.py")));

  ScopedEnv no_script("HSD_PLOT_SCRIPT");
  ScopedEnv no_python("HSD_PYTHON");
  const auto help = RunShell(Quote(hsd) + " calibrate --help");
  ASSERT_EQ(help.exit_code, 0) << help.err;
  EXPECT_NE(help.out.find("The pictures come from " + script +
                          " run by /usr/bin/python3 "),
            std::string::npos)
      << help.out;

  if (HavePlotting()) {
    // The installed hsd end to end on 1.5 s logs with small budgets (the
    // settings of the interrupt tests), pictures included.
    TempDir work;
    const std::string truth = SourcePath("datasets/rig_a/truth.toml");
    for (const auto& [name, seed] :
         {std::pair{"train.csv", 3}, {"validate.csv", 4}}) {
      const auto g = RunShell(
          Quote(hsd) + " generate --quiet --params " + Quote(truth) +
          " --excitation 'p2p:from=0.05,to=0.1,move_time=0.6 for 0.8 then "
          "hold for 0.7' --force 'steps:times=0.9,levels=1500' --duration "
          "1.5 --seed " +
          std::to_string(seed) + " --out " + Quote(work.File(name)));
      ASSERT_EQ(g.exit_code, 0) << g.err;
    }
    const std::string out = work.File("out");
    const auto run =
        RunShell(Quote(hsd) + " calibrate --quiet --data " +
                 Quote(work.File("train.csv")) + " --validate " +
                 Quote(work.File("validate.csv")) + " --truth " + Quote(truth) +
                 " --free friction.viscous,friction.coulomb --max-iterations 8 "
                 "--global-evals 40 --local-evals 10 --out " +
                 Quote(out));
    // The load force is not logged and the fit stops after 8 iterations:
    // the verdict is "not to be used" (exit 3), and every file, pictures
    // included, is written all the same.
    ASSERT_EQ(run.exit_code, 3) << run.err;
    EXPECT_EQ(run.err.find("warning: no pictures"), std::string::npos)
        << run.err;
    const auto listed = nlohmann::json::parse(ReadFile(out + "/plots.json"));
    ASSERT_EQ(listed.size(), 5u) << listed.dump();
    for (const auto& f : listed) {
      EXPECT_TRUE(IsPng(out + "/" + f.get<std::string>())) << f;
    }
  }

  // Without the installed copy, the source tree's script of the build.
  fs::remove(script);
  const auto fallback = RunShell(Quote(hsd) + " calibrate --help");
  EXPECT_NE(fallback.out.find("The pictures come from " +
                              SourcePath("tools/plot.py") + " run by "),
            std::string::npos)
      << fallback.out;
}

// The Python module in the prefix's site-packages: python3 imports it from
// there (not from the build tree) and it runs, beside the installed CLI.
TEST(Install, TheInstalledPythonModuleImportsAndRuns) {
  // python/CMakeLists.txt writes where the package goes in a prefix.
  const std::string where =
      std::string(HSD_BUILD_DIR) + "/python/install_dir.txt";
  if (!fs::exists(where)) GTEST_SKIP() << "built without the Python module";
  TempDir prefix;
  const auto install =
      RunShell(std::string("'") + HSD_CMAKE_COMMAND + "' --install '" +
               HSD_BUILD_DIR + "' --prefix " + Quote(prefix.path()));
  ASSERT_EQ(install.exit_code, 0) << install.out << install.err;
  const std::string site = prefix.File(ReadFile(where));
  ScopedEnv no_path("PYTHONPATH");
  const auto run = RunShell(
      "cd " + Quote(prefix.path()) + " && PYTHONPATH=" + Quote(site) +
      " /usr/bin/python3 -c \"import hsd; "
      "print(hsd.__file__); "
      "print(hsd.load_params('" +
      SourcePath("datasets/rig_a/truth.toml") + "')['cylinder.stroke'])\"");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.out, site + "/hsd/__init__.py\n0.2\n");
  const auto cli = RunShell(
      Quote(prefix.File("bin/hsd")) + " export --params " +
      Quote(SourcePath("datasets/rig_a/truth.toml")) + " --format csv");
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_NE(cli.out.find("\ncylinder.stroke,0.2,m,\n"), std::string::npos)
      << cli.out;
  EXPECT_TRUE(fs::exists(prefix.File("share/doc/hsd/model.md")));
}

}  // namespace
}  // namespace hsd::testing
