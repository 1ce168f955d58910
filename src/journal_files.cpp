// The journal's file layer: reading a file whole, writing through the one atomic writer, the
// content states an edit compares, and the fault-injection items of the journal.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <random>
#include <set>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "bulgekit/references.h"
#include "posix_file.h"

#include "journal_impl.h"
#include "quoting.h"
#include "status.h"

namespace bulgekit {

namespace fs = std::filesystem;

std::string errnoText(int error) {
  return std::generic_category().message(error);
}

Diagnostic systemError(std::string what, int error, const fs::path& file) {
  return errorDiagnostic(fmt::format("{}: {}", what, errnoText(error)), file.string(), error);
}

JournalFaults journalFaults() {
  JournalFaults faults;
  for (const std::string_view item : posix::faultItems()) {
    if (const auto n = posix::faultNumber(item, "scene_write_fail:")) {
      faults.scene_write_fail = static_cast<std::size_t>(*n);
    } else if (const auto after = posix::faultNumber(item, "journal_exit_after:")) {
      faults.exit_after = static_cast<std::size_t>(*after);
    } else if (item == "catalogue_write_fail") {
      faults.catalogue_write_fail = true;
    }
  }
  return faults;
}

std::string randomToken() {
  static std::random_device device;
  std::uniform_int_distribution<unsigned> digit(0, 15);
  std::string token;
  for (int i = 0; i < 16; ++i) token += "0123456789abcdef"[digit(device)];
  return token;
}

Bytes readAll(const fs::path& path) {
  Bytes out;
  int fd;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    if (errno != ENOENT) out.error = errno;
    return out;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    out.error = S_ISDIR(st.st_mode) ? EISDIR : EINVAL;
    out.not_regular = true;
    ::close(fd);
    return out;
  }
  out.exists = true;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      out.error = errno;
      break;
    }
    if (got == 0) break;
    out.bytes.append(buffer, static_cast<std::size_t>(got));
  }
  ::close(fd);
  return out;
}

bool sameContent(const LoadedState& a, const LoadedState& b) {
  return a.exists == b.exists && (!a.exists || (a.size == b.size && a.hash == b.hash));
}

std::optional<int> fsyncFolder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno;
  const int result = ::fsync(fd) != 0 && errno != EINVAL ? errno : 0;
  ::close(fd);
  if (result != 0) return result;
  return std::nullopt;
}

mode_t modeOf(const fs::path& path, mode_t otherwise) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) return st.st_mode & 07777;
  return otherwise;
}

std::optional<Diagnostic> writeError(const posix::WriteResult& written, const fs::path& file) {
  if (written.ok()) return std::nullopt;
  return errorDiagnostic(written.error, file.string(), written.error_number);
}

// Writes a new file that nobody else can have made, with `mode`, through the
// one atomic writer (docs/projects.md, "One atomic writer"): its temporary is
// linked into place, which fails when the name exists.
std::optional<Diagnostic> writeNewFile(const fs::path& path, std::string_view bytes, mode_t mode) {
  posix::AtomicWrite write;
  write.bytes = bytes;
  write.replace = false;
  write.new_file_mode = mode & 07777;
  const posix::WriteResult written = posix::writeFileAtomically(path, write);
  if (auto error = writeError(written, path)) return error;
  if (!written.created) {
    return systemError(fmt::format("cannot create {}", quoted(path)), EEXIST, path);
  }
  return std::nullopt;
}

// The catalogue file, as a save writes it: the previous content becomes
// NAME.bak first, so the .bak is the version before, as after every save.
std::optional<Diagnostic> writeCatalogueBytes(const fs::path& real, std::string_view bytes,
                                              std::string_view previous) {
  posix::AtomicWrite write;
  write.bytes = bytes;
  write.backup_path = real.parent_path() / (real.filename().string() + ".bak");
  write.backup_bytes = previous;
  return writeError(posix::writeFileAtomically(real, write), real);
}

fs::path realCatalogue(const fs::path& path) {
  std::error_code ec;
  if (fs::is_symlink(path, ec)) {
    fs::path real = fs::weakly_canonical(path, ec);
    if (!ec) return real;
  }
  return path;
}

LoadedState stateNow(const fs::path& path) {
  std::optional<LoadedState> state = fileState(path).state;
  // An unreadable file matches nothing the journal expects: it is left alone.
  if (!state) {
    LoadedState unknown;
    unknown.exists = true;
    unknown.size = ~std::uint64_t{0};
    return unknown;
  }
  return *state;
}

FileState fileState(const fs::path& path) {
  FileState out;
  const Bytes bytes = readAll(path);
  if (bytes.error != 0) {
    out.diagnostics.push_back(
        errorDiagnostic(fmt::format("cannot read {}: {}", quoted(path),
                                    bytes.not_regular ? std::string("it is not a regular file")
                                                      : errnoText(bytes.error)),
                        path.string(), bytes.error));
    return out;
  }
  out.state = bytes.exists ? contentState(bytes.bytes) : LoadedState{};
  return out;
}

}  // namespace bulgekit
