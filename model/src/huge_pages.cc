// PreferHugePages: madvise(MADV_HUGEPAGE) on the aligned interior, then
// MADV_POPULATE_WRITE on the whole pages.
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
  // Advice only: a kernel without transparent huge pages refuses it, and
  // the memory then works as before.
  if (last > first) {
    (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
  }
#if defined(MADV_POPULATE_WRITE)
  // Every caller touches the whole region next: mapped in one call, its
  // small pages too cost no fault each (on a virtual machine most of a
  // fault's cost is the trap). Kernels before 5.14 refuse it.
  constexpr std::uintptr_t kPage = std::uintptr_t{1} << 12;
  const std::uintptr_t page_first = (begin + kPage - 1) & ~(kPage - 1);
  const std::uintptr_t page_last = (begin + bytes) & ~(kPage - 1);
  if (page_last > page_first) {
    (void)madvise(reinterpret_cast<void*>(page_first), page_last - page_first,
                  MADV_POPULATE_WRITE);
  }
#endif
#else
  (void)data;
  (void)bytes;
#endif
}

void ResizeInHugePages(std::string* buffer, std::size_t bytes) {
  ReserveInHugePages(buffer, bytes);
  buffer->resize(bytes);
}

}  // namespace hsd::internal
