// The shared text helpers of hsd/model/internal/text.h.
#include "hsd/model/internal/text.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "hsd/model/param_file.h"

namespace hsd::internal {
namespace {

char Lower(char c) {
  return static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
}

std::string Printf(const char* format, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

std::size_t EditDistance(std::string_view a, std::string_view b) {
  // Three rolling rows: the transposition looks two rows back.
  std::vector<std::size_t> before(b.size() + 1), above(b.size() + 1),
      row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) above[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = Lower(a[i - 1]) == Lower(b[j - 1]) ? 0 : 1;
      row[j] = std::min({above[j] + 1, row[j - 1] + 1, above[j - 1] + cost});
      if (i > 1 && j > 1 && Lower(a[i - 1]) == Lower(b[j - 2]) &&
          Lower(a[i - 2]) == Lower(b[j - 1])) {
        row[j] = std::min(row[j], before[j - 2] + 1);
      }
    }
    std::swap(before, above);
    std::swap(above, row);
  }
  return above[b.size()];
}

std::size_t TypoLimit(std::string_view name) {
  return std::max<std::size_t>(2, name.size() / 3);
}

std::string ClosestName(std::string_view name,
                        std::span<const std::string_view> candidates,
                        std::size_t max_edits, const NameDistance& distance) {
  std::string_view best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (std::string_view c : candidates) {
    const std::size_t d = distance ? distance(name, c) : EditDistance(name, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best_d <= max_edits ? std::string(best) : std::string();
}

std::string ClosestName(std::string_view name,
                        std::span<const std::string_view> candidates) {
  return ClosestName(name, candidates, TypoLimit(name));
}

std::string ClosestName(std::string_view name,
                        std::initializer_list<std::string_view> candidates) {
  return ClosestName(name, std::span(candidates.begin(), candidates.size()));
}

std::string DidYouMean(std::string_view hint) {
  return hint.empty() ? std::string()
                      : " (did you mean '" + std::string(hint) + "'?)";
}

std::string Sig6(double v) { return Printf("%.6g", v); }
std::string Sig9(double v) { return Printf("%.9g", v); }

std::string ReadFileText(const std::string& path, std::string_view kind) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(
      std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) {
    throw ParamFileError(
        path, 0, 0, "",
        "cannot open " + std::string(kind) + " file: " + std::strerror(errno));
  }
  std::string text;
  char buf[1 << 14];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f.get())) > 0) text.append(buf, n);
  if (std::ferror(f.get())) {
    // fopen succeeds on a folder; the read fails with EISDIR.
    throw ParamFileError(
        path, 0, 0, "",
        "cannot read " + std::string(kind) + " file: " + std::strerror(errno));
  }
  return text;
}

}  // namespace hsd::internal
