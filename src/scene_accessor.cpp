// The scene layer's accessor tables and decoding: which component types and
// element types glTF 2.0 allows, the range checks that make an accessor safe to
// read, and decoding its data into doubles (docs/scenes.md).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "scene_impl.h"
#include "scene_read.h"

namespace bulgekit {

namespace {

// Elements an accessor without a bufferView (all zeros) may have: 64 Mi,
// far beyond any mesh, and small enough to allocate.
constexpr std::size_t kMaxDatalessCount = std::size_t{1} << 26;

bool isMatrix(int type) {
  return type == TINYGLTF_TYPE_MAT2 || type == TINYGLTF_TYPE_MAT3 || type == TINYGLTF_TYPE_MAT4;
}

// How one element lies in memory. Matrix columns start on 4-byte boundaries
// (glTF 2.0, "Data Alignment"), which pads MAT2/MAT3 of bytes and MAT3 of shorts.
struct ElementLayout {
  std::size_t size = 0;
  int columns = 1;
  int rows = 1;
  std::size_t column_stride = 0;
};

ElementLayout layoutOf(int type, int component_type) {
  ElementLayout layout;
  const std::size_t component = componentSize(component_type);
  const int components = componentsOf(type);
  if (isMatrix(type)) {
    const int n = type == TINYGLTF_TYPE_MAT2 ? 2 : type == TINYGLTF_TYPE_MAT3 ? 3 : 4;
    layout.columns = n;
    layout.rows = n;
    layout.column_stride = (static_cast<std::size_t>(n) * component + 3) / 4 * 4;
  } else {
    layout.columns = 1;
    layout.rows = components;
    layout.column_stride = static_cast<std::size_t>(components) * component;
  }
  layout.size = layout.column_stride * static_cast<std::size_t>(layout.columns);
  return layout;
}

double readComponent(const std::uint8_t* p, int type, bool normalized) {
  switch (type) {
    case kByte: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case kUnsignedByte: {
      std::uint8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? v / 255.0 : v;
    }
    case kShort: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case kUnsignedShort: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case kUnsignedInt: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case kFloat: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default:
      return 0;
  }
}

}  // namespace

std::string componentName(int type) {
  switch (type) {
    case kByte:
      return "BYTE";
    case kUnsignedByte:
      return "UNSIGNED_BYTE";
    case kShort:
      return "SHORT";
    case kUnsignedShort:
      return "UNSIGNED_SHORT";
    case TINYGLTF_COMPONENT_TYPE_INT:
      return "INT";
    case kUnsignedInt:
      return "UNSIGNED_INT";
    case kFloat:
      return "FLOAT";
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
      return "DOUBLE";
    default:
      return std::to_string(type);
  }
}

std::string typeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return std::to_string(type);
  }
}

// Only the component types glTF 2.0 allows; 0 for any other.
std::size_t componentSize(int type) {
  switch (type) {
    case kByte:
    case kUnsignedByte:
      return 1;
    case kShort:
    case kUnsignedShort:
      return 2;
    case kUnsignedInt:
    case kFloat:
      return 4;
    default:
      return 0;
  }
}

// The range checks that make decodeAccessor safe. Message without the scene name.
std::optional<std::string> checkAccessor(const tinygltf::Model& model, int index) {
  const tinygltf::Accessor& a = model.accessors[static_cast<std::size_t>(index)];
  const std::string what = "accessor " + std::to_string(index);
  if (componentSize(a.componentType) == 0) {
    return what + " has component type " + componentName(a.componentType) +
           ", which glTF 2.0 does not allow";
  }
  if (componentsOf(a.type) == 0) return what + " has an unknown type " + typeName(a.type);
  if (a.count == 0) return what + " has count 0 (glTF requires at least 1)";
  if (a.normalized && a.componentType != kByte && a.componentType != kUnsignedByte &&
      a.componentType != kShort && a.componentType != kUnsignedShort) {
    return what + " is normalized, which only byte and short components may be";
  }
  const ElementLayout layout = layoutOf(a.type, a.componentType);
  if (a.bufferView < 0 && a.count > kMaxDatalessCount) {
    // Without a view nothing bounds the count by the file's size.
    return what + " has no data and a count of " + std::to_string(a.count) + ", more than the " +
           std::to_string(kMaxDatalessCount) + " bulgekit reads";
  }
  if (a.bufferView >= 0) {
    if (static_cast<std::size_t>(a.bufferView) >= model.bufferViews.size()) {
      return what + " refers to bufferView " + std::to_string(a.bufferView) + ", but there are " +
             std::to_string(model.bufferViews.size());
    }
    const tinygltf::BufferView& view = model.bufferViews[static_cast<std::size_t>(a.bufferView)];
    const std::size_t stride = view.byteStride != 0 ? view.byteStride : layout.size;
    if (stride < layout.size) {
      return what + ": bufferView " + std::to_string(a.bufferView) + " has byteStride " +
             std::to_string(view.byteStride) + ", less than one " + typeName(a.type) + " of " +
             componentName(a.componentType) + " (" + std::to_string(layout.size) + " bytes)";
    }
    if (a.byteOffset % componentSize(a.componentType) != 0) {
      return what + " has byteOffset " + std::to_string(a.byteOffset) +
             ", not a multiple of its component size";
    }
    const Wide end = Wide(a.byteOffset) + Wide(stride) * Wide(a.count - 1) + Wide(layout.size);
    if (end > Wide(view.byteLength)) {
      return what + ": its data runs past the end of bufferView " + std::to_string(a.bufferView) +
             " (" + std::to_string(a.count) + " elements from byte " +
             std::to_string(a.byteOffset) + " need " +
             (end > Wide(std::numeric_limits<std::uint64_t>::max())
                  ? std::string("more than 2^64")
                  : std::to_string(static_cast<std::uint64_t>(end))) +
             " bytes; the view has " + std::to_string(view.byteLength) + ")";
    }
  }
  if (a.sparse.isSparse) {
    const auto& s = a.sparse;
    if (s.count < 1 || static_cast<std::size_t>(s.count) > a.count) {
      return what + " has a sparse count of " + std::to_string(s.count) + " for " +
             std::to_string(a.count) + " elements";
    }
    const std::size_t index_size =
        (s.indices.componentType == kUnsignedByte || s.indices.componentType == kUnsignedShort ||
         s.indices.componentType == kUnsignedInt)
            ? componentSize(s.indices.componentType)
            : 0;
    if (index_size == 0) {
      return what + ": sparse indices have component type " +
             componentName(s.indices.componentType) + " (unsigned byte, short or int required)";
    }
    const auto check_view = [&](int view_index, int offset, std::size_t bytes,
                                const char* part) -> std::optional<std::string> {
      if (view_index < 0 || static_cast<std::size_t>(view_index) >= model.bufferViews.size()) {
        return what + ": sparse " + part + " refer to bufferView " + std::to_string(view_index) +
               ", but there are " + std::to_string(model.bufferViews.size());
      }
      const auto& view = model.bufferViews[static_cast<std::size_t>(view_index)];
      if (offset < 0 || Wide(static_cast<unsigned>(offset)) + Wide(bytes) > Wide(view.byteLength)) {
        return what + ": sparse " + part + " run past the end of bufferView " +
               std::to_string(view_index);
      }
      return std::nullopt;
    };
    if (auto e = check_view(s.indices.bufferView, s.indices.byteOffset,
                            index_size * static_cast<std::size_t>(s.count), "indices")) {
      return e;
    }
    if (auto e = check_view(s.values.bufferView, s.values.byteOffset,
                            layout.size * static_cast<std::size_t>(s.count), "values")) {
      return e;
    }
  }
  return std::nullopt;
}

bool allFinite(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

int componentsOf(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT2:
      return 4;
    case TINYGLTF_TYPE_MAT3:
      return 9;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

std::optional<std::string> decodeAccessor(const tinygltf::Model& model, int index,
                                          std::vector<double>& out) {
  out.clear();
  if (index < 0 || static_cast<std::size_t>(index) >= model.accessors.size()) {
    return "accessor " + std::to_string(index) + " does not exist (there are " +
           std::to_string(model.accessors.size()) + ")";
  }
  if (auto error = checkAccessor(model, index)) return error;
  const tinygltf::Accessor& a = model.accessors[static_cast<std::size_t>(index)];
  const int components = componentsOf(a.type);
  const ElementLayout layout = layoutOf(a.type, a.componentType);
  const std::size_t component = componentSize(a.componentType);
  out.assign(a.count * static_cast<std::size_t>(components), 0.0);

  const auto read_elements = [&](const std::uint8_t* base, std::size_t stride, std::size_t count,
                                 const auto& destination) {
    for (std::size_t e = 0; e < count; ++e) {
      const std::uint8_t* p = base + e * stride;
      double* o = destination(e);
      for (int c = 0; c < layout.columns; ++c) {
        for (int r = 0; r < layout.rows; ++r) {
          o[c * layout.rows + r] =
              readComponent(p + static_cast<std::size_t>(c) * layout.column_stride +
                                static_cast<std::size_t>(r) * component,
                            a.componentType, a.normalized);
        }
      }
    }
  };

  if (a.bufferView >= 0) {
    const auto& view = model.bufferViews[static_cast<std::size_t>(a.bufferView)];
    const auto& buffer = model.buffers[static_cast<std::size_t>(view.buffer)];
    const std::size_t stride = view.byteStride != 0 ? view.byteStride : layout.size;
    read_elements(
        buffer.data.data() + view.byteOffset + a.byteOffset, stride, a.count,
        [&](std::size_t e) { return out.data() + e * static_cast<std::size_t>(components); });
  }
  if (a.sparse.isSparse) {
    const auto& s = a.sparse;
    const auto& index_view = model.bufferViews[static_cast<std::size_t>(s.indices.bufferView)];
    const auto& index_buffer = model.buffers[static_cast<std::size_t>(index_view.buffer)];
    const std::uint8_t* indices = index_buffer.data.data() + index_view.byteOffset +
                                  static_cast<std::size_t>(s.indices.byteOffset);
    const std::size_t index_size = componentSize(s.indices.componentType);
    std::vector<std::size_t> targets(static_cast<std::size_t>(s.count));
    for (std::size_t i = 0; i < targets.size(); ++i) {
      const double v = readComponent(indices + i * index_size, s.indices.componentType, false);
      if (v >= static_cast<double>(a.count)) {
        return "accessor " + std::to_string(index) + ": sparse index " +
               std::to_string(static_cast<std::uint64_t>(v)) + " is out of range (count " +
               std::to_string(a.count) + ")";
      }
      targets[i] = static_cast<std::size_t>(v);
    }
    const auto& value_view = model.bufferViews[static_cast<std::size_t>(s.values.bufferView)];
    const auto& value_buffer = model.buffers[static_cast<std::size_t>(value_view.buffer)];
    read_elements(value_buffer.data.data() + value_view.byteOffset +
                      static_cast<std::size_t>(s.values.byteOffset),
                  layout.size, targets.size(), [&](std::size_t e) {
                    return out.data() + targets[e] * static_cast<std::size_t>(components);
                  });
  }
  return std::nullopt;
}

}  // namespace bulgekit
