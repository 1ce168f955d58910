// src/naming.h: the names bulgekit gives objects of a scene that have none (internal; the rule
// is in docs/scenes.md, "Names").
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace bulgekit {

// `name`, or `kind` followed by `index` ("node3", "skin0") when `name` is empty.
[[nodiscard]] inline std::string nameOr(std::string_view name, std::string_view kind,
                                        std::int64_t index) {
  if (!name.empty()) return std::string(name);
  std::string out(kind);
  out += std::to_string(index);
  return out;
}

}  // namespace bulgekit
