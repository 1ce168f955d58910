// The scene layer: the SceneDocument, and loading a scene from its bytes
// (bulgekit/scene.h). The parts of reading are in scene_*.cpp (src/scene_read.h).
#include "bulgekit/scene.h"

#include <cstring>
#include <limits>
#include <sstream>

#include "posix_file.h"
#include "scene_impl.h"
#include "scene_read.h"
#include "scene_uri.h"

namespace bulgekit {

namespace {

// Deeper JSON than this is refused before tinygltf sees it: its extras parser
// recurses once per level, so a hostile file could otherwise exhaust the stack.
constexpr int kMaxJsonDepth = 200;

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

}  // namespace

Diagnostic sceneError(const SceneImpl& impl, std::string message) {
  Diagnostic d;
  d.severity = Severity::kError;
  d.message = impl.name + ": " + std::move(message);
  return d;
}

Diagnostic sceneWarning(const SceneImpl& impl, std::string message) {
  Diagnostic d = sceneError(impl, std::move(message));
  d.severity = Severity::kWarning;
  return d;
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
  useFileAccess(loader, access);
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

  if (!checkModel(impl, diagnostics)) return;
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
    return nameOr("", "node", node);
  return nodeNameIn(model, node);
}

int nodeCount(const SceneDocument& document) {
  return static_cast<int>(SceneAccess::get(document).model.nodes.size());
}

}  // namespace bulgekit
