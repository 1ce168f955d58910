// The bake's provenance record (bulgekit/rebake.h, docs/rebake.md).
#include "provenance.h"

#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <set>

#include "bulgekit/format.h"
#include "posix_file.h"
#include "quoting.h"
#include "scene_impl.h"
#include "scene_uri.h"
#include "status.h"

namespace bulgekit {

namespace {

using OrderedJson = nlohmann::ordered_json;

// SHA-256 (FIPS 180-4). SHA-256 rather than a fast 64-bit hash: a user can check a record
// against `sha256sum FILE`, and a collision (a changed scene taken for fresh) is out of
// reach; hashing runs at hundreds of MB/s, far below the cost of the bake itself.
class Sha256 {
 public:
  void update(const void* data, std::size_t size) {
    const auto* bytes = static_cast<const std::uint8_t*>(data);
    length_ += size;
    while (size > 0) {
      const std::size_t take = std::min(size, std::size_t{64} - fill_);
      std::memcpy(block_.data() + fill_, bytes, take);
      fill_ += take;
      bytes += take;
      size -= take;
      if (fill_ == 64) {
        compress();
        fill_ = 0;
      }
    }
  }

  std::string hex() {
    const std::uint64_t bits = length_ * 8;
    const std::uint8_t one = 0x80;
    update(&one, 1);
    const std::uint8_t zero = 0;
    while (fill_ != 56) update(&zero, 1);
    std::array<std::uint8_t, 8> length{};
    for (int i = 0; i < 8; ++i) length[i] = static_cast<std::uint8_t>(bits >> (56 - 8 * i));
    update(length.data(), length.size());
    static constexpr char kDigits[] = "0123456789abcdef";
    std::string out;
    for (std::uint32_t word : state_) {
      for (int shift = 28; shift >= 0; shift -= 4) out += kDigits[(word >> shift) & 0xF];
    }
    return out;
  }

 private:
  static std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

  void compress() {
    static constexpr std::array<std::uint32_t, 64> kK = {
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2};
    std::array<std::uint32_t, 64> w{};
    for (int i = 0; i < 16; ++i) {
      w[i] = (std::uint32_t{block_[4 * i]} << 24) | (std::uint32_t{block_[4 * i + 1]} << 16) |
             (std::uint32_t{block_[4 * i + 2]} << 8) | std::uint32_t{block_[4 * i + 3]};
    }
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::array<std::uint32_t, 8> v = state_;
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t s1 = rotr(v[4], 6) ^ rotr(v[4], 11) ^ rotr(v[4], 25);
      const std::uint32_t ch = (v[4] & v[5]) ^ (~v[4] & v[6]);
      const std::uint32_t t1 = v[7] + s1 + ch + kK[i] + w[i];
      const std::uint32_t s0 = rotr(v[0], 2) ^ rotr(v[0], 13) ^ rotr(v[0], 22);
      const std::uint32_t maj = (v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]);
      const std::uint32_t t2 = s0 + maj;
      v = {t1 + t2, v[0], v[1], v[2], v[3] + t1, v[4], v[5], v[6]};
    }
    for (int i = 0; i < 8; ++i) state_[i] += v[i];
  }

  std::array<std::uint32_t, 8> state_ = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                         0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::array<std::uint8_t, 64> block_{};
  std::size_t fill_ = 0;
  std::uint64_t length_ = 0;
};

Diagnostic errorAbout(const std::string& name, const std::string& message) {
  return {Severity::kError, 0, 0, 0, name + ": " + message, {}, {}};
}

bool isHexDigest(const std::string& text) {
  return text.size() == 64 && text.find_first_not_of("0123456789abcdef") == std::string::npos;
}

}  // namespace

std::string sha256Hex(std::string_view bytes) {
  Sha256 hash;
  hash.update(bytes.data(), bytes.size());
  return hash.hex();
}

std::string definitionHash(const Definition& definition) {
  return sha256Hex(writeDefinition(definition));
}

std::string resourceHash(const std::filesystem::path& scene_folder, const std::string& uri) {
  const ResourceRead read = readSceneResource(uri, sceneRootsFor(scene_folder), kMaxSceneBytes);
  return read.bytes ? sha256Hex(*read.bytes) : std::string();
}

SceneForBake loadSceneForBake(const std::filesystem::path& path) {
  SceneForBake result;
  const std::string name = path.string();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    result.load.diagnostics.push_back(errorAbout(name, "is a directory, not a glTF file"));
    return result;
  }
  posix::RegularFileRead read = posix::readRegularFile(path, kMaxSceneBytes);
  if (!read.contents) {
    // Worded as loadScene() words it, so that `bulge bake` says the same as before.
    std::string message;
    if (read.error_number != 0) {
      message = std::string("cannot open: ") + std::strerror(read.error_number);
    } else {
      const std::size_t reason = read.error.find("': ");
      message = "cannot read: " +
                (reason == std::string::npos ? read.error : read.error.substr(reason + 3));
    }
    result.load.diagnostics.push_back(errorAbout(name, message));
    return result;
  }
  const std::string& text = *read.contents;
  std::filesystem::path dir = path.parent_path();
  if (dir.empty()) dir = ".";
  result.load =
      loadSceneFromMemory(std::span<const std::uint8_t>(
                              reinterpret_cast<const std::uint8_t*>(text.data()), text.size()),
                          name, dir);
  if (!result.load.document) return result;

  SceneContent content;
  content.sha256 = sha256Hex(text);
  const SceneImpl& impl = SceneAccess::get(*result.load.document);
  for (std::size_t i = 0; i < impl.buffer_origin.size() && i < impl.model.buffers.size(); ++i) {
    if (impl.buffer_origin[i] != BufferOrigin::kExternal || i >= impl.buffer_uri.size()) continue;
    const std::vector<unsigned char>& data = impl.model.buffers[i].data;
    content.resources.push_back(
        {impl.buffer_uri[i],
         sha256Hex(std::string_view(reinterpret_cast<const char*>(data.data()), data.size()))});
  }
  if (impl.source.is_object() && impl.source.contains("images") &&
      impl.source["images"].is_array()) {
    for (const Json& image : impl.source["images"]) {
      if (!image.is_object() || !image.contains("uri") || !image["uri"].is_string()) continue;
      const std::string& uri = image["uri"].get_ref<const std::string&>();
      if (uri.rfind("data:", 0) == 0) continue;  // inside the scene file, hashed with it
      content.resources.push_back({uri, resourceHash(dir, uri)});
    }
  }
  result.content = std::move(content);
  return result;
}

BakeProvenance makeProvenance(const SceneDocument& document, const SceneContent& content,
                              const Catalogue& catalogue, const BakeOptions& options) {
  BakeProvenance provenance;
  provenance.scene = std::filesystem::path(document.name()).filename().string();
  provenance.content = content;
  std::set<std::int32_t> codes;
  for (const BulgeReference& reference : bulgeReferences(document)) codes.insert(reference.code);
  for (std::int32_t code : codes) {
    if (const Definition* definition = findDefinition(catalogue, code)) {
      provenance.definitions.push_back({code, definition->name, definitionHash(*definition)});
    }
  }
  provenance.tolerance = options.tolerance;
  provenance.fps = options.fps;
  provenance.quantize = options.quantize;
  return provenance;
}

OrderedJson provenanceToJson(const BakeProvenance& provenance) {
  OrderedJson json;
  json["version"] = provenance.version;
  json["tool"] = "bulgekit";
  json["tool_version"] = provenance.tool_version;
  json["scene"] = provenance.scene;
  json["scene_sha256"] = provenance.content.sha256;
  json["resources"] = OrderedJson::array();
  for (const ResourceHash& resource : provenance.content.resources) {
    json["resources"].push_back({{"uri", resource.uri}, {"sha256", resource.sha256}});
  }
  json["definitions"] = OrderedJson::array();
  for (const DefinitionHash& definition : provenance.definitions) {
    json["definitions"].push_back(
        {{"code", definition.code}, {"name", definition.name}, {"sha256", definition.sha256}});
  }
  json["options"] = {{"tolerance", provenance.tolerance},
                     {"fps", provenance.fps},
                     {"quantize", provenance.quantize}};
  return json;
}

std::optional<BakeProvenance> provenanceFromJson(const nlohmann::json& json, std::string& error) {
  const auto fail = [&error](const std::string& message) -> std::optional<BakeProvenance> {
    error = message;
    return std::nullopt;
  };
  if (!json.is_object()) return fail("asset.extras.bulgekit is not an object");
  BakeProvenance p;
  const auto field = [&json](const char* key) -> const nlohmann::json* {
    const auto it = json.find(key);
    return it == json.end() ? nullptr : &*it;
  };
  const nlohmann::json* version = field("version");
  if (!version || !version->is_number_integer())
    return fail("version is missing or not a whole number");
  p.version = version->get<int>();
  if (p.version != kProvenanceVersion) {
    return fail("version " + std::to_string(p.version) + " is not " +
                std::to_string(kProvenanceVersion) + ", the one this bulgekit reads");
  }
  const auto text = [&](const char* key, std::string& out) {
    const nlohmann::json* value = field(key);
    if (!value || !value->is_string()) return false;
    out = value->get<std::string>();
    return true;
  };
  if (!text("tool_version", p.tool_version)) return fail("tool_version is missing or not text");
  if (!text("scene", p.scene)) return fail("scene is missing or not text");
  if (!text("scene_sha256", p.content.sha256) || !isHexDigest(p.content.sha256)) {
    return fail("scene_sha256 is missing or not a SHA-256 in hexadecimal");
  }
  const nlohmann::json* resources = field("resources");
  if (!resources || !resources->is_array()) return fail("resources is missing or not an array");
  for (const nlohmann::json& r : *resources) {
    if (!r.is_object() || !r.contains("uri") || !r["uri"].is_string() || !r.contains("sha256") ||
        !r["sha256"].is_string()) {
      return fail("resources holds an entry without a text uri and sha256");
    }
    p.content.resources.push_back({r["uri"].get<std::string>(), r["sha256"].get<std::string>()});
  }
  const nlohmann::json* definitions = field("definitions");
  if (!definitions || !definitions->is_array()) {
    return fail("definitions is missing or not an array");
  }
  for (const nlohmann::json& d : *definitions) {
    if (!d.is_object() || !d.contains("code") || !d["code"].is_number_integer() ||
        !d.contains("sha256") || !d["sha256"].is_string()) {
      return fail("definitions holds an entry without a whole-number code and a text sha256");
    }
    DefinitionHash hash;
    hash.code = d["code"].get<std::int32_t>();
    hash.sha256 = d["sha256"].get<std::string>();
    if (d.contains("name") && d["name"].is_string()) hash.name = d["name"].get<std::string>();
    p.definitions.push_back(std::move(hash));
  }
  const nlohmann::json* options = field("options");
  if (!options || !options->is_object()) return fail("options is missing or not an object");
  const auto number = [&](const char* key, double& out) {
    const auto it = options->find(key);
    if (it == options->end() || !it->is_number()) return false;
    out = it->get<double>();
    return true;
  };
  if (!number("tolerance", p.tolerance))
    return fail("options.tolerance is missing or not a number");
  if (!number("fps", p.fps)) return fail("options.fps is missing or not a number");
  const auto quantize = options->find("quantize");
  if (quantize == options->end() || !quantize->is_boolean()) {
    return fail("options.quantize is missing or not true/false");
  }
  p.quantize = quantize->get<bool>();
  return p;
}

std::string provenanceJson(const BakeProvenance& provenance) {
  return provenanceToJson(provenance).dump(2);
}

namespace {

// `read`, with `error` as its diagnostic when it holds no record.
ProvenanceRead withError(ProvenanceRead read, std::string error) {
  if (!read.provenance) read.diagnostics.push_back(errorDiagnostic(std::move(error)));
  return read;
}

}  // namespace

ProvenanceRead parseProvenanceJson(std::string_view text) {
  ProvenanceRead read;
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return withError(std::move(read), "the record is not valid JSON");
  std::string error;
  read.provenance = provenanceFromJson(json, error);
  return withError(std::move(read), std::move(error));
}

Status stampProvenance(SceneDocument& document, const BakeProvenance& provenance) {
  SceneImpl& impl = SceneAccess::get(document);
  Json record = Json::parse(provenanceToJson(provenance).dump());
  Json extras = Json::object();
  if (impl.source.is_object() && impl.source.contains("asset") &&
      impl.source["asset"].is_object() && impl.source["asset"].contains("extras")) {
    extras = impl.source["asset"]["extras"];
  } else if (impl.model.asset.extras.IsObject()) {
    extras = valueToJson(impl.model.asset.extras);
  }
  if (!extras.is_object()) {
    return errorStatus(
        sceneError(impl,
                   "asset.extras is not an object, so the bake's provenance cannot be added "
                   "to it without losing it (docs/rebake.md)"));
  }
  extras["bulgekit"] = std::move(record);
  if (impl.source.is_object() && impl.source.contains("asset") &&
      impl.source["asset"].is_object()) {
    impl.source["asset"]["extras"] = extras;
  }
  impl.model.asset.extras = jsonToValue(extras);
  return {};
}

std::optional<std::string> gltfJsonText(const std::filesystem::path& path, std::string& error,
                                        bool& missing) {
  missing = false;
  const posix::PathKind kind = posix::pathKind(path);
  if (!kind.exists) {
    missing = kind.error.empty();
    error = missing ? "there is no file " + quotePath(path) : kind.error;
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  if (!kind.regular || !in) {
    error = "cannot read " + quotePath(path) + (kind.regular ? "" : ": it is not a regular file");
    return std::nullopt;
  }
  std::array<char, 20> header{};
  in.read(header.data(), header.size());
  const std::streamsize got = in.gcount();
  const auto u32 = [&header](int at) {
    std::uint32_t v = 0;
    std::memcpy(&v, header.data() + at, 4);
    return v;  // little-endian machines only, as the rest of the scene layer
  };
  if (got >= 4 && std::memcmp(header.data(), "glTF", 4) == 0) {
    if (got < 20 || u32(16) != 0x4E4F534A) {
      error = quotePath(path) + " is a .glb without a JSON chunk";
      return std::nullopt;
    }
    const std::uint32_t length = u32(12);
    if (kind.status.st_size < 0 || length > static_cast<std::uint64_t>(kind.status.st_size) -
                                                std::min<std::uint64_t>(20, kind.status.st_size)) {
      error = quotePath(path) + " is a .glb whose JSON chunk runs past the end of the file";
      return std::nullopt;
    }
    std::string json(length, '\0');
    in.read(json.data(), length);
    if (static_cast<std::uint32_t>(in.gcount()) != length) {
      error = "cannot read " + quotePath(path) + ": it ended early";
      return std::nullopt;
    }
    return json;
  }
  posix::RegularFileRead read = posix::readRegularFile(path, kMaxSceneBytes);
  if (!read.contents) {
    error = read.error;
    return std::nullopt;
  }
  return std::move(*read.contents);
}

ProvenanceRead readProvenance(const std::filesystem::path& output) {
  ProvenanceRead read;
  std::string unread;
  const std::optional<std::string> text = gltfJsonText(output, unread, read.missing);
  if (!text) return withError(std::move(read), std::move(unread));
  const nlohmann::json json = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object()) {
    return withError(std::move(read), quotePath(output) + " is not glTF: its JSON does not parse");
  }
  const auto asset = json.find("asset");
  if (asset == json.end() || !asset->is_object() || !asset->contains("extras") ||
      !(*asset)["extras"].is_object() || !(*asset)["extras"].contains("bulgekit")) {
    return withError(std::move(read), quotePath(output) +
                                          " has no asset.extras.bulgekit, the record of what it "
                                          "was baked from");
  }
  std::string error;
  read.provenance = provenanceFromJson((*asset)["extras"]["bulgekit"], error);
  return withError(std::move(read), quotePath(output) + ": asset.extras.bulgekit: " + error);
}

}  // namespace bulgekit
