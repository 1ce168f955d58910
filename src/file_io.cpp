#include "bulgekit/file_io.h"

#include <cerrno>
#include <iostream>
#include <iterator>

#include "posix_file.h"
#include "status.h"

namespace bulgekit {

FileRead readFile(const std::string& path) {
  FileRead result;
  if (path == "-") {
    result.contents = std::string(std::istreambuf_iterator<char>(std::cin), {});
    return result;
  }
  posix::RegularFileRead read = posix::readRegularFile(path, posix::kMaxCatalogueBytes);
  if (read.contents) {
    result.contents = std::move(*read.contents);
  } else {
    result.diagnostics.push_back(errorDiagnostic(std::move(read.error)));
  }
  return result;
}

// The Status of a write of the POSIX layer.
Status writeStatus(posix::WriteResult written) {
  if (written.ok()) return {};
  return errorStatus(std::move(written.error));
}

Status writeFileAtomically(const std::string& path, std::string_view contents,
                           const std::string& backup_path) {
  posix::AtomicWrite write;
  write.bytes = contents;
  std::optional<std::string> previous;
  if (!backup_path.empty()) {
    const posix::WriteTarget target = posix::resolveWriteTarget(path);
    const posix::PathKind kind = posix::pathKind(target.file);
    if (target.error.empty() && kind.exists && kind.regular) {
      posix::RegularFileRead read = posix::readRegularFile(target.file, posix::kMaxFileBytes);
      if (!read.contents) return errorStatus(std::move(read.error));
      previous = std::move(read.contents);
      // PATH.bak of a file reached through a link lives beside the file, as a catalogue's does.
      write.backup_path = backup_path == path + ".bak"
                              ? std::filesystem::path(target.file.string() + ".bak")
                              : std::filesystem::path(backup_path);
      write.backup_bytes = *previous;
    }
  }
  return writeStatus(posix::writeFileAtomically(path, write));
}

Status keepBackup(const std::string& path, const std::string& backup_path) {
  posix::RegularFileRead read = posix::readRegularFile(path, posix::kMaxFileBytes);
  if (!read.contents) {
    if (read.error_number == ENOENT) return {};
    return errorStatus(std::move(read.error));
  }
  posix::AtomicWrite write;
  write.bytes = *read.contents;
  write.mode_from = std::filesystem::path(path);
  return writeStatus(posix::writeFileAtomically(backup_path, write));
}

}  // namespace bulgekit
