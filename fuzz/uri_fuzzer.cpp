// libFuzzer target over the resolver of the files a scene names (src/scene_uri.h): any bytes, as
// a uri, must be refused or resolve strictly inside the scene's folder or its project, never
// crash, hang or trip a sanitizer. Seeds: fuzz/uri_corpus/, tokens: fuzz/uri.dict. Run with
// `make fuzz`.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "../src/quoting.h"
#include "../src/scene_uri.h"

namespace {

namespace fs = std::filesystem;

void require(bool condition) {
  if (!condition) std::abort();
}

bool strictlyInside(const fs::path& root, const fs::path& path) {
  return bulgekit::isWithin(root, path) && path != root && !path.filename().empty();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view uri(reinterpret_cast<const char*>(data), size);
  // Roots that do not exist: the file-system half then finds nothing, which it must say
  // without opening anything.
  const bulgekit::SceneRoots in_project{"/nonexistent-bulgekit-fuzz/project/wire",
                                        fs::path("/nonexistent-bulgekit-fuzz/project")};
  const bulgekit::SceneRoots alone{"/nonexistent-bulgekit-fuzz/alone", std::nullopt};
  for (const bulgekit::SceneRoots* roots : {&in_project, &alone}) {
    const bulgekit::UriResolution lexical = bulgekit::resolveUriLexically(uri, *roots);
    if (lexical.path) {
      require(lexical.error.empty());
      const fs::path normal = lexical.path->lexically_normal();
      require(strictlyInside(roots->folder, normal) ||
              (roots->project && strictlyInside(*roots->project, normal)));
      const auto decoded = bulgekit::percentDecodeUri(uri);
      require(decoded && !decoded->empty() && decoded->front() != '/' &&
              decoded->find('\0') == std::string::npos &&
              decoded->size() <= bulgekit::kMaxUriPathBytes);
    } else {
      require(!lexical.error.empty());
    }
    const bulgekit::UriResolution full = bulgekit::resolveSceneUri(uri, *roots);
    if (full.path) {
      require(strictlyInside(roots->folder, *full.path) ||
              (roots->project && strictlyInside(*roots->project, *full.path)));
    }
    require(!(full.path && !lexical.path));  // the file system only ever refuses more
  }
  const auto decoded = bulgekit::percentDecodeUri(uri);
  if (decoded) require(decoded->size() <= uri.size());
  if (uri.find('%') == std::string_view::npos) require(decoded && *decoded == uri);
  // A quoted value stays short, whatever it holds.
  require(bulgekit::quoteValue(uri).size() <= 110);
  return 0;
}
