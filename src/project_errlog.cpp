// The project's errlog: its timestamps, appends, reads and clears (bulgekit/project.h,
// docs/projects.md).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <ctime>

#include <fmt/format.h>

#include "bulgekit/project.h"
#include "posix_file.h"
#include "project_files.h"
#include "quoting.h"
#include "status.h"

namespace bulgekit {

namespace fs = std::filesystem;

using posix::openRetrying;
using posix::UniqueFd;

std::string errlogTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  ::gmtime_r(&now, &utc);
  char buffer[32];
  const std::size_t length = std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return std::string(buffer, length);
}

namespace {

// The errlog is bulgekit's own file: it is opened with O_NOFOLLOW, so a link
// planted at its name is refused rather than followed (docs/projects.md), and it
// must be a regular file. O_NONBLOCK: a FIFO there never blocks the open.
constexpr int kOwnFile = O_NOFOLLOW | O_NONBLOCK | O_NOCTTY;

std::optional<Diagnostic> ownFileError(const fs::path& path, std::string_view what, int error) {
  if (error == ELOOP) {
    return errorDiagnostic(fmt::format("cannot {} {}: it is a symbolic link, and the errlog is "
                                       "bulgekit's own file, never written through one",
                                       what, quoted(path)),
                           path.string(), ELOOP);
  }
  return projectSystemError(fmt::format("cannot {} {}", what, quoted(path)), error, path);
}

// Looked at before opening, so that nothing is opened that is not a regular file of ours.
std::optional<Diagnostic> refuseOwnFile(const fs::path& path, std::string_view what) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return std::nullopt;  // missing: created; else open says
  if (S_ISLNK(st.st_mode)) return ownFileError(path, what, ELOOP);
  if (S_ISREG(st.st_mode)) return std::nullopt;
  return errorDiagnostic(fmt::format("cannot {} {}: it is {}, not a regular file", what,
                                     quoted(path), posix::fileKind(st.st_mode)),
                         path.string());
}

std::optional<Diagnostic> notRegularError(const fs::path& path, std::string_view what, int fd) {
  struct stat st {};
  if (::fstat(fd, &st) != 0)
    return projectSystemError(fmt::format("cannot {} {}", what, quoted(path)), errno, path);
  if (S_ISREG(st.st_mode)) return std::nullopt;
  return errorDiagnostic(fmt::format("cannot {} {}: it is {}, not a regular file", what,
                                     quoted(path), posix::fileKind(st.st_mode)),
                         path.string());
}

std::optional<Diagnostic> appendLines(const fs::path& errlog,
                                      const std::vector<std::string>& lines) {
  if (lines.empty()) return std::nullopt;
  const std::string time = errlogTimestamp();
  std::string buffer;
  for (const std::string& line : lines) buffer += fmt::format("{} {}\n", time, line);
  if (auto error = refuseOwnFile(errlog, "append to")) return error;
  UniqueFd fd(openRetrying(errlog.c_str(), O_WRONLY | O_CREAT | O_APPEND | kOwnFile, kNewFileMode));
  if (!fd.valid()) return ownFileError(errlog, "append to", errno);
  if (auto error = notRegularError(errlog, "append to", fd.get())) return error;
  std::string_view rest(buffer);
  while (!rest.empty()) {
    const ssize_t written = ::write(fd.get(), rest.data(), rest.size());
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) {
      return projectSystemError(fmt::format("cannot append to {}", quoted(errlog)),
                                written < 0 ? errno : ENOSPC, errlog);
    }
    rest.remove_prefix(static_cast<std::size_t>(written));
  }
  if (const int error = fd.close(); error != 0) {
    return projectSystemError(fmt::format("cannot append to {}", quoted(errlog)), error, errlog);
  }
  return std::nullopt;
}

std::optional<Diagnostic> truncate(const fs::path& errlog) {
  // Truncating in place keeps the inode, so a concurrent O_APPEND writer lands in the new file.
  // O_TRUNC is left to ftruncate, after the type check: a device is never truncated.
  if (auto error = refuseOwnFile(errlog, "clear")) return error;
  UniqueFd fd(openRetrying(errlog.c_str(), O_WRONLY | O_CREAT | kOwnFile, kNewFileMode));
  if (!fd.valid()) return ownFileError(errlog, "clear", errno);
  if (auto error = notRegularError(errlog, "clear", fd.get())) return error;
  if (::ftruncate(fd.get(), 0) != 0) {
    return projectSystemError(fmt::format("cannot clear {}", quoted(errlog)), errno, errlog);
  }
  if (const int error = fd.close(); error != 0) {
    return projectSystemError(fmt::format("cannot clear {}", quoted(errlog)), error, errlog);
  }
  return std::nullopt;
}

}  // namespace

Status appendErrlog(const fs::path& errlog, const std::vector<std::string>& lines) {
  return statusOf(appendLines(errlog, lines));
}

ErrlogLines readErrlog(const fs::path& errlog, std::optional<std::size_t> tail) {
  ErrlogLines result;
  FileBytes file = readBytes(errlog, posix::kMaxErrlogBytes, posix::Links::kRefuse);
  if (file.error) {
    result.diagnostics.push_back(std::move(*file.error));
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

Status clearErrlog(const fs::path& errlog) {
  return statusOf(truncate(errlog));
}

}  // namespace bulgekit
