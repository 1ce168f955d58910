// The journal's record on disk (docs/projects.md, "Edits that change several files"): what it
// holds, written as JSON and read back with every field checked.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <random>
#include <set>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "bulgekit/references.h"
#include "posix_file.h"

#include "journal_impl.h"
#include "quoting.h"

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

std::string hashText(std::uint64_t hash) {
  return fmt::format("{:016x}", hash);
}

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64Encode(std::string_view bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = static_cast<unsigned char>(bytes[i]) << 16 |
                            static_cast<unsigned char>(bytes[i + 1]) << 8 |
                            static_cast<unsigned char>(bytes[i + 2]);
    for (int shift : {18, 12, 6, 0}) out += kBase64[v >> shift & 63];
  }
  if (i < bytes.size()) {
    std::uint32_t v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kBase64[v >> 18 & 63];
    out += kBase64[v >> 12 & 63];
    out += i + 1 < bytes.size() ? kBase64[v >> 6 & 63] : '=';
    out += '=';
  }
  return out;
}

std::optional<std::string> base64Decode(std::string_view text) {
  std::string out;
  std::uint32_t buffer = 0;
  int bits = 0;
  std::size_t padding = 0;
  for (char c : text) {
    if (c == '=') {
      ++padding;
      continue;
    }
    if (padding > 0) return std::nullopt;
    const char* at = std::find(kBase64, kBase64 + 64, c);
    if (at == kBase64 + 64) return std::nullopt;
    buffer = buffer << 6 | static_cast<std::uint32_t>(at - kBase64);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>(buffer >> bits & 0xff);
    }
  }
  if (text.size() % 4 != 0 || padding > 2) return std::nullopt;
  return out;
}

Json stateJson(const LoadedState& state) {
  return {{"size", state.size}, {"fnv1a", hashText(state.hash)}};
}

std::optional<LoadedState> stateFromJson(const Json& json) {
  if (!json.is_object() || !json.contains("size") || !json["size"].is_number_unsigned() ||
      !json.contains("fnv1a") || !json["fnv1a"].is_string())
    return std::nullopt;
  LoadedState state;
  state.exists = true;
  state.size = json["size"].get<std::uint64_t>();
  const std::string hash = json["fnv1a"].get<std::string>();
  const auto [end, ec] = std::from_chars(hash.data(), hash.data() + hash.size(), state.hash, 16);
  if (ec != std::errc() || end != hash.data() + hash.size()) return std::nullopt;
  return state;
}

}  // namespace

std::string storedPath(const Project& project, const fs::path& path) {
  const fs::path relative = path.lexically_normal().lexically_relative(project.root);
  if (!relative.empty() && *relative.begin() != "..") return relative.generic_string();
  return path.lexically_normal().string();
}

fs::path resolved(const Project& project, const std::string& stored) {
  const fs::path path(stored);
  return path.is_absolute() ? path : project.root / path;
}

bool insideProject(const std::string& stored) {
  const fs::path path(stored);
  if (stored.empty() || path.is_absolute()) return false;
  return std::none_of(path.begin(), path.end(), [](const fs::path& part) { return part == ".."; });
}

std::string journalText(const Journal& journal) {
  Json scenes = Json::array();
  for (const JournalScene& scene : journal.scenes) {
    Json joints = Json::array();
    for (const JointCodeChange& joint : scene.joints) {
      joints.push_back({{"joint", joint.joint}, {"from", joint.from}, {"to", joint.to}});
    }
    scenes.push_back({{"path", scene.path},
                      {"create", scene.create},
                      {"before", scene.create ? Json(nullptr) : stateJson(scene.before)},
                      {"after", stateJson(scene.after)},
                      {"new_file", scene.new_file},
                      {"old_file", scene.create ? Json(nullptr) : Json(scene.old_file)},
                      {"joints", joints}});
  }
  auto bytesJson = [](const std::string& bytes) {
    Json out = stateJson(contentState(bytes));
    out["base64"] = base64Encode(bytes);
    return out;
  };
  const Json json = {{"bulge_journal", kJournalVersion},
                     {"edit", journal.description},
                     {"pid", static_cast<long long>(::getpid())},
                     {"started", errlogTimestamp()},
                     {"catalogue",
                      {{"path", journal.catalogue},
                       {"old", bytesJson(journal.old_catalogue)},
                       {"new", bytesJson(journal.new_catalogue)}}},
                     {"scenes", scenes}};
  return json.dump(1, ' ', true, Json::error_handler_t::replace) + "\n";
}

ParsedJournal parseJournal(const std::string& text) {
  ParsedJournal out;
  const Json json = Json::parse(text, nullptr, false);
  auto bad = [&](std::string why) {
    out.error = std::move(why);
    return out;
  };
  if (json.is_discarded() || !json.is_object()) return bad("it is not a JSON object");
  if (!json.contains("bulge_journal") || !json["bulge_journal"].is_number_integer())
    return bad("it has no \"bulge_journal\" version number");
  if (json["bulge_journal"].get<long long>() != kJournalVersion) {
    return bad(fmt::format("it is version {}, and this bulge reads version {} only",
                           json["bulge_journal"].dump(), kJournalVersion));
  }
  Journal journal;
  if (json.contains("edit") && json["edit"].is_string()) journal.description = json["edit"];
  const Json& catalogue = json.value("catalogue", Json());
  if (!catalogue.is_object() || !catalogue.value("path", Json()).is_string())
    return bad("\"catalogue\" has no \"path\"");
  journal.catalogue = catalogue["path"];
  if (!insideProject(journal.catalogue)) {
    return bad(
        fmt::format("the catalogue '{}' is not a path inside the project", journal.catalogue));
  }
  for (const char* key : {"old", "new"}) {
    const Json& item = catalogue.value(key, Json());
    const std::optional<LoadedState> state = stateFromJson(item);
    if (!state || !item.value("base64", Json()).is_string())
      return bad(fmt::format("\"catalogue\".\"{}\" is not size, fnv1a and base64", key));
    std::optional<std::string> bytes = base64Decode(item["base64"].get<std::string>());
    if (!bytes || !sameContent(contentState(*bytes), *state))
      return bad(fmt::format("\"catalogue\".\"{}\" does not match its size and hash", key));
    (std::string_view(key) == "old" ? journal.old_catalogue : journal.new_catalogue) =
        std::move(*bytes);
  }
  const Json& scenes = json.value("scenes", Json());
  if (!scenes.is_array()) return bad("\"scenes\" is not a list");
  for (const Json& item : scenes) {
    JournalScene scene;
    if (!item.is_object() || !item.value("path", Json()).is_string() ||
        !item.value("create", Json()).is_boolean() || !item.value("new_file", Json()).is_string())
      return bad("a scene has no \"path\", \"create\" or \"new_file\"");
    scene.path = item["path"];
    scene.create = item["create"];
    scene.new_file = item["new_file"];
    const std::optional<LoadedState> after = stateFromJson(item.value("after", Json()));
    if (!after) return bad(fmt::format("scene '{}' has no \"after\"", scene.path));
    scene.after = *after;
    if (!scene.create) {
      const std::optional<LoadedState> before = stateFromJson(item.value("before", Json()));
      if (!before || !item.value("old_file", Json()).is_string())
        return bad(fmt::format("scene '{}' has no \"before\" or \"old_file\"", scene.path));
      scene.before = *before;
      scene.old_file = item["old_file"];
    }
    // A journal may come with a project from elsewhere: it is acted on only
    // when every file it names lies inside the project, and every temporary
    // is one of ours beside its scene.
    if (!insideProject(scene.path)) {
      return bad(fmt::format("scene '{}' is not a path inside the project", scene.path));
    }
    for (const std::string* name : {&scene.new_file, &scene.old_file}) {
      if (name->empty() && name == &scene.old_file) continue;
      if (!insideProject(*name) ||
          fs::path(*name).parent_path() != fs::path(scene.path).parent_path() ||
          !isJournalTemporary(fs::path(*name).filename().string()))
        return bad(fmt::format("scene '{}' names '{}', which is not a journal temporary beside it",
                               scene.path, *name));
    }
    for (const Json& joint : item.value("joints", Json::array())) {
      if (!joint.is_object() || !joint.value("joint", Json()).is_string() ||
          !joint.value("from", Json()).is_number_integer() ||
          !joint.value("to", Json()).is_number_integer())
        return bad(fmt::format("scene '{}' has a joint without joint, from and to", scene.path));
      scene.joints.push_back({joint["joint"], joint["from"], joint["to"]});
    }
    journal.scenes.push_back(std::move(scene));
  }
  out.journal = std::move(journal);
  return out;
}

fs::path journalPath(const Project& project) {
  return project.miscData() / kJournalFileName;
}

}  // namespace bulgekit
