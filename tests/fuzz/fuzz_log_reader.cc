// Fuzzes the CSV log reader with its column and unit mapping. The first
// line of the input is a list of --column mappings separated by spaces, the
// rest is the file. Errors are expected; crashes, leaks and sanitizer
// reports are not.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <string>
#include <vector>

#include "hsd/model/log.h"

namespace {

std::string TempPath() {
  static std::string path = [] {
    char tmpl[] = "/tmp/hsd_fuzz_log_XXXXXX";
    const int fd = mkstemp(tmpl);
    if (fd < 0) std::abort();
    close(fd);
    return std::string(tmpl);
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::size_t nl = input.find('\n');
  const std::string first =
      nl == std::string::npos ? input : input.substr(0, nl);
  const std::string body = nl == std::string::npos ? "" : input.substr(nl + 1);
  std::vector<std::string> mappings;
  std::istringstream words(first);
  for (std::string w; words >> w;) mappings.push_back(w);

  const std::string path = TempPath();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  std::fwrite(body.data(), 1, body.size(), f);
  std::fclose(f);

  try {
    hsd::LogReadOptions options;
    options.columns = hsd::ColumnMap::Parse(mappings);
    options.drop_missing = (size % 2) == 1;
    std::string error;
    if (!options.IsValid(&error)) return 0;
    const hsd::Log log = hsd::ReadLog(path, options);
    // What the reader accepts must hold its promises.
    const auto& t = log.get(hsd::Channel::kT);
    for (std::size_t k = 1; k < t.size(); ++k) {
      if (!(t[k] > t[k - 1])) std::abort();
    }
  } catch (const std::exception&) {
  }
  return 0;
}
