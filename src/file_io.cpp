#include "bulgekit/file_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <iterator>

#include <fmt/format.h>

namespace bulgekit {

namespace {

std::string systemError(int error) {
  return std::strerror(error);
}

// Writes all of `data` to `fd`, retrying short writes; returns errno or 0.
int writeAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t written = ::write(fd, data.data(), data.size());
    if (written < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data.remove_prefix(static_cast<std::size_t>(written));
  }
  return 0;
}

std::string writeTemporaryThenRename(const std::string& path, std::string_view contents) {
  const std::filesystem::path target(path);
  const std::filesystem::path folder = target.has_parent_path() ? target.parent_path() : ".";
  const std::string temporary =
      (folder / fmt::format(".{}.tmp.{}", target.filename().string(), ::getpid())).string();
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fmt::format("cannot write '{}': {}", path, systemError(errno));
  int error = writeAll(fd, contents);
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error == 0 && ::rename(temporary.c_str(), path.c_str()) != 0) error = errno;
  if (error != 0) {
    ::unlink(temporary.c_str());
    return fmt::format("cannot write '{}': {}", path, systemError(error));
  }
  // The rename is durable only once the folder itself is flushed.
  const int folder_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (folder_fd >= 0) {
    ::fsync(folder_fd);
    ::close(folder_fd);
  }
  return {};
}

}  // namespace

FileRead readFile(const std::string& path) {
  FileRead result;
  if (path == "-") {
    result.contents = std::string(std::istreambuf_iterator<char>(std::cin), {});
    return result;
  }
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    result.error = fmt::format("cannot read '{}': it is a folder", path);
    return result;
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    result.error = fmt::format("cannot read '{}': {}", path, systemError(errno));
    return result;
  }
  std::string contents;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got < 0) {
      if (errno == EINTR) continue;
      result.error = fmt::format("cannot read '{}': {}", path, systemError(errno));
      ::close(fd);
      return result;
    }
    if (got == 0) break;
    contents.append(buffer, static_cast<std::size_t>(got));
  }
  ::close(fd);
  result.contents = std::move(contents);
  return result;
}

std::string writeFileAtomically(const std::string& path, std::string_view contents,
                                const std::string& backup_path) {
  if (!backup_path.empty()) {
    std::error_code ec;
    if (std::filesystem::exists(path, ec)) {
      FileRead previous = readFile(path);
      if (!previous.contents) return previous.error;
      if (std::string error = writeTemporaryThenRename(backup_path, *previous.contents);
          !error.empty()) {
        return error;
      }
    }
  }
  return writeTemporaryThenRename(path, contents);
}

}  // namespace bulgekit
