// bulgekit/scene_render.h: pictures of a glTF character, posed and bulged.
//
// The glue between the scene layer and the deformer (bulgekit/character.h) on
// one side and the software renderer (bulgekit/render.h) on the other: it binds
// the scene's skinned meshes to a catalogue, deforms them at a time of an
// animation, places every mesh in the scene with its node's transform and
// renders one shaded picture, or the rest / skinning only / skinning with
// bulges comparison. `bulge render` and `bulge demo` call it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/render.h"
#include "bulgekit/scene.h"

namespace bulgekit {

struct SceneRenderOptions {
  // The animation to pose from: an index into animations(document), -1 for
  // the nodes' rest transforms, nullopt for the first animation (or the rest
  // transforms when the scene has none).
  std::optional<int> animation;
  double time = 0;  // seconds into the animation
  View view = View::kFront;
  int size = 1024;       // the picture (each panel of a comparison) is size × size pixels
  int samples = 8;       // antialiasing samples per pixel: 1, 4, 8 or 16
  bool compare = false;  // rest pose | skinning only | skinning with bulges, tinted, with a legend
  std::string title;     // the heading; empty: the scene's file name
};

struct SceneRenderResult {
  std::vector<std::uint8_t> png;        // the picture; empty on failure
  std::vector<Diagnostic> diagnostics;  // binding's, and the failure's when there is one
  double max_displacement = 0;          // the largest |bulged − skinned| of a vertex, scene units
  std::size_t vertices = 0;             // vertices rendered, over every primitive
  [[nodiscard]] bool ok() const { return !png.empty() && !hasErrors(diagnostics); }
};

// Renders `document` at options.time. Every skinned primitive is deformed by
// the deformer (bulges included, with `catalogue`'s definitions) and drawn in
// the scene's space (its node's global transform at that pose). Errors, as
// diagnostics (line 0) naming the scene: it has no skinned triangle mesh, the
// animation index is out of range, the time is not finite, a bulged joint
// cannot be bound (a code the catalogue lacks, a bone with no child, ...), or
// the picture cannot be made (its size, cairo).
[[nodiscard]] SceneRenderResult renderScene(const SceneDocument& document,
                                            const Catalogue& catalogue,
                                            const SceneRenderOptions& options = {});

}  // namespace bulgekit
