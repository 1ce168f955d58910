// bulgekit/file_io.h: the few file operations every layer above the format shares.
//
// Reading returns the bytes, or an error naming the path and the system's
// reason; only regular files are read (docs/security.md). Writing is atomic: a
// temporary file with an unpredictable name beside the target is written,
// flushed and renamed over it, so a reader never sees half a file and a failed
// write leaves the old file as it was (docs/projects.md, "One atomic writer").
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/diagnostic.h"

namespace bulgekit {

struct FileRead {
  std::string contents;  // the whole file; empty on failure
  // On failure one error, "cannot read 'PATH': REASON". The initializer lets
  // FileRead{text} leave it out without a -Wmissing-field-initializers warning.
  std::vector<Diagnostic> diagnostics = {};
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Reads a whole file, or standard input when `path` is "-". A path that is not a
// regular file after following symbolic links (a FIFO, a device, a socket, a
// folder) is refused at once, without blocking, as is a file larger than 1 GiB
// (the catalogue cap of docs/projects.md: every caller reads a catalogue).
[[nodiscard]] FileRead readFile(const std::string& path);

// Writes `contents` to `path` atomically, keeping the mode of the file it
// replaces (a new file gets 0666 narrowed by the umask). A symbolic link at
// `path` is followed, and the file it points to is replaced; a `path` that is
// not a regular file (a device, a FIFO, a folder) is refused, never replaced.
// When `backup_path` is not empty and `path` exists, its previous contents are
// kept there first (also atomically); `PATH.bak` of a linked file is kept beside
// the file the link points to. A failure's message names the path.
[[nodiscard]] Status writeFileAtomically(const std::string& path, std::string_view contents,
                                         const std::string& backup_path = {});

// Keeps a copy of the file at `path` as `backup_path`, written atomically with
// the mode of `path` (and, as root, its owner), so that a backup is never more
// readable than its original. Succeeds too when `path` does not exist; a
// failure's message names the path.
[[nodiscard]] Status keepBackup(const std::string& path, const std::string& backup_path);

}  // namespace bulgekit
