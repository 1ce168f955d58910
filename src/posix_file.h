// src/posix_file.h: the one place where bulgekit opens files it did not make and replaces
// files it writes (internal; the rules are in docs/security.md and docs/projects.md).
//
// Reading: only regular files are read, found without ever blocking (a FIFO, a device, a
// socket or a folder is a clear error, at once), and never more than a stated number of bytes.
//
// Writing: every file the tool writes goes through writeFileAtomically() below, which writes a
// temporary file with an unpredictable name beside the target, flushes it, renames it over the
// target and flushes the folder, keeping the target's mode (and, as root, its owner). Nothing
// else in the library creates temporary files or renames over a file.
#pragma once

#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace bulgekit::posix {

// An open file descriptor, closed when it goes.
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

// open(2) with O_CLOEXEC, again while a signal interrupts it.
[[nodiscard]] int openRetrying(const char* path, int flags, mode_t mode = 0);

// The environment variable of the fault-injection test hook (docs/projects.md).
inline constexpr std::string_view kFaultEnvironment = "BULGEKIT_FAULT";

// The items of the BULGEKIT_FAULT test hook (docs/projects.md), comma-separated, in order;
// empty when the variable is not set. Each writer reads the items it knows.
[[nodiscard]] std::vector<std::string_view> faultItems();
// The number N of an item `PREFIXN` (e.g. "write_fail_after:" and "write_fail_after:100");
// nullopt when the item has another prefix or N is not a whole number.
[[nodiscard]] std::optional<std::uint64_t> faultNumber(std::string_view item,
                                                       std::string_view prefix);

// The largest catalogue read (docs/projects.md): far beyond any real one, small enough that a
// huge file is refused before it is read into memory.
inline constexpr std::uint64_t kMaxCatalogueBytes = std::uint64_t{1} << 30;
// The largest errlog read by `bulge errlog` (docs/projects.md).
inline constexpr std::uint64_t kMaxErrlogBytes = std::uint64_t{1} << 30;
// The largest other file read whole (keepBackup() of bulgekit/file_io.h, scenes compared by
// merge): the size limit of a .glb.
inline constexpr std::uint64_t kMaxFileBytes = std::uint64_t{4} << 30;

struct RegularFileRead {
  std::optional<std::string> contents;  // nullopt on failure
  // "cannot read 'PATH': REASON"; REASON says e.g. "it is a FIFO, not a regular file" or
  // "it is larger than N bytes".
  std::string error;
  int error_number = 0;   // errno when a system call failed (ENOENT for a missing file)
  struct stat status {};  // of the file read, when contents is set
};

// Whether a symbolic link at the path itself is followed.
enum class Links { kFollow, kRefuse };

// Opens `path` following symlinks, without ever blocking (O_NONBLOCK, then fstat): refuses anything
// that is not a regular file, and refuses a file larger than `max_bytes` before reading it (and
// again if it grows while being read).
[[nodiscard]] RegularFileRead readRegularFile(const std::filesystem::path& path,
                                              std::uint64_t max_bytes);
// The same; with Links::kRefuse a symbolic link at `path` is refused (O_NOFOLLOW), with a message
// that says so.
[[nodiscard]] RegularFileRead readRegularFile(const std::filesystem::path& path,
                                              std::uint64_t max_bytes, Links links);

// "a FIFO", "a character device", "a folder", ... for the file type bits of `mode`.
[[nodiscard]] std::string fileKind(mode_t mode);

// What is at a path, after following symbolic links, found without opening it.
struct PathKind {
  bool exists = false;
  bool regular = false;  // exists and is a regular file
  struct stat status {};
  std::string error;  // when stat failed for a reason other than "does not exist"
  int error_number = 0;
};
[[nodiscard]] PathKind pathKind(const std::filesystem::path& path);

// Where a write to `path` lands: a symbolic link at `path` is followed (so a file shared by a link
// stays shared), except a link in a sticky world-writable folder (such as /tmp) that belongs to
// neither the user nor the folder's owner, which is refused as the kernel's protected_symlinks
// rule refuses it. Dangling links resolve to where they point.
struct WriteTarget {
  std::filesystem::path file;  // absolute
  std::string error;           // "refusing to follow the symbolic link ..." when refused
};
[[nodiscard]] WriteTarget resolveWriteTarget(const std::filesystem::path& path);

// The fault-injection test hook, read from BULGEKIT_FAULT at every write (docs/projects.md).
struct Faults {
  std::optional<std::uint64_t> write_fail_after;  // bytes of temporary files, over one write
  bool fsync_fail = false;
  bool folder_fsync_fail = false;  // flushing the folder after the rename: a warning, not a failure
  bool readonly = false;
  bool exit_after_temporary = false;
  // Test-only: the process exits with kExitAfterCreate right after creating the temporary file,
  // before writing to it, so that a test can look at the temporary's mode.
  bool exit_after_create = false;
};
inline constexpr int kExitAfterTemporary = 75;
inline constexpr int kExitAfterCreate = 76;
[[nodiscard]] Faults faultsFromEnvironment();

struct AtomicWrite {
  std::string_view bytes;
  // When set, `backup_bytes` (the target's previous content, as the caller read it) is first
  // written to this path the same way, after the new content is safely in its temporary file and
  // before that is renamed over the target; so a failure anywhere leaves both files as they were.
  std::optional<std::filesystem::path> backup_path = std::nullopt;
  std::string_view backup_bytes = {};
  // false: the target is only created when missing (link(2), never replacing a file that
  // appeared meanwhile); WriteResult::created says whether it was.
  bool replace = true;
  // The mode of a new file; std::nullopt is 0666 narrowed by the umask. An existing target's
  // mode is kept.
  std::optional<mode_t> new_file_mode = std::nullopt;
  // When set, the written file (and the backup) get this file's mode, and as root its owner,
  // whether or not the target exists: a copy such as SCENE.bak is never more readable than SCENE.
  std::optional<std::filesystem::path> mode_from = std::nullopt;
};

struct WriteResult {
  std::string error;   // empty on success, else "cannot write 'TARGET': DETAIL"
  std::string detail;  // DETAIL alone, for callers that word the message themselves
  int error_number = 0;
  bool created = false;  // with replace = false: the file was missing and is now there
  // The backup was replaced (and the target's rename then failed): it now holds the old content,
  // which the target still has too.
  bool backup_written = false;
  std::vector<std::string> warnings;  // the write happened, but e.g. the folder flush failed
  std::vector<std::filesystem::path> removed_temporaries;  // leftovers of killed writers
  [[nodiscard]] bool ok() const { return error.empty(); }
};

// Writes `write.bytes` to `target` atomically: `target` is written where it lives (as
// resolveWriteTarget() says) and must be a regular file or missing, never a device, a FIFO, a
// folder or a socket (the backup path too). First removes the leftover temporary files of killed
// writers of the same target (removeLeftoverTemporaries()). Then creates `.NAME.tmp.PID.RANDOM`
// beside it (RANDOM: 16 hex digits from getrandom) with O_CREAT|O_EXCL|O_NOFOLLOW|O_CLOEXEC and
// the final mode from the start (never wider), holds an flock on it while it is in use, writes,
// fsyncs, keeps the owner when running as root, renames it over the target and fsyncs the folder.
// On failure the target (and the backup) are as they were and no temporary file is left.
[[nodiscard]] WriteResult writeFileAtomically(const std::filesystem::path& target,
                                              const AtomicWrite& write);

// Whether `file_name` is one of our temporary names for a file called `name`: `.NAME.tmp.PID.HEX`
// (and the older `.NAME.tmp.PID` and `.NAME.tmp-PID-N`).
[[nodiscard]] bool isTemporaryName(std::string_view file_name, std::string_view name);

// Removes, in `dir`, the temporary files of `name` that no running writer holds (their writer was
// killed: the flock it held went with it). Temporaries of writes still running are left alone.
// Returns the paths removed.
[[nodiscard]] std::vector<std::filesystem::path> removeLeftoverTemporaries(
    const std::filesystem::path& dir, std::string_view name);

}  // namespace bulgekit::posix
