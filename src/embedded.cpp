#include "bulgekit/embedded.h"

namespace bulgekit {

const EmbeddedFile* findEmbedded(std::span<const EmbeddedFile> files, std::string_view path) {
  for (const EmbeddedFile& file : files) {
    if (file.path == path) return &file;
  }
  return nullptr;
}

}  // namespace bulgekit
