// Huge pages for the binding's large arrays (deformer_buffer.h).
#include "deformer_buffer.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace bulgekit::detail {

// Binding a million vertices touches about a hundred megabytes of fresh
// memory; faulting that in 4 KiB pages can cost more than the binding's
// arithmetic (on a loaded virtual machine, tens of microseconds a page).
// Large blocks therefore ask for transparent huge pages where Linux offers them.
void adviseHugePages(void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto address = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (address + kHugePage - 1) / kHugePage * kHugePage;
  const std::uintptr_t last = (address + bytes) / kHugePage * kHugePage;
  if (last > first) {
    // Only advice: without huge pages the memory works the same.
    (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
  }
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace bulgekit::detail
