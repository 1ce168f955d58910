// bulgekit/file_io.h: the few file operations every layer above the format shares.
//
// Reading returns the bytes or a message naming the path and the system's
// reason. Writing is atomic: a temporary file beside the target is written,
// flushed and renamed over it, so a reader never sees half a file and a failed
// write leaves the old file as it was.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace bulgekit {

struct FileRead {
  std::optional<std::string> contents;  // nullopt on failure
  std::string error;                    // "cannot read 'PATH': REASON" on failure
};

// Reads a whole file, or standard input when `path` is "-".
[[nodiscard]] FileRead readFile(const std::string& path);

// Writes `contents` to `path` atomically. When `backup_path` is not empty and
// `path` exists, its previous contents are kept there first (also atomically).
// Returns an empty string on success, otherwise a message naming the path.
[[nodiscard]] std::string writeFileAtomically(const std::string& path, std::string_view contents,
                                              const std::string& backup_path = {});

}  // namespace bulgekit
