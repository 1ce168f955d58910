// The scene layer: loading, checking and reading glTF (bulgekit/scene.h).
#include "bulgekit/scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <variant>

#include "posix_file.h"
#include "scene_impl.h"
#include "scene_uri.h"

namespace bulgekit {

namespace {

constexpr int kByte = TINYGLTF_COMPONENT_TYPE_BYTE;
constexpr int kUnsignedByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kShort = TINYGLTF_COMPONENT_TYPE_SHORT;
constexpr int kUnsignedShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kUnsignedInt = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

// Deeper JSON than this is refused before tinygltf sees it: its extras parser
// recurses once per level, so a hostile file could otherwise exhaust the stack.
constexpr int kMaxJsonDepth = 200;

// Elements an accessor without a bufferView (all zeros) may have: 64 Mi,
// far beyond any mesh, and small enough to allocate.
constexpr std::size_t kMaxDatalessCount = std::size_t{1} << 26;

// |sum of weights - 1| above which a vertex counts as not normalised. Float
// weights that were normalised in single precision are well inside it.
constexpr double kWeightTolerance = 1e-4;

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

using Wide = unsigned __int128;  // byte arithmetic that cannot overflow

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

// A name or value from the file, quoted and cut short (docs/scenes.md, "Diagnostics").
std::string quote(std::string_view s) {
  return quoteValue(s);
}

// A message that carries text from the file which bulgekit did not quote itself (tinygltf's,
// the JSON parser's): cut to a few hundred bytes, so that a 70 MB value is not echoed.
std::string shortened(std::string message) {
  constexpr std::size_t kLimit = 300;
  if (message.size() <= kLimit) return message;
  const std::size_t total = message.size();
  std::size_t cut = 200;
  while (cut > 0 && (static_cast<unsigned char>(message[cut]) & 0xC0) == 0x80) --cut;
  message.resize(cut);
  return message + "... (" + std::to_string(total) + " bytes in all)";
}

// tinygltf error text: one message per line, trailing newlines dropped.
std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) lines.push_back(line);
  }
  return lines;
}

std::uint32_t readU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

// --- file access for tinygltf --------------------------------------------------

// What tinygltf may read: only the files bulgekit resolved (src/scene_uri.h) and read itself
// before tinygltf runs, keyed as tinygltf asks for them. tinygltf never touches the file system.
struct FileAccess {
  struct File {
    std::filesystem::path source;  // the file the bytes came from, for telling keys apart
    std::vector<unsigned char> bytes;
    int uses = 0;
  };
  using Files = std::map<std::string, File>;
  Files files;
};

// The name under which tinygltf asks for the file of `uri`: its own decoding (dlib::urldecode,
// where '+' is a space and a bad escape decodes anyway), with no folder in front (the base
// folder given to tinygltf is empty).
std::string tinygltfKey(std::string_view uri) {
  const auto hex = [](char c) -> unsigned {
    if (c >= '0' && c <= '9') return static_cast<unsigned>(c - '0');
    if (c >= 'a' && c <= 'f') return static_cast<unsigned>(c - 'a' + 10);
    if (c >= 'A' && c <= 'F') return static_cast<unsigned>(c - 'A' + 10);
    return 0;
  };
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%' && uri.size() > i + 2) {
      out += static_cast<char>((hex(uri[i + 1]) << 4 | hex(uri[i + 2])) & 0xFF);
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool fsFileExists(const std::string& path, void* user) {
  const auto* access = static_cast<const FileAccess*>(user);
  return access != nullptr && access->files.count(path) > 0;
}

std::string fsExpandPath(const std::string& path, void*) {
  return path;
}

bool fsReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user) {
  auto* access = static_cast<FileAccess*>(user);
  if (access == nullptr || access->files.count(path) == 0) {
    if (err) *err = "not one of the files bulgekit read for the scene";
    return false;
  }
  const auto it = access->files.find(path);
  if (--it->second.uses <= 0) {
    *out = std::move(it->second.bytes);
    access->files.erase(it);
  } else {
    *out = it->second.bytes;
  }
  return true;
}

bool fsWriteWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*) {
  if (err) *err = "bulgekit writes files itself";
  return false;
}

// Images are kept as the file has them (uri or bufferView) and never decoded:
// nothing in bulgekit looks at pixels, and a save must not re-encode them.
bool keepImageAsIs(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                   const unsigned char*, int, void*) {
  return true;
}

// Extensions that change how geometry or animation data is stored; a file that
// requires any other extension only changes looks, which bulgekit passes through.
bool isUnsupportedRequiredExtension(const std::string& name) {
  static const std::set<std::string> kPassThrough = {"KHR_mesh_quantization",
                                                     "KHR_texture_transform",
                                                     "KHR_texture_basisu",
                                                     "EXT_texture_webp",
                                                     "EXT_texture_avif",
                                                     "KHR_materials_unlit",
                                                     "KHR_materials_emissive_strength",
                                                     "KHR_materials_ior",
                                                     "KHR_materials_specular",
                                                     "KHR_materials_transmission",
                                                     "KHR_materials_volume",
                                                     "KHR_materials_clearcoat",
                                                     "KHR_materials_sheen",
                                                     "KHR_materials_iridescence",
                                                     "KHR_materials_anisotropy",
                                                     "KHR_materials_dispersion",
                                                     "KHR_materials_pbrSpecularGlossiness",
                                                     "KHR_lights_punctual",
                                                     "KHR_materials_variants"};
  return kPassThrough.count(name) == 0;
}

}  // namespace

// --- shared helpers ------------------------------------------------------------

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

Diagnostic sceneError(const SceneDocument::Impl& impl, std::string message) {
  Diagnostic d;
  d.severity = Severity::kError;
  d.message = impl.name + ": " + std::move(message);
  return d;
}

Diagnostic sceneWarning(const SceneDocument::Impl& impl, std::string message) {
  Diagnostic d = sceneError(impl, std::move(message));
  d.severity = Severity::kWarning;
  return d;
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

tinygltf::Value jsonToValue(const Json& json) {
  switch (json.type()) {
    case Json::value_t::object: {
      tinygltf::Value::Object object;
      for (const auto& [key, value] : json.items()) object.emplace(key, jsonToValue(value));
      return tinygltf::Value(std::move(object));
    }
    case Json::value_t::array: {
      tinygltf::Value::Array array;
      for (const auto& value : json) array.push_back(jsonToValue(value));
      return tinygltf::Value(std::move(array));
    }
    case Json::value_t::string:
      return tinygltf::Value(json.get<std::string>());
    case Json::value_t::boolean:
      return tinygltf::Value(json.get<bool>());
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned: {
      const auto v = json.get<std::int64_t>();
      if (v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max()) {
        return tinygltf::Value(static_cast<int>(v));
      }
      return tinygltf::Value(static_cast<double>(v));
    }
    case Json::value_t::number_float:
      return tinygltf::Value(json.get<double>());
    default:
      return tinygltf::Value();
  }
}

Json valueToJson(const tinygltf::Value& value) {
  switch (value.Type()) {
    case tinygltf::OBJECT_TYPE: {
      Json object = Json::object();
      for (const auto& [key, v] : value.Get<tinygltf::Value::Object>())
        object[key] = valueToJson(v);
      return object;
    }
    case tinygltf::ARRAY_TYPE: {
      Json array = Json::array();
      for (const auto& v : value.Get<tinygltf::Value::Array>()) array.push_back(valueToJson(v));
      return array;
    }
    case tinygltf::STRING_TYPE:
      return value.Get<std::string>();
    case tinygltf::BOOL_TYPE:
      return value.Get<bool>();
    case tinygltf::INT_TYPE:
      return value.Get<int>();
    case tinygltf::REAL_TYPE:
      return value.Get<double>();
    default:
      return nullptr;
  }
}

std::size_t sourceCount(const SceneDocument::Impl& impl, const char* kind) {
  if (!impl.source.is_object()) return 0;
  const auto it = impl.source.find(kind);
  if (it == impl.source.end() || !it->is_array()) return 0;
  return it->size();
}

void markDirty(SceneDocument::Impl& impl, const char* kind, int index) {
  if (index >= 0 && static_cast<std::size_t>(index) < sourceCount(impl, kind)) {
    impl.dirty[kind].insert(index);
  }
}

namespace {

tinygltf::Value* modelExtras(tinygltf::Model& model, const std::string& kind, int index) {
  const auto at = [&](auto& array) -> tinygltf::Value* {
    if (index < 0 || static_cast<std::size_t>(index) >= array.size()) return nullptr;
    return &array[static_cast<std::size_t>(index)].extras;
  };
  if (kind == "nodes") return at(model.nodes);
  if (kind == "meshes") return at(model.meshes);
  if (kind == "skins") return at(model.skins);
  if (kind == "animations") return at(model.animations);
  return nullptr;
}

}  // namespace

Json objectExtras(const SceneDocument::Impl& impl, const char* kind, int index) {
  if (index >= 0 && static_cast<std::size_t>(index) < sourceCount(impl, kind)) {
    const Json& object = impl.source[kind][static_cast<std::size_t>(index)];
    if (!object.is_object()) return nullptr;
    const auto it = object.find("extras");
    return it == object.end() ? Json() : *it;
  }
  auto* extras = modelExtras(const_cast<tinygltf::Model&>(impl.model), kind, index);
  return extras ? valueToJson(*extras) : Json();
}

void setObjectExtras(SceneDocument::Impl& impl, const char* kind, int index, const Json& extras) {
  if (index >= 0 && static_cast<std::size_t>(index) < sourceCount(impl, kind)) {
    Json& object = impl.source[kind][static_cast<std::size_t>(index)];
    if (object.is_object()) {
      if (extras.is_null()) {
        object.erase("extras");
      } else {
        object["extras"] = extras;
      }
    }
  }
  if (auto* value = modelExtras(impl.model, kind, index)) {
    *value = extras.is_null() ? tinygltf::Value() : jsonToValue(extras);
  }
}

// --- SceneDocument ---------------------------------------------------------------

SceneDocument::SceneDocument() : impl_(std::make_unique<Impl>()) {}
SceneDocument::~SceneDocument() = default;
SceneDocument::SceneDocument(const SceneDocument& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
SceneDocument& SceneDocument::operator=(const SceneDocument& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
SceneDocument::SceneDocument(SceneDocument&& other) noexcept : impl_(std::move(other.impl_)) {
  other.impl_ = nullptr;
}
SceneDocument& SceneDocument::operator=(SceneDocument&& other) noexcept {
  impl_ = std::move(other.impl_);
  return *this;
}

const std::string& SceneDocument::name() const {
  static const std::string kMovedFrom = "(moved-from document)";
  return impl_ ? impl_->name : kMovedFrom;
}

// --- checking the model -----------------------------------------------------------

namespace {

class Checker {
 public:
  Checker(const SceneDocument::Impl& impl, std::vector<Diagnostic>& out)
      : impl_(impl), model_(impl.model), out_(out) {}

  bool run() {
    checkExtensions();
    checkBufferViews();
    for (std::size_t i = 0; i < model_.accessors.size(); ++i) {
      if (auto e = checkAccessor(model_, static_cast<int>(i))) error(*e);
    }
    checkMeshes();
    checkNodes();
    checkSkins();
    checkScenes();
    checkAnimations();
    checkMaterials();
    return ok_;
  }

 private:
  void error(std::string message) {
    out_.push_back(sceneError(impl_, std::move(message)));
    ok_ = false;
  }

  bool inRange(int index, std::size_t size) const {
    return index >= 0 && static_cast<std::size_t>(index) < size;
  }

  // An optional reference (-1 = absent) that must be in range when present.
  void reference(int index, std::size_t size, const std::string& what, const char* kind) {
    if (index != -1 && !inRange(index, size)) {
      error(what + " refers to " + kind + " " + std::to_string(index) + ", but there are " +
            std::to_string(size));
    }
  }

  void checkExtensions() {
    for (const auto& name : model_.extensionsRequired) {
      if (isUnsupportedRequiredExtension(name)) {
        error("requires the extension " + name + ", which bulgekit does not support");
      }
    }
  }

  void checkBufferViews() {
    for (std::size_t i = 0; i < model_.bufferViews.size(); ++i) {
      const auto& view = model_.bufferViews[i];
      const std::string what = "bufferView " + std::to_string(i);
      if (!inRange(view.buffer, model_.buffers.size())) {
        error(what + " refers to buffer " + std::to_string(view.buffer) + ", but there are " +
              std::to_string(model_.buffers.size()));
        continue;
      }
      const auto& buffer = model_.buffers[static_cast<std::size_t>(view.buffer)];
      if (view.byteLength == 0) error(what + " has byteLength 0");
      if (Wide(view.byteOffset) + Wide(view.byteLength) > Wide(buffer.data.size())) {
        error(what + " runs past the end of buffer " + std::to_string(view.buffer) + " (bytes " +
              std::to_string(view.byteOffset) + " + " + std::to_string(view.byteLength) + " of " +
              std::to_string(buffer.data.size()) + ")");
      }
    }
  }

  void checkMeshes() {
    for (std::size_t m = 0; m < model_.meshes.size(); ++m) {
      const auto& mesh = model_.meshes[m];
      const std::string name = "mesh " + std::to_string(m);
      if (mesh.primitives.empty()) error(name + " has no primitives");
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
        const auto& primitive = mesh.primitives[p];
        const std::string what = name + " primitive " + std::to_string(p);
        for (const auto& [attribute, accessor] : primitive.attributes) {
          if (!inRange(accessor, model_.accessors.size())) {
            error(what + ": attribute " + attribute + " refers to accessor " +
                  std::to_string(accessor) + ", but there are " +
                  std::to_string(model_.accessors.size()));
          }
        }
        reference(primitive.indices, model_.accessors.size(), what + ": indices", "accessor");
        reference(primitive.material, model_.materials.size(), what, "material");
        for (std::size_t t = 0; t < primitive.targets.size(); ++t) {
          for (const auto& [attribute, accessor] : primitive.targets[t]) {
            if (!inRange(accessor, model_.accessors.size())) {
              error(what + ": morph target " + std::to_string(t) + " " + attribute +
                    " refers to accessor " + std::to_string(accessor) + ", but there are " +
                    std::to_string(model_.accessors.size()));
            }
          }
        }
        if (primitive.mode < -1 || primitive.mode > TINYGLTF_MODE_TRIANGLE_FAN) {
          error(what + " has an unknown mode " + std::to_string(primitive.mode));
        }
      }
    }
  }

  void checkNodes() {
    const std::size_t n = model_.nodes.size();
    std::vector<int> parent(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& node = model_.nodes[i];
      const std::string what = "node " + std::to_string(i) +
                               (node.name.empty() ? std::string() : " (" + quote(node.name) + ")");
      reference(node.mesh, model_.meshes.size(), what, "mesh");
      reference(node.skin, model_.skins.size(), what, "skin");
      reference(node.camera, model_.cameras.size(), what, "camera");
      for (int child : node.children) {
        if (!inRange(child, n)) {
          error(what + " has child " + std::to_string(child) + ", but there are " +
                std::to_string(n) + " nodes");
        } else if (parent[static_cast<std::size_t>(child)] != -1) {
          error("node " + std::to_string(child) + " has two parents (nodes " +
                std::to_string(parent[static_cast<std::size_t>(child)]) + " and " +
                std::to_string(i) + ")");
        } else if (static_cast<std::size_t>(child) == i) {
          error(what + " is its own child");
        } else {
          parent[static_cast<std::size_t>(child)] = static_cast<int>(i);
        }
      }
      const auto sized = [&](const std::vector<double>& v, std::size_t size, const char* key) {
        if (!v.empty() && v.size() != size) {
          error(what + ": " + key + " has " + std::to_string(v.size()) + " numbers, not " +
                std::to_string(size));
        } else if (!allFinite(v)) {
          error(what + ": " + key + " holds NaN or infinity");
        }
      };
      sized(node.matrix, 16, "matrix");
      sized(node.translation, 3, "translation");
      sized(node.rotation, 4, "rotation");
      sized(node.scale, 3, "scale");
      if (node.rotation.size() == 4 && allFinite(node.rotation)) {
        const double length2 =
            node.rotation[0] * node.rotation[0] + node.rotation[1] * node.rotation[1] +
            node.rotation[2] * node.rotation[2] + node.rotation[3] * node.rotation[3];
        if (length2 < 1e-12) error(what + ": rotation is a zero quaternion");
      }
      if (!allFinite(node.weights)) error(what + ": weights hold NaN or infinity");
    }
    if (!ok_) return;
    // With at most one parent each, the nodes not reachable from a root are
    // exactly those on or below a cycle.
    std::vector<char> seen(n, 0);
    std::vector<int> stack;
    for (std::size_t i = 0; i < n; ++i) {
      if (parent[i] == -1) stack.push_back(static_cast<int>(i));
    }
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      seen[static_cast<std::size_t>(node)] = 1;
      for (int child : model_.nodes[static_cast<std::size_t>(node)].children)
        stack.push_back(child);
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!seen[i]) {
        error("node " + std::to_string(i) + " is part of a cycle in the node hierarchy");
        break;
      }
    }
  }

  void checkSkins() {
    for (std::size_t s = 0; s < model_.skins.size(); ++s) {
      const auto& skin = model_.skins[s];
      const std::string what = "skin " + std::to_string(s) +
                               (skin.name.empty() ? std::string() : " (" + quote(skin.name) + ")");
      if (skin.joints.empty()) error(what + " has no joints");
      std::set<int> unique;
      for (int joint : skin.joints) {
        if (!inRange(joint, model_.nodes.size())) {
          error(what + " has joint " + std::to_string(joint) + ", but there are " +
                std::to_string(model_.nodes.size()) + " nodes");
        } else if (!unique.insert(joint).second) {
          error(what + " lists node " + std::to_string(joint) + " twice");
        }
      }
      reference(skin.skeleton, model_.nodes.size(), what + ": skeleton", "node");
      reference(skin.inverseBindMatrices, model_.accessors.size(), what + ": inverseBindMatrices",
                "accessor");
    }
  }

  void checkScenes() {
    for (std::size_t s = 0; s < model_.scenes.size(); ++s) {
      for (int node : model_.scenes[s].nodes) {
        if (!inRange(node, model_.nodes.size())) {
          error("scene " + std::to_string(s) + " refers to node " + std::to_string(node) +
                ", but there are " + std::to_string(model_.nodes.size()));
        }
      }
    }
    reference(model_.defaultScene, model_.scenes.size(), "the default scene", "scene");
  }

  void checkAnimations() {
    for (std::size_t a = 0; a < model_.animations.size(); ++a) {
      const auto& animation = model_.animations[a];
      const std::string what = "animation " + std::to_string(a);
      for (std::size_t c = 0; c < animation.channels.size(); ++c) {
        const auto& channel = animation.channels[c];
        const std::string where = what + " channel " + std::to_string(c);
        if (!inRange(channel.sampler, animation.samplers.size())) {
          error(where + " refers to sampler " + std::to_string(channel.sampler) +
                ", but there are " + std::to_string(animation.samplers.size()));
        }
        reference(channel.target_node, model_.nodes.size(), where, "node");
      }
      for (std::size_t s = 0; s < animation.samplers.size(); ++s) {
        const auto& sampler = animation.samplers[s];
        const std::string where = what + " sampler " + std::to_string(s);
        if (!inRange(sampler.input, model_.accessors.size())) {
          error(where + ": input refers to accessor " + std::to_string(sampler.input) +
                ", but there are " + std::to_string(model_.accessors.size()));
        }
        if (!inRange(sampler.output, model_.accessors.size())) {
          error(where + ": output refers to accessor " + std::to_string(sampler.output) +
                ", but there are " + std::to_string(model_.accessors.size()));
        }
        if (sampler.interpolation != "LINEAR" && sampler.interpolation != "STEP" &&
            sampler.interpolation != "CUBICSPLINE") {
          error(where + " has unknown interpolation " + quote(sampler.interpolation));
        }
      }
    }
  }

  void checkMaterials() {
    for (std::size_t t = 0; t < model_.textures.size(); ++t) {
      const std::string what = "texture " + std::to_string(t);
      reference(model_.textures[t].source, model_.images.size(), what, "image");
      reference(model_.textures[t].sampler, model_.samplers.size(), what, "sampler");
    }
    for (std::size_t i = 0; i < model_.images.size(); ++i) {
      reference(model_.images[i].bufferView, model_.bufferViews.size(),
                "image " + std::to_string(i), "bufferView");
    }
    for (std::size_t m = 0; m < model_.materials.size(); ++m) {
      const auto& material = model_.materials[m];
      const std::string what = "material " + std::to_string(m);
      const std::size_t textures = model_.textures.size();
      reference(material.pbrMetallicRoughness.baseColorTexture.index, textures, what, "texture");
      reference(material.pbrMetallicRoughness.metallicRoughnessTexture.index, textures, what,
                "texture");
      reference(material.normalTexture.index, textures, what, "texture");
      reference(material.occlusionTexture.index, textures, what, "texture");
      reference(material.emissiveTexture.index, textures, what, "texture");
    }
  }

  const SceneDocument::Impl& impl_;
  const tinygltf::Model& model_;
  std::vector<Diagnostic>& out_;
  bool ok_ = true;
};

// Every index, count, offset and enumerated field of glTF 2.0 that tinygltf reads, checked as
// the 64-bit value the JSON holds before tinygltf narrows it: tinygltf keeps most of them in an
// int and silently truncates (2^32 + 3 becomes 3), or drops a field that is not an integer.
// Whether an index names an existing object is the Checker's job, after tinygltf.
class IndexPrecheck {
 public:
  IndexPrecheck(const Json& root, const std::function<void(std::string)>& error)
      : root_(root), error_(error) {}

  void run() {
    if (root_.contains("scene")) small(root_, "scene", "the default scene");
    each("scenes", "scene",
         [&](const Json& scene, const std::string& what) { smallArray(scene, "nodes", what); });
    each("nodes", "node", [&](const Json& node, const std::string& what) {
      for (const char* key : {"camera", "skin", "mesh"}) small(node, key, what);
      smallArray(node, "children", what);
    });
    each("skins", "skin", [&](const Json& skin, const std::string& what) {
      for (const char* key : {"inverseBindMatrices", "skeleton"}) small(skin, key, what);
      smallArray(skin, "joints", what);
    });
    each("meshes", "mesh", [&](const Json& mesh, const std::string& what) {
      items(mesh, "primitives", what + " primitive",
            [&](const Json& primitive, const std::string& where) {
              smallObject(primitive, "attributes", where);
              for (const char* key : {"indices", "material", "mode"}) small(primitive, key, where);
              items(primitive, "targets", where + " morph target",
                    [&](const Json& target, const std::string& at) {
                      if (target.is_object()) {
                        for (const auto& [name, value] : target.items())
                          smallValue(value, name, at);
                      }
                    });
            });
    });
    each("accessors", "accessor", [&](const Json& accessor, const std::string& what) {
      for (const char* key : {"bufferView", "componentType"}) small(accessor, key, what);
      for (const char* key : {"byteOffset", "count"}) large(accessor, key, what);
      const auto sparse = accessor.find("sparse");
      if (sparse == accessor.end() || !sparse->is_object()) return;
      const std::string where = what + " sparse";
      small(*sparse, "count", where);
      for (const char* part : {"indices", "values"}) {
        const auto it = sparse->find(part);
        if (it == sparse->end() || !it->is_object()) continue;
        const std::string at = where + " " + part;
        for (const char* key : {"bufferView", "byteOffset", "componentType"}) small(*it, key, at);
      }
    });
    each("bufferViews", "bufferView", [&](const Json& view, const std::string& what) {
      for (const char* key : {"buffer", "target"}) small(view, key, what);
      for (const char* key : {"byteOffset", "byteLength", "byteStride"}) large(view, key, what);
    });
    each("buffers", "buffer",
         [&](const Json& buffer, const std::string& what) { large(buffer, "byteLength", what); });
    each("animations", "animation", [&](const Json& animation, const std::string& what) {
      items(animation, "channels", what + " channel",
            [&](const Json& channel, const std::string& where) {
              small(channel, "sampler", where);
              const auto target = channel.find("target");
              if (target != channel.end() && target->is_object())
                small(*target, "node", where + " target");
            });
      items(animation, "samplers", what + " sampler",
            [&](const Json& sampler, const std::string& where) {
              for (const char* key : {"input", "output"}) small(sampler, key, where);
            });
    });
    each("images", "image",
         [&](const Json& image, const std::string& what) { small(image, "bufferView", what); });
    each("textures", "texture", [&](const Json& texture, const std::string& what) {
      for (const char* key : {"sampler", "source"}) small(texture, key, what);
    });
    each("samplers", "sampler", [&](const Json& sampler, const std::string& what) {
      for (const char* key : {"magFilter", "minFilter", "wrapS", "wrapT"})
        small(sampler, key, what);
    });
    each("materials", "material", [&](const Json& material, const std::string& what) {
      const auto texture_info = [&](const Json& owner, const char* key) {
        const auto it = owner.find(key);
        if (it == owner.end() || !it->is_object()) return;
        for (const char* field : {"index", "texCoord"}) small(*it, field, what + " " + key);
      };
      for (const char* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) {
        texture_info(material, key);
      }
      const auto pbr = material.find("pbrMetallicRoughness");
      if (pbr != material.end() && pbr->is_object()) {
        for (const char* key : {"baseColorTexture", "metallicRoughnessTexture"}) {
          texture_info(*pbr, key);
        }
      }
    });
    if (suppressed_ > 0) {
      error_("and " + std::to_string(suppressed_) + " more fields like these");
    }
  }

 private:
  // A hostile file may hold millions of bad fields; the first few say enough.
  static constexpr int kMaxReported = 20;
  // tinygltf keeps these in an int.
  static constexpr std::uint64_t kIntMax = std::numeric_limits<std::int32_t>::max();
  // And these in a size_t, which holds any integer the JSON parser keeps as one.
  static constexpr std::uint64_t kSizeMax = std::numeric_limits<std::uint64_t>::max();

  template <typename F>
  void each(const char* kind, const char* singular, const F& f) {
    const auto it = root_.find(kind);
    if (it == root_.end() || !it->is_array()) return;
    for (std::size_t i = 0; i < it->size(); ++i) {
      if ((*it)[i].is_object()) f((*it)[i], std::string(singular) + " " + std::to_string(i));
    }
  }

  template <typename F>
  void items(const Json& owner, const char* key, const std::string& what, const F& f) {
    const auto it = owner.find(key);
    if (it == owner.end() || !it->is_array()) return;
    for (std::size_t i = 0; i < it->size(); ++i) {
      if ((*it)[i].is_object()) f((*it)[i], what + " " + std::to_string(i));
    }
  }

  static std::string describe(const Json& value) {
    switch (value.type()) {
      case Json::value_t::string:
        return "the string " + quoteValue(value.get_ref<const std::string&>());
      case Json::value_t::array:
        return "an array";
      case Json::value_t::object:
        return "an object";
      case Json::value_t::boolean:
        return value.get<bool>() ? "true" : "false";
      case Json::value_t::null:
        return "null";
      default:
        return value.dump();
    }
  }

  void check(const Json& value, const std::string& key, const std::string& what,
             std::uint64_t max) {
    const std::string name = what + ": " + quoteValue(key);
    if (value.is_number_unsigned()) {
      const std::uint64_t v = value.get<std::uint64_t>();
      if (v > max) {
        report(name + " is " + std::to_string(v) +
               ", more than the largest value bulgekit reads (" + std::to_string(max) + ")");
      }
    } else if (value.is_number_integer()) {
      report(name + " is " + std::to_string(value.get<std::int64_t>()) +
             ", but it must not be negative");
    } else {
      report(name + " must be a whole number, not " + describe(value));
    }
  }

  void small(const Json& owner, const char* key, const std::string& what) {
    const auto it = owner.find(key);
    if (it != owner.end()) check(*it, key, what, kIntMax);
  }
  void large(const Json& owner, const char* key, const std::string& what) {
    const auto it = owner.find(key);
    if (it != owner.end()) check(*it, key, what, kSizeMax);
  }
  void smallValue(const Json& value, const std::string& key, const std::string& what) {
    check(value, key, what, kIntMax);
  }
  void smallArray(const Json& owner, const char* key, const std::string& what) {
    const auto it = owner.find(key);
    if (it == owner.end() || !it->is_array()) return;
    for (std::size_t i = 0; i < it->size(); ++i) {
      check((*it)[i], std::string(key) + "[" + std::to_string(i) + "]", what, kIntMax);
    }
  }
  void smallObject(const Json& owner, const char* key, const std::string& what) {
    const auto it = owner.find(key);
    if (it == owner.end() || !it->is_object()) return;
    for (const auto& [name, value] : it->items()) {
      check(value, std::string(key) + "." + name, what, kIntMax);
    }
  }

  void report(std::string message) {
    if (++reported_ <= kMaxReported) {
      error_(std::move(message));
    } else {
      ++suppressed_;
    }
  }

  const Json& root_;
  const std::function<void(std::string)>& error_;
  int reported_ = 0;
  std::size_t suppressed_ = 0;
};

// The media types of the data: URIs tinygltf decodes (IsDataURI); any other data: URI it
// would take for a file name.
constexpr const char* kDecodedDataUris[] = {"data:application/octet-stream;base64,",
                                            "data:application/gltf-buffer;base64,",
                                            "data:image/jpeg;base64,",
                                            "data:image/png;base64,",
                                            "data:image/bmp;base64,",
                                            "data:image/gif;base64,",
                                            "data:text/plain;base64,"};

// The header tinygltf decodes `uri` by, or empty when it does not.
std::string_view decodedDataUriHeader(std::string_view uri) {
  for (const char* header : kDecodedDataUris) {
    if (uri.rfind(header, 0) == 0) return header;
  }
  return {};
}

// How many bytes a base64 payload decodes to, found without decoding it; nullopt when it is
// not base64 (padding optional, as tinygltf reads it).
std::optional<std::uint64_t> base64Size(std::string_view payload) {
  std::size_t length = payload.size();
  std::size_t padding = 0;
  while (padding < 2 && length > 0 && payload[length - 1] == '=') {
    --length;
    ++padding;
  }
  for (std::size_t i = 0; i < length; ++i) {
    const char c = payload[i];
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '/') return std::nullopt;
  }
  if (length % 4 == 1 || (padding > 0 && (length + padding) % 4 != 0)) return std::nullopt;
  return std::uint64_t{length / 4} * 3 + (length % 4 == 0 ? 0 : length % 4 - 1);
}

// Checks on the JSON that must come before tinygltf reads it, because tinygltf
// itself would read out of bounds, drop objects silently (so that indices no
// longer match the file) or reach for files it must not.
//
// The external files a scene names are resolved and read here (src/scene_uri.h), into
// `access`, so that tinygltf reads nothing itself; `roots` is null for a scene held in memory.
bool precheckJson(const SceneDocument::Impl& impl, const Json& root, bool is_glb,
                  const SceneRoots* roots, FileAccess& access, std::vector<Diagnostic>& out) {
  bool ok = true;
  const auto error = [&](std::string message) {
    out.push_back(sceneError(impl, std::move(message)));
    ok = false;
  };
  const auto array = [&](const char* key) -> const Json* {
    const auto it = root.find(key);
    if (it == root.end()) return nullptr;
    if (!it->is_array()) {
      error(std::string("\"") + key + "\" is not an array");
      return nullptr;
    }
    return &*it;
  };
  const auto index_of = [](const Json& object, const char* key) -> std::optional<std::int64_t> {
    if (!object.is_object()) return std::nullopt;
    const auto it = object.find(key);
    if (it == object.end() || !it->is_number_integer()) return std::nullopt;
    return it->get<std::int64_t>();
  };
  const auto size_of = [](const Json& object, const char* key) -> std::uint64_t {
    if (!object.is_object()) return 0;
    const auto it = object.find(key);
    if (it == object.end() || !it->is_number_unsigned()) return 0;
    return it->get<std::uint64_t>();
  };

  const auto asset = root.find("asset");
  if (asset == root.end() || !asset->is_object()) {
    error("not a glTF file: it has no \"asset\" object");
    return false;
  }
  const auto version = asset->find("version");
  if (version == asset->end() || !version->is_string()) {
    error("not a glTF file: \"asset\" has no \"version\"");
  } else if (version->get<std::string>().rfind("2.", 0) != 0) {
    const std::string& text = version->get_ref<const std::string&>();
    const bool plain = text.size() <= 16 && std::all_of(text.begin(), text.end(), [](char c) {
                         return std::isalnum(static_cast<unsigned char>(c)) || c == '.';
                       });
    error("glTF version " + (plain ? text : quote(text)) + " is not supported (2.x is)");
  }
  const std::function<void(std::string)> index_error = error;
  IndexPrecheck(root, index_error).run();
  if (!ok) return false;
  const auto warning = [&](std::string message) {
    out.push_back(sceneWarning(impl, std::move(message)));
  };
  // Registers bytes for tinygltf under the key it will ask for; false when two uris that name
  // different files would share a key.
  const auto provide = [&](const std::string& uri, const std::filesystem::path& source,
                           std::vector<unsigned char> bytes) {
    auto [it, inserted] = access.files.try_emplace(tinygltfKey(uri));
    if (!inserted && it->second.source != source) return false;
    if (inserted) {
      it->second.source = source;
      it->second.bytes = std::move(bytes);
    }
    ++it->second.uses;
    return true;
  };
  // What tinygltf is given for an image: never read (nothing in bulgekit looks at pixels), so a
  // byte in its place.
  const std::vector<unsigned char> kUnreadImage{0};

  const Json* buffers = array("buffers");
  const Json* views = array("bufferViews");
  if (buffers) {
    for (std::size_t i = 0; i < buffers->size(); ++i) {
      const Json& buffer = (*buffers)[i];
      const auto uri = buffer.is_object() ? buffer.find("uri") : buffer.end();
      const bool has_uri = buffer.is_object() && uri != buffer.end() && uri->is_string();
      const std::string what = "buffer " + std::to_string(i);
      if (!has_uri) {
        if (!(is_glb && i == 0)) {
          error(what + " has no uri" +
                (is_glb ? " (only the first buffer of a .glb may use its BIN chunk)" : ""));
        }
        continue;
      }
      const std::string& text = uri->get_ref<const std::string&>();
      const auto length_it = buffer.find("byteLength");
      if (length_it == buffer.end()) {
        error(what + " has no byteLength");
        continue;
      }
      const std::uint64_t length = length_it->get<std::uint64_t>();
      if (text.rfind("data:", 0) == 0) {
        const std::string_view header = decodedDataUriHeader(text);
        const std::optional<std::uint64_t> size =
            header.empty() ? std::nullopt
                           : base64Size(std::string_view(text).substr(header.size()));
        if (header.empty()) {
          error(what + ": its uri " + quote(text) +
                " is not a data: URI glTF allows for a buffer (base64, of "
                "application/octet-stream or application/gltf-buffer)");
        } else if (!size) {
          error(what + ": its data: URI " + quote(text) + " is not valid base64");
        } else if (*size != length) {
          error(what + ": its data: URI holds " + std::to_string(*size) +
                " bytes, but its byteLength is " + std::to_string(length));
        }
        continue;
      }
      if (roots == nullptr) {
        error(what + " refers to the external file " + quote(text) +
              ", which cannot be read for a scene held in memory");
        continue;
      }
      ResourceRead read = readSceneResource(text, *roots, length);
      if (!read.bytes) {
        error(what + ": uri " + quote(text) + " " + read.error);
      } else if (read.bytes->size() != length) {
        error(what + ": uri " + quote(text) + " names a file of " +
              std::to_string(read.bytes->size()) + " bytes, but its byteLength is " +
              std::to_string(length));
      } else {
        std::vector<unsigned char> bytes(read.bytes->begin(), read.bytes->end());
        std::string().swap(*read.bytes);
        if (!provide(text, read.path, std::move(bytes))) {
          error(what + ": uri " + quote(text) +
                " names a different file than another buffer's uri that tinygltf reads as the "
                "same name; rename one of the files");
        }
      }
    }
  }
  const auto view_fits = [&](std::int64_t view) {
    if (!views || view < 0 || static_cast<std::size_t>(view) >= views->size()) return false;
    const Json& v = (*views)[static_cast<std::size_t>(view)];
    const auto buffer = index_of(v, "buffer");
    if (!buffer || !buffers || *buffer < 0 ||
        static_cast<std::size_t>(*buffer) >= buffers->size()) {
      return false;
    }
    const std::uint64_t length =
        size_of((*buffers)[static_cast<std::size_t>(*buffer)], "byteLength");
    return Wide(size_of(v, "byteOffset")) + Wide(size_of(v, "byteLength")) <= Wide(length);
  };
  if (const Json* images = array("images")) {
    for (std::size_t i = 0; i < images->size(); ++i) {
      const std::string what = "image " + std::to_string(i);
      if (const auto view = index_of((*images)[i], "bufferView"); view && !view_fits(*view)) {
        error(what + " refers to bufferView " + std::to_string(*view) +
              ", which does not exist or runs past the end of its buffer");
      }
      const Json& image = (*images)[i];
      const auto uri = image.is_object() ? image.find("uri") : image.end();
      if (!image.is_object() || uri == image.end() || !uri->is_string()) continue;
      const std::string& text = uri->get_ref<const std::string&>();
      if (text.rfind("data:", 0) == 0) {
        const std::size_t comma = text.find(',');
        const std::uint64_t payload = comma == std::string::npos ? 0 : text.size() - comma - 1;
        if (payload / 4 * 3 > kMaxImageBytes) {
          error(what + ": its data: URI holds about " + std::to_string(payload / 4 * 3) +
                " bytes, more than the " + std::to_string(kMaxImageBytes) + " an image may have");
        } else if (decodedDataUriHeader(text).empty()) {
          (void)provide(text, text, kUnreadImage);  // kept as it is, never decoded
        }
        continue;
      }
      if (roots == nullptr) {
        (void)provide(text, text, kUnreadImage);  // kept as it is: no folder to look in
        continue;
      }
      const UriResolution resolution = resolveSceneUri(text, *roots);
      if (resolution.missing) {
        warning(what + ": uri " + quote(text) + " " + resolution.error + "; it is kept as it is");
        (void)provide(text, text, kUnreadImage);
      } else if (!resolution.path) {
        error(what + ": uri " + quote(text) + " " + resolution.error);
      } else if (resolution.size > kMaxImageBytes) {
        error(what + ": uri " + quote(text) + " is refused: the file is " +
              std::to_string(resolution.size) + " bytes, more than the " +
              std::to_string(kMaxImageBytes) + " an image may have");
      } else {
        (void)provide(text, *resolution.path, kUnreadImage);
      }
    }
  }
  const Json* accessors = array("accessors");
  if (const Json* meshes = array("meshes")) {
    for (std::size_t m = 0; m < meshes->size(); ++m) {
      const Json& mesh = (*meshes)[m];
      const auto primitives = mesh.is_object() ? mesh.find("primitives") : mesh.end();
      if (!mesh.is_object() || primitives == mesh.end() || !primitives->is_array() ||
          primitives->empty()) {
        error("mesh " + std::to_string(m) + " has no primitives");
        continue;
      }
      for (std::size_t p = 0; p < primitives->size(); ++p) {
        const Json& primitive = (*primitives)[p];
        const std::string what = "mesh " + std::to_string(m) + " primitive " + std::to_string(p);
        const auto attributes =
            primitive.is_object() ? primitive.find("attributes") : primitive.end();
        if (!primitive.is_object() || attributes == primitive.end() || !attributes->is_object()) {
          error(what + " has no attributes");
          continue;
        }
        if (const auto indices = index_of(primitive, "indices")) {
          const std::size_t count = accessors ? accessors->size() : 0;
          if (*indices < 0 || static_cast<std::size_t>(*indices) >= count) {
            error(what + ": indices refer to accessor " + std::to_string(*indices) +
                  ", but there are " + std::to_string(count));
          } else if (const auto view =
                         index_of((*accessors)[static_cast<std::size_t>(*indices)], "bufferView");
                     !view || !views || *view < 0 ||
                     static_cast<std::size_t>(*view) >= views->size()) {
            error(what + ": the indices accessor " + std::to_string(*indices) +
                  " has no valid bufferView");
          }
        }
      }
    }
  }
  return ok;
}

}  // namespace

// --- reading the model -----------------------------------------------------------

namespace {

struct BulgeRead {
  std::optional<BulgeAttributes> attributes;
  std::optional<std::int32_t> code;  // a valid bulge_code, even when another key is bad
  std::optional<std::string> error;
};

// DESIGN.md §4. Integral numbers are accepted for bulge_code even when written
// as 5.0, and 0/1 for bulge_mirror, because exporters (Blender's among them)
// do not always keep the JSON type of a custom property.
BulgeRead parseBulgeExtras(const Json& extras) {
  BulgeRead read;
  if (!extras.is_object()) return read;
  const auto code = extras.find("bulge_code");
  if (code == extras.end()) return read;
  BulgeAttributes attributes;
  const auto fail = [&](std::string message) {
    read.error = std::move(message);
    return read;
  };
  if (code->is_number_integer()) {
    if (code->is_number_unsigned()
            ? code->get<std::uint64_t>() > 2147483647u
            : (code->get<std::int64_t>() < 0 || code->get<std::int64_t>() > 2147483647)) {
      return fail("bulge_code " + code->dump() + " is outside 0..2147483647");
    }
    attributes.code = static_cast<std::int32_t>(code->get<std::int64_t>());
  } else if (code->is_number_float()) {
    const double v = code->get<double>();
    if (!std::isfinite(v) || v != std::floor(v)) {
      return fail("bulge_code must be an integer, not " + code->dump());
    }
    if (v < 0 || v > 2147483647.0)
      return fail("bulge_code " + code->dump() + " is outside 0..2147483647");
    attributes.code = static_cast<std::int32_t>(v);
  } else {
    return fail("bulge_code must be an integer, not " + code->dump());
  }
  read.code = attributes.code;
  if (const auto f = extras.find("bulge_factor"); f != extras.end()) {
    if (!f->is_number() || !std::isfinite(f->get<double>())) {
      return fail("bulge_factor must be a number, not " + f->dump());
    }
    attributes.factor = f->get<double>();
  }
  if (const auto a = extras.find("bulge_angle"); a != extras.end()) {
    if (!a->is_number() || !std::isfinite(a->get<double>())) {
      return fail("bulge_angle must be a number of degrees, not " + a->dump());
    }
    if (a->get<double>() < 0) return fail("bulge_angle must not be negative, not " + a->dump());
    attributes.angle = a->get<double>();
  }
  if (const auto m = extras.find("bulge_mirror"); m != extras.end()) {
    if (m->is_boolean()) {
      attributes.mirror = m->get<bool>();
    } else if (m->is_number_integer() &&
               (m->get<std::int64_t>() == 0 || m->get<std::int64_t>() == 1)) {
      attributes.mirror = m->get<std::int64_t>() == 1;
    } else {
      return fail("bulge_mirror must be true or false, not " + m->dump());
    }
  }
  if (const auto d = extras.find("bulge_driver"); d != extras.end()) {
    if (!d->is_string())
      return fail("bulge_driver must be a joint name (a string), not " + d->dump());
    attributes.driver = d->get<std::string>();
  }
  read.attributes = std::move(attributes);
  return read;
}

struct AttributeRead {
  std::vector<double> values;
  bool present = false;
};

class PrimitiveReader {
 public:
  PrimitiveReader(SceneDocument::Impl& impl, std::vector<Diagnostic>& out)
      : impl_(impl), model_(impl.model), out_(out) {
    quantized_ = std::find(model_.extensionsUsed.begin(), model_.extensionsUsed.end(),
                           "KHR_mesh_quantization") != model_.extensionsUsed.end();
  }

  bool read() {
    impl_.primitives.clear();
    for (std::size_t n = 0; n < model_.nodes.size(); ++n) {
      const auto& node = model_.nodes[n];
      if (node.mesh < 0 || node.skin < 0) continue;
      const auto& mesh = model_.meshes[static_cast<std::size_t>(node.mesh)];
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
        readPrimitive(static_cast<int>(n), node.mesh, static_cast<int>(p));
      }
    }
    if (renormalised_ > 0) {
      out_.push_back(sceneWarning(impl_, "skin weights of " + std::to_string(renormalised_) +
                                             (renormalised_ == 1 ? " vertex do" : " vertices do") +
                                             " not sum to 1 and were renormalised"));
    }
    if (unweighted_ > 0) {
      out_.push_back(sceneWarning(
          impl_,
          std::to_string(unweighted_) + (unweighted_ == 1 ? " vertex has" : " vertices have") +
              " no skin weight and " + (unweighted_ == 1 ? "was" : "were") +
              " bound to the first joint of " + (unweighted_ == 1 ? "its" : "their") + " skin"));
    }
    return ok_;
  }

 private:
  void error(const std::string& where, std::string message) {
    out_.push_back(sceneError(impl_, where + ": " + std::move(message)));
    ok_ = false;
  }

  // Reads attribute `name`, checking type and component type; nullopt on error.
  std::optional<AttributeRead> attribute(const tinygltf::Primitive& primitive,
                                         const std::string& where, const std::string& name,
                                         int type, const std::vector<std::pair<int, bool>>& allowed,
                                         const std::string& allowed_text) {
    AttributeRead read;
    const auto it = primitive.attributes.find(name);
    if (it == primitive.attributes.end()) return read;
    read.present = true;
    const auto& accessor = model_.accessors[static_cast<std::size_t>(it->second)];
    const std::string what = name + " (accessor " + std::to_string(it->second) + ")";
    if (accessor.type != type) {
      error(where, what + " is " + typeName(accessor.type) + ", not " + typeName(type));
      return std::nullopt;
    }
    const bool allowed_type =
        std::any_of(allowed.begin(), allowed.end(), [&](const std::pair<int, bool>& a) {
          return a.first == accessor.componentType && a.second == accessor.normalized;
        });
    if (!allowed_type) {
      error(where, what + " has component type " + componentName(accessor.componentType) +
                       (accessor.normalized ? " (normalized)" : "") + "; " + name + " must be " +
                       allowed_text);
      return std::nullopt;
    }
    if (auto e = decodeAccessor(model_, it->second, read.values)) {
      error(where, *e);
      return std::nullopt;
    }
    if (!allFinite(read.values)) {
      error(where, what + " holds NaN or infinity");
      return std::nullopt;
    }
    return read;
  }

  void readPrimitive(int node, int mesh_index, int primitive_index) {
    const auto& mesh = model_.meshes[static_cast<std::size_t>(mesh_index)];
    const auto& primitive = mesh.primitives[static_cast<std::size_t>(primitive_index)];
    const int skin_index = model_.nodes[static_cast<std::size_t>(node)].skin;
    const std::string mesh_name =
        mesh.name.empty() ? "mesh" + std::to_string(mesh_index) : mesh.name;
    const std::string name = mesh_name + "[" + std::to_string(primitive_index) + "]";
    const std::string where =
        "mesh " + quote(mesh_name) + " primitive " + std::to_string(primitive_index);
    const int mode = primitive.mode == -1 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES) {
      static const char* const kModes[] = {"POINTS",      "LINES",     "LINE_LOOP",
                                           "LINE_STRIP",  "TRIANGLES", "TRIANGLE_STRIP",
                                           "TRIANGLE_FAN"};
      out_.push_back(sceneWarning(
          impl_, where + ": mode " + kModes[mode] + " is not supported (only TRIANGLES); skipped"));
      return;
    }
    using Allowed = std::vector<std::pair<int, bool>>;
    Allowed position_types = {{kFloat, false}};
    Allowed normal_types = {{kFloat, false}};
    std::string position_text = "FLOAT";
    std::string normal_text = "FLOAT";
    if (quantized_) {
      position_types.insert(position_types.end(), {{kByte, false},
                                                   {kByte, true},
                                                   {kUnsignedByte, false},
                                                   {kUnsignedByte, true},
                                                   {kShort, false},
                                                   {kShort, true},
                                                   {kUnsignedShort, false},
                                                   {kUnsignedShort, true}});
      normal_types.insert(normal_types.end(), {{kByte, true}, {kShort, true}});
      position_text = "FLOAT, or (KHR_mesh_quantization) a byte or short";
      normal_text = "FLOAT, or (KHR_mesh_quantization) a normalized byte or short";
    }
    const Allowed joint_types = {{kUnsignedByte, false}, {kUnsignedShort, false}};
    const Allowed weight_types = {{kFloat, false}, {kUnsignedByte, true}, {kUnsignedShort, true}};
    const std::string joint_text = "UNSIGNED_BYTE or UNSIGNED_SHORT";
    const std::string weight_text = "FLOAT, or normalized UNSIGNED_BYTE or UNSIGNED_SHORT";

    auto position =
        attribute(primitive, where, "POSITION", TINYGLTF_TYPE_VEC3, position_types, position_text);
    if (!position) return;
    if (!position->present) {
      error(where, "has no POSITION attribute");
      return;
    }
    auto normal =
        attribute(primitive, where, "NORMAL", TINYGLTF_TYPE_VEC3, normal_types, normal_text);
    auto joints0 =
        attribute(primitive, where, "JOINTS_0", TINYGLTF_TYPE_VEC4, joint_types, joint_text);
    auto weights0 =
        attribute(primitive, where, "WEIGHTS_0", TINYGLTF_TYPE_VEC4, weight_types, weight_text);
    auto joints1 =
        attribute(primitive, where, "JOINTS_1", TINYGLTF_TYPE_VEC4, joint_types, joint_text);
    auto weights1 =
        attribute(primitive, where, "WEIGHTS_1", TINYGLTF_TYPE_VEC4, weight_types, weight_text);
    if (!normal || !joints0 || !weights0 || !joints1 || !weights1) return;
    const std::size_t vertices = position->values.size() / 3;
    if (!joints0->present || !weights0->present) {
      error(where, std::string("is used with a skin by node ") + quote(nodeNameOf(node)) +
                       " but has no " + (joints0->present ? "WEIGHTS_0" : "JOINTS_0") +
                       " attribute");
      return;
    }
    if (joints1->present != weights1->present) {
      error(where, std::string("has ") + (joints1->present ? "JOINTS_1 without WEIGHTS_1"
                                                           : "WEIGHTS_1 without JOINTS_1"));
      return;
    }
    if (primitive.attributes.count("JOINTS_2") || primitive.attributes.count("WEIGHTS_2")) {
      out_.push_back(sceneWarning(
          impl_, where + ": more than 8 influences per vertex; JOINTS_2 and above are ignored"));
    }
    const auto same_count = [&](const AttributeRead& read, int width, const char* what) {
      if (read.present && read.values.size() / static_cast<std::size_t>(width) != vertices) {
        error(where, std::string(what) + " has " +
                         std::to_string(read.values.size() / static_cast<std::size_t>(width)) +
                         " elements but POSITION has " + std::to_string(vertices));
        return false;
      }
      return true;
    };
    if (!same_count(*normal, 3, "NORMAL") || !same_count(*joints0, 4, "JOINTS_0") ||
        !same_count(*weights0, 4, "WEIGHTS_0") || !same_count(*joints1, 4, "JOINTS_1") ||
        !same_count(*weights1, 4, "WEIGHTS_1")) {
      return;
    }

    SkinnedPrimitive out;
    out.node = node;
    out.mesh = mesh_index;
    out.primitive = primitive_index;
    out.skin = skin_index;
    out.name = name;
    SkinnedMesh& geometry = out.geometry;
    geometry.positions.assign(position->values.begin(), position->values.end());
    geometry.normals.assign(normal->values.begin(), normal->values.end());

    if (primitive.indices >= 0) {
      const auto& accessor = model_.accessors[static_cast<std::size_t>(primitive.indices)];
      const std::string what = "indices (accessor " + std::to_string(primitive.indices) + ")";
      if (accessor.type != TINYGLTF_TYPE_SCALAR || accessor.normalized ||
          (accessor.componentType != kUnsignedByte && accessor.componentType != kUnsignedShort &&
           accessor.componentType != kUnsignedInt)) {
        error(where, what + " must be SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT, not " +
                         typeName(accessor.type) + " " + componentName(accessor.componentType));
        return;
      }
      std::vector<double> indices;
      if (auto e = decodeAccessor(model_, primitive.indices, indices)) {
        error(where, *e);
        return;
      }
      if (indices.size() % 3 != 0) {
        error(where,
              what + " holds " + std::to_string(indices.size()) + " indices, not a multiple of 3");
        return;
      }
      geometry.indices.resize(indices.size());
      for (std::size_t i = 0; i < indices.size(); ++i) {
        if (indices[i] >= static_cast<double>(vertices)) {
          error(where, what + ": index " + std::to_string(static_cast<std::uint64_t>(indices[i])) +
                           " at position " + std::to_string(i) + " is out of range (" +
                           std::to_string(vertices) + " vertices)");
          return;
        }
        geometry.indices[i] = static_cast<std::uint32_t>(indices[i]);
      }
    } else if (vertices % 3 != 0) {
      error(where,
            "has no indices and " + std::to_string(vertices) + " vertices, not a multiple of 3");
      return;
    }

    const auto& skin = model_.skins[static_cast<std::size_t>(skin_index)];
    const std::size_t joint_count = skin.joints.size();
    const int influences = joints1->present ? 8 : 4;
    geometry.influences = influences;
    geometry.joints.resize(vertices * static_cast<std::size_t>(influences));
    geometry.weights.resize(vertices * static_cast<std::size_t>(influences));
    for (std::size_t v = 0; v < vertices; ++v) {
      double w[8];
      double j[8];
      for (int k = 0; k < influences; ++k) {
        const std::size_t at = v * 4 + static_cast<std::size_t>(k % 4);
        w[k] = k < 4 ? weights0->values[at] : weights1->values[at];
        j[k] = k < 4 ? joints0->values[at] : joints1->values[at];
      }
      double sum = 0;
      for (int k = 0; k < influences; ++k) {
        if (w[k] < 0) {
          error(where, "vertex " + std::to_string(v) + " has a negative skin weight");
          return;
        }
        if (j[k] >= static_cast<double>(joint_count)) {
          if (w[k] > 0) {
            error(where, "vertex " + std::to_string(v) + " refers to joint " +
                             std::to_string(static_cast<std::uint64_t>(j[k])) + " but skin " +
                             quote(skinNameOf(skin_index)) + " has " + std::to_string(joint_count) +
                             " joints");
            return;
          }
          j[k] = 0;  // an unused slot; any valid joint will do
        }
        sum += w[k];
      }
      if (sum <= 0) {
        ++unweighted_;
        w[0] = 1;
        j[0] = 0;
        for (int k = 1; k < influences; ++k) w[k] = 0;
      } else if (std::abs(sum - 1.0) > kWeightTolerance) {
        ++renormalised_;
        for (int k = 0; k < influences; ++k) w[k] /= sum;
      }
      for (int k = 0; k < influences; ++k) {
        const std::size_t at =
            v * static_cast<std::size_t>(influences) + static_cast<std::size_t>(k);
        geometry.weights[at] = static_cast<float>(w[k]);
        geometry.joints[at] = static_cast<std::uint16_t>(j[k]);
      }
    }
    impl_.primitives.push_back(std::move(out));
  }

  std::string nodeNameOf(int node) const {
    const auto& name = model_.nodes[static_cast<std::size_t>(node)].name;
    return name.empty() ? "node" + std::to_string(node) : name;
  }
  std::string skinNameOf(int skin) const {
    const auto& name = model_.skins[static_cast<std::size_t>(skin)].name;
    return name.empty() ? "skin" + std::to_string(skin) : name;
  }

  SceneDocument::Impl& impl_;
  const tinygltf::Model& model_;
  std::vector<Diagnostic>& out_;
  bool quantized_ = false;
  bool ok_ = true;
  std::size_t renormalised_ = 0;
  std::size_t unweighted_ = 0;
};

std::string nodeNameIn(const tinygltf::Model& model, int node) {
  const auto& name = model.nodes[static_cast<std::size_t>(node)].name;
  return name.empty() ? "node" + std::to_string(node) : name;
}

// Reads node `node`'s bulge attributes, reporting a bad value once.
std::optional<BulgeAttributes> readBulge(const SceneDocument::Impl& impl, int node,
                                         std::vector<Diagnostic>* out) {
  BulgeRead read = parseBulgeExtras(objectExtras(impl, "nodes", node));
  if (read.error && out) {
    out->push_back(sceneError(impl, "joint " + quote(nodeNameIn(impl.model, node)) + " (node " +
                                        std::to_string(node) + "): " + *read.error));
  }
  return read.attributes;
}

bool readSkins(SceneDocument::Impl& impl, std::vector<Diagnostic>& out) {
  const auto& model = impl.model;
  bool ok = true;
  impl.skins.clear();
  std::map<int, std::optional<BulgeAttributes>> bulges;  // each node read (and reported) once
  for (std::size_t s = 0; s < model.skins.size(); ++s) {
    const auto& skin = model.skins[s];
    SceneSkin scene_skin;
    scene_skin.name = skin.name.empty() ? "skin" + std::to_string(s) : skin.name;
    scene_skin.joint_nodes = skin.joints;
    std::vector<double> matrices;
    if (skin.inverseBindMatrices >= 0) {
      const auto& accessor = model.accessors[static_cast<std::size_t>(skin.inverseBindMatrices)];
      const std::string what = "skin " + quote(scene_skin.name) +
                               ": inverseBindMatrices (accessor " +
                               std::to_string(skin.inverseBindMatrices) + ")";
      if (accessor.type != TINYGLTF_TYPE_MAT4 || accessor.componentType != kFloat) {
        out.push_back(sceneError(impl, what + " must be MAT4 FLOAT, not " +
                                           typeName(accessor.type) + " " +
                                           componentName(accessor.componentType)));
        ok = false;
        continue;
      }
      if (auto e = decodeAccessor(model, skin.inverseBindMatrices, matrices)) {
        out.push_back(sceneError(impl, what + ": " + *e));
        ok = false;
        continue;
      }
      if (matrices.size() / 16 < skin.joints.size()) {
        out.push_back(sceneError(impl, what + " holds " + std::to_string(matrices.size() / 16) +
                                           " matrices for " + std::to_string(skin.joints.size()) +
                                           " joints"));
        ok = false;
        continue;
      }
      if (!allFinite(matrices)) {
        out.push_back(sceneError(impl, what + " holds NaN or infinity"));
        ok = false;
        continue;
      }
    }
    std::map<int, int> joint_of_node;
    for (std::size_t j = 0; j < skin.joints.size(); ++j)
      joint_of_node[skin.joints[j]] = static_cast<int>(j);
    auto& joints = scene_skin.skeleton.joints;
    joints.resize(skin.joints.size());
    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
      const int node = skin.joints[j];
      RigJoint& joint = joints[j];
      joint.name = nodeNameIn(model, node);
      if (!matrices.empty()) {
        std::copy(matrices.begin() + static_cast<std::ptrdiff_t>(j * 16),
                  matrices.begin() + static_cast<std::ptrdiff_t>(j * 16 + 16),
                  joint.inverse_bind.begin());
      }
      for (int up = impl.parent[static_cast<std::size_t>(node)]; up != -1;
           up = impl.parent[static_cast<std::size_t>(up)]) {
        if (const auto it = joint_of_node.find(up); it != joint_of_node.end()) {
          joint.parent = it->second;
          break;
        }
      }
      if (auto it = bulges.find(node); it != bulges.end()) {
        joint.bulge = it->second;
      } else {
        joint.bulge = bulges[node] = readBulge(impl, node, &out);
      }
    }
    // node_order is depth-first, children in array order: the first child of a
    // joint here is the first one met walking its subtree.
    for (int node : impl.node_order) {
      if (const auto it = joint_of_node.find(node); it != joint_of_node.end()) {
        const int parent = joints[static_cast<std::size_t>(it->second)].parent;
        if (parent >= 0) joints[static_cast<std::size_t>(parent)].children.push_back(it->second);
      }
    }
    impl.skins.push_back(std::move(scene_skin));
  }
  return ok;
}

}  // namespace

bool readScene(SceneDocument::Impl& impl, std::vector<Diagnostic>& diagnostics) {
  const auto& model = impl.model;
  const std::size_t n = model.nodes.size();
  impl.parent.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    for (int child : model.nodes[i].children)
      impl.parent[static_cast<std::size_t>(child)] = static_cast<int>(i);
  }
  impl.node_order.clear();
  std::vector<int> stack;
  for (std::size_t i = n; i-- > 0;) {
    if (impl.parent[i] == -1) stack.push_back(static_cast<int>(i));
  }
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    impl.node_order.push_back(node);
    const auto& children = model.nodes[static_cast<std::size_t>(node)].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(*it);
  }
  decodeRestPose(impl);
  // Bad joint attributes are reported by readSkins but do not make the
  // document unusable (see scene.h), so they do not count here.
  bool ok = readSkins(impl, diagnostics);
  PrimitiveReader reader(impl, diagnostics);
  ok = reader.read() && ok;
  ok = decodeAnimations(impl, diagnostics) && ok;
  return ok;
}

// --- loading ------------------------------------------------------------------------

namespace {

// Parses the JSON of a scene, refusing nesting deeper than kMaxJsonDepth.
std::optional<Json> parseJson(const char* begin, const char* end, std::string& error) {
  struct TooDeep {};
  try {
    Json json = Json::parse(
        begin, end,
        [](int depth, Json::parse_event_t, Json&) {
          if (depth > kMaxJsonDepth) throw TooDeep{};
          return true;
        },
        /*allow_exceptions=*/true, /*ignore_comments=*/false);
    return json;
  } catch (const TooDeep&) {
    error = "the JSON is nested more than " + std::to_string(kMaxJsonDepth) + " levels deep";
  } catch (const Json::exception& e) {
    error = shortened(std::string("not valid JSON: ") + e.what());
  }
  return std::nullopt;
}

void loadInto(SceneLoadResult& result, std::span<const std::uint8_t> bytes, std::string_view name,
              const std::filesystem::path& base_dir) {
  auto& diagnostics = result.diagnostics;
  SceneDocument document;
  auto& impl = SceneAccess::get(document);
  impl.name = std::string(name);
  const auto fail = [&](std::string message) {
    diagnostics.push_back(sceneError(impl, std::move(message)));
  };

  if (bytes.empty()) return fail("the file is empty");
  if (bytes.size() > std::numeric_limits<std::uint32_t>::max()) {
    return fail("the file is larger than 4 GiB, which bulgekit does not read");
  }
  const bool is_glb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  const char* json_begin = reinterpret_cast<const char*>(bytes.data());
  const char* json_end = json_begin + bytes.size();
  std::size_t glb_length = bytes.size();
  if (is_glb) {
    if (bytes.size() < 12) {
      return fail("truncated .glb: " + std::to_string(bytes.size()) +
                  " bytes, less than its 12-byte header");
    }
    const std::uint32_t version = readU32(bytes.data() + 4);
    glb_length = readU32(bytes.data() + 8);
    if (version != 2)
      return fail("the .glb container has version " + std::to_string(version) + ", not 2");
    if (glb_length > bytes.size()) {
      return fail("truncated .glb: its header says " + std::to_string(glb_length) +
                  " bytes but there are " + std::to_string(bytes.size()));
    }
    if (glb_length < 20) return fail("truncated .glb: no room for its JSON chunk");
    const std::uint32_t json_length = readU32(bytes.data() + 12);
    if (readU32(bytes.data() + 16) != 0x4E4F534Au)
      return fail("the first chunk of the .glb is not JSON");
    if (20ull + json_length > glb_length) {
      return fail("truncated .glb: the JSON chunk needs " + std::to_string(json_length) +
                  " bytes but " + std::to_string(glb_length - 20) + " remain");
    }
    const std::uint64_t bin_start = 20ull + json_length;
    if (bin_start < glb_length) {
      if (bin_start + 8 > glb_length)
        return fail("truncated .glb: its BIN chunk header is cut off");
      const std::uint32_t bin_length = readU32(bytes.data() + bin_start);
      if (readU32(bytes.data() + bin_start + 4) != 0x004E4942u) {
        return fail("the second chunk of the .glb is not BIN");
      }
      if (bin_start + 8 + bin_length > glb_length) {
        return fail("truncated .glb: the BIN chunk needs " + std::to_string(bin_length) +
                    " bytes but " + std::to_string(glb_length - bin_start - 8) + " remain");
      }
      if (bin_length % 4 != 0)
        return fail("the BIN chunk of the .glb is not a multiple of 4 bytes long");
    }
    json_begin = reinterpret_cast<const char*>(bytes.data()) + 20;
    json_end = json_begin + json_length;
  }

  std::string json_error;
  auto source = parseJson(json_begin, json_end, json_error);
  if (!source) return fail(json_error);
  if (!source->is_object()) return fail("not a glTF file: the JSON is not an object");
  std::optional<SceneRoots> roots;
  if (!base_dir.empty()) roots = sceneRootsFor(base_dir);
  FileAccess access;
  if (!precheckJson(impl, *source, is_glb, roots ? &*roots : nullptr, access, diagnostics)) return;
  if (roots) {
    impl.source_dir = roots->folder;
    impl.roots = roots;
  }
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(keepImageAsIs, nullptr);
  loader.SetFsCallbacks({fsFileExists, fsExpandPath, fsReadWholeFile, fsWriteWholeFile, &access});
  std::string err;
  std::string warn;
  bool loaded = false;
  try {
    if (is_glb) {
      loaded = loader.LoadBinaryFromMemory(&impl.model, &err, &warn, bytes.data(),
                                           static_cast<unsigned int>(glb_length), "");
    } else {
      loaded = loader.LoadASCIIFromString(&impl.model, &err, &warn, json_begin,
                                          static_cast<unsigned int>(json_end - json_begin), "");
    }
  } catch (const std::exception& e) {
    loaded = false;
    err = std::string("tinygltf failed: ") + e.what();
  }
  for (const auto& line : splitLines(warn)) {
    diagnostics.push_back(sceneWarning(impl, shortened(line)));
  }
  if (!loaded) {
    const auto lines = splitLines(err);
    if (lines.empty()) fail("could not be read as glTF");
    for (const auto& line : lines) fail(shortened(line));
    return;
  }

  // Where each buffer came from; data URIs are dropped from memory once decoded.
  auto& buffers_json = (*source)["buffers"];
  for (std::size_t i = 0; i < impl.model.buffers.size(); ++i) {
    auto& buffer = impl.model.buffers[i];
    if (buffer.uri.empty()) {
      impl.buffer_origin.push_back(BufferOrigin::kGlbChunk);
      impl.buffer_uri.emplace_back();
    } else if (buffer.uri.rfind("data:", 0) == 0) {
      impl.buffer_origin.push_back(BufferOrigin::kDataUri);
      impl.buffer_uri.emplace_back();
      std::string().swap(buffer.uri);
      if (buffers_json.is_array() && i < buffers_json.size() && buffers_json[i].is_object()) {
        buffers_json[i].erase("uri");
      }
    } else {
      impl.buffer_origin.push_back(BufferOrigin::kExternal);
      impl.buffer_uri.push_back(buffer.uri);
    }
  }
  if (buffers_json.is_null()) source->erase("buffers");
  impl.source = std::move(*source);

  if (!Checker(impl, diagnostics).run()) return;
  if (!readScene(impl, diagnostics)) return;
  result.document = std::move(document);
}

}  // namespace

SceneLoadResult loadSceneFromMemory(std::span<const std::uint8_t> bytes, std::string_view name,
                                    const std::filesystem::path& base_dir) {
  SceneLoadResult result;
  try {
    loadInto(result, bytes, name, base_dir);
  } catch (const std::exception& e) {
    result.document.reset();
    result.diagnostics.push_back({Severity::kError,
                                  0,
                                  0,
                                  0,
                                  std::string(name) + ": internal error while reading: " + e.what(),
                                  {},
                                  {}});
  } catch (...) {
    result.document.reset();
    result.diagnostics.push_back(
        {Severity::kError, 0, 0, 0, std::string(name) + ": internal error while reading", {}, {}});
  }
  return result;
}

SceneLoadResult loadScene(const std::filesystem::path& path) {
  SceneLoadResult result;
  const std::string name = path.string();
  const auto fail = [&](const std::string& message) {
    result.diagnostics.push_back({Severity::kError, 0, 0, 0, name + ": " + message, {}, {}});
    return result;
  };
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return fail("is a directory, not a glTF file");
  posix::RegularFileRead read = posix::readRegularFile(path, kMaxSceneBytes);
  if (!read.contents) {
    if (read.error_number != 0)
      return fail(std::string("cannot open: ") + std::strerror(read.error_number));
    // "cannot read 'PATH': REASON" names the file again; the diagnostic names it once.
    const std::size_t reason = read.error.find("': ");
    return fail("cannot read: " +
                (reason == std::string::npos ? read.error : read.error.substr(reason + 3)));
  }
  const std::string& text = *read.contents;
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(text.data()),
                                            text.size());
  std::filesystem::path dir = path.parent_path();
  if (dir.empty()) dir = ".";
  return loadSceneFromMemory(bytes, name, dir);
}

// --- reading accessors of the document ----------------------------------------------

const std::vector<SkinnedPrimitive>& skinnedPrimitives(const SceneDocument& document) {
  return SceneAccess::get(document).primitives;
}

const std::vector<SceneSkin>& sceneSkins(const SceneDocument& document) {
  return SceneAccess::get(document).skins;
}

std::string nodeName(const SceneDocument& document, int node) {
  const auto& model = SceneAccess::get(document).model;
  if (node < 0 || static_cast<std::size_t>(node) >= model.nodes.size())
    return "node" + std::to_string(node);
  return nodeNameIn(model, node);
}

int nodeCount(const SceneDocument& document) {
  return static_cast<int>(SceneAccess::get(document).model.nodes.size());
}

// --- joint attributes ---------------------------------------------------------------

namespace {

constexpr const char* kBulgeKeys[] = {"bulge_code", "bulge_factor", "bulge_angle", "bulge_mirror",
                                      "bulge_driver"};

bool isJoint(const tinygltf::Model& model, int node) {
  return std::any_of(model.skins.begin(), model.skins.end(), [&](const tinygltf::Skin& skin) {
    return std::find(skin.joints.begin(), skin.joints.end(), node) != skin.joints.end();
  });
}

// The joint node called `name`, or the error to report.
std::variant<int, Diagnostic> findJoint(const SceneDocument::Impl& impl, std::string_view name) {
  const auto& model = impl.model;
  std::vector<int> matches;
  bool named_node_exists = false;
  for (std::size_t i = 0; i < model.nodes.size(); ++i) {
    if (nodeNameIn(model, static_cast<int>(i)) != name) continue;
    named_node_exists = true;
    if (isJoint(model, static_cast<int>(i))) matches.push_back(static_cast<int>(i));
  }
  if (matches.size() == 1) return matches.front();
  if (matches.size() > 1) {
    return sceneError(impl, "joint name " + quote(name) + " is ambiguous: nodes " +
                                std::to_string(matches[0]) + " and " + std::to_string(matches[1]) +
                                " are both called that");
  }
  return sceneError(impl, named_node_exists
                              ? "node " + quote(name) + " is not a joint of any skin"
                              : "no joint called " + quote(name) + " (no node has that name)");
}

void refreshBulge(SceneDocument::Impl& impl, int node) {
  const auto bulge = readBulge(impl, node, nullptr);
  for (auto& skin : impl.skins) {
    for (std::size_t j = 0; j < skin.joint_nodes.size(); ++j) {
      if (skin.joint_nodes[j] == node) skin.skeleton.joints[j].bulge = bulge;
    }
  }
}

}  // namespace

std::optional<Diagnostic> assignBulge(SceneDocument& document, std::string_view joint_name,
                                      const BulgeAttributes& attributes) {
  auto& impl = SceneAccess::get(document);
  try {
    const auto found = findJoint(impl, joint_name);
    if (const auto* error = std::get_if<Diagnostic>(&found)) return *error;
    const int node = std::get<int>(found);
    const std::string joint = "joint " + quote(joint_name) + ": ";
    if (attributes.code < 0) {
      return sceneError(impl, joint + "bulge code " + std::to_string(attributes.code) +
                                  " is outside 0..2147483647");
    }
    if (!std::isfinite(attributes.factor))
      return sceneError(impl, joint + "the bulge factor must be a finite number");
    if (!std::isfinite(attributes.angle) || attributes.angle < 0) {
      return sceneError(impl,
                        joint + "the bulge angle must be a finite number of degrees, 0 or more");
    }
    if (!attributes.driver.empty()) {
      bool found_driver = false;
      for (const auto& skin : impl.model.skins) {
        if (std::find(skin.joints.begin(), skin.joints.end(), node) == skin.joints.end()) continue;
        for (int other : skin.joints) {
          if (nodeNameIn(impl.model, other) == attributes.driver) found_driver = true;
        }
      }
      if (!found_driver) {
        return sceneError(impl, joint + "driver " + quote(attributes.driver) +
                                    " is not a joint of the same skin");
      }
    }
    Json extras = objectExtras(impl, "nodes", node);
    if (!extras.is_object()) extras = Json::object();  // a non-object extras cannot hold keys
    extras["bulge_code"] = attributes.code;
    extras["bulge_factor"] = attributes.factor;
    extras["bulge_angle"] = attributes.angle;
    extras["bulge_mirror"] = attributes.mirror;
    if (attributes.driver.empty()) {
      extras.erase("bulge_driver");
    } else {
      extras["bulge_driver"] = attributes.driver;
    }
    setObjectExtras(impl, "nodes", node, extras);
    refreshBulge(impl, node);
    return std::nullopt;
  } catch (const std::exception& e) {
    return sceneError(impl, std::string("internal error while assigning: ") + e.what());
  }
}

std::optional<Diagnostic> unassignBulge(SceneDocument& document, std::string_view joint_name) {
  auto& impl = SceneAccess::get(document);
  try {
    const auto found = findJoint(impl, joint_name);
    if (const auto* error = std::get_if<Diagnostic>(&found)) return *error;
    const int node = std::get<int>(found);
    Json extras = objectExtras(impl, "nodes", node);
    if (!extras.is_object()) return std::nullopt;
    bool changed = false;
    for (const char* key : kBulgeKeys) changed = extras.erase(key) > 0 || changed;
    if (!changed) return std::nullopt;
    // Extras that only held the bulge go away with it rather than stay as {}.
    setObjectExtras(impl, "nodes", node, extras.empty() ? Json() : extras);
    refreshBulge(impl, node);
    return std::nullopt;
  } catch (const std::exception& e) {
    return sceneError(impl, std::string("internal error while unassigning: ") + e.what());
  }
}

std::vector<BulgeReference> bulgeReferences(const SceneDocument& document) {
  const auto& impl = SceneAccess::get(document);
  std::vector<BulgeReference> references;
  for (std::size_t i = 0; i < impl.model.nodes.size(); ++i) {
    const int node = static_cast<int>(i);
    if (!isJoint(impl.model, node)) continue;
    // A joint whose other keys are bad still refers to its definition.
    const BulgeRead read = parseBulgeExtras(objectExtras(impl, "nodes", node));
    if (read.code) references.push_back({nodeNameIn(impl.model, node), node, *read.code});
  }
  return references;
}

}  // namespace bulgekit
