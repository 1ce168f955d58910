// What the benchmarks share.
#pragma once

#include <malloc.h>

namespace bulgekit::bench {

// glibc's settings for the duration of a benchmark: freed pages stay with the
// process instead of going back to the kernel. Restored to glibc's initial
// thresholds afterwards so that later benchmarks start as they would alone.
class KeepFreedPages {
 public:
  KeepFreedPages() {
    // Start from a consolidated heap, whatever ran before (the deformer
    // benchmarks leave hundreds of megabytes of freed blocks behind).
    malloc_trim(0);
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  }
  ~KeepFreedPages() {
    mallopt(M_MMAP_THRESHOLD, 128 * 1024);
    mallopt(M_TRIM_THRESHOLD, 128 * 1024);
  }
  KeepFreedPages(const KeepFreedPages&) = delete;
  KeepFreedPages& operator=(const KeepFreedPages&) = delete;
};

}  // namespace bulgekit::bench
