// The JSON precheck: what must be checked in the JSON before tinygltf reads it,
// and the external files a scene names, resolved and read for tinygltf.
#include <algorithm>
#include <cctype>
#include <functional>

#include "quoting.h"
#include "scene_impl.h"
#include "scene_read.h"
#include "scene_uri.h"

namespace bulgekit {

namespace {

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

}  // namespace

// Checks on the JSON that must come before tinygltf reads it, because tinygltf
// itself would read out of bounds, drop objects silently (so that indices no
// longer match the file) or reach for files it must not.
//
// The external files a scene names are resolved and read here (src/scene_uri.h), into
// `access`, so that tinygltf reads nothing itself; `roots` is null for a scene held in memory.
bool precheckJson(const SceneImpl& impl, const Json& root, bool is_glb, const SceneRoots* roots,
                  FileAccess& access, std::vector<Diagnostic>& out) {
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
    error("glTF version " + (plain ? text : quoteValue(text)) + " is not supported (2.x is)");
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
          error(what + ": its uri " + quoteValue(text) +
                " is not a data: URI glTF allows for a buffer (base64, of "
                "application/octet-stream or application/gltf-buffer)");
        } else if (!size) {
          error(what + ": its data: URI " + quoteValue(text) + " is not valid base64");
        } else if (*size != length) {
          error(what + ": its data: URI holds " + std::to_string(*size) +
                " bytes, but its byteLength is " + std::to_string(length));
        }
        continue;
      }
      if (roots == nullptr) {
        error(what + " refers to the external file " + quoteValue(text) +
              ", which cannot be read for a scene held in memory");
        continue;
      }
      ResourceRead read = readSceneResource(text, *roots, length);
      if (!read.bytes) {
        error(what + ": uri " + quoteValue(text) + " " + read.error);
      } else if (read.bytes->size() != length) {
        error(what + ": uri " + quoteValue(text) + " names a file of " +
              std::to_string(read.bytes->size()) + " bytes, but its byteLength is " +
              std::to_string(length));
      } else {
        std::vector<unsigned char> bytes(read.bytes->begin(), read.bytes->end());
        std::string().swap(*read.bytes);
        if (!provide(text, read.path, std::move(bytes))) {
          error(what + ": uri " + quoteValue(text) +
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
        warning(what + ": uri " + quoteValue(text) + " " + resolution.error +
                "; it is kept as it is");
        (void)provide(text, text, kUnreadImage);
      } else if (!resolution.path) {
        error(what + ": uri " + quoteValue(text) + " " + resolution.error);
      } else if (resolution.size > kMaxImageBytes) {
        error(what + ": uri " + quoteValue(text) + " is refused: the file is " +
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

}  // namespace bulgekit
