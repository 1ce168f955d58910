// Reading `bulge_types` against std::from_chars alone (docs/performance.md: the reader
// must reach at least half the speed of from_chars over the same numbers).
//
// Both benchmarks work on the same generated 50 MB catalogue and report the
// whole file's bytes as processed, so their MB/s compare directly: the ratio
// is the share of the reader's time that is number conversion.
//
// BM_ReadCatalogue times readCatalogue() alone, given the text as a project
// load gives it (shared, so it is kept without a copy): the result is destroyed with
// the timer paused, and the allocator is asked to keep the pages it was given
// between iterations, as a long-running process (bulge serve) would. Without
// that, each iteration makes the kernel supply ~60 MB of fresh pages again,
// which on a virtual machine costs several times the whole parse and says
// nothing about the reader. BM_ReadCatalogueColdPages keeps that cost in, so
// that it stays visible.
#include <benchmark/benchmark.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "bench_support.h"
#include "bulgekit/format.h"

namespace {

constexpr std::size_t kCatalogueBytes = 50u << 20;

// A catalogue as a rigger's file would look after years of use: definitions of
// two to four sections, three to seven keypoints each, numbers in %.6f (values
// on the 1e-6 grid, so the writer spells them as Alias does).
std::string makeCatalogue(std::size_t bytes) {
  std::mt19937 random(42);
  std::uniform_int_distribution<int> micro(0, 1000000);
  std::uniform_int_distribution<int> sections(2, 4);
  std::uniform_int_distribution<int> keypoints(3, 7);
  auto grid = [](double value) { return std::round(value * 1e6) / 1e6; };
  std::string text;
  text.reserve(bytes + 4096);
  for (std::int32_t code = 0; text.size() < bytes; ++code) {
    bulgekit::Definition definition;
    definition.name = "Muscle " + std::to_string(code);
    definition.code = code;
    const int section_count = sections(random);
    for (int s = 0; s < section_count; ++s) {
      bulgekit::Section section;
      section.angle = s * 360 / section_count;
      const int keypoint_count = keypoints(random);
      for (int k = 0; k < keypoint_count; ++k) {
        const double p = grid(static_cast<double>(k) / (keypoint_count - 1));
        const double x = grid(p * (0.9 + 0.1e-6 * micro(random)));
        const double y = grid(0.1e-6 * micro(random));
        section.keypoints.push_back({p, x, y});
      }
      definition.sections.push_back(std::move(section));
    }
    if (!text.empty()) text += '\n';
    text += bulgekit::writeDefinition(definition);
  }
  return text;
}

const std::string& catalogueText() {
  static const std::string text = makeCatalogue(kCatalogueBytes);
  return text;
}

struct NumberSpans {
  std::vector<std::string_view> integers;  // codes and angles
  std::vector<std::string_view> decimals;  // keypoint values
};

// The numbers of the catalogue, split out before timing starts, so that
// BM_FromChars measures conversion and nothing else.
const NumberSpans& numberSpans() {
  static const NumberSpans spans = [] {
    NumberSpans out;
    const std::string_view text = catalogueText();
    std::string_view previous;
    std::size_t pos = 0;
    while (pos < text.size()) {
      while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\n')) ++pos;
      const std::size_t start = pos;
      if (pos < text.size() && text[pos] == '"') {
        pos = text.find('"', pos + 1) + 1;
      } else {
        while (pos < text.size() && text[pos] != ' ' && text[pos] != '\n') ++pos;
      }
      const std::string_view token = text.substr(start, pos - start);
      if (token.empty()) break;
      const char c = token.front();
      const bool numeric = (c >= '0' && c <= '9') || c == '-' || c == '.';
      if (numeric) {
        if (previous == "code:" || previous == "angle:") {
          out.integers.push_back(token);
        } else {
          out.decimals.push_back(token);
        }
      }
      previous = token;
    }
    return out;
  }();
  return spans;
}

void readRepeatedly(benchmark::State& state) {
  const std::string& text = catalogueText();
  std::size_t definitions = 0;
  for (auto _ : state) {
    // As a project load does: the file's bytes, just read, are handed to the
    // reader, which keeps them as the catalogue's source without a copy.
    state.PauseTiming();
    auto bytes = std::make_shared<const std::string>(text);
    state.ResumeTiming();
    auto result = std::make_unique<bulgekit::ReadResult>(bulgekit::readCatalogue(std::move(bytes)));
    benchmark::DoNotOptimize(result.get());
    definitions = result->catalogue.definitions.size();
    state.PauseTiming();
    result.reset();
    state.ResumeTiming();
  }
  state.counters["definitions"] = static_cast<double>(definitions);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}

void BM_ReadCatalogueColdPages(benchmark::State& state) {
  readRepeatedly(state);
}
BENCHMARK(BM_ReadCatalogueColdPages)->Unit(benchmark::kMillisecond);

void BM_ReadCatalogue(benchmark::State& state) {
  const bulgekit::bench::KeepFreedPages keep;
  readRepeatedly(state);
}
BENCHMARK(BM_ReadCatalogue)->Unit(benchmark::kMillisecond);

void BM_FromChars(benchmark::State& state) {
  const std::string& text = catalogueText();
  const NumberSpans& spans = numberSpans();
  for (auto _ : state) {
    double sum = 0;
    for (std::string_view token : spans.decimals) {
      double value = 0;
      std::from_chars(token.data(), token.data() + token.size(), value);
      sum += value;
    }
    std::int64_t integer_sum = 0;
    for (std::string_view token : spans.integers) {
      std::int64_t value = 0;
      std::from_chars(token.data(), token.data() + token.size(), value);
      integer_sum += value;
    }
    benchmark::DoNotOptimize(sum);
    benchmark::DoNotOptimize(integer_sum);
  }
  state.counters["numbers"] = static_cast<double>(spans.decimals.size() + spans.integers.size());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_FromChars)->Unit(benchmark::kMillisecond);

}  // namespace
