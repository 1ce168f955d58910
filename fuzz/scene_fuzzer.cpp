// libFuzzer target over the scene reader: any bytes, as a .gltf or a .glb,
// must give a document or errors, never a crash, a hang or a sanitizer report.
// Seeds: fuzz/scene_corpus/. Run with `make fuzz`.
#include <cstddef>
#include <cstdint>
#include <span>

#include "bulgekit/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const bulgekit::SceneLoadResult result =
      bulgekit::loadSceneFromMemory(std::span<const std::uint8_t>(data, size), "fuzz.glb");
  if (!result.document) return 0;
  // Exercise what the tools do with a document that was read.
  const bulgekit::SceneDocument& document = *result.document;
  const auto& primitives = bulgekit::skinnedPrimitives(document);
  const auto infos = bulgekit::animations(document);
  const int animation = infos.empty() ? -1 : 0;
  const double time = infos.empty() ? 0.0 : infos[0].duration * 0.5;
  for (std::size_t p = 0; p < primitives.size() && p < 4; ++p) {
    (void)bulgekit::poseAt(document, p, animation, time);
    (void)bulgekit::readMorphTargets(document, p);
  }
  for (int node = 0; node < bulgekit::nodeCount(document) && node < 16; ++node) {
    (void)bulgekit::morphWeightsAt(document, node, animation, time);
  }
  (void)bulgekit::bulgeReferences(document);
  (void)bulgekit::encodeScene(document, (size & 1) != 0);
  return 0;
}
