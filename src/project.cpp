#include "bulgekit/project.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <ctime>
#include <system_error>

#include <fmt/format.h>

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

constexpr mode_t kNewFileMode = 0666;  // narrowed by the umask, as any editor's new file is
constexpr int kExitAfterTemporary = 75;

std::string errnoText(int error) {
  return std::generic_category().message(error);
}

ProjectError systemError(std::string what, int error) {
  return ProjectError{fmt::format("{}: {}", what, errnoText(error)), error};
}

std::string quoted(const fs::path& path) {
  return fmt::format("'{}'", path.string());
}

// Paths are kept absolute so that messages say exactly which folder was meant,
// and without a trailing slash so that parent_path() walks up.
fs::path absoluteNormal(const fs::path& path) {
  std::error_code ec;
  fs::path out = fs::absolute(path, ec);
  if (ec) out = path;
  out = out.lexically_normal();
  if (!out.has_filename() && out.has_relative_path()) out = out.parent_path();
  return out;
}

bool isDirectory(const fs::path& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

bool holdsMiscData(const fs::path& dir) {
  return isDirectory(dir / kMiscDataFolder);
}

std::optional<fs::path> walkUp(const fs::path& start) {
  for (fs::path dir = absoluteNormal(start);; dir = dir.parent_path()) {
    if (holdsMiscData(dir)) return dir;
    if (dir == dir.parent_path() || dir.empty()) return std::nullopt;
  }
}

std::uint64_t fnv1a(std::string_view bytes) {
  std::uint64_t hash = 14695981039346656037ull;
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

std::int64_t mtimeNanoseconds(const struct stat& st) {
  return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

// The fault-injection test hook (docs/projects.md). Read at every save so that
// a test can change it between calls; it is consulted only on the write path.
struct Faults {
  std::optional<std::uint64_t> write_fail_after;  // bytes of temporary files, over one save
  bool fsync_fail = false;
  bool readonly = false;
  bool exit_after_temporary = false;
};

Faults faultsFromEnvironment() {
  Faults faults;
  const char* spec = std::getenv(std::string(kFaultEnvironment).c_str());
  if (spec == nullptr) return faults;
  std::string_view rest(spec);
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    constexpr std::string_view kWriteFailAfter = "write_fail_after:";
    if (item.starts_with(kWriteFailAfter)) {
      std::uint64_t bytes = 0;
      const std::string_view number = item.substr(kWriteFailAfter.size());
      const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), bytes);
      if (ec == std::errc() && end == number.data() + number.size()) {
        faults.write_fail_after = bytes;
      }
    } else if (item == "fsync_fail") {
      faults.fsync_fail = true;
    } else if (item == "readonly") {
      faults.readonly = true;
    } else if (item == "exit_after_temp") {
      faults.exit_after_temporary = true;
    }
  }
  return faults;
}

class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  UniqueFd(UniqueFd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept {
    if (this != &other) {
      reset();
      fd_ = std::exchange(other.fd_, -1);
    }
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd() { reset(); }

  [[nodiscard]] int get() const { return fd_; }
  [[nodiscard]] bool valid() const { return fd_ >= 0; }
  // close() reports write-back errors on some file systems, so the writer checks it.
  int close() {
    const int result = ::close(std::exchange(fd_, -1));
    return result == 0 ? 0 : errno;
  }

 private:
  void reset() {
    if (fd_ >= 0) ::close(std::exchange(fd_, -1));
  }
  int fd_ = -1;
};

int openRetrying(const char* path, int flags, mode_t mode = 0) {
  int fd;
  do {
    fd = ::open(path, flags | O_CLOEXEC, mode);
  } while (fd < 0 && errno == EINTR);
  return fd;
}

// Where a catalogue really lives: a symbolic link is followed, so that a
// catalogue shared between projects by a link stays shared (and is locked and
// backed up beside the real file) instead of being replaced by a copy.
struct Target {
  fs::path file;
  fs::path dir;
  std::string name;

  [[nodiscard]] fs::path lock() const { return dir / fmt::format(".{}.lock", name); }
  [[nodiscard]] fs::path backup() const { return dir / fmt::format("{}.bak", name); }
};

Target targetOf(const fs::path& path) {
  fs::path file = absoluteNormal(path);
  std::error_code ec;
  if (fs::is_symlink(file, ec)) {
    fs::path real = fs::weakly_canonical(file, ec);
    if (!ec) file = real;
  }
  return Target{file, file.parent_path(), file.filename().string()};
}

// An exclusive flock on the lock file beside the catalogue. The lock file is
// never deleted: removing it would let two processes lock different inodes.
class FileLock {
 public:
  // Fails only when no lock file can be opened at all; an existing lock file in
  // a read-only folder is locked through a read-only descriptor.
  [[nodiscard]] std::optional<ProjectError> acquire(const fs::path& lock_path) {
    fd_ = UniqueFd(openRetrying(lock_path.c_str(), O_RDWR | O_CREAT, kNewFileMode));
    if (!fd_.valid()) {
      const int create_error = errno;
      fd_ = UniqueFd(openRetrying(lock_path.c_str(), O_RDONLY));
      if (!fd_.valid()) {
        return systemError(fmt::format("cannot create the lock file {}", quoted(lock_path)),
                           create_error);
      }
    }
    while (::flock(fd_.get(), LOCK_EX) != 0) {
      if (errno != EINTR) {
        const int error = errno;
        fd_ = UniqueFd();
        return systemError(fmt::format("cannot lock {}", quoted(lock_path)), error);
      }
    }
    return std::nullopt;
  }
  [[nodiscard]] bool held() const { return fd_.valid(); }

 private:
  UniqueFd fd_;  // closing it releases the lock
};

struct FileBytes {
  std::optional<ProjectError> error;
  bool exists = false;
  std::string bytes;
  struct stat st {};
};

FileBytes readBytes(const fs::path& path) {
  FileBytes out;
  UniqueFd fd(openRetrying(path.c_str(), O_RDONLY));
  if (!fd.valid()) {
    if (errno != ENOENT)
      out.error = systemError(fmt::format("cannot read {}", quoted(path)), errno);
    return out;
  }
  if (::fstat(fd.get(), &out.st) != 0) {
    out.error = systemError(fmt::format("cannot read {}", quoted(path)), errno);
    return out;
  }
  if (S_ISDIR(out.st.st_mode)) {
    out.error = systemError(fmt::format("cannot read {}", quoted(path)), EISDIR);
    return out;
  }
  out.exists = true;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(fd.get(), buffer, sizeof buffer);
    if (got < 0) {
      if (errno == EINTR) continue;
      out.error = systemError(fmt::format("cannot read {}", quoted(path)), errno);
      return out;
    }
    if (got == 0) break;
    out.bytes.append(buffer, static_cast<std::size_t>(got));
  }
  return out;
}

LoadedState stateOf(const FileBytes& file) {
  if (!file.exists) return LoadedState{};
  LoadedState state = contentState(file.bytes);
  state.mtime_ns = mtimeNanoseconds(file.st);
  return state;
}

// A content match: exists, size and hash. mtime alone changes on `touch`.
bool sameContent(const LoadedState& a, const LoadedState& b) {
  return a.exists == b.exists && a.size == b.size && a.hash == b.hash;
}

std::string temporaryName(const std::string& name) {
  static std::atomic<unsigned> counter{0};
  return fmt::format(".{}.tmp.{}.{}", name, ::getpid(), ++counter);
}

bool allDigits(std::string_view text) {
  return !text.empty() && text.find_first_not_of("0123456789") == std::string_view::npos;
}

// Ours: `.NAME.tmp.PID.N` (this file) and `.NAME.tmp.PID` (bulgekit/file_io.h).
// Anything else in the folder was never ours and is left alone.
bool isOurTemporary(std::string_view file_name, const std::string& name) {
  const std::string prefix = fmt::format(".{}.tmp.", name);
  if (!file_name.starts_with(prefix)) return false;
  std::string_view rest = file_name.substr(prefix.size());
  const std::size_t dot = rest.find('.');
  if (dot == std::string_view::npos) return allDigits(rest);
  return allDigits(rest.substr(0, dot)) && allDigits(rest.substr(dot + 1));
}

// Only under the lock: a temporary file of a save in progress elsewhere would
// otherwise be removed from under it.
std::vector<fs::path> removeLeftoverTemporaries(const Target& target) {
  std::vector<fs::path> removed;
  std::error_code ec;
  for (fs::directory_iterator it(target.dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& entry = it->path();
    if (!isOurTemporary(entry.filename().string(), target.name)) continue;
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    if (::unlink(entry.c_str()) == 0) removed.push_back(entry);
  }
  return removed;
}

// Writes `bytes` to a new temporary file in `target.dir` and flushes it to disk.
// `budget` is what the write_fail_after fault still allows over this save.
struct Temporary {
  std::optional<ProjectError> error;
  fs::path path;
};

// `mode_of`, when given, is the file whose permissions the new one keeps.
Temporary writeTemporary(const Target& target, std::string_view bytes, const struct stat* mode_of,
                         const Faults& faults, std::optional<std::uint64_t>& budget) {
  Temporary out;
  out.path = target.dir / temporaryName(target.name);
  auto fail = [&](int error) {
    out.error = systemError(fmt::format("cannot write {}", quoted(out.path)), error);
    ::unlink(out.path.c_str());
    return out;
  };
  if (faults.readonly) {
    out.error = systemError(fmt::format("cannot create {}", quoted(out.path)), EROFS);
    return out;
  }
  UniqueFd fd(openRetrying(out.path.c_str(), O_WRONLY | O_CREAT | O_EXCL, kNewFileMode));
  if (!fd.valid()) {
    out.error = systemError(fmt::format("cannot create {}", quoted(out.path)), errno);
    return out;
  }
  if (mode_of && ::fchmod(fd.get(), mode_of->st_mode & 07777) != 0) return fail(errno);
  while (!bytes.empty()) {
    std::size_t chunk = bytes.size();
    if (budget) {
      if (*budget == 0) return fail(ENOSPC);
      chunk = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, *budget));
    }
    const ssize_t written = ::write(fd.get(), bytes.data(), chunk);
    if (written < 0) {
      if (errno == EINTR) continue;
      return fail(errno);
    }
    // A write that makes no progress would loop for ever; a full disk is the likely cause.
    if (written == 0) return fail(ENOSPC);
    bytes.remove_prefix(static_cast<std::size_t>(written));
    if (budget) *budget -= static_cast<std::uint64_t>(written);
  }
  if (faults.fsync_fail) return fail(EIO);
  if (::fsync(fd.get()) != 0) return fail(errno);
  if (const int error = fd.close(); error != 0) return fail(error);
  return out;
}

std::optional<int> fsyncFolder(const fs::path& dir) {
  UniqueFd fd(openRetrying(dir.c_str(), O_RDONLY | O_DIRECTORY));
  if (!fd.valid()) return errno;
  // Some file systems cannot flush a folder; the rename is then as durable as they allow.
  if (::fsync(fd.get()) != 0 && errno != EINVAL) return errno;
  return std::nullopt;
}

std::string errlogLine(const CatalogueFile& file, std::string message) {
  Diagnostic note;
  note.severity = Severity::kWarning;
  note.message = std::move(message);
  return formatDiagnostic(file.display_name, note);
}

// Installs the default catalogue where none is. link() rather than rename()
// so that a catalogue that appeared meanwhile (a lock-less loader in a folder
// whose lock file cannot be made) is never overwritten.
std::optional<ProjectError> installDefault(const Target& target) {
  const Faults faults = faultsFromEnvironment();
  std::optional<std::uint64_t> budget = faults.write_fail_after;
  const Temporary temporary =
      writeTemporary(target, defaultCatalogueText(), nullptr, faults, budget);
  if (temporary.error) {
    return ProjectError{fmt::format("cannot install the default catalogue at {}: {}",
                                    quoted(target.file), temporary.error->message),
                        temporary.error->error_number};
  }
  const int linked = ::link(temporary.path.c_str(), target.file.c_str());
  const int link_error = linked == 0 ? 0 : errno;
  ::unlink(temporary.path.c_str());
  if (link_error != 0 && link_error != EEXIST) {
    return systemError(
        fmt::format("cannot install the default catalogue at {}", quoted(target.file)), link_error);
  }
  (void)fsyncFolder(target.dir);
  return std::nullopt;
}

LoadResult loadAt(const CatalogueFile& file, const Target& target, bool locked) {
  LoadResult result;
  std::vector<std::string> log;
  if (locked) {
    result.removed_temporaries = removeLeftoverTemporaries(target);
    for (const fs::path& removed : result.removed_temporaries) {
      log.push_back(errlogLine(file, fmt::format("removed {}, left over from an interrupted save",
                                                 removed.filename().string())));
    }
  }
  FileBytes bytes = readBytes(target.file);
  if (!bytes.error && !bytes.exists && file.install_default) {
    if (auto error = installDefault(target)) {
      result.error = std::move(error);
    } else {
      result.installed_default = true;
      log.push_back(errlogLine(file, "the file was missing; installed the default catalogue"));
      bytes = readBytes(target.file);
    }
  }
  if (!result.error && bytes.error) result.error = std::move(bytes.error);
  if (!result.error && !bytes.exists) {
    result.error = systemError(fmt::format("cannot read {}", quoted(target.file)), ENOENT);
  }
  if (!result.error) {
    result.read = readCatalogue(bytes.bytes);
    result.state = stateOf(bytes);
    for (const Diagnostic& diagnostic : result.read.diagnostics) {
      log.push_back(formatDiagnostic(file.display_name, diagnostic));
    }
  }
  // What was removed or installed is recorded even when the read then failed.
  if (file.errlog && !log.empty()) result.errlog_error = appendErrlog(*file.errlog, log);
  return result;
}

SaveResult saveAt(const CatalogueFile& file, const Target& target, const Catalogue& catalogue,
                  const LoadedState& expected) {
  SaveResult result;
  auto failWith = [&](SaveStatus status, ProjectError error) {
    result.status = status;
    result.error = std::move(error);
    return result;
  };
  if (auto why = checkCatalogue(catalogue)) {
    return failWith(SaveStatus::kInvalid,
                    ProjectError{fmt::format("refusing to save {}: {}", file.display_name, *why)});
  }
  const FileBytes current = readBytes(target.file);
  if (current.error) return failWith(SaveStatus::kFailed, *current.error);
  if (!sameContent(stateOf(current), expected)) {
    return failWith(
        SaveStatus::kStale,
        ProjectError{fmt::format("{} changed on disk since it was read; reload and try again",
                                 file.display_name)});
  }

  const Faults faults = faultsFromEnvironment();
  std::optional<std::uint64_t> budget = faults.write_fail_after;
  const struct stat* mode = current.exists ? &current.st : nullptr;
  auto unchanged = [&](const ProjectError& cause) {
    const std::string kept =
        current.exists ? "the old file and its .bak are unchanged" : "nothing was written";
    return ProjectError{
        fmt::format("cannot save {}: {}; {}", quoted(target.file), cause.message, kept),
        cause.error_number};
  };

  const std::string text = writeEditedCatalogue(catalogue);
  const Temporary temporary = writeTemporary(target, text, mode, faults, budget);
  if (temporary.error) return failWith(SaveStatus::kFailed, unchanged(*temporary.error));
  if (faults.exit_after_temporary) ::_exit(kExitAfterTemporary);

  if (current.exists) {
    const Temporary backup = writeTemporary(target, current.bytes, mode, faults, budget);
    if (backup.error) {
      ::unlink(temporary.path.c_str());
      return failWith(SaveStatus::kFailed, unchanged(*backup.error));
    }
    if (::rename(backup.path.c_str(), target.backup().c_str()) != 0) {
      const int error = errno;
      ::unlink(backup.path.c_str());
      ::unlink(temporary.path.c_str());
      return failWith(
          SaveStatus::kFailed,
          unchanged(systemError(
              fmt::format("cannot rename {} to {}", quoted(backup.path), quoted(target.backup())),
              error)));
    }
  }
  if (::rename(temporary.path.c_str(), target.file.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.path.c_str());
    // The .bak already holds the current content here, which the file still has too.
    return failWith(
        SaveStatus::kFailed,
        ProjectError{fmt::format("cannot save {}: cannot rename {} over it: {}; the "
                                 "old file is unchanged",
                                 quoted(target.file), quoted(temporary.path), errnoText(error)),
                     error});
  }
  if (auto error = fsyncFolder(target.dir)) {
    result.warnings.push_back(fmt::format("saved {}, but flushing the folder {} failed: {}",
                                          quoted(target.file), quoted(target.dir),
                                          errnoText(*error)));
  }

  result.status = SaveStatus::kSaved;
  result.state = contentState(text);
  struct stat st {};
  if (::stat(target.file.c_str(), &st) == 0) result.state.mtime_ns = mtimeNanoseconds(st);
  result.preserved_skipped = catalogue.skipped.size();
  return result;
}

}  // namespace

ProjectLookup findProjectOfScene(const fs::path& scene) {
  ProjectLookup lookup;
  const fs::path folder = absoluteNormal(scene).parent_path();
  if (auto root = walkUp(folder)) {
    lookup.project = Project{*root};
    lookup.source = ProjectSource::kScene;
  } else {
    lookup.error = fmt::format(
        "no bulge project holds the scene {}: no misc_data/ folder in {} or any folder above it",
        quoted(scene), quoted(folder));
  }
  return lookup;
}

ProjectLookup findProject(const ProjectQuery& query) {
  ProjectLookup lookup;
  if (query.project_dir) {
    const fs::path root = absoluteNormal(*query.project_dir);
    if (holdsMiscData(root)) {
      lookup.project = Project{root};
      lookup.source = ProjectSource::kExplicit;
    } else {
      lookup.error = fmt::format(
          "--project {}: not a bulge project (it holds no misc_data/ folder); run `bulge init {}` "
          "to make one",
          quoted(root), root.string());
    }
    return lookup;
  }

  std::vector<std::string> tried;
  if (query.scene) {
    ProjectLookup of_scene = findProjectOfScene(*query.scene);
    if (of_scene.ok()) return of_scene;
    tried.push_back(fmt::format("no misc_data/ folder at or above the scene's folder {}",
                                quoted(absoluteNormal(*query.scene).parent_path())));
  }

  const char* environment = std::getenv(std::string(kProjectEnvironment).c_str());
  if (environment != nullptr && *environment != '\0') {
    const fs::path root = absoluteNormal(environment);
    if (holdsMiscData(root)) {
      lookup.project = Project{root};
      lookup.source = ProjectSource::kEnvironment;
    } else {
      lookup.error = fmt::format(
          "{}={}: not a bulge project (it holds no misc_data/ folder); run `bulge init {}` to "
          "make one",
          kProjectEnvironment, environment, root.string());
    }
    return lookup;
  }

  std::error_code ec;
  const fs::path start = query.start ? *query.start : fs::current_path(ec);
  if (auto root = walkUp(start)) {
    lookup.project = Project{*root};
    lookup.source = ProjectSource::kWalkUp;
    return lookup;
  }
  tried.push_back(fmt::format("no misc_data/ folder in {} or any folder above it",
                              quoted(absoluteNormal(start))));
  std::string searched;
  for (const std::string& item : tried) searched += (searched.empty() ? "" : ", and ") + item;
  lookup.error = fmt::format(
      "no bulge project found: --project not given, {} not set, {}; run `bulge init` to make one "
      "here",
      kProjectEnvironment, searched);
  return lookup;
}

CatalogueFile projectCatalogue(const Project& project) {
  CatalogueFile file;
  file.path = project.catalogue();
  file.errlog = project.errlog();
  file.install_default = true;
  file.display_name = fmt::format("{}/{}", kMiscDataFolder, kCatalogueFileName);
  return file;
}

CatalogueFile catalogueFileAt(const fs::path& path) {
  const fs::path absolute = absoluteNormal(path);
  if (absolute.parent_path().filename() == kMiscDataFolder &&
      absolute.filename() == kCatalogueFileName) {
    return projectCatalogue(Project{absolute.parent_path().parent_path()});
  }
  CatalogueFile file;
  file.path = absolute;
  file.display_name = path.string();
  return file;
}

CatalogueLookup resolveCatalogue(const std::optional<fs::path>& catalogue_override,
                                 const ProjectQuery& query) {
  CatalogueLookup lookup;
  ProjectLookup project = findProject(query);
  if (project.ok()) lookup.project = project.project;
  if (catalogue_override) {
    lookup.file = catalogueFileAt(*catalogue_override);
  } else if (project.ok()) {
    lookup.file = projectCatalogue(*project.project);
  } else {
    lookup.error = project.error;
  }
  return lookup;
}

InitResult initProject(const fs::path& dir) {
  InitResult result;
  result.project = Project{absoluteNormal(dir)};
  std::error_code ec;
  fs::create_directories(result.project.root, ec);
  if (ec) {
    result.error =
        systemError(fmt::format("cannot create {}", quoted(result.project.root)), ec.value());
    return result;
  }
  for (const auto& [folder, created] :
       {std::pair{result.project.miscData(), &result.created_misc_data},
        std::pair{result.project.wire(), &result.created_wire}}) {
    *created = fs::create_directory(folder, ec);
    if (ec || !isDirectory(folder)) {
      result.error =
          systemError(fmt::format("cannot create {}", quoted(folder)), ec ? ec.value() : ENOTDIR);
      return result;
    }
  }
  const CatalogueFile file = projectCatalogue(result.project);
  const Target target = targetOf(file.path);
  // Looked at before locking, so that an existing project in a read-only folder inits fine.
  FileBytes existing = readBytes(target.file);
  if (!existing.error && existing.exists) return result;
  FileLock lock;
  if (auto error = lock.acquire(target.lock())) {
    result.error = std::move(error);
    return result;
  }
  existing = readBytes(target.file);
  if (existing.error) {
    result.error = existing.error;
    return result;
  }
  if (existing.exists) return result;
  if (auto error = installDefault(target)) {
    result.error = std::move(error);
    return result;
  }
  result.installed_default = true;
  // The catalogue is in place; an errlog that cannot be written does not undo that.
  (void)appendErrlog(*file.errlog,
                     {errlogLine(file, "the file was missing; installed the default catalogue")});
  return result;
}

LoadedState contentState(std::string_view bytes) {
  LoadedState state;
  state.exists = true;
  state.size = bytes.size();
  state.hash = fnv1a(bytes);
  return state;
}

LoadResult loadCatalogue(const CatalogueFile& file) {
  const Target target = targetOf(file.path);
  // Saves replace the file by a rename, so a plain read needs no lock; the lock
  // (and its file) is taken only when there is something to clean or install.
  bool leftovers = false;
  std::error_code ec;
  for (fs::directory_iterator it(target.dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (isOurTemporary(it->path().filename().string(), target.name)) leftovers = true;
  }
  const bool missing = !fs::exists(target.file, ec) && !ec;
  if (!leftovers && !(missing && file.install_default)) return loadAt(file, target, false);
  FileLock lock;
  // A folder where no lock file can be made cannot be saved to either, so
  // reading it without the lock is safe; nothing is cleaned there.
  (void)lock.acquire(target.lock());
  return loadAt(file, target, lock.held());
}

SaveResult saveCatalogue(const CatalogueFile& file, const Catalogue& catalogue,
                         const LoadedState& expected) {
  const Target target = targetOf(file.path);
  FileLock lock;
  if (auto error = lock.acquire(target.lock())) {
    SaveResult result;
    result.status = SaveStatus::kFailed;
    result.error = ProjectError{fmt::format("cannot save {}: {}; the old file is unchanged",
                                            quoted(target.file), error->message),
                                error->error_number};
    return result;
  }
  return saveAt(file, target, catalogue, expected);
}

SaveResult saveCatalogue(const fs::path& path, const Catalogue& catalogue,
                         const LoadedState& expected) {
  return saveCatalogue(catalogueFileAt(path), catalogue, expected);
}

EditResult editCatalogue(const CatalogueFile& file,
                         const std::function<EditOutcome(Catalogue&)>& edit) {
  EditResult result;
  const Target target = targetOf(file.path);
  FileLock lock;
  if (auto error = lock.acquire(target.lock())) {
    result.status = EditStatus::kFailed;
    result.message =
        fmt::format("cannot edit {}: {}; nothing was changed", quoted(target.file), error->message);
    result.error_number = error->error_number;
    return result;
  }
  result.load = loadAt(file, target, /*locked=*/true);
  if (!result.load.ok()) {
    result.status = EditStatus::kFailed;
    result.message = result.load.error->message;
    result.error_number = result.load.error->error_number;
    return result;
  }
  result.catalogue = result.load.read.catalogue;
  result.state = result.load.state;

  Catalogue edited = result.load.read.catalogue;
  const EditOutcome outcome = edit(edited);
  if (outcome.action == EditOutcome::Action::kRefuse) {
    result.status = EditStatus::kRefused;
    result.message = outcome.message;
    return result;
  }
  if (outcome.action == EditOutcome::Action::kKeep) {
    result.status = EditStatus::kUnchanged;
    return result;
  }
  if (auto why = checkCatalogue(edited)) {
    result.status = EditStatus::kInvalid;
    result.message = *why;
    return result;
  }
  // Rewriting identical bytes would only churn the .bak.
  if (sameContent(contentState(writeEditedCatalogue(edited)), result.load.state)) {
    result.status = EditStatus::kUnchanged;
    result.catalogue = std::move(edited);
    return result;
  }

  SaveResult saved = saveAt(file, target, edited, result.load.state);
  result.warnings = std::move(saved.warnings);
  if (!saved.ok()) {
    result.status =
        saved.status == SaveStatus::kInvalid ? EditStatus::kInvalid : EditStatus::kFailed;
    result.message = saved.error ? saved.error->message : std::string();
    result.error_number = saved.error ? saved.error->error_number : 0;
    return result;
  }
  result.status = EditStatus::kSaved;
  result.catalogue = std::move(edited);
  result.state = saved.state;
  result.preserved_skipped = saved.preserved_skipped;
  return result;
}

std::string errlogTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  ::gmtime_r(&now, &utc);
  char buffer[32];
  const std::size_t length = std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return std::string(buffer, length);
}

std::optional<ProjectError> appendErrlog(const fs::path& errlog,
                                         const std::vector<std::string>& lines) {
  if (lines.empty()) return std::nullopt;
  const std::string time = errlogTimestamp();
  std::string buffer;
  for (const std::string& line : lines) buffer += fmt::format("{} {}\n", time, line);
  UniqueFd fd(openRetrying(errlog.c_str(), O_WRONLY | O_CREAT | O_APPEND, kNewFileMode));
  if (!fd.valid()) return systemError(fmt::format("cannot append to {}", quoted(errlog)), errno);
  std::string_view rest(buffer);
  while (!rest.empty()) {
    const ssize_t written = ::write(fd.get(), rest.data(), rest.size());
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) {
      return systemError(fmt::format("cannot append to {}", quoted(errlog)),
                         written < 0 ? errno : ENOSPC);
    }
    rest.remove_prefix(static_cast<std::size_t>(written));
  }
  if (const int error = fd.close(); error != 0) {
    return systemError(fmt::format("cannot append to {}", quoted(errlog)), error);
  }
  return std::nullopt;
}

ErrlogLines readErrlog(const fs::path& errlog, std::optional<std::size_t> tail) {
  ErrlogLines result;
  FileBytes file = readBytes(errlog);
  if (file.error) {
    result.error = std::move(file.error);
    return result;
  }
  std::string_view rest(file.bytes);
  while (!rest.empty()) {
    const std::size_t newline = rest.find('\n');
    result.lines.emplace_back(rest.substr(0, newline));
    rest = newline == std::string_view::npos ? std::string_view() : rest.substr(newline + 1);
  }
  if (tail && result.lines.size() > *tail) {
    result.lines.erase(result.lines.begin(),
                       result.lines.end() - static_cast<std::ptrdiff_t>(*tail));
  }
  return result;
}

std::optional<ProjectError> clearErrlog(const fs::path& errlog) {
  // Truncating in place keeps the inode, so a concurrent O_APPEND writer lands in the new file.
  UniqueFd fd(openRetrying(errlog.c_str(), O_WRONLY | O_CREAT | O_TRUNC, kNewFileMode));
  if (!fd.valid()) return systemError(fmt::format("cannot clear {}", quoted(errlog)), errno);
  if (const int error = fd.close(); error != 0) {
    return systemError(fmt::format("cannot clear {}", quoted(errlog)), error);
  }
  return std::nullopt;
}

fs::path catalogueLockPath(const CatalogueFile& file) {
  return targetOf(file.path).lock();
}

fs::path catalogueTarget(const CatalogueFile& file) {
  return targetOf(file.path).file;
}

std::optional<ProjectError> lockCatalogue(const CatalogueFile& file, CatalogueLock& lock) {
  auto held = std::make_shared<FileLock>();
  if (auto error = held->acquire(targetOf(file.path).lock())) return error;
  lock.held = std::move(held);
  return std::nullopt;
}

LoadResult loadLockedCatalogue(const CatalogueFile& file, const CatalogueLock& lock) {
  return loadAt(file, targetOf(file.path), lock.ok());
}

}  // namespace bulgekit
