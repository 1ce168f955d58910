// src/project_files.h: what project.cpp and project_errlog.cpp share (internal): how a file of
// the project is read and made, and how a failed system call is reported (docs/projects.md).
#pragma once

#include <sys/stat.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "bulgekit/project.h"
#include "posix_file.h"

namespace bulgekit {

inline constexpr mode_t kNewFileMode = 0666;  // narrowed by the umask, as any editor's new file is

// An error about `file`: `what` and the text of errno `error`, with that errno.
[[nodiscard]] Diagnostic projectSystemError(std::string what, int error,
                                            const std::filesystem::path& file);

struct FileBytes {
  std::optional<Diagnostic> error;
  bool exists = false;
  std::string bytes;
  struct stat st {};
};

// The whole file, refused past `max_bytes`; a file that does not exist is no error (exists false).
[[nodiscard]] FileBytes readBytes(const std::filesystem::path& path,
                                  std::uint64_t max_bytes = posix::kMaxCatalogueBytes,
                                  posix::Links links = posix::Links::kFollow);

}  // namespace bulgekit
