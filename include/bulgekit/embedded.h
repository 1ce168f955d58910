// bulgekit/embedded.h: files compiled into the library (cmake/embed.cmake).
#pragma once

#include <span>
#include <string_view>

namespace bulgekit {

struct EmbeddedFile {
  std::string_view path;  // relative to its folder in the repository
  std::string_view data;
};

// data/: the default catalogue.
[[nodiscard]] std::span<const EmbeddedFile> dataFiles();
// web/: the browser Lister and Section editor.
[[nodiscard]] std::span<const EmbeddedFile> webFiles();
// Third-party browser files installed by npm (three.js), served under vendor/.
[[nodiscard]] std::span<const EmbeddedFile> webVendorFiles();

// The file at `path` in `files`, or nullptr.
[[nodiscard]] const EmbeddedFile* findEmbedded(std::span<const EmbeddedFile> files,
                                               std::string_view path);

}  // namespace bulgekit
