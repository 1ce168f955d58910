// bulgekit/character.h: a scene bound to a catalogue, posed, deformed and baked.
//
// This is the glue between the scene layer (bulgekit/scene.h) and the deformer
// (bulgekit/deformer.h): it binds every skinned primitive of a scene once, then
// deforms the whole character at any time of any animation, or bakes its
// bulges into glTF morph targets with animated weights so that any viewer plays
// them with the skeleton animation (DESIGN §5).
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
  double fps = 0;  // > 0: sample every animation at this rate; 0: at its keyframe times
  // Called with the fraction done, from the baking thread.
  std::function<void(double)> progress;
};

struct BakedTarget {
  std::string primitive;  // "MESH[PRIMITIVE]"
  std::string joint;      // the bulged joint
  std::int32_t code = 0;
  float max_delta = 0;  // the largest |position delta| of the target, scene units
};

struct BakeResult {
  std::vector<BakedTarget> targets;
  std::size_t animations = 0;   // animations that got a weights channel
  std::size_t samples = 0;      // weight keyframes written, over all channels
  double max_displacement = 0;  // the largest A·|Δ| reached in any sample, scene units
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Adds to `document` one morph target per bulged joint of each bulged mesh
// (position and normal deltas: the joint's field at A = 1) and, for every
// animation, a LINEAR "weights" channel holding each joint's A, sampled at the
// animation's keyframe times or at options.fps. The document is changed only
// when the result is ok().
[[nodiscard]] BakeResult bakeCharacter(SceneDocument& document, const Catalogue& catalogue,
                                       const BakeOptions& options = {});

}  // namespace bulgekit
