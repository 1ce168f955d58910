// Where the files a scene names may be (src/scene_uri.h, docs/scenes.md).
#include "scene_uri.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>

#include "bulgekit/project.h"
#include "posix_file.h"
#include "quoting.h"

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// RFC 3986 3.1: ALPHA *( ALPHA / DIGIT / "+" / "-" / "." ) ":". A relative reference cannot
// start like this (its first segment may not hold a ':'), so anything that does has a scheme.
std::optional<std::string_view> schemeOf(std::string_view uri) {
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return std::nullopt;
  for (std::size_t i = 1; i < uri.size(); ++i) {
    const char c = uri[i];
    if (c == ':') return uri.substr(0, i);
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '-' && c != '.') break;
  }
  return std::nullopt;
}

std::string lowered(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// A root as the rules compare it: absolute, normal, and without the empty last component that
// a trailing separator leaves.
fs::path tidyRoot(fs::path root) {
  root = root.lexically_normal();
  while (root.has_relative_path() && root.filename().empty()) root = root.parent_path();
  return root;
}

bool strictlyWithin(const fs::path& root, const fs::path& path) {
  return isWithin(root, path) && tidyRoot(path) != root;
}

bool insideARoot(const SceneRoots& roots, const fs::path& path) {
  return strictlyWithin(roots.folder, path) ||
         (roots.project && strictlyWithin(*roots.project, path));
}

std::string where(const SceneRoots& roots) {
  std::string out = "the scene's folder " + quotePath(roots.folder);
  if (roots.project && *roots.project != roots.folder) {
    out += " and its project " + quotePath(*roots.project);
  }
  return out;
}

std::string kindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

UriResolution refused(std::string error) {
  UriResolution resolution;
  resolution.error = std::move(error);
  return resolution;
}

}  // namespace

SceneRoots sceneRootsFor(const fs::path& folder) {
  SceneRoots roots;
  std::error_code ec;
  fs::path absolute = fs::absolute(folder.empty() ? fs::path(".") : folder, ec);
  if (ec) absolute = folder;
  fs::path canonical = fs::weakly_canonical(absolute, ec);
  roots.folder = tidyRoot(ec ? absolute : canonical);
  const ProjectLookup project = findProjectOfScene(absolute / "scene.gltf");
  if (project.ok()) {
    fs::path root = fs::weakly_canonical(project.project->root, ec);
    roots.project = tidyRoot(ec ? project.project->root : root);
  }
  return roots;
}

std::optional<std::string> percentDecodeUri(std::string_view uri) {
  std::string out;
  out.reserve(uri.size());
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] != '%') {
      out += uri[i];
      continue;
    }
    if (i + 2 >= uri.size()) return std::nullopt;
    const int high = hexValue(uri[i + 1]);
    const int low = hexValue(uri[i + 2]);
    if (high < 0 || low < 0) return std::nullopt;
    out += static_cast<char>(high * 16 + low);
    i += 2;
  }
  return out;
}

bool isWithin(const fs::path& root, const fs::path& path) {
  const fs::path tidy = tidyRoot(root);
  auto r = tidy.begin();
  auto p = path.begin();
  for (; r != tidy.end(); ++r, ++p) {
    if (p == path.end() || *r != *p) return false;
  }
  return true;
}

UriResolution resolveUriLexically(std::string_view uri, const SceneRoots& roots) {
  constexpr const char* kRelativeOnly =
      "a scene may only name files by a path relative to its own folder";
  if (uri.empty()) return refused("is empty");
  if (const auto scheme = schemeOf(uri)) {
    const std::string name = lowered(*scheme);
    if (name == "file") {
      return refused("is refused: a file: URI is an absolute path, and " +
                     std::string(kRelativeOnly));
    }
    if (name == "data") {
      return refused(
          "is refused: it is a data: URI that is not base64 of a media type glTF "
          "allows");
    }
    return refused("is refused: it has the scheme " + quoteValue(name + ":") +
                   ", and only relative paths and data: URIs are read");
  }
  const std::optional<std::string> decoded = percentDecodeUri(uri);
  if (!decoded) {
    return refused("is not a valid URI: a '%' must be followed by two hexadecimal digits");
  }
  if (decoded->size() > kMaxUriPathBytes) {
    return refused("is refused: it is longer than " + std::to_string(kMaxUriPathBytes) +
                   " bytes once decoded");
  }
  if (decoded->find('\0') != std::string::npos) return refused("is refused: it holds a NUL byte");
  if (decoded->empty()) return refused("is empty once decoded");
  if (decoded->front() == '/') {
    return refused("is refused: it is an absolute path, and " + std::string(kRelativeOnly));
  }
  const fs::path joined = roots.folder / fs::path(*decoded);
  const fs::path normal = joined.lexically_normal();
  if (!insideARoot(roots, normal)) {
    if (tidyRoot(normal) == roots.folder || (roots.project && tidyRoot(normal) == *roots.project)) {
      return refused("is refused: it names a folder, not a file");
    }
    return refused("is refused: it leads outside " + where(roots));
  }
  // "sub/", "." and "sub/.." end in a separator once normal: a folder, whatever is there.
  if (normal.filename().empty()) return refused("is refused: it names a folder, not a file");
  UriResolution resolution;
  resolution.path = joined;
  return resolution;
}

UriResolution resolveSceneUri(std::string_view uri, const SceneRoots& roots) {
  UriResolution lexical = resolveUriLexically(uri, roots);
  if (!lexical.path) return lexical;
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(*lexical.path, ec);
  if (ec) {
    return refused("cannot be resolved: " + ec.message());
  }
  if (!insideARoot(roots, canonical)) {
    return refused("is refused: it resolves (through a symbolic link) to " + quotePath(canonical) +
                   ", outside " + where(roots));
  }
  struct stat status {};
  if (::stat(canonical.c_str(), &status) != 0) {
    const int error_number = errno;
    UriResolution resolution = refused(
        error_number == ENOENT ? "names no file (there is no " + quotePath(canonical) + ")"
                               : "cannot be read: " + std::string(std::strerror(error_number)));
    resolution.missing = error_number == ENOENT || error_number == ENOTDIR;
    return resolution;
  }
  if (!S_ISREG(status.st_mode)) {
    const std::string kind = kindOf(status.st_mode);
    return refused(kind == "not a regular file"
                       ? "is refused: it is not a regular file"
                       : "is refused: it is " + kind + ", not a regular file");
  }
  UriResolution resolution;
  resolution.path = canonical;
  resolution.size = static_cast<std::uint64_t>(status.st_size);
  return resolution;
}

ResourceRead readSceneResource(std::string_view uri, const SceneRoots& roots,
                               std::uint64_t max_bytes) {
  ResourceRead read;
  const UriResolution resolution = resolveSceneUri(uri, roots);
  if (!resolution.path) {
    read.error = resolution.error;
    read.missing = resolution.missing;
    return read;
  }
  if (resolution.size > max_bytes) {
    read.error = "is refused: the file is " + std::to_string(resolution.size) +
                 " bytes, more than the " + std::to_string(max_bytes) + " it may have";
    return read;
  }
  read.path = *resolution.path;
  posix::RegularFileRead file = posix::readRegularFile(*resolution.path, max_bytes);
  if (!file.contents) {
    read.error = "is refused: " + file.error;
    return read;
  }
  read.bytes = std::move(file.contents);
  return read;
}

}  // namespace bulgekit
