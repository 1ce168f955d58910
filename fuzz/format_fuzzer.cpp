// libFuzzer target for the bulge_types reader: any bytes must come back as a
// catalogue and diagnostics that keep every promise of readCatalogue() (see
// tests/support/format_invariants.h); a broken promise aborts, which libFuzzer
// reports as a finding. Run it with fuzz/run.sh, or `make fuzz`.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "../tests/support/format_invariants.h"
#include "bulgekit/format.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const bulgekit::ReadResult result = bulgekit::readCatalogue(text);
  const std::string broken = bulgekit::testing::checkReadInvariants(text, result);
  if (!broken.empty()) {
    std::fprintf(stderr, "format_fuzzer: invariant broken: %s\n", broken.c_str());
    std::abort();
  }
  return 0;
}
