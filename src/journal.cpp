#include "bulgekit/journal.h"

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

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

using Json = nlohmann::json;

constexpr std::string_view kJournalDisplay = "misc_data/.bulge_journal";

std::string errnoText(int error) {
  return std::generic_category().message(error);
}

std::string quoted(const fs::path& path) {
  return fmt::format("'{}'", path.string());
}

ProjectError systemError(std::string what, int error) {
  return ProjectError{fmt::format("{}: {}", what, errnoText(error)), error};
}

// The fault-injection items of this layer (docs/projects.md), read at every edit.
struct JournalFaults {
  std::optional<std::size_t> scene_write_fail;  // the Nth scene temporary (1-based) fails
  bool catalogue_write_fail = false;            // replacing the catalogue fails
  // The process exits (status 75, as if killed) once this many files of the
  // apply step are in place (0: right after the journal is written).
  std::optional<std::size_t> exit_after;
};

constexpr int kExitAsKilled = 75;

JournalFaults journalFaults() {
  JournalFaults faults;
  for (const std::string_view item : posix::faultItems()) {
    if (const auto n = posix::faultNumber(item, "scene_write_fail:")) {
      faults.scene_write_fail = static_cast<std::size_t>(*n);
    } else if (const auto after = posix::faultNumber(item, "journal_exit_after:")) {
      faults.exit_after = static_cast<std::size_t>(*after);
    } else if (item == "catalogue_write_fail") {
      faults.catalogue_write_fail = true;
    }
  }
  return faults;
}

// Unpredictable, so that nobody can plant a file or a link at the name first.
std::string randomToken() {
  static std::random_device device;
  std::uniform_int_distribution<unsigned> digit(0, 15);
  std::string token;
  for (int i = 0; i < 16; ++i) token += "0123456789abcdef"[digit(device)];
  return token;
}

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

struct Bytes {
  bool exists = false;
  std::string bytes;
  int error = 0;             // errno when the file exists but cannot be read
  bool not_regular = false;  // it is a folder, a FIFO, a device or a socket
};

Bytes readAll(const fs::path& path) {
  Bytes out;
  int fd;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    if (errno != ENOENT) out.error = errno;
    return out;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    out.error = S_ISDIR(st.st_mode) ? EISDIR : EINVAL;
    out.not_regular = true;
    ::close(fd);
    return out;
  }
  out.exists = true;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      out.error = errno;
      break;
    }
    if (got == 0) break;
    out.bytes.append(buffer, static_cast<std::size_t>(got));
  }
  ::close(fd);
  return out;
}

bool sameContent(const LoadedState& a, const LoadedState& b) {
  return a.exists == b.exists && (!a.exists || (a.size == b.size && a.hash == b.hash));
}

std::optional<int> fsyncFolder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno;
  const int result = ::fsync(fd) != 0 && errno != EINVAL ? errno : 0;
  ::close(fd);
  if (result != 0) return result;
  return std::nullopt;
}

mode_t modeOf(const fs::path& path, mode_t otherwise) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) return st.st_mode & 07777;
  return otherwise;
}

std::optional<ProjectError> writeError(const posix::WriteResult& written) {
  if (written.ok()) return std::nullopt;
  return ProjectError{written.error, written.error_number};
}

// Writes a new file that nobody else can have made, with `mode`, through the
// one atomic writer (docs/projects.md, "One atomic writer"): its temporary is
// linked into place, which fails when the name exists.
std::optional<ProjectError> writeNewFile(const fs::path& path, std::string_view bytes,
                                         mode_t mode) {
  posix::AtomicWrite write;
  write.bytes = bytes;
  write.replace = false;
  write.new_file_mode = mode & 07777;
  const posix::WriteResult written = posix::writeFileAtomically(path, write);
  if (auto error = writeError(written)) return error;
  if (!written.created) {
    return systemError(fmt::format("cannot create {}", quoted(path)), EEXIST);
  }
  return std::nullopt;
}

// The catalogue file, as a save writes it: the previous content becomes
// NAME.bak first, so the .bak is the version before, as after every save.
std::optional<ProjectError> writeCatalogueBytes(const fs::path& real, std::string_view bytes,
                                                std::string_view previous) {
  posix::AtomicWrite write;
  write.bytes = bytes;
  write.backup_path = real.parent_path() / (real.filename().string() + ".bak");
  write.backup_bytes = previous;
  return writeError(posix::writeFileAtomically(real, write));
}

fs::path realCatalogue(const fs::path& path) {
  std::error_code ec;
  if (fs::is_symlink(path, ec)) {
    fs::path real = fs::weakly_canonical(path, ec);
    if (!ec) return real;
  }
  return path;
}

// ---------------------------------------------------------------------------
// The journal on disk (docs/projects.md, "Edits that change several files").

struct JournalScene {
  std::string path;  // relative to the project root, or absolute when outside it
  bool create = false;
  LoadedState before;  // !exists for create
  LoadedState after;
  std::string new_file;  // the new content, waiting to be renamed over `path`
  std::string old_file;  // a hard link to (or copy of) the old content; empty for create
  std::vector<JointCodeChange> joints;
};

struct Journal {
  std::string description;
  std::string catalogue;  // the catalogue's path, as the scenes' are
  std::string old_catalogue;
  std::string new_catalogue;
  std::vector<JournalScene> scenes;
};

std::string storedPath(const Project& project, const fs::path& path) {
  const fs::path relative = path.lexically_normal().lexically_relative(project.root);
  if (!relative.empty() && *relative.begin() != "..") return relative.generic_string();
  return path.lexically_normal().string();
}

fs::path resolved(const Project& project, const std::string& stored) {
  const fs::path path(stored);
  return path.is_absolute() ? path : project.root / path;
}

// Relative, and never climbing out with "..".
bool insideProject(const std::string& stored) {
  const fs::path path(stored);
  if (stored.empty() || path.is_absolute()) return false;
  return std::none_of(path.begin(), path.end(), [](const fs::path& part) { return part == ".."; });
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

// The journal's content, or why it cannot be acted on.
struct ParsedJournal {
  std::optional<Journal> journal;
  std::string error;
};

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

// ---------------------------------------------------------------------------
// Locks

struct ProjectLocks {
  CatalogueLock project;    // the project's catalogue lock: the project lock
  CatalogueLock catalogue;  // the edited catalogue's, when it is another file
  const CatalogueLock& of(const CatalogueFile& file, const Project& owner) const {
    return catalogueLockPath(file) == catalogueLockPath(projectCatalogue(owner)) ? project
                                                                                 : catalogue;
  }
};

std::optional<ProjectError> lockProject(const Project& project, const CatalogueFile* also,
                                        ProjectLocks& locks) {
  const CatalogueFile own = projectCatalogue(project);
  if (auto error = lockCatalogue(own, locks.project)) return error;
  if (also != nullptr && catalogueLockPath(*also) != catalogueLockPath(own)) {
    if (auto error = lockCatalogue(*also, locks.catalogue)) return error;
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------
// Finishing or undoing a journal

enum class Where { kOld, kNew, kElsewhere };

Where whereIs(const LoadedState& now, const LoadedState& old_state, const LoadedState& new_state) {
  if (sameContent(now, new_state)) return Where::kNew;
  if (sameContent(now, old_state)) return Where::kOld;
  return Where::kElsewhere;
}

struct Applied {
  bool finished = false;
  bool rolled_back = false;
  std::vector<std::string> notes;
  std::optional<ProjectError> error;  // neither worked; the journal must stay
  std::string why;                    // why it was rolled back
};

LoadedState stateNow(const fs::path& path) {
  std::optional<LoadedState> state = fileState(path);
  // An unreadable file matches nothing the journal expects: it is left alone.
  if (!state) {
    LoadedState unknown;
    unknown.exists = true;
    unknown.size = ~std::uint64_t{0};
    return unknown;
  }
  return *state;
}

Applied rollBack(const Project& project, const Journal& journal, std::string why) {
  Applied out;
  out.why = std::move(why);
  out.rolled_back = true;
  for (const JournalScene& scene : journal.scenes) {
    const fs::path path = resolved(project, scene.path);
    const LoadedState now = stateNow(path);
    if (sameContent(now, scene.after)) {
      if (scene.create) {
        if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
          out.error = systemError(fmt::format("cannot remove {}", quoted(path)), errno);
          continue;
        }
        out.notes.push_back(fmt::format("removed {}, which the edit had created", scene.path));
        continue;
      }
      const fs::path old_file = resolved(project, scene.old_file);
      if (!sameContent(stateNow(old_file), scene.before)) {
        out.notes.push_back(fmt::format(
            "cannot restore {}: its old content ({}) is gone; it keeps the edit's codes",
            scene.path, scene.old_file));
        continue;
      }
      if (::rename(old_file.c_str(), path.c_str()) != 0) {
        out.error = systemError(
            fmt::format("cannot rename {} back over {}", quoted(old_file), quoted(path)), errno);
        continue;
      }
      out.notes.push_back(fmt::format("restored {}", scene.path));
    } else if (!(scene.create ? !now.exists : sameContent(now, scene.before))) {
      out.notes.push_back(fmt::format(
          "left {} as it is: it changed since the edit began (another program wrote it)",
          scene.path));
    }
  }
  for (const JournalScene& scene : journal.scenes) {
    (void)fsyncFolder(resolved(project, scene.path).parent_path());
  }
  const fs::path catalogue = realCatalogue(resolved(project, journal.catalogue));
  const LoadedState now = stateNow(catalogue);
  const Where where =
      whereIs(now, contentState(journal.old_catalogue), contentState(journal.new_catalogue));
  if (where == Where::kNew && journal.old_catalogue != journal.new_catalogue) {
    if (auto error = writeCatalogueBytes(catalogue, journal.old_catalogue, journal.new_catalogue)) {
      out.error = std::move(error);
    } else {
      out.notes.push_back(fmt::format("restored {} to its old content", journal.catalogue));
    }
  } else if (where == Where::kElsewhere) {
    out.notes.push_back(
        fmt::format("left {} as it is: it changed since the edit began (another program wrote it)",
                    journal.catalogue));
  }
  return out;
}

// Finishes the journal's edit where every file is still on its old or its new
// content and every new scene is ready; else undoes it.
Applied applyJournal(const Project& project, const Journal& journal, const JournalFaults& faults) {
  const fs::path catalogue = realCatalogue(resolved(project, journal.catalogue));
  const Where catalogue_at = whereIs(stateNow(catalogue), contentState(journal.old_catalogue),
                                     contentState(journal.new_catalogue));
  if (catalogue_at == Where::kElsewhere) {
    return rollBack(project, journal,
                    fmt::format("{} changed since the edit began", journal.catalogue));
  }
  std::vector<bool> pending;
  for (const JournalScene& scene : journal.scenes) {
    const fs::path path = resolved(project, scene.path);
    const LoadedState now = stateNow(path);
    LoadedState before = scene.before;
    if (scene.create) before = LoadedState{};
    const Where at = whereIs(now, before, scene.after);
    if (at == Where::kElsewhere) {
      return rollBack(project, journal, fmt::format("{} changed since the edit began", scene.path));
    }
    if (at == Where::kOld &&
        !sameContent(stateNow(resolved(project, scene.new_file)), scene.after)) {
      return rollBack(
          project, journal,
          fmt::format("the new content of {} ({}) is missing", scene.path, scene.new_file));
    }
    pending.push_back(at == Where::kOld);
  }

  Applied out;
  std::size_t in_place = 0;
  auto maybeExit = [&] {
    if (faults.exit_after && *faults.exit_after == in_place) ::_exit(kExitAsKilled);
  };
  maybeExit();
  if (catalogue_at == Where::kOld && journal.old_catalogue != journal.new_catalogue) {
    std::optional<ProjectError> error;
    if (faults.catalogue_write_fail) {
      error = systemError(fmt::format("cannot write {}", quoted(catalogue)), ENOSPC);
    } else {
      error = writeCatalogueBytes(catalogue, journal.new_catalogue, journal.old_catalogue);
    }
    if (error) return rollBack(project, journal, error->message);
    ++in_place;
    maybeExit();
  }
  std::set<fs::path> folders;
  for (std::size_t i = 0; i < journal.scenes.size(); ++i) {
    if (!pending[i]) continue;
    const JournalScene& scene = journal.scenes[i];
    const fs::path path = resolved(project, scene.path);
    const fs::path new_file = resolved(project, scene.new_file);
    int result = 0;
    if (scene.create) {
      // link() never replaces a file that appeared meanwhile; rename() would.
      result = ::link(new_file.c_str(), path.c_str());
      if (result == 0) ::unlink(new_file.c_str());
    } else {
      result = ::rename(new_file.c_str(), path.c_str());
    }
    if (result != 0) {
      const ProjectError error = systemError(
          fmt::format("cannot put the new content of {} in place", quoted(path)), errno);
      return rollBack(project, journal, error.message);
    }
    folders.insert(path.parent_path());
    ++in_place;
    maybeExit();
  }
  for (const fs::path& folder : folders) (void)fsyncFolder(folder);
  out.finished = true;
  return out;
}

// Removes the journal (first, so that an interrupted clean-up leaves nothing
// that could be acted on) and then every temporary file it names.
void removeJournal(const Project& project, const Journal* journal) {
  ::unlink(journalPath(project).c_str());
  (void)fsyncFolder(project.miscData());
  if (journal == nullptr) return;
  for (const JournalScene& scene : journal->scenes) {
    ::unlink(resolved(project, scene.new_file).c_str());
    if (!scene.old_file.empty()) ::unlink(resolved(project, scene.old_file).c_str());
  }
}

// The folders where a journalled edit may leave temporary files.
std::vector<fs::path> temporaryFolders(const Project& project) {
  std::vector<fs::path> folders = {project.wire(), project.miscData()};
  const fs::path real = realCatalogue(project.catalogue()).parent_path();
  if (real != project.miscData()) folders.push_back(real);
  return folders;
}

bool hasLeftovers(const Project& project) {
  std::error_code ec;
  for (const fs::path& folder : temporaryFolders(project)) {
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
      if (isJournalTemporary(it->path().filename().string())) return true;
    }
  }
  return false;
}

std::vector<std::string> sweepLeftovers(const Project& project) {
  std::vector<std::string> notes;
  std::error_code ec;
  for (const fs::path& folder : temporaryFolders(project)) {
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
      const fs::path& entry = it->path();
      if (!isJournalTemporary(entry.filename().string())) continue;
      std::error_code type_ec;
      if (!it->is_regular_file(type_ec) && !it->is_symlink(type_ec)) continue;
      if (::unlink(entry.c_str()) == 0) {
        notes.push_back(fmt::format("removed {}, left over from an interrupted edit",
                                    storedPath(project, entry)));
      }
    }
  }
  return notes;
}

std::string errlogNote(const std::string& message) {
  Diagnostic note;
  note.severity = Severity::kWarning;
  note.message = message;
  return formatDiagnostic(std::string(kJournalDisplay), note);
}

// recoverProject with the project's lock held.
RecoveryReport recoverLocked(const Project& project, const CatalogueFile* edited) {
  RecoveryReport report;
  const fs::path path = journalPath(project);
  const Bytes bytes = readAll(path);
  if (bytes.error != 0) {
    report.found = true;
    report.error =
        systemError(fmt::format("cannot read the journal {}", quoted(path)), bytes.error);
    return report;
  }
  if (bytes.exists) {
    report.found = true;
    ParsedJournal parsed = parseJournal(bytes.bytes);
    if (!parsed.journal) {
      report.error = ProjectError{fmt::format(
          "the journal {} of an interrupted edit cannot be used: {}; nothing was changed; move it "
          "aside once you have checked the catalogue and the scenes by hand",
          quoted(path), parsed.error)};
      return report;
    }
    const Journal& journal = *parsed.journal;
    report.description = journal.description;
    // The journal's catalogue may be another file than the one being edited.
    const CatalogueFile journal_catalogue = catalogueFileAt(resolved(project, journal.catalogue));
    CatalogueLock extra;
    const fs::path lock_path = catalogueLockPath(journal_catalogue);
    if (lock_path != catalogueLockPath(projectCatalogue(project)) &&
        (edited == nullptr || lock_path != catalogueLockPath(*edited))) {
      if (auto error = lockCatalogue(journal_catalogue, extra)) {
        report.error = std::move(error);
        return report;
      }
    }
    Applied applied = applyJournal(project, journal, JournalFaults{});
    report.notes = applied.notes;
    if (applied.error) {
      report.error = ProjectError{
          fmt::format("the interrupted edit \"{}\" could be neither finished nor undone: {}; the "
                      "journal {} is kept and the next bulge command tries again",
                      journal.description, applied.error->message, quoted(path)),
          applied.error->error_number};
    } else if (applied.finished) {
      report.finished = true;
      report.notes.insert(
          report.notes.begin(),
          fmt::format("finished the interrupted edit \"{}\": the catalogue and its {} scene{} now "
                      "have the new codes",
                      journal.description, journal.scenes.size(),
                      journal.scenes.size() == 1 ? "" : "s"));
    } else {
      report.rolled_back = true;
      report.notes.insert(
          report.notes.begin(),
          fmt::format("undid the interrupted edit \"{}\" ({}): the catalogue and the scenes are as "
                      "they were before it",
                      journal.description, applied.why));
    }
    if (!report.error) removeJournal(project, &journal);
  }
  if (!report.error) {
    std::vector<std::string> swept = sweepLeftovers(project);
    report.notes.insert(report.notes.end(), swept.begin(), swept.end());
  }
  std::vector<std::string> log;
  for (const std::string& note : report.notes) log.push_back(errlogNote(note));
  if (report.error) log.push_back(errlogNote(report.error->message));
  (void)appendErrlog(project.errlog(), log);
  return report;
}

}  // namespace

bool isJournalTemporary(std::string_view file_name) {
  // The second form is the temporary of a scene save into a journal temporary.
  return file_name.starts_with(kJournalTemporaryPrefix) ||
         (file_name.starts_with('.') && file_name.substr(1).starts_with(kJournalTemporaryPrefix));
}

std::optional<LoadedState> fileState(const fs::path& path, std::string* error) {
  const Bytes bytes = readAll(path);
  if (bytes.error != 0) {
    if (error != nullptr) {
      *error = fmt::format(
          "cannot read {}: {}", quoted(path),
          bytes.not_regular ? std::string("it is not a regular file") : errnoText(bytes.error));
    }
    return std::nullopt;
  }
  if (!bytes.exists) return LoadedState{};
  return contentState(bytes.bytes);
}

ScenePlan planSceneRecode(const fs::path& wire_dir, std::int32_t from, std::int32_t to) {
  ScenePlan plan;
  for (const fs::path& file : sceneFilesIn(wire_dir)) {
    std::string error;
    const std::optional<LoadedState> before = fileState(file, &error);
    if (!before) {
      Diagnostic d;
      d.message = error;
      plan.diagnostics.push_back(std::move(d));
      continue;
    }
    SceneLoadResult loaded = loadScene(file);
    if (!loaded.document) {
      for (const Diagnostic& d : loaded.diagnostics) {
        if (d.severity == Severity::kError) plan.diagnostics.push_back(d);
      }
      continue;
    }
    SceneToWrite scene{file, false, *before, std::move(*loaded.document), {}};
    // Collected first: assignBulge re-reads the skins, which would invalidate the loop.
    std::vector<std::pair<std::string, BulgeAttributes>> joints;
    for (const SceneSkin& skin : sceneSkins(scene.document)) {
      for (const RigJoint& joint : skin.skeleton.joints) {
        if (joint.bulge && joint.bulge->code == from) joints.emplace_back(joint.name, *joint.bulge);
      }
    }
    if (joints.empty()) continue;
    bool failed = false;
    for (auto& [name, attributes] : joints) {
      attributes.code = to;
      if (std::optional<Diagnostic> failure = assignBulge(scene.document, name, attributes)) {
        plan.diagnostics.push_back(*failure);
        failed = true;
        break;
      }
      scene.joints.push_back({name, from, to});
    }
    if (failed) continue;
    // A scene that changed while it was read would be saved from a mix.
    if (!sameContent(fileState(file).value_or(LoadedState{}), *before)) {
      Diagnostic d;
      d.message = fmt::format("{}: it changed while it was being read; run the command again",
                              file.string());
      plan.diagnostics.push_back(std::move(d));
      continue;
    }
    plan.scenes.push_back(std::move(scene));
  }
  return plan;
}

RecoveryReport recoverProject(const Project& project) {
  std::error_code ec;
  if (!fs::exists(journalPath(project), ec) && !fs::is_symlink(journalPath(project), ec) &&
      !hasLeftovers(project)) {
    return {};
  }
  ProjectLocks locks;
  if (auto error = lockProject(project, nullptr, locks)) {
    RecoveryReport report;
    report.found = true;
    report.error = std::move(error);
    return report;
  }
  return recoverLocked(project, nullptr);
}

ProjectEditResult editProject(const CatalogueFile& file, const Project& project,
                              const ProjectEdit& edit) {
  ProjectEditResult result;
  auto failed = [&](std::string message, int error_number = 0) {
    result.status = EditStatus::kFailed;
    result.message = std::move(message);
    result.error_number = error_number;
    return result;
  };
  ProjectLocks locks;
  if (auto error = lockProject(project, &file, locks)) {
    return failed(
        fmt::format("cannot edit {}: {}; nothing was changed", quoted(file.path), error->message),
        error->error_number);
  }
  result.recovery = recoverLocked(project, &file);
  if (result.recovery.error) return failed(result.recovery.error->message);

  result.load = loadLockedCatalogue(file, locks.of(file, project));
  if (!result.load.ok()) {
    return failed(result.load.error->message, result.load.error->error_number);
  }
  result.catalogue = result.load.read.catalogue;
  if (!insideProject(storedPath(project, file.path))) {
    return failed(fmt::format(
        "{} lies outside the project {}, whose scenes this edit changes; an edit of several files "
        "works on the project's own catalogue only (use --project alone); nothing was changed",
        quoted(file.path), quoted(project.root)));
  }
  const fs::path real = catalogueTarget(file);
  const Bytes old_bytes = readAll(real);
  if (old_bytes.error != 0 || !old_bytes.exists) {
    const int error = old_bytes.error != 0 ? old_bytes.error : ENOENT;
    return failed(systemError(fmt::format("cannot read {}", quoted(real)), error).message, error);
  }
  if (!sameContent(contentState(old_bytes.bytes), result.load.state)) {
    return failed(fmt::format("{} changed on disk while it was being read; run the command again",
                              file.display_name));
  }

  Catalogue edited = result.load.read.catalogue;
  const EditOutcome outcome = edit.edit(edited);
  if (outcome.action == EditOutcome::Action::kRefuse) {
    result.status = EditStatus::kRefused;
    result.message = outcome.message;
    return result;
  }
  const bool keep = outcome.action == EditOutcome::Action::kKeep;
  if (keep) edited = result.load.read.catalogue;
  if (auto why = keep ? std::nullopt : checkCatalogue(edited)) {
    result.status = EditStatus::kInvalid;
    result.message = *why;
    return result;
  }
  // Only the definitions the edit changed are rewritten (docs/format.md, "Edits keep bytes").
  const std::string new_bytes = keep ? old_bytes.bytes : writeEditedCatalogue(edited);
  ScenePlan plan = edit.plan_scenes ? edit.plan_scenes(edited) : ScenePlan{};
  result.scene_diagnostics = plan.diagnostics;
  if (hasErrors(plan.diagnostics)) {
    result.status = EditStatus::kRefused;
    result.message = "some scenes cannot be changed (see above)";
    return result;
  }
  if (new_bytes == old_bytes.bytes && plan.scenes.empty()) {
    result.status = EditStatus::kUnchanged;
    result.catalogue = std::move(edited);
    return result;
  }

  // Everything new goes to temporary files first: a full disk or a kill here
  // leaves every target as it was (and the temporaries to the next sweep).
  const JournalFaults faults = journalFaults();
  Journal journal;
  journal.description = edit.description;
  journal.catalogue = storedPath(project, file.path);
  journal.old_catalogue = old_bytes.bytes;
  journal.new_catalogue = new_bytes;
  std::vector<fs::path> made;
  auto abandon = [&](std::string message, int error_number) {
    for (const fs::path& path : made) ::unlink(path.c_str());
    return failed(std::move(message), error_number);
  };
  std::set<fs::path> folders;
  for (std::size_t i = 0; i < plan.scenes.size(); ++i) {
    const SceneToWrite& scene = plan.scenes[i];
    const fs::path dir = scene.path.parent_path();
    // A merge may bring the first scenes of a project that has no wire/ yet.
    if (std::error_code ec; !fs::is_directory(dir, ec)) {
      fs::create_directories(dir, ec);
      if (ec) {
        return abandon(fmt::format("cannot create the folder {}: {}; nothing was changed",
                                   quoted(dir), ec.message()),
                       ec.value());
      }
    }
    const std::string token = randomToken();
    const std::string name = scene.path.filename().string();
    const fs::path new_file =
        dir / fmt::format("{}{}.new.{}", kJournalTemporaryPrefix, token, name);
    if (faults.scene_write_fail && *faults.scene_write_fail == i + 1) {
      return abandon(fmt::format("cannot write {}: {}; nothing was changed", quoted(scene.path),
                                 errnoText(ENOSPC)),
                     ENOSPC);
    }
    made.push_back(new_file);
    if (std::optional<Diagnostic> error = saveScene(scene.document, new_file)) {
      return abandon(fmt::format("cannot write {}: {}; nothing was changed", quoted(scene.path),
                                 error->message),
                     0);
    }
    std::string read_error;
    const std::optional<LoadedState> after = fileState(new_file, &read_error);
    if (!after) return abandon(read_error + "; nothing was changed", 0);
    JournalScene entry;
    entry.path = storedPath(project, scene.path);
    entry.create = scene.create;
    entry.after = *after;
    entry.new_file = storedPath(project, new_file);
    entry.joints = scene.joints;
    if (scene.create) {
      std::error_code ec;
      if (fs::exists(scene.path, ec) || fs::is_symlink(scene.path, ec)) {
        return abandon(fmt::format("{} appeared while the edit was being prepared; it is never "
                                   "overwritten; nothing was changed",
                                   quoted(scene.path)),
                       EEXIST);
      }
    } else {
      // A hard link keeps the old content at no cost in space; where links
      // are not allowed, a copy does.
      const fs::path old_file =
          dir / fmt::format("{}{}.old.{}", kJournalTemporaryPrefix, token, name);
      if (::link(scene.path.c_str(), old_file.c_str()) != 0) {
        const Bytes bytes = readAll(scene.path);
        if (!bytes.exists) {
          return abandon(systemError(fmt::format("cannot read {}", quoted(scene.path)),
                                     bytes.error != 0 ? bytes.error : ENOENT)
                                 .message +
                             "; nothing was changed",
                         bytes.error);
        }
        if (auto error = writeNewFile(old_file, bytes.bytes, modeOf(scene.path, 0644))) {
          return abandon(error->message + "; nothing was changed", error->error_number);
        }
      }
      made.push_back(old_file);
      if (!sameContent(stateNow(old_file), scene.before)) {
        return abandon(fmt::format("{} changed on disk since it was read; nothing was changed; "
                                   "run the command again",
                                   scene.path.string()),
                       0);
      }
      entry.before = scene.before;
      entry.old_file = storedPath(project, old_file);
    }
    journal.scenes.push_back(std::move(entry));
    folders.insert(dir);
  }
  for (const fs::path& folder : folders) (void)fsyncFolder(folder);

  posix::AtomicWrite journal_write;
  const std::string journal_text = journalText(journal);
  journal_write.bytes = journal_text;
  if (auto error = writeError(posix::writeFileAtomically(journalPath(project), journal_write))) {
    return abandon(fmt::format("cannot write the journal: {}; nothing was changed", error->message),
                   error->error_number);
  }
  if (auto error = fsyncFolder(project.miscData())) {
    removeJournal(project, &journal);
    for (const fs::path& path : made) ::unlink(path.c_str());
    return failed(
        systemError(fmt::format("cannot flush {}", quoted(project.miscData())), *error).message +
            "; nothing was changed",
        *error);
  }

  Applied applied = applyJournal(project, journal, faults);
  result.notes = applied.notes;
  if (applied.error) {
    std::vector<std::string> log;
    for (const std::string& note : applied.notes) log.push_back(errlogNote(note));
    const std::string message = fmt::format(
        "the edit \"{}\" failed ({}) and could not be undone: {}; the journal {} is kept and the "
        "next bulge command tries again",
        edit.description, applied.why, applied.error->message, quoted(journalPath(project)));
    log.push_back(errlogNote(message));
    (void)appendErrlog(project.errlog(), log);
    return failed(message, applied.error->error_number);
  }
  removeJournal(project, &journal);
  if (applied.rolled_back) {
    std::vector<std::string> log;
    result.rolled_back = true;
    result.message = fmt::format(
        "{}; undone: the catalogue and every scene are as they were before the edit", applied.why);
    for (const std::string& note : applied.notes) log.push_back(errlogNote(note));
    log.push_back(
        errlogNote(fmt::format("the edit \"{}\" failed: {}", edit.description, result.message)));
    (void)appendErrlog(project.errlog(), log);
    result.status = EditStatus::kFailed;
    return result;
  }
  result.status = EditStatus::kSaved;
  result.catalogue = std::move(edited);
  result.catalogue_written = new_bytes != old_bytes.bytes;
  result.preserved_skipped = result.catalogue.skipped.size();
  result.written = std::move(plan.scenes);
  return result;
}

SceneSaveResult saveSceneChecked(const SceneDocument& document, const fs::path& path,
                                 const LoadedState& expected, bool keep_backup) {
  SceneSaveResult result;
  ProjectLocks locks;
  const ProjectLookup lookup = findProjectOfScene(path);
  if (lookup.ok()) {
    if (auto error = lockProject(*lookup.project, nullptr, locks)) {
      result.message =
          fmt::format("cannot save {}: {}; the scene is unchanged", quoted(path), error->message);
      return result;
    }
    result.recovery = recoverLocked(*lookup.project, nullptr);
    if (result.recovery.error) {
      result.message =
          fmt::format("cannot save {}: {}", quoted(path), result.recovery.error->message);
      return result;
    }
  }
  std::string error;
  const std::optional<LoadedState> now = fileState(path, &error);
  if (!now) {
    result.message = error;
    return result;
  }
  if (!sameContent(*now, expected)) {
    result.status = SceneSaveStatus::kStale;
    result.message = fmt::format(
        "{} changed on disk since it was read (another command or program saved it meanwhile); "
        "nothing was written; run the command again",
        path.string());
    return result;
  }
  if (keep_backup && now->exists) {
    // SCENE.bak gets the scene's own mode (docs/projects.md, "One atomic writer").
    if (std::string failure = keepBackup(path.string(), path.string() + ".bak"); !failure.empty()) {
      result.message = failure;
      return result;
    }
  }
  if (std::optional<Diagnostic> failure = saveScene(document, path)) {
    result.message = failure->message;
    return result;
  }
  result.status = SceneSaveStatus::kSaved;
  return result;
}

}  // namespace bulgekit
