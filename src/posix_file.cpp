#include "posix_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/random.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "quoting.h"

namespace bulgekit::posix {

namespace fs = std::filesystem;

namespace {

std::string errnoText(int error) {
  return std::generic_category().message(error);
}

std::string notRegular(mode_t mode) {
  if (S_ISDIR(mode)) return "it is a folder";
  return fmt::format("it is {}, not a regular file", fileKind(mode));
}

std::uint64_t randomBits() {
  std::uint64_t bits = 0;
  auto* out = reinterpret_cast<unsigned char*>(&bits);
  std::size_t got = 0;
  while (got < sizeof bits) {
    const ssize_t n = ::getrandom(out + got, sizeof bits - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    got += static_cast<std::size_t>(n);
  }
  return bits;
}

bool allOf(std::string_view text, std::string_view alphabet) {
  return !text.empty() && text.find_first_not_of(alphabet) == std::string_view::npos;
}

constexpr std::string_view kDigits = "0123456789";
constexpr std::string_view kHex = "0123456789abcdef";

}  // namespace

int openRetrying(const char* path, int flags, mode_t mode) {
  int fd;
  do {
    fd = ::open(path, flags | O_CLOEXEC, mode);
  } while (fd < 0 && errno == EINTR);
  return fd;
}

std::vector<std::string_view> faultItems() {
  std::vector<std::string_view> items;
  const char* spec = std::getenv(kFaultEnvironment.data());
  if (spec == nullptr) return items;
  std::string_view rest(spec);
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    items.push_back(rest.substr(0, comma));
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
  }
  return items;
}

std::optional<std::uint64_t> faultNumber(std::string_view item, std::string_view prefix) {
  if (!item.starts_with(prefix)) return std::nullopt;
  const std::string_view number = item.substr(prefix.size());
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (ec != std::errc() || end != number.data() + number.size()) return std::nullopt;
  return value;
}

std::string fileKind(mode_t mode) {
  if (S_ISREG(mode)) return "a regular file";
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

RegularFileRead readRegularFile(const fs::path& path, std::uint64_t max_bytes) {
  return readRegularFile(path, max_bytes, Links::kFollow);
}

RegularFileRead readRegularFile(const fs::path& path, std::uint64_t max_bytes, Links links) {
  RegularFileRead out;
  auto fail = [&](std::string reason, int error) {
    out.error = fmt::format("cannot read {}: {}", quoted(path), reason);
    out.error_number = error;
    return out;
  };
  auto failErrno = [&](int error) { return fail(errnoText(error), error); };
  // Looked at before opening, so that a device is not even opened (an open can have effects).
  struct stat before {};
  const int stat_result =
      links == Links::kFollow ? ::stat(path.c_str(), &before) : ::lstat(path.c_str(), &before);
  if (stat_result != 0) return failErrno(errno);
  if (links == Links::kRefuse && S_ISLNK(before.st_mode)) {
    return fail("it is a symbolic link, and this file is never read through one", ELOOP);
  }
  if (!S_ISREG(before.st_mode)) return fail(notRegular(before.st_mode), 0);
  // O_NONBLOCK: should a FIFO take the file's place meanwhile, the open still returns at once.
  const int flags = O_RDONLY | O_NONBLOCK | O_NOCTTY | (links == Links::kRefuse ? O_NOFOLLOW : 0);
  UniqueFd fd(openRetrying(path.c_str(), flags));
  if (!fd.valid()) {
    if (errno == ELOOP && links == Links::kRefuse) {
      return fail("it is a symbolic link, and this file is never read through one", ELOOP);
    }
    return failErrno(errno);
  }
  if (::fstat(fd.get(), &out.status) != 0) return failErrno(errno);
  if (!S_ISREG(out.status.st_mode)) return fail(notRegular(out.status.st_mode), 0);
  const auto too_large = [&] { return fmt::format("it is larger than {} bytes", max_bytes); };
  if (static_cast<std::uint64_t>(out.status.st_size) > max_bytes) return fail(too_large(), EFBIG);
  std::string contents;
  contents.reserve(static_cast<std::size_t>(out.status.st_size));
  char buffer[1 << 16];
  for (;;) {
    const ssize_t got = ::read(fd.get(), buffer, sizeof buffer);
    if (got < 0) {
      if (errno == EINTR) continue;
      return failErrno(errno);
    }
    if (got == 0) break;
    if (contents.size() + static_cast<std::size_t>(got) > max_bytes) {
      return fail(fmt::format("it grew beyond {} bytes while being read", max_bytes), EFBIG);
    }
    contents.append(buffer, static_cast<std::size_t>(got));
  }
  out.contents = std::move(contents);
  return out;
}

PathKind pathKind(const fs::path& path) {
  PathKind out;
  if (::stat(path.c_str(), &out.status) != 0) {
    if (errno != ENOENT) {
      out.error_number = errno;
      out.error = fmt::format("cannot look at {}: {}", quoted(path), errnoText(out.error_number));
    }
    return out;
  }
  out.exists = true;
  out.regular = S_ISREG(out.status.st_mode);
  return out;
}

WriteTarget resolveWriteTarget(const fs::path& path) {
  WriteTarget out;
  std::error_code ec;
  fs::path file = fs::absolute(path, ec);
  if (ec) file = path;
  file = file.lexically_normal();
  struct stat link {};
  if (::lstat(file.c_str(), &link) != 0 || !S_ISLNK(link.st_mode)) {
    out.file = std::move(file);
    return out;
  }
  struct stat folder {};
  if (::stat(file.parent_path().c_str(), &folder) == 0 && (folder.st_mode & S_ISVTX) &&
      (folder.st_mode & S_IWOTH) && link.st_uid != ::geteuid() && link.st_uid != folder.st_uid) {
    out.error = fmt::format(
        "refusing to follow the symbolic link {}: it is in a folder anyone can write to and "
        "belongs to another user",
        quoted(file));
    out.file = std::move(file);
    return out;
  }
  fs::path real = fs::weakly_canonical(file, ec);
  out.file = ec ? std::move(file) : std::move(real);
  return out;
}

Faults faultsFromEnvironment() {
  Faults faults;
  for (const std::string_view item : faultItems()) {
    if (const auto bytes = faultNumber(item, "write_fail_after:")) {
      faults.write_fail_after = *bytes;
    } else if (item == "fsync_fail") {
      faults.fsync_fail = true;
    } else if (item == "folder_fsync_fail") {
      faults.folder_fsync_fail = true;
    } else if (item == "readonly") {
      faults.readonly = true;
    } else if (item == "exit_after_temp") {
      faults.exit_after_temporary = true;
    } else if (item == "exit_after_create") {
      faults.exit_after_create = true;
    }
  }
  return faults;
}

bool isTemporaryName(std::string_view file_name, std::string_view name) {
  const std::string prefix = fmt::format(".{}.tmp", name);
  if (!file_name.starts_with(prefix)) return false;
  std::string_view rest = file_name.substr(prefix.size());
  if (rest.starts_with('-')) {
    // `.NAME.tmp-PID-N`, from the scene writer of earlier versions.
    rest.remove_prefix(1);
    const std::size_t dash = rest.find('-');
    return dash != std::string_view::npos && allOf(rest.substr(0, dash), kDigits) &&
           allOf(rest.substr(dash + 1), kDigits);
  }
  if (!rest.starts_with('.')) return false;
  rest.remove_prefix(1);
  const std::size_t dot = rest.find('.');
  if (dot == std::string_view::npos) return allOf(rest, kDigits);
  return allOf(rest.substr(0, dot), kDigits) && allOf(rest.substr(dot + 1), kHex);
}

std::vector<fs::path> removeLeftoverTemporaries(const fs::path& dir, std::string_view name) {
  std::vector<fs::path> removed;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& entry = it->path();
    if (!isTemporaryName(entry.filename().string(), name)) continue;
    // O_NOFOLLOW and the type check: only a file of ours is ever removed, never through a link.
    UniqueFd fd(openRetrying(entry.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY));
    if (!fd.valid()) continue;
    struct stat st {};
    if (::fstat(fd.get(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    // A writer holds an flock on its temporary while it runs; the kernel drops it when the writer
    // dies. So a temporary we can lock is one whose writer is gone.
    if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) continue;
    struct stat now {};
    if (::lstat(entry.c_str(), &now) != 0 || now.st_ino != st.st_ino || now.st_dev != st.st_dev) {
      continue;
    }
    // Unlinked while locked: a writer that locks it after us sees no link left and starts over.
    if (::unlink(entry.c_str()) == 0) removed.push_back(entry);
  }
  return removed;
}

namespace {

// One write's temporary file: created, locked, filled and flushed, or an error.
struct Temporary {
  fs::path path;
  UniqueFd fd;  // open and flock'ed until the temporary is renamed or removed
  std::string detail;
  int error_number = 0;
  [[nodiscard]] bool ok() const { return detail.empty(); }
  void discard() {
    if (!path.empty()) ::unlink(path.c_str());
    fd = UniqueFd();
  }
};

// The group a new file in `dir` gets: the folder's when it is set-group-ID, else ours.
gid_t newFileGroup(const fs::path& dir) {
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0 && (st.st_mode & S_ISGID)) return st.st_gid;
  return ::getegid();
}

// `previous` is the file being replaced, whose mode (and owner, as root) the new one keeps.
Temporary createTemporary(const fs::path& target, const struct stat* previous,
                          std::optional<mode_t> new_file_mode, const Faults& faults) {
  Temporary out;
  const fs::path dir = target.parent_path();
  auto fail = [&](std::string detail, int error) {
    out.detail = std::move(detail);
    out.error_number = error;
    out.discard();
    out.path.clear();
    return std::move(out);
  };
  if (faults.readonly) {
    return fail(fmt::format("cannot create a temporary file beside it: {}", errnoText(EROFS)),
                EROFS);
  }
  // A new file's mode is narrowed by the umask in open(); a replaced file's is set exactly.
  mode_t final_mode = new_file_mode.value_or(0666);
  mode_t open_mode = final_mode & 0777;
  if (previous) {
    final_mode = previous->st_mode & 07777;
    open_mode = final_mode & 0777;
    // Until it has the old file's group, a temporary with group or other bits could be read by
    // a group that could not read the old file: it starts as the owner's alone.
    const bool keeps_owner = ::geteuid() == 0 && previous->st_uid != ::geteuid();
    if (previous->st_gid != newFileGroup(dir) || keeps_owner) open_mode &= 0700;
  }
  for (int attempt = 0; attempt < 100; ++attempt) {
    out.path = dir / fmt::format(".{}.tmp.{}.{:016x}", target.filename().string(), ::getpid(),
                                 randomBits());
    out.fd = UniqueFd(
        openRetrying(out.path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW, open_mode));
    if (!out.fd.valid()) {
      if (errno == EEXIST) continue;
      const int error = errno;
      out.path.clear();
      return fail(fmt::format("cannot create a temporary file beside it: {}", errnoText(error)),
                  error);
    }
    while (::flock(out.fd.get(), LOCK_EX) != 0 && errno == EINTR) {
    }
    struct stat st {};
    if (::fstat(out.fd.get(), &st) != 0) {
      const int error = errno;
      return fail(fmt::format("cannot create a temporary file beside it: {}", errnoText(error)),
                  error);
    }
    if (st.st_nlink > 0) break;
    // A cleaner took it for a leftover between our open and our lock: start over.
    out.fd = UniqueFd();
    out.path.clear();
  }
  if (!out.fd.valid()) {
    out.path.clear();  // the last name tried is someone else's file
    return fail(fmt::format("cannot create a temporary file beside it: {}", errnoText(EEXIST)),
                EEXIST);
  }
  if (faults.exit_after_create) ::_exit(kExitAfterCreate);
  if (previous) {
    if (::geteuid() == 0) {
      // A file system without owners (vfat) refuses; the file then stays the owner's alone.
      if (::fchown(out.fd.get(), previous->st_uid, previous->st_gid) != 0) final_mode &= 0700;
    } else if (previous->st_gid != newFileGroup(dir)) {
      // Ours to give when we are in that group; when not, the file stays the owner's alone.
      if (::fchown(out.fd.get(), static_cast<uid_t>(-1), previous->st_gid) != 0) final_mode &= 0700;
    }
    if (::fchmod(out.fd.get(), final_mode) != 0) {
      const int error = errno;
      return fail(fmt::format("cannot set the mode of {}: {}", quoted(out.path), errnoText(error)),
                  error);
    }
  }
  return out;
}

// Fills and flushes `temporary`; `budget` is what the write_fail_after fault still allows.
void fillTemporary(Temporary& temporary, std::string_view bytes, const Faults& faults,
                   std::optional<std::uint64_t>& budget) {
  auto fail = [&](int error, std::string_view what) {
    temporary.detail = fmt::format("cannot {} the temporary file {}: {}", what,
                                   quoted(temporary.path), errnoText(error));
    temporary.error_number = error;
    temporary.discard();
  };
  while (!bytes.empty()) {
    std::size_t chunk = bytes.size();
    if (budget) {
      if (*budget == 0) return fail(ENOSPC, "write");
      chunk = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, *budget));
    }
    const ssize_t written = ::write(temporary.fd.get(), bytes.data(), chunk);
    if (written < 0) {
      if (errno == EINTR) continue;
      return fail(errno, "write");
    }
    // A write that makes no progress would loop for ever; a full disk is the likely cause.
    if (written == 0) return fail(ENOSPC, "write");
    bytes.remove_prefix(static_cast<std::size_t>(written));
    if (budget) *budget -= static_cast<std::uint64_t>(written);
  }
  if (faults.fsync_fail) return fail(EIO, "flush");
  if (::fsync(temporary.fd.get()) != 0) return fail(errno, "flush");
}

std::optional<int> fsyncFolder(const fs::path& dir) {
  UniqueFd fd(openRetrying(dir.c_str(), O_RDONLY | O_DIRECTORY));
  if (!fd.valid()) return errno;
  // Some file systems cannot flush a folder; the rename is then as durable as they allow.
  if (::fsync(fd.get()) != 0 && errno != EINVAL) return errno;
  return std::nullopt;
}

// Closes the temporary (reporting a late write-back error) and renames it over `target`. A
// duplicate of the descriptor keeps the temporary's flock until the rename is done, so that no
// cleaner takes it for a leftover in between.
std::optional<std::pair<std::string, int>> commit(Temporary& temporary, const fs::path& target,
                                                  bool replace, bool& created) {
  UniqueFd hold(::fcntl(temporary.fd.get(), F_DUPFD_CLOEXEC, 0));
  if (const int error = temporary.fd.close(); error != 0) {
    temporary.discard();
    return std::pair{fmt::format("cannot write the temporary file {}: {}", quoted(temporary.path),
                                 errnoText(error)),
                     error};
  }
  if (!replace) {
    const int linked = ::link(temporary.path.c_str(), target.c_str());
    const int error = linked == 0 ? 0 : errno;
    ::unlink(temporary.path.c_str());
    if (error != 0 && error != EEXIST) {
      return std::pair{fmt::format("cannot link the temporary file {} to it: {}",
                                   quoted(temporary.path), errnoText(error)),
                       error};
    }
    created = error == 0;
    return std::nullopt;
  }
  if (::rename(temporary.path.c_str(), target.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.path.c_str());
    return std::pair{fmt::format("cannot rename the temporary file {} over it: {}",
                                 quoted(temporary.path), errnoText(error)),
                     error};
  }
  created = true;
  return std::nullopt;
}

}  // namespace

WriteResult writeFileAtomically(const fs::path& path, const AtomicWrite& write) {
  WriteResult result;
  const WriteTarget resolved = resolveWriteTarget(path);
  const fs::path& target = resolved.file;
  auto fail = [&](std::string detail, int error) {
    result.error = fmt::format("cannot write {}: {}", quoted(path), detail);
    result.detail = std::move(detail);
    result.error_number = error;
    return result;
  };
  if (!resolved.error.empty()) return fail(resolved.error, EPERM);

  const PathKind existing = pathKind(target);
  if (!existing.error.empty()) return fail(existing.error, existing.error_number);
  if (existing.exists && !existing.regular) {
    return fail(fmt::format("{}; refusing to replace it", notRegular(existing.status.st_mode)), 0);
  }
  std::optional<WriteTarget> backup;
  if (write.backup_path) {
    backup = resolveWriteTarget(*write.backup_path);
    if (!backup->error.empty()) return fail(backup->error, EPERM);
    const PathKind kind = pathKind(backup->file);
    if (!kind.error.empty()) return fail(kind.error, kind.error_number);
    if (kind.exists && !kind.regular) {
      return fail(fmt::format("its backup {}: {}; refusing to replace it", quoted(backup->file),
                              notRegular(kind.status.st_mode)),
                  0);
    }
  }

  result.removed_temporaries =
      removeLeftoverTemporaries(target.parent_path(), target.filename().string());
  const Faults faults = faultsFromEnvironment();
  std::optional<std::uint64_t> budget = faults.write_fail_after;
  const struct stat* previous = existing.exists ? &existing.status : nullptr;
  struct stat model {};
  if (write.mode_from) {
    if (::stat(write.mode_from->c_str(), &model) != 0) {
      const int error = errno;
      return fail(fmt::format("cannot look at {}: {}", quoted(*write.mode_from), errnoText(error)),
                  error);
    }
    previous = &model;
  }

  Temporary temporary = createTemporary(target, previous, write.new_file_mode, faults);
  if (!temporary.ok()) return fail(temporary.detail, temporary.error_number);
  fillTemporary(temporary, write.bytes, faults, budget);
  if (!temporary.ok()) return fail(temporary.detail, temporary.error_number);
  if (faults.exit_after_temporary) ::_exit(kExitAfterTemporary);

  if (backup) {
    (void)removeLeftoverTemporaries(backup->file.parent_path(), backup->file.filename().string());
    Temporary copy = createTemporary(backup->file, previous, write.new_file_mode, faults);
    if (copy.ok()) fillTemporary(copy, write.backup_bytes, faults, budget);
    bool ignored = false;
    std::optional<std::pair<std::string, int>> failed;
    if (!copy.ok()) {
      failed = std::pair{copy.detail, copy.error_number};
    } else {
      failed = commit(copy, backup->file, true, ignored);
    }
    if (failed) {
      temporary.discard();
      return fail(failed->first, failed->second);
    }
    result.backup_written = true;
  }
  if (auto failed = commit(temporary, target, write.replace, result.created)) {
    return fail(failed->first, failed->second);
  }
  std::vector<fs::path> folders = {target.parent_path()};
  if (backup && backup->file.parent_path() != target.parent_path()) {
    folders.push_back(backup->file.parent_path());
  }
  for (const fs::path& folder : folders) {
    const std::optional<int> error = faults.folder_fsync_fail ? EIO : fsyncFolder(folder);
    if (error) {
      result.warnings.push_back(fmt::format("wrote {}, but flushing the folder {} failed: {}",
                                            quoted(target), quoted(folder), errnoText(*error)));
    }
  }
  return result;
}

}  // namespace bulgekit::posix
