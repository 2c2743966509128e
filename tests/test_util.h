// Helpers shared by the tests: temporary folders, running the hsd binary,
// reading whole files.
#ifndef HSD_TESTS_TEST_UTIL_H_
#define HSD_TESTS_TEST_UTIL_H_

#include <filesystem>
#include <string>

namespace hsd::testing {

// A fresh, empty folder removed when the object goes out of scope.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const {
    return (path_ / name).string();
  }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs the hsd executable with the given argument string (shell syntax) and
// captures its exit code and both output streams.
CommandResult RunHsd(const std::string& args);

std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& content);

// Path of a file in the source tree, e.g. SourcePath("datasets/nominal.toml").
std::string SourcePath(const std::string& relative);

}  // namespace hsd::testing

#endif  // HSD_TESTS_TEST_UTIL_H_
