// PreferHugePages: madvise(MADV_HUGEPAGE) on the aligned interior.
#include "hsd/model/internal/huge_pages.h"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace hsd::internal {

void PreferHugePages(const void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{1} << 21;
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t last = (begin + bytes) & ~(kHuge - 1);
  if (last <= first) return;
  // Advice only: a kernel without transparent huge pages refuses it, and
  // the memory then works as before.
  (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

void ResizeInHugePages(std::string* buffer, std::size_t bytes) {
  buffer->reserve(bytes);
  PreferHugePages(buffer->data(), buffer->capacity());
  buffer->resize(bytes);
}

}  // namespace hsd::internal
