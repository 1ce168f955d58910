#include "bulgekit/project.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <ctime>
#include <system_error>

#include <fmt/format.h>

#include "posix_file.h"
#include "project_files.h"
#include "quoting.h"
#include "status.h"

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

std::string errnoText(int error) {
  return std::generic_category().message(error);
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

using posix::openRetrying;
using posix::UniqueFd;

// Where a catalogue really lives: a symbolic link is followed, so that a
// catalogue shared between projects by a link stays shared (and is locked and
// backed up beside the real file) instead of being replaced by a copy.
struct Target {
  fs::path file;
  fs::path dir;
  std::string name;
  std::string error;  // a link that is not followed (posix::resolveWriteTarget)

  [[nodiscard]] fs::path lock() const { return dir / fmt::format(".{}.lock", name); }
  [[nodiscard]] fs::path backup() const { return dir / fmt::format("{}.bak", name); }
};

Target targetOf(const fs::path& path) {
  posix::WriteTarget resolved = posix::resolveWriteTarget(absoluteNormal(path));
  fs::path file = std::move(resolved.file);
  fs::path dir = file.parent_path();
  std::string name = file.filename().string();
  return Target{std::move(file), std::move(dir), std::move(name), std::move(resolved.error)};
}

// Checked before any lock is taken or any file made beside the target: a
// catalogue that is a FIFO, a device or a folder (or a link to one) is refused
// at once, so nothing waits on it and nothing appears beside a device.
std::optional<Diagnostic> refuseUnusable(const Target& target) {
  if (!target.error.empty()) return errorDiagnostic(target.error, target.file.string(), EPERM);
  const posix::PathKind kind = posix::pathKind(target.file);
  if (!kind.error.empty()) {
    return errorDiagnostic(kind.error, target.file.string(), kind.error_number);
  }
  if (kind.exists && !kind.regular) {
    const std::string why =
        S_ISDIR(kind.status.st_mode)
            ? std::string("it is a folder")
            : fmt::format("it is {}, not a regular file", posix::fileKind(kind.status.st_mode));
    return errorDiagnostic(
        fmt::format("cannot use {} as a catalogue: {}", quoted(target.file), why),
        target.file.string());
  }
  return std::nullopt;
}

// An exclusive flock on the lock file beside the catalogue. The lock file is
// never deleted: removing it would let two processes lock different inodes.
class FileLock {
 public:
  // Fails only when no lock file can be opened at all; an existing lock file in
  // a read-only folder is locked through a read-only descriptor.
  [[nodiscard]] std::optional<Diagnostic> acquire(const fs::path& lock_path) {
    // The lock file is ours: never opened through a link, never a FIFO or a device.
    constexpr int kOwn = O_NOFOLLOW | O_NONBLOCK | O_NOCTTY;
    fd_ = UniqueFd(openRetrying(lock_path.c_str(), O_RDWR | O_CREAT | kOwn, kNewFileMode));
    if (!fd_.valid()) {
      const int create_error = errno;
      fd_ = UniqueFd(openRetrying(lock_path.c_str(), O_RDONLY | kOwn));
      if (!fd_.valid()) {
        return projectSystemError(fmt::format("cannot create the lock file {}", quoted(lock_path)),
                                  create_error == ELOOP || errno == ELOOP ? ELOOP : create_error,
                                  lock_path);
      }
    }
    struct stat st {};
    if (::fstat(fd_.get(), &st) != 0 || !S_ISREG(st.st_mode)) {
      fd_ = UniqueFd();
      return errorDiagnostic(
          fmt::format("cannot use the lock file {}: it is not a regular file", quoted(lock_path)),
          lock_path.string());
    }
    while (::flock(fd_.get(), LOCK_EX) != 0) {
      if (errno != EINTR) {
        const int error = errno;
        fd_ = UniqueFd();
        return projectSystemError(fmt::format("cannot lock {}", quoted(lock_path)), error,
                                  lock_path);
      }
    }
    return std::nullopt;
  }
  [[nodiscard]] bool held() const { return fd_.valid(); }

 private:
  UniqueFd fd_;  // closing it releases the lock
};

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

std::optional<Diagnostic> writeError(const posix::WriteResult& written, const fs::path& file) {
  if (written.ok()) return std::nullopt;
  return errorDiagnostic(written.detail, file.string(), written.error_number);
}

std::string errlogLine(const CatalogueFile& file, std::string message) {
  Diagnostic note;
  note.severity = Severity::kWarning;
  note.message = std::move(message);
  return formatDiagnostic(file.display_name, note);
}

// Installs the default catalogue where none is, never replacing a catalogue
// that appeared meanwhile (a lock-less loader in a folder whose lock file
// cannot be made).
std::optional<Diagnostic> installDefault(const Target& target) {
  posix::AtomicWrite write;
  write.bytes = defaultCatalogueText();
  write.replace = false;
  if (auto error = writeError(posix::writeFileAtomically(target.file, write), target.file)) {
    error->message = fmt::format("cannot install the default catalogue at {}: {}",
                                 quoted(target.file), error->message);
    return error;
  }
  return std::nullopt;
}

LoadResult loadAt(const CatalogueFile& file, const Target& target, bool locked) {
  LoadResult result;
  std::vector<std::string> log;
  if (locked) {
    result.removed_temporaries = posix::removeLeftoverTemporaries(target.dir, target.name);
    for (const fs::path& removed : result.removed_temporaries) {
      log.push_back(errlogLine(file, fmt::format("removed {}, left over from an interrupted save",
                                                 removed.filename().string())));
    }
  }
  std::optional<Diagnostic> error;
  FileBytes bytes = readBytes(target.file);
  if (!bytes.error && !bytes.exists && file.install_default) {
    error = installDefault(target);
    if (!error) {
      result.installed_default = true;
      log.push_back(errlogLine(file, "the file was missing; installed the default catalogue"));
      bytes = readBytes(target.file);
    }
  }
  if (!error && bytes.error) error = std::move(bytes.error);
  if (!error && !bytes.exists) {
    error =
        projectSystemError(fmt::format("cannot read {}", quoted(target.file)), ENOENT, target.file);
  }
  if (error) {
    result.diagnostics.push_back(std::move(*error));
  } else {
    result.state = stateOf(bytes);
    result.read = readCatalogue(std::make_shared<const std::string>(std::move(bytes.bytes)));
    for (const Diagnostic& diagnostic : result.read.diagnostics) {
      log.push_back(formatDiagnostic(file.display_name, diagnostic));
    }
  }
  // What was removed or installed is recorded even when the read then failed.
  // An errlog that cannot be appended to is a warning: the load itself succeeded.
  if (file.errlog && !log.empty()) {
    for (Diagnostic& failed : appendErrlog(*file.errlog, log).diagnostics) {
      failed.severity = Severity::kWarning;
      result.diagnostics.push_back(std::move(failed));
    }
  }
  return result;
}

SaveResult saveAt(const CatalogueFile& file, const Target& target, const Catalogue& catalogue,
                  const LoadedState& expected) {
  SaveResult result;
  auto failWith = [&](SaveStatus status, Diagnostic error) {
    result.status = status;
    result.diagnostics.push_back(std::move(error));
    return result;
  };
  if (const Status why = checkCatalogue(catalogue); !why.ok()) {
    return failWith(
        SaveStatus::kInvalid,
        errorDiagnostic(fmt::format("refusing to save {}: {}", file.display_name, why.message()),
                        target.file.string()));
  }
  const FileBytes current = readBytes(target.file);
  if (current.error) return failWith(SaveStatus::kFailed, *current.error);
  if (!sameContent(stateOf(current), expected)) {
    return failWith(
        SaveStatus::kStale,
        errorDiagnostic(fmt::format("{} changed on disk since it was read; reload and try again",
                                    file.display_name),
                        target.file.string()));
  }

  posix::WriteResult written;
  auto unchanged = [&](Diagnostic cause) {
    // A failed final rename leaves the old file, with a .bak that now equals it.
    const std::string kept = !current.exists          ? "nothing was written"
                             : written.backup_written ? "the old file is unchanged"
                                                      : "the old file and its .bak are unchanged";
    cause.message = fmt::format("cannot save {}: {}; {}", quoted(target.file), cause.message, kept);
    return cause;
  };

  const std::string text = writeEditedCatalogue(catalogue);
  posix::AtomicWrite write;
  write.bytes = text;
  if (current.exists) {
    write.backup_path = target.backup();
    write.backup_bytes = current.bytes;
  }
  written = posix::writeFileAtomically(target.file, write);
  if (auto error = writeError(written, target.file)) {
    return failWith(SaveStatus::kFailed, unchanged(std::move(*error)));
  }
  for (std::string& warning : written.warnings) {
    result.diagnostics.push_back(warningDiagnostic(std::move(warning), target.file.string()));
  }

  result.status = SaveStatus::kSaved;
  result.state = contentState(text);
  struct stat st {};
  if (::stat(target.file.c_str(), &st) == 0) result.state.mtime_ns = mtimeNanoseconds(st);
  result.preserved_skipped = catalogue.skipped.size();
  return result;
}

}  // namespace

Diagnostic projectSystemError(std::string what, int error, const fs::path& file) {
  return errorDiagnostic(fmt::format("{}: {}", what, errnoText(error)), file.string(), error);
}

FileBytes readBytes(const fs::path& path, std::uint64_t max_bytes, posix::Links links) {
  FileBytes out;
  posix::RegularFileRead read = posix::readRegularFile(path, max_bytes, links);
  if (!read.contents) {
    if (read.error_number != ENOENT) {
      out.error = errorDiagnostic(read.error, path.string(), read.error_number);
    }
    return out;
  }
  out.exists = true;
  out.bytes = std::move(*read.contents);
  out.st = read.status;
  return out;
}

ProjectLookup findProjectOfScene(const fs::path& scene) {
  ProjectLookup lookup;
  const fs::path folder = absoluteNormal(scene).parent_path();
  if (auto root = walkUp(folder)) {
    lookup.project = Project{*root};
    lookup.source = ProjectSource::kScene;
  } else {
    lookup.diagnostics.push_back(errorDiagnostic(fmt::format(
        "no bulge project holds the scene {}: no misc_data/ folder in {} or any folder above it",
        quoted(scene), quoted(folder))));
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
      lookup.diagnostics.push_back(errorDiagnostic(
          fmt::format("--project {}: not a bulge project (it holds no misc_data/ folder); run "
                      "`bulge init {}` to make one",
                      quoted(root), root.string()),
          root.string()));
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
      lookup.diagnostics.push_back(errorDiagnostic(
          fmt::format("{}={}: not a bulge project (it holds no misc_data/ folder); run `bulge "
                      "init {}` to make one",
                      kProjectEnvironment, environment, root.string()),
          root.string()));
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
  lookup.diagnostics.push_back(errorDiagnostic(
      fmt::format("no bulge project found: --project not given, {} not set, {}; run `bulge init` "
                  "to make one here",
                  kProjectEnvironment, searched)));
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
    lookup.diagnostics = std::move(project.diagnostics);
  }
  return lookup;
}

InitResult initProject(const fs::path& dir) {
  InitResult result;
  result.project = Project{absoluteNormal(dir)};
  std::error_code ec;
  fs::create_directories(result.project.root, ec);
  if (ec) {
    result.diagnostics.push_back(
        projectSystemError(fmt::format("cannot create {}", quoted(result.project.root)), ec.value(),
                           result.project.root));
    return result;
  }
  for (const auto& [folder, created] :
       {std::pair{result.project.miscData(), &result.created_misc_data},
        std::pair{result.project.wire(), &result.created_wire}}) {
    *created = fs::create_directory(folder, ec);
    if (ec || !isDirectory(folder)) {
      result.diagnostics.push_back(projectSystemError(
          fmt::format("cannot create {}", quoted(folder)), ec ? ec.value() : ENOTDIR, folder));
      return result;
    }
  }
  const CatalogueFile file = projectCatalogue(result.project);
  const Target target = targetOf(file.path);
  if (auto error = refuseUnusable(target)) {
    result.diagnostics.push_back(std::move(*error));
    return result;
  }
  // Looked at before locking, so that an existing project in a read-only folder inits fine.
  FileBytes existing = readBytes(target.file);
  if (!existing.error && existing.exists) return result;
  FileLock lock;
  std::optional<Diagnostic> error = lock.acquire(target.lock());
  if (!error) {
    existing = readBytes(target.file);
    error = existing.error;
  }
  if (!error && existing.exists) return result;
  if (!error) error = installDefault(target);
  if (error) {
    result.diagnostics.push_back(std::move(*error));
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
  if (auto error = refuseUnusable(target)) {
    LoadResult result;
    result.diagnostics.push_back(std::move(*error));
    return result;
  }
  // Saves replace the file by a rename, so a plain read needs no lock; the lock
  // (and its file) is taken only when there is something to clean or install.
  bool leftovers = false;
  std::error_code ec;
  for (fs::directory_iterator it(target.dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (posix::isTemporaryName(it->path().filename().string(), target.name)) leftovers = true;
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
  std::optional<Diagnostic> error = refuseUnusable(target);
  if (!error) error = lock.acquire(target.lock());
  if (error) {
    SaveResult result;
    result.status = SaveStatus::kFailed;
    error->message = fmt::format("cannot save {}: {}; the old file is unchanged",
                                 quoted(target.file), error->message);
    result.diagnostics.push_back(std::move(*error));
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
  std::optional<Diagnostic> error = refuseUnusable(target);
  if (!error) error = lock.acquire(target.lock());
  if (error) {
    result.status = EditStatus::kFailed;
    error->message =
        fmt::format("cannot edit {}: {}; nothing was changed", quoted(target.file), error->message);
    result.diagnostics.push_back(std::move(*error));
    return result;
  }
  result.load = loadAt(file, target, /*locked=*/true);
  if (!result.load.ok()) {
    result.status = EditStatus::kFailed;
    result.diagnostics.push_back(*firstError(result.load.diagnostics));
    return result;
  }
  result.catalogue = result.load.read.catalogue;
  result.state = result.load.state;

  Catalogue edited = result.load.read.catalogue;
  const EditOutcome outcome = edit(edited);
  if (outcome.action == EditOutcome::Action::kRefuse) {
    result.status = EditStatus::kRefused;
    result.diagnostics.push_back(errorDiagnostic(outcome.message, target.file.string()));
    return result;
  }
  if (outcome.action == EditOutcome::Action::kKeep) {
    result.status = EditStatus::kUnchanged;
    return result;
  }
  if (const Status why = checkCatalogue(edited); !why.ok()) {
    result.status = EditStatus::kInvalid;
    result.diagnostics.push_back(errorDiagnostic(std::string(why.message()), target.file.string()));
    return result;
  }
  // Rewriting identical bytes would only churn the .bak.
  if (sameContent(contentState(writeEditedCatalogue(edited)), result.load.state)) {
    result.status = EditStatus::kUnchanged;
    result.catalogue = std::move(edited);
    return result;
  }

  SaveResult saved = saveAt(file, target, edited, result.load.state);
  result.diagnostics = std::move(saved.diagnostics);
  if (!saved.ok()) {
    result.status =
        saved.status == SaveStatus::kInvalid ? EditStatus::kInvalid : EditStatus::kFailed;
    return result;
  }
  result.status = EditStatus::kSaved;
  result.catalogue = std::move(edited);
  result.state = saved.state;
  result.preserved_skipped = saved.preserved_skipped;
  return result;
}

fs::path catalogueLockPath(const CatalogueFile& file) {
  return targetOf(file.path).lock();
}

fs::path catalogueTarget(const CatalogueFile& file) {
  return targetOf(file.path).file;
}

Status lockCatalogue(const CatalogueFile& file, CatalogueLock& lock) {
  auto held = std::make_shared<FileLock>();
  if (auto error = held->acquire(targetOf(file.path).lock())) return statusOf(std::move(error));
  lock.held = std::move(held);
  return {};
}

LoadResult loadLockedCatalogue(const CatalogueFile& file, const CatalogueLock& lock) {
  return loadAt(file, targetOf(file.path), lock.ok());
}

}  // namespace bulgekit
