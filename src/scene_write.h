// src/scene_write.h: what the scene's writers share (internal; scene_deformed.cpp,
// scene_write.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace bulgekit {

// Every value is finite: no NaN, no infinity.
[[nodiscard]] inline bool allFinite(const std::vector<float>& values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

}  // namespace bulgekit
