// Internal to the hsd libraries, not public API. A hint for the large
// buffers of one run (a log's text, the output table, a trajectory): on
// Linux, memory is mapped on first touch, one 4 KiB page fault at a time
// unless the region may use transparent huge pages (2 MiB, one fault each),
// which "madvise" mode, the common default, grants only on request. On a
// virtual machine a 4 KiB first touch costs several microseconds, so a
// 10 MB table costs tens of milliseconds to touch in small pages.
#ifndef HSD_MODEL_INTERNAL_HUGE_PAGES_H_
#define HSD_MODEL_INTERNAL_HUGE_PAGES_H_

#include <cstddef>
#include <string>

namespace hsd::internal {

// Asks the kernel to back the 2 MiB-aligned part of [data, data + bytes)
// with huge pages, and maps the whole pages of the region at once (no
// fault a page): for a region the caller is about to write in full. Each
// is a no-op on other systems and where the kernel declines. Call it
// before the first touch (after reserve, before resize or the first write).
void PreferHugePages(const void* data, std::size_t bytes);

// v->reserve(n) (a std::vector or std::string), the memory it holds then
// hinted for huge pages before the first write touches it.
template <typename Container>
void ReserveInHugePages(Container* v, std::size_t n) {
  v->reserve(n);
  PreferHugePages(v->data(), v->capacity() * sizeof(*v->data()));
}

// buffer->resize(bytes), the memory it newly takes hinted for huge pages
// before the resize first touches it.
void ResizeInHugePages(std::string* buffer, std::size_t bytes);

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_HUGE_PAGES_H_
