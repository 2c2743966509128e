// The documents against the code. The parameter references of README.md and
// docs/model.md are generated from the parameter table, and these tests fail
// when either drifts from it (run `hsd params --markdown` and paste the
// output between the markers). docs/model.md is the model the sources cite:
// every citation of one of its sections must name a section it has, and no
// source may cite the spec by a name the repository does not hold.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "hsd/model/param_file.h"
#include "test_util.h"

namespace hsd {
namespace {

// The text between the generated-reference markers of a document.
std::string ParameterBlock(const std::string& relative) {
  const std::string text = testing::ReadFile(testing::SourcePath(relative));
  const std::string begin =
      "<!-- BEGIN PARAMETER REFERENCE (generated: hsd params --markdown) -->\n";
  const std::string end = "<!-- END PARAMETER REFERENCE -->";
  const auto b = text.find(begin);
  const auto e = text.find(end);
  EXPECT_NE(b, std::string::npos) << relative << " has no begin marker";
  EXPECT_NE(e, std::string::npos) << relative << " has no end marker";
  if (b == std::string::npos || e == std::string::npos || e < b) return "";
  return text.substr(b + begin.size(), e - b - begin.size());
}

TEST(Readme, ParameterReferenceMatchesTheTable) {
  EXPECT_EQ(ParameterBlock("README.md"), ParameterReferenceMarkdown());
}

TEST(Readme, TheTwoCommandsAreTheScriptsCiRuns) {
  const std::string readme =
      testing::ReadFile(testing::SourcePath("README.md"));
  EXPECT_NE(readme.find("bash tools/main_job.sh"), std::string::npos);
  EXPECT_NE(readme.find("bash tools/test.sh"), std::string::npos);
  const std::string ci = testing::ReadFile(testing::SourcePath(".ci/run"));
  EXPECT_NE(ci.find("bash tools/test.sh"), std::string::npos);
}

TEST(ModelDoc, ParameterReferenceMatchesTheTable) {
  EXPECT_EQ(ParameterBlock("docs/model.md"), ParameterReferenceMarkdown());
}

// The files whose comments and strings cite the model: C++ sources, Python
// and shell scripts, CMake lists. Hidden folders (.git) and build trees
// (any folder holding a CMakeCache.txt) are skipped.
std::vector<std::filesystem::path> CitingFiles() {
  namespace fs = std::filesystem;
  const fs::path root = testing::SourcePath("");
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(root);
       it != fs::recursive_directory_iterator(); ++it) {
    const fs::path& p = it->path();
    if (it->is_directory()) {
      if (p.filename().string().starts_with(".") ||
          fs::exists(p / "CMakeCache.txt")) {
        it.disable_recursion_pending();
      }
      continue;
    }
    const std::string ext = p.extension().string();
    if (ext == ".h" || ext == ".cc" || ext == ".py" || ext == ".sh" ||
        p.filename() == "CMakeLists.txt") {
      files.push_back(p);
    }
  }
  return files;
}

std::string Relative(const std::filesystem::path& p) {
  return std::filesystem::relative(p, testing::SourcePath("")).string();
}

int LineOf(const std::string& text, std::size_t pos) {
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
}

// "2" for every "## 2. Title" heading and "2.7" for every "### 2.7 Title".
std::set<std::string> Sections(const std::string& doc) {
  static const std::regex heading(R"(^(?:## (\d+)\.|### (\d+\.\d+)) \S.*$)");
  std::set<std::string> out;
  std::istringstream in(doc);
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, heading)) {
      out.insert(m[1].matched ? m[1].str() : m[2].str());
    }
  }
  return out;
}

TEST(ModelDoc, HasTheEightSectionsTheSourcesCite) {
  const std::set<std::string> sections =
      Sections(testing::ReadFile(testing::SourcePath("docs/model.md")));
  for (const char* n : {"1", "2", "3", "4", "5", "6", "7", "8"}) {
    EXPECT_TRUE(sections.count(n) == 1)
        << "docs/model.md has no '## " << n << ". ...' heading";
  }
}

TEST(ModelDoc, EveryCitedSectionExists) {
  const std::set<std::string> sections =
      Sections(testing::ReadFile(testing::SourcePath("docs/model.md")));
  // A citation may break across comment lines or string literals:
  // "docs/model.md\n// section 4", "(docs/model.md "\n "section 5)".
  static const std::regex citation(
      R"(docs/model\.md(?:[\s"]|//|#)*sections? (\d+(?:\.\d+)?))");
  std::string missing;
  int citations = 0;
  for (const auto& path : CitingFiles()) {
    const std::string text = testing::ReadFile(path.string());
    for (auto it = std::sregex_iterator(text.begin(), text.end(), citation);
         it != std::sregex_iterator(); ++it) {
      ++citations;
      const std::string n = (*it)[1].str();
      if (sections.count(n) == 0) {
        missing += "\n  " + Relative(path) + ":" +
                   std::to_string(LineOf(text, it->position())) +
                   " cites section " + n;
      }
    }
  }
  EXPECT_TRUE(missing.empty())
      << "citations of sections docs/model.md does not have:" << missing;
  // The sources do cite it (a pattern that matched nothing would pass).
  EXPECT_GT(citations, 0);
}

TEST(ModelDoc, NoSourceCitesTheOldSpecName) {
  // The spec's old name, spelt in two pieces so this file does not match.
  const std::string old_name = std::string("MODEL") + ".md";
  std::string found;
  for (const auto& path : CitingFiles()) {
    const std::string text = testing::ReadFile(path.string());
    for (auto pos = text.find(old_name); pos != std::string::npos;
         pos = text.find(old_name, pos + 1)) {
      found +=
          "\n  " + Relative(path) + ":" + std::to_string(LineOf(text, pos));
    }
  }
  EXPECT_TRUE(found.empty())
      << old_name
      << " is not in the repository; cite docs/model.md instead:" << found;
}

}  // namespace
}  // namespace hsd
