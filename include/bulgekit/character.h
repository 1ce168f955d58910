// bulgekit/character.h: a scene bound to a catalogue, posed, deformed and baked.
//
// This is the glue between the scene layer (bulgekit/scene.h) and the deformer
// (bulgekit/deformer.h): it binds every skinned primitive of a scene once, then
// deforms the whole character at any time of any animation, or bakes its
// bulges into glTF morph targets with animated weights so that any viewer plays
// them with the skeleton animation (docs/baking.md).
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/deformer.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/scene.h"
#include "bulgekit/thread_pool.h"

namespace bulgekit {

// One skinned primitive of the scene, bound.
struct BoundPrimitive {
  std::size_t primitive = 0;  // index in skinnedPrimitives(document)
  BoundMesh bound;
};

// Every skinned primitive of a scene, bound to a catalogue. It refers to the
// document it was bound from, which must outlive it and stay unchanged.
struct Character {
  const SceneDocument* document = nullptr;
  std::vector<BoundPrimitive> primitives;

  // Number of bulged joints bound over all primitives.
  [[nodiscard]] std::size_t bulgeCount() const;
};

struct CharacterBind {
  Character character;
  std::vector<Diagnostic> diagnostics;  // the binder's, per primitive
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// What a binding is for. Frames (deform, render, the demo's poses) need the
// bound meshes only; a bake also needs every field's dense deltas, which it
// writes as morph targets and which cost 24 bytes per vertex per field.
enum class BindPurpose { kFrames, kBake };

// Binds every skinned primitive of `document`. A scene with no skinned mesh is
// an error. A joint's fault (a code the catalogue lacks, no child, ...) is an
// error naming the scene, the joint and the code; that joint is left out.
[[nodiscard]] CharacterBind bindCharacter(const SceneDocument& document, const Catalogue& catalogue,
                                          ThreadPool* pool = nullptr,
                                          BindPurpose purpose = BindPurpose::kBake);

// The character at `time` in `animation` (-1 = the rest pose of the nodes).
struct CharacterPose {
  std::vector<DeformedPrimitive> primitives;  // one per bound primitive, in order
  double max_bend = 0;                        // the largest bend φ of any bulged joint, degrees
  double max_amount = 0;                      // the largest A
};

// Deforms every primitive at that pose, positions and normals.
[[nodiscard]] CharacterPose deformCharacter(const Character& character, int animation, double time,
                                            ThreadPool& pool);

// The same with every bulge amount forced to `amount` (e.g. 0 for skinning alone).
[[nodiscard]] CharacterPose deformCharacterWithAmount(const Character& character, int animation,
                                                      double time, float amount, ThreadPool& pool);

struct BakeOptions {
  // > 0: a weight key every 1/fps seconds of every animation (docs/baking.md);
  // 0: keys placed where they are needed, within `tolerance`.
  double fps = 0;
  // The largest difference allowed between the linearly interpolated weight
  // and the deformer's own amount A, as a fraction of each bulge's
  // |bulge_factor| (0.001 = 0.1 %). Must be > 0; used when fps is 0.
  double tolerance = 0.001;
  // Write the targets as normalized int16 (KHR_mesh_quantization, required
  // by the file): 6 bytes a vertex instead of 12 per attribute. The weights
  // then hold A times the target's scale (MorphTargetsAdded::weight_scales).
  bool quantize = false;
  // Called with the fraction done, from the baking thread.
  std::function<void(double)> progress;
};

struct BakedTarget {
  std::string primitive;  // "MESH[PRIMITIVE]"
  std::string joint;      // the bulged joint
  std::int32_t code = 0;
  float max_delta = 0;             // the largest |position delta| of the target, scene units
  std::size_t moved_vertices = 0;  // vertices whose position delta is not zero
  std::size_t vertex_count = 0;    // vertices of the primitive
  MorphTargetEncoding encoding;    // how its accessors were written
};

// One weights channel written: a mesh node in one animation.
struct BakedChannel {
  std::string animation;
  std::string node;           // the mesh node
  std::size_t keys = 0;       // keyframes written
  double max_error = 0;       // the largest |interpolated weight - A| found, over its bulges,
                              // as a fraction of that bulge's |bulge_factor|
  double max_error_time = 0;  // where
};

struct BakeResult {
  std::vector<BakedTarget> targets;
  std::vector<BakedChannel> channels;
  std::size_t animations = 0;   // animations that got a weights channel
  std::size_t samples = 0;      // weight keyframes written, over all channels
  double max_displacement = 0;  // the largest A·|Δ| reached at any key, scene units
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Adds to `document` one morph target per bulged joint of each bulged mesh
// (position and normal deltas: the joint's field at A = 1; sparse where that
// is smaller, docs/baking.md) and, for every animation, a LINEAR "weights"
// channel holding each joint's A: at options.fps, or at keys placed so that
// the interpolated weight stays within options.tolerance of A at every
// instant (docs/baking.md says how they are found). The document is changed
// only when the result is ok(). A tolerance that is not > 0 or an fps < 0 is
// an error.
[[nodiscard]] BakeResult bakeCharacter(SceneDocument& document, const Catalogue& catalogue,
                                       const BakeOptions& options = {});

}  // namespace bulgekit
