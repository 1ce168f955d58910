// tinygltf's file callbacks: tinygltf reads only the bytes bulgekit resolved and
// read itself (src/scene_uri.h), and writes nothing.
#include "scene_read.h"

namespace bulgekit {

// The name under which tinygltf asks for the file of `uri`: its own decoding (dlib::urldecode,
// where '+' is a space and a bad escape decodes anyway), with no folder in front (the base
// folder given to tinygltf is empty).
std::string tinygltfKey(std::string_view uri) {
  const auto hex = [](char c) -> unsigned {
    if (c >= '0' && c <= '9') return static_cast<unsigned>(c - '0');
    if (c >= 'a' && c <= 'f') return static_cast<unsigned>(c - 'a' + 10);
    if (c >= 'A' && c <= 'F') return static_cast<unsigned>(c - 'A' + 10);
    return 0;
  };
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%' && uri.size() > i + 2) {
      out += static_cast<char>((hex(uri[i + 1]) << 4 | hex(uri[i + 2])) & 0xFF);
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

namespace {

bool fsFileExists(const std::string& path, void* user) {
  const auto* access = static_cast<const FileAccess*>(user);
  return access != nullptr && access->files.count(path) > 0;
}

std::string fsExpandPath(const std::string& path, void*) {
  return path;
}

bool fsReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user) {
  auto* access = static_cast<FileAccess*>(user);
  if (access == nullptr || access->files.count(path) == 0) {
    if (err) *err = "not one of the files bulgekit read for the scene";
    return false;
  }
  const auto it = access->files.find(path);
  if (--it->second.uses <= 0) {
    *out = std::move(it->second.bytes);
    access->files.erase(it);
  } else {
    *out = it->second.bytes;
  }
  return true;
}

bool fsWriteWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*) {
  if (err) *err = "bulgekit writes files itself";
  return false;
}

// Images are kept as the file has them (uri or bufferView) and never decoded:
// nothing in bulgekit looks at pixels, and a save must not re-encode them.
bool keepImageAsIs(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                   const unsigned char*, int, void*) {
  return true;
}

}  // namespace

void useFileAccess(tinygltf::TinyGLTF& loader, FileAccess& access) {
  loader.SetImageLoader(keepImageAsIs, nullptr);
  loader.SetFsCallbacks({fsFileExists, fsExpandPath, fsReadWholeFile, fsWriteWholeFile, &access});
}

}  // namespace bulgekit
