// src/posix_file.h: reading files the tool did not make (internal; docs/security.md).
//
// Only regular files are read, found without ever blocking (a FIFO, a device, a socket or a
// folder is a clear error at once), and never more than a stated number of bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace bulgekit::posix {

struct RegularFileRead {
  std::optional<std::string> contents;  // nullopt on failure
  // "cannot read 'PATH': REASON"; REASON says e.g. "it is a FIFO, not a regular file" or
  // "it is larger than N bytes".
  std::string error;
  int error_number = 0;  // errno when a system call failed (ENOENT for a missing file)
};

// Opens `path` following symlinks, without ever blocking (O_NONBLOCK, then fstat): refuses anything
// that is not a regular file, and refuses a file larger than `max_bytes` before reading it (and
// again if it grows while being read).
[[nodiscard]] RegularFileRead readRegularFile(const std::filesystem::path& path,
                                              std::uint64_t max_bytes);

}  // namespace bulgekit::posix
