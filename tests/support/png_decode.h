// PNG files decoded with cairo, as a reader independent of the code that wrote
// them: shared by the plot and render tests.
#pragma once

#include <cstdint>
#include <vector>

namespace bulgekit::testing {

// 8-bit RGBA with straight alpha (un-premultiplied, so colours compare).
struct DecodedPng {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  // empty when the bytes were no PNG
  [[nodiscard]] const std::uint8_t* at(int x, int y) const {
    return &rgba[(static_cast<std::size_t>(y) * width + x) * 4];
  }
  // Rec. 709 luma of a pixel, 0 to 255.
  [[nodiscard]] double luminance(int x, int y) const {
    const std::uint8_t* p = at(x, y);
    return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
  }
};

[[nodiscard]] DecodedPng decodePng(const std::vector<std::uint8_t>& bytes);

}  // namespace bulgekit::testing
