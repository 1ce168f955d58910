// Reads a catalogue, binds the built-in demo arm with a bulge on its upper arm
// and deforms one frame of its elbow bend (README.md, "Using the library").
// Usage: deform_frame [CATALOGUE]; its code 5 is the bulge (without an
// argument, the default catalogue's "Generic").
#include <bulgekit/bulgekit.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  using namespace bulgekit;
  const FileRead file =
      argc > 1 ? readFile(argv[1]) : FileRead{std::string(defaultCatalogueText())};
  if (!file.ok())
    return std::fprintf(stderr, "%s\n", firstError(file.diagnostics)->message.c_str()), 1;
  const ReadResult read = readCatalogue(file.contents);
  SceneDocument arm = makeDemoArmScene();
  if (Status error = assignBulge(arm, "shoulder", {.code = 5}); !error.ok()) {
    return std::fprintf(stderr, "%s\n", std::string(error.message()).c_str()), 1;
  }
  const SkinnedPrimitive& primitive = skinnedPrimitives(arm).front();
  const BindResult bind =
      bindMesh(sceneSkins(arm)[primitive.skin].skeleton, primitive.geometry, read.catalogue);
  if (!bind.ok()) return std::fprintf(stderr, "%s\n", bind.diagnostics.front().message.c_str()), 1;
  // One second into "elbow_bend": the elbow at its full bend.
  const Pose pose = poseAt(arm, 0, findAnimation(arm, "elbow_bend").value_or(-1), 1.0);
  const std::vector<BulgeAmount> amounts = computeAmounts(bind.bound, pose);
  std::vector<float> skinned(3 * bind.bound.vertex_count), bulged(skinned.size());
  std::vector<float> none(amounts.size(), 0.0f), full;
  for (const BulgeAmount& a : amounts) full.push_back(static_cast<float>(a.amount));
  ThreadPool pool(1);
  if (!deformFrame(bind.bound, pose, none, skinned, {}, pool) ||
      !deformFrame(bind.bound, pose, full, bulged, {}, pool))
    return 1;
  double largest = 0;
  for (std::size_t i = 0; i < skinned.size(); i += 3) {
    const double move = std::hypot(bulged[i] - skinned[i], bulged[i + 1] - skinned[i + 1],
                                   bulged[i + 2] - skinned[i + 2]);
    largest = std::max(largest, move);
  }
  std::printf("%zu vertices, %zu bulge(s); bend %.1f degrees, amount %.3f; largest move %.4f m\n",
              bind.bound.vertex_count, amounts.size(), amounts.front().bend, amounts.front().amount,
              largest);
}
