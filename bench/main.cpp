// bulge_bench: every benchmark of docs/performance.md in one executable, so that the
// ratios the targets speak of are taken within one run on one machine.
#include <benchmark/benchmark.h>

BENCHMARK_MAIN();
