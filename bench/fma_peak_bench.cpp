// The FP pipes' peak, for each SIMD tier the CPU has (docs/deformer.md, "What
// limits the kernels"): BM_FmaPeak/TIER runs independent FMAs (ten chains,
// more than the FMA latency times the pipes, so nothing waits) and reports
// GFMA/s, instructions per second of the tier's widest register. A frame
// kernel's FMA count per vertex divided by this gives the shortest time that
// kernel can take on this CPU, however its data moves; compare it with the
// frame's bound. In the same run as the frame benchmarks, so that both see
// the same clock.
#include <benchmark/benchmark.h>

#include "bulgekit/deformer.h"

namespace {

using namespace bulgekit;

// Instructions per call of the loops below.
constexpr long kFmasPerCall = 10 * 1000;

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
// Ten independent chains, as the instructions themselves: a compiler may not
// reorder, merge or vectorise them.
#define BULGEKIT_TEN_FMAS(reg)                 \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "2\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "3\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "4\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "5\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "6\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "7\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "8\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "9\n\t"                                      \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg \
  "10\n\t"                                     \
  "vfmadd231ps %%" reg "0, %%" reg "1, %%" reg "11\n\t"

__attribute__((target("avx2,fma"))) void fmasYmm() {
  for (int i = 0; i < 1000; ++i) {
    asm volatile(BULGEKIT_TEN_FMAS("ymm")::
                     : "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10",
                       "xmm11");
  }
}

__attribute__((target("avx512f"))) void fmasZmm() {
  for (int i = 0; i < 1000; ++i) {
    asm volatile(BULGEKIT_TEN_FMAS("zmm")::
                     : "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10",
                       "xmm11");
  }
}
#undef BULGEKIT_TEN_FMAS

void fmaPeak(benchmark::State& state, void (*fmas)()) {
  for (auto _ : state) fmas();
  state.counters["GFMA/s"] = benchmark::Counter(
      static_cast<double>(kFmasPerCall) * static_cast<double>(state.iterations()) / 1e9,
      benchmark::Counter::kIsRate);
}

[[maybe_unused]] const bool kPeaksRegistered = [] {
  if (kernelAvailable(Kernel::kAvx2)) {
    benchmark::RegisterBenchmark("BM_FmaPeak/avx2", fmaPeak, fmasYmm);
  }
  if (kernelAvailable(Kernel::kAvx512)) {
    benchmark::RegisterBenchmark("BM_FmaPeak/avx512", fmaPeak, fmasZmm);
  }
  return true;
}();
#endif

}  // namespace
