// The README's parameter reference is generated from the parameter table;
// this test fails when the two drift apart (run `hsd params --markdown` and
// paste the output between the markers).
#include <gtest/gtest.h>

#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

TEST(Readme, ParameterReferenceMatchesTheTable) {
  const std::string readme =
      testing::ReadFile(testing::SourcePath("README.md"));
  const std::string begin =
      "<!-- BEGIN PARAMETER REFERENCE (generated: hsd params --markdown) -->\n";
  const std::string end = "<!-- END PARAMETER REFERENCE -->";
  const auto b = readme.find(begin);
  const auto e = readme.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  const std::string block =
      readme.substr(b + begin.size(), e - b - begin.size());
  EXPECT_EQ(block, ParameterReferenceMarkdown());
}

TEST(Readme, TheTwoCommandsAreTheScriptsCiRuns) {
  const std::string readme =
      testing::ReadFile(testing::SourcePath("README.md"));
  EXPECT_NE(readme.find("bash tools/main_job.sh"), std::string::npos);
  EXPECT_NE(readme.find("bash tools/test.sh"), std::string::npos);
  const std::string ci = testing::ReadFile(testing::SourcePath(".ci/run"));
  EXPECT_NE(ci.find("bash tools/test.sh"), std::string::npos);
}

}  // namespace
}  // namespace hsd
