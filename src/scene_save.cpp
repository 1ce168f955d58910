// The scene layer: writing glTF and GLB (bulgekit/scene.h, saveScene).
#include <algorithm>
#include <sstream>

#include "bulgekit/scene.h"
#include "posix_file.h"
#include "quoting.h"
#include "scene_impl.h"
#include "status.h"

namespace bulgekit {

namespace {

std::string base64(const std::uint8_t* data, std::size_t size) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const std::uint32_t v = static_cast<std::uint32_t>(data[i]) << 16 |
                            static_cast<std::uint32_t>(data[i + 1]) << 8 | data[i + 2];
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += kAlphabet[v >> 6 & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == size) {
    const std::uint32_t v = static_cast<std::uint32_t>(data[i]) << 16;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += "==";
  } else if (i + 2 == size) {
    const std::uint32_t v =
        static_cast<std::uint32_t>(data[i]) << 16 | static_cast<std::uint32_t>(data[i + 1]) << 8;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += kAlphabet[v >> 6 & 63];
    out += '=';
  }
  return out;
}

// URIs in glTF are percent-encoded (RFC 3986); the file they name is not.
std::string percentDecode(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool sameFile(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  const bool same = std::filesystem::equivalent(a, b, ec);
  return !ec && same;
}

std::string imageMime(const Json& image, const std::string& path) {
  if (const auto it = image.find("mimeType"); it != image.end() && it->is_string())
    return it->get<std::string>();
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  if (ext == ".ktx2") return "image/ktx2";
  return "application/octet-stream";
}

bool noImageWrite(const std::string*, const std::string*, const tinygltf::Image*, bool,
                  std::string*, void*) {
  return false;  // images are written from the source JSON (see encode)
}

// Everything but the buffers' bytes, which encode() writes itself: copying
// them only to have tinygltf base64 them and throw the text away would cost
// more than the rest of a save.
tinygltf::Model copyWithoutBufferData(const tinygltf::Model& model) {
  tinygltf::Model copy;
  copy.accessors = model.accessors;
  copy.animations = model.animations;
  copy.bufferViews = model.bufferViews;
  copy.materials = model.materials;
  copy.meshes = model.meshes;
  copy.nodes = model.nodes;
  copy.textures = model.textures;
  copy.images = model.images;
  copy.skins = model.skins;
  copy.samplers = model.samplers;
  copy.cameras = model.cameras;
  copy.scenes = model.scenes;
  copy.lights = model.lights;
  copy.defaultScene = model.defaultScene;
  copy.extensionsUsed = model.extensionsUsed;
  copy.extensionsRequired = model.extensionsRequired;
  copy.asset = model.asset;
  copy.extras = model.extras;
  copy.extensions = model.extensions;
  for (const auto& buffer : model.buffers) {
    tinygltf::Buffer empty;
    empty.name = buffer.name;
    empty.extras = buffer.extras;
    copy.buffers.push_back(std::move(empty));
  }
  for (auto& image : copy.images) std::vector<unsigned char>().swap(image.image);
  return copy;
}

struct Encoded {
  Json json;
  std::vector<std::uint8_t> bin;
  bool has_bin = false;
};

std::optional<std::string> encode(const SceneImpl& impl, bool binary,
                                  const std::filesystem::path* target_dir, Encoded& out) {
  const auto& model = impl.model;
  {
    tinygltf::Model copy = copyWithoutBufferData(model);
    tinygltf::TinyGLTF writer;
    writer.SetImageWriter(noImageWrite, nullptr);
    std::ostringstream text;
    if (!writer.WriteGltfSceneToStream(&copy, text, false, false))
      return "tinygltf could not write the scene";
    out.json = Json::parse(text.str());
  }
  Json& doc = out.json;

  // Objects read from the file and not changed structurally are written back
  // exactly as read; tinygltf drops some properties (skin extras, accessor
  // extensions, nulls and empty arrays in extras, integers beyond 32 bits).
  static const char* const kKinds[] = {"accessors", "animations", "bufferViews", "cameras",
                                       "images",    "materials",  "meshes",      "nodes",
                                       "samplers",  "scenes",     "skins",       "textures"};
  for (const char* kind : kKinds) {
    if (!doc.contains(kind) || !doc[kind].is_array()) continue;
    Json& array = doc[kind];
    std::vector<int> model_index;
    if (std::string_view(kind) == "animations") {
      // tinygltf leaves out animations without channels.
      for (std::size_t i = 0; i < model.animations.size(); ++i) {
        if (!model.animations[i].channels.empty()) model_index.push_back(static_cast<int>(i));
      }
    } else {
      for (std::size_t i = 0; i < array.size(); ++i) model_index.push_back(static_cast<int>(i));
    }
    if (model_index.size() != array.size()) continue;
    const std::size_t from_file = sourceCount(impl, kind);
    const auto dirty = impl.dirty.find(kind);
    for (std::size_t j = 0; j < array.size(); ++j) {
      const int i = model_index[j];
      if (static_cast<std::size_t>(i) >= from_file) continue;
      const Json& source = impl.source[kind][static_cast<std::size_t>(i)];
      if (!source.is_object()) continue;
      if (dirty == impl.dirty.end() || dirty->second.count(i) == 0) {
        array[j] = source;
        continue;
      }
      for (const char* key : {"extras", "extensions"}) {
        if (const auto it = source.find(key); it != source.end()) {
          array[j][key] = *it;
        } else {
          array[j].erase(key);
        }
      }
    }
  }
  for (const char* key :
       {"asset", "extensions", "extras", "extensionsUsed", "extensionsRequired", "scene"}) {
    if (impl.source.is_object() && impl.source.contains(key)) doc[key] = impl.source[key];
  }

  // Buffers.
  const std::size_t buffers_from_file = sourceCount(impl, "buffers");
  const auto origin = [&](std::size_t i) {
    return i < impl.buffer_origin.size() ? impl.buffer_origin[i] : BufferOrigin::kCreated;
  };
  if (model.buffers.empty()) {
    doc.erase("buffers");
  } else if (binary) {
    std::vector<std::size_t> offsets;
    for (const auto& buffer : model.buffers) {
      out.bin.resize((out.bin.size() + 3) / 4 * 4, 0);
      offsets.push_back(out.bin.size());
      out.bin.insert(out.bin.end(), buffer.data.begin(), buffer.data.end());
    }
    Json merged = buffers_from_file > 0 && impl.source["buffers"][0].is_object()
                      ? impl.source["buffers"][0]
                      : Json::object();
    merged.erase("uri");
    merged["byteLength"] = out.bin.size();
    doc["buffers"] = Json::array({merged});
    out.has_bin = true;
    if (doc.contains("bufferViews")) {
      Json& views = doc["bufferViews"];
      for (std::size_t j = 0; j < views.size() && j < model.bufferViews.size(); ++j) {
        // Only touched when merging moved it, so that a one-buffer file keeps
        // its views exactly as they were written.
        const auto& view = model.bufferViews[j];
        const std::size_t shift = offsets[static_cast<std::size_t>(view.buffer)];
        if (view.buffer != 0) views[j]["buffer"] = 0;
        if (shift != 0) views[j]["byteOffset"] = view.byteOffset + shift;
      }
    }
  } else {
    Json buffers = Json::array();
    for (std::size_t i = 0; i < model.buffers.size(); ++i) {
      const auto& data = model.buffers[i].data;
      Json b = i < buffers_from_file && impl.source["buffers"][i].is_object()
                   ? impl.source["buffers"][i]
               : doc["buffers"].is_array() && i < doc["buffers"].size() ? doc["buffers"][i]
                                                                        : Json::object();
      b["byteLength"] = data.size();
      const std::string& uri = i < impl.buffer_uri.size() ? impl.buffer_uri[i] : std::string();
      if (origin(i) == BufferOrigin::kExternal && target_dir != nullptr &&
          sameFile(impl.source_dir / percentDecode(uri), *target_dir / percentDecode(uri))) {
        b["uri"] = uri;  // the same .bin, untouched: leave it where it is
      } else {
        b["uri"] = "data:application/octet-stream;base64," + base64(data.data(), data.size());
      }
      buffers.push_back(std::move(b));
    }
    doc["buffers"] = std::move(buffers);
  }

  // Images: a uri that no longer resolves from the target's folder is embedded.
  if (doc.contains("images") && doc["images"].is_array()) {
    for (auto& image : doc["images"]) {
      if (!image.is_object()) continue;
      const auto uri = image.find("uri");
      if (uri == image.end() || !uri->is_string() || uri->get<std::string>().rfind("data:", 0) == 0)
        continue;
      const std::string file = percentDecode(uri->get<std::string>());
      if (impl.source_dir.empty()) continue;
      if (target_dir != nullptr && sameFile(impl.source_dir / file, *target_dir / file)) continue;
      if (!impl.roots) continue;
      // Read under the rules of loading (docs/scenes.md), again: the file may have changed.
      const ResourceRead read =
          readSceneResource(uri->get<std::string>(), *impl.roots, kMaxImageBytes);
      if (read.missing) continue;  // it was missing when read too; keep the reference
      if (!read.bytes) return "image uri " + quoteValue(uri->get<std::string>()) + " " + read.error;
      const auto* bytes = reinterpret_cast<const std::uint8_t*>(read.bytes->data());
      image["uri"] =
          "data:" + imageMime(image, file) + ";base64," + base64(bytes, read.bytes->size());
    }
  }

  // glTF forbids empty top-level arrays; a removed animation list must go.
  for (auto it = doc.begin(); it != doc.end();) {
    if (it->is_array() && it->empty()) {
      it = doc.erase(it);
    } else {
      ++it;
    }
  }
  return std::nullopt;
}

std::vector<std::uint8_t> glbContainer(const std::string& json,
                                       const std::vector<std::uint8_t>& bin, bool has_bin) {
  const auto put32 = [](std::vector<std::uint8_t>& v, std::uint32_t x) {
    for (int i = 0; i < 4; ++i) v.push_back(static_cast<std::uint8_t>(x >> (8 * i)));
  };
  const std::size_t json_padded = (json.size() + 3) / 4 * 4;
  const std::size_t bin_padded = (bin.size() + 3) / 4 * 4;
  const std::size_t total = 12 + 8 + json_padded + (has_bin ? 8 + bin_padded : 0);
  std::vector<std::uint8_t> out;
  out.reserve(total);
  out.insert(out.end(), {'g', 'l', 'T', 'F'});
  put32(out, 2);
  put32(out, static_cast<std::uint32_t>(total));
  put32(out, static_cast<std::uint32_t>(json_padded));
  put32(out, 0x4E4F534Au);
  out.insert(out.end(), json.begin(), json.end());
  out.resize(out.size() + json_padded - json.size(), ' ');
  if (has_bin) {
    put32(out, static_cast<std::uint32_t>(bin_padded));
    put32(out, 0x004E4942u);
    out.insert(out.end(), bin.begin(), bin.end());
    out.resize(out.size() + bin_padded - bin.size(), 0);
  }
  return out;
}

Status writeError(const std::filesystem::path& path, std::string message) {
  return errorStatus(path.string() + ": " + std::move(message));
}

std::optional<std::string> encodeBytes(const SceneImpl& impl, bool binary,
                                       const std::filesystem::path* target_dir,
                                       std::vector<std::uint8_t>& bytes) {
  Encoded encoded;
  if (auto error = encode(impl, binary, target_dir, encoded)) return error;
  if (binary) {
    const std::string json = encoded.json.dump(-1, ' ', false, Json::error_handler_t::replace);
    const std::size_t total = 28 + json.size() + encoded.bin.size() + 8;
    if (total > std::numeric_limits<std::uint32_t>::max())
      return std::string("the scene is too large for a .glb (4 GiB)");
    bytes = glbContainer(json, encoded.bin, encoded.has_bin);
  } else {
    const std::string json =
        encoded.json.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
    bytes.assign(json.begin(), json.end());
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> writeSceneBytes(const std::filesystem::path& path, const void* data,
                                           std::size_t size) {
  posix::AtomicWrite write;
  write.bytes = std::string_view(static_cast<const char*>(data), size);
  posix::WriteResult written = posix::writeFileAtomically(path, write);
  if (written.ok()) return std::nullopt;
  return std::move(written.detail);
}

int appendBufferView(SceneImpl& impl, const void* data, std::size_t size, int target) {
  auto& model = impl.model;
  if (impl.own_buffer < 0) {
    model.buffers.emplace_back();
    impl.own_buffer = static_cast<int>(model.buffers.size() - 1);
    impl.buffer_origin.resize(model.buffers.size(), BufferOrigin::kCreated);
    impl.buffer_uri.resize(model.buffers.size());
  }
  auto& bytes = model.buffers[static_cast<std::size_t>(impl.own_buffer)].data;
  bytes.resize((bytes.size() + 3) / 4 * 4, 0);  // every accessor starts 4-aligned
  const std::size_t offset = bytes.size();
  const auto* p = static_cast<const unsigned char*>(data);
  bytes.insert(bytes.end(), p, p + size);
  tinygltf::BufferView view;
  view.buffer = impl.own_buffer;
  view.byteOffset = offset;
  view.byteLength = size;
  view.target = target;
  model.bufferViews.push_back(std::move(view));
  return static_cast<int>(model.bufferViews.size() - 1);
}

void addLinearChannel(tinygltf::Animation& animation, int input, int output, int node,
                      const std::string& path) {
  tinygltf::AnimationSampler sampler;
  sampler.input = input;
  sampler.output = output;
  sampler.interpolation = "LINEAR";
  tinygltf::AnimationChannel channel;
  channel.sampler = static_cast<int>(animation.samplers.size());
  channel.target_node = node;
  channel.target_path = path;
  animation.samplers.push_back(std::move(sampler));
  animation.channels.push_back(std::move(channel));
}

int addFloatAccessor(SceneImpl& impl, const std::vector<float>& values, int type, bool with_bounds,
                     int target) {
  const int components = componentsOf(type);
  tinygltf::Accessor accessor;
  accessor.bufferView =
      appendBufferView(impl, values.data(), values.size() * sizeof(float), target);
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.type = type;
  accessor.count = values.size() / static_cast<std::size_t>(components);
  if (with_bounds && accessor.count > 0) {
    accessor.minValues.assign(static_cast<std::size_t>(components),
                              std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(static_cast<std::size_t>(components),
                              -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < values.size(); ++i) {
      const std::size_t c = i % static_cast<std::size_t>(components);
      accessor.minValues[c] = std::min<double>(accessor.minValues[c], values[i]);
      accessor.maxValues[c] = std::max<double>(accessor.maxValues[c], values[i]);
    }
  }
  impl.model.accessors.push_back(std::move(accessor));
  return static_cast<int>(impl.model.accessors.size() - 1);
}

int addAccessor(SceneImpl& impl, const void* data, std::size_t bytes, int component_type, int type,
                std::size_t count, int target) {
  tinygltf::Accessor accessor;
  accessor.bufferView = appendBufferView(impl, data, bytes, target);
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = count;
  impl.model.accessors.push_back(std::move(accessor));
  return static_cast<int>(impl.model.accessors.size() - 1);
}

SceneBytes encodeScene(const SceneDocument& document, bool binary) {
  SceneBytes result;
  const auto& impl = SceneAccess::get(document);
  try {
    if (auto error = encodeBytes(impl, binary, nullptr, result.bytes)) {
      result.bytes.clear();
      result.diagnostics.push_back(sceneError(impl, *error));
    }
  } catch (const std::exception& e) {
    result.bytes.clear();
    result.diagnostics.push_back(
        sceneError(impl, std::string("internal error while writing: ") + e.what()));
  }
  return result;
}

Status saveScene(const SceneDocument& document, const std::filesystem::path& path) {
  const auto& impl = SceneAccess::get(document);
  try {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    std::error_code ec;
    std::filesystem::path target_dir = std::filesystem::absolute(path, ec).parent_path();
    if (ec) target_dir = path.parent_path();
    std::vector<std::uint8_t> bytes;
    if (auto error = encodeBytes(impl, ext == ".glb", &target_dir, bytes))
      return writeError(path, *error);
    if (auto error = writeSceneBytes(path, bytes.data(), bytes.size()))
      return writeError(path, *error);
    return {};
  } catch (const std::exception& e) {
    return writeError(path, std::string("internal error while writing: ") + e.what());
  }
}

}  // namespace bulgekit
