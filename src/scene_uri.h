// src/scene_uri.h: where the files a scene names may be (internal; the rules are in
// docs/scenes.md, "Files a scene names", and docs/security.md).
//
// A scene names its external buffers and images by URI. Each is percent-decoded, must be a
// relative path, and must lead, with every symbolic link followed, to a regular file inside the
// scene's folder or its project's root. resolveUriLexically() is the pure half of the rule (no
// file is looked at; fuzzed by fuzz/uri_fuzzer.cpp); resolveSceneUri() adds the half that follows
// symbolic links, and readSceneResource() reads what it allows. No file is opened before its
// resolved path has been found inside.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace bulgekit {

// The largest decoded URI path read (PATH_MAX on Linux).
inline constexpr std::size_t kMaxUriPathBytes = 4096;
// The largest image file (or data: URI image) a scene may name: 256 MiB, beyond any texture.
inline constexpr std::uint64_t kMaxImageBytes = std::uint64_t{256} << 20;
// The largest scene file read: the size limit of a .glb.
inline constexpr std::uint64_t kMaxSceneBytes = std::uint64_t{4} << 30;

// The folders a scene's files may be in, each absolute, lexically normal and without a trailing
// separator. sceneRootsFor() makes them canonical (every symbolic link resolved).
struct SceneRoots {
  std::filesystem::path folder;                  // the scene's folder
  std::optional<std::filesystem::path> project;  // its project's root, when it is in one
};

// The roots of a scene whose folder is `folder`: the folder, and the project that
// findProjectOfScene() of bulgekit/project.h finds for a scene in it, both canonical.
[[nodiscard]] SceneRoots sceneRootsFor(const std::filesystem::path& folder);

// What a URI resolves to. When `path` is empty, `error` says which rule the URI breaks, worded to
// follow "uri 'URI' " (for example "is refused: it is an absolute path; ..."). `missing` is set
// (with `path` empty and `error` saying so) when the URI is allowed but no file is there.
struct UriResolution {
  std::optional<std::filesystem::path> path;
  std::string error;
  bool missing = false;
  std::uint64_t size = 0;  // resolveSceneUri: the file's size in bytes
};

// RFC 3986 percent-decoding: nullopt when a '%' is not followed by two hexadecimal digits.
// '+' stays '+'.
[[nodiscard]] std::optional<std::string> percentDecodeUri(std::string_view uri);

// Whether `path` is `root` or below it, comparing whole components of the two paths as given
// (both absolute and lexically normal); never a test on string prefixes.
[[nodiscard]] bool isWithin(const std::filesystem::path& root, const std::filesystem::path& path);

// The pure half of the rule: refuses a URI that is empty, not valid percent-encoding, longer than
// kMaxUriPathBytes once decoded, holds a NUL byte, has a scheme (file:, http:, data:, ...), is an
// absolute path, or whose decoded path, joined to roots.folder and normalised lexically, is not
// strictly inside roots.folder or roots.project. Otherwise `path` is that joined path, *not*
// normalised (a symbolic link followed by ".." must be resolved by the file system, not by
// dropping the link). Looks at no file.
[[nodiscard]] UriResolution resolveUriLexically(std::string_view uri, const SceneRoots& roots);

// resolveUriLexically(), then the joined path with every symbolic link followed
// (weakly_canonical) must still be strictly inside a root and be a regular file; `path` is then
// that canonical path and `size` its size. Looks at files with stat, readlink and the like, and
// never opens one.
[[nodiscard]] UriResolution resolveSceneUri(std::string_view uri, const SceneRoots& roots);

struct ResourceRead {
  std::optional<std::string> bytes;  // nullopt on failure
  std::string error;                 // as UriResolution::error, or "is refused: cannot read ..."
  bool missing = false;              // as UriResolution::missing
  std::filesystem::path path;        // the file read (canonical)
};

// Resolves `uri` with resolveSceneUri() and reads the file it allows, refusing one larger than
// `max_bytes` before reading it (posix::readRegularFile, which refuses any file that is not a
// regular file when opened).
[[nodiscard]] ResourceRead readSceneResource(std::string_view uri, const SceneRoots& roots,
                                             std::uint64_t max_bytes);

}  // namespace bulgekit
