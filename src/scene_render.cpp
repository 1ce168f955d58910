#include "bulgekit/scene_render.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string_view>

#include "bulgekit/character.h"
#include "bulgekit/thread_pool.h"
#include "status.h"

namespace bulgekit {
namespace {

// The meshes of a scene merged into one triangle list in scene space.
struct MergedMesh {
  std::vector<float> positions;
  std::vector<float> normals;  // empty when a primitive has none: the renderer computes them
  std::vector<std::uint32_t> indices;

  [[nodiscard]] MeshView view() const { return {positions, normals, indices, {}}; }
};

// Appends one primitive, moved by `m` (column-major), normals by its inverse transpose.
void append(MergedMesh& merged, const std::vector<float>& positions,
            const std::vector<float>& normals, const std::vector<std::uint32_t>& indices,
            const Mat4& m, bool keep_normals) {
  const auto base = static_cast<std::uint32_t>(merged.positions.size() / 3);
  const std::size_t n = positions.size() / 3;
  auto at = [&m](int r, int c) { return m[c * 4 + r]; };
  // Cofactors of the linear part: the inverse transpose up to a scale, which
  // the renderer's normalisation removes.
  double cof[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
      cof[r][c] = at(r1, c1) * at(r2, c2) - at(r1, c2) * at(r2, c1);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double x = positions[3 * i], y = positions[3 * i + 1], z = positions[3 * i + 2];
    for (int r = 0; r < 3; ++r) {
      merged.positions.push_back(
          static_cast<float>(at(r, 0) * x + at(r, 1) * y + at(r, 2) * z + at(r, 3)));
    }
    if (keep_normals) {
      const double nx = normals[3 * i], ny = normals[3 * i + 1], nz = normals[3 * i + 2];
      for (int r = 0; r < 3; ++r) {
        merged.normals.push_back(
            static_cast<float>(cof[r][0] * nx + cof[r][1] * ny + cof[r][2] * nz));
      }
    }
  }
  if (indices.empty()) {
    for (std::size_t i = 0; i < n; ++i)
      merged.indices.push_back(base + static_cast<std::uint32_t>(i));
  } else {
    for (std::uint32_t index : indices) merged.indices.push_back(base + index);
  }
}

std::string sceneLabel(const SceneDocument& document) {
  const std::string& name = document.name();
  const std::string file = std::filesystem::path(name).filename().string();
  return file.empty() ? name : file;
}

std::string formatTime(double time) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.2f", time);
  return buffer;
}

// The view, size, samples and headings, which a single picture (PictureOptions) and a
// comparison (CompareOptions) both take from the scene's options.
template <class Options>
Options framing(const SceneRenderOptions& options, const std::string& title,
                const std::string& subtitle) {
  Options out;
  out.view = options.view;
  out.size = options.size;
  out.samples = options.samples;
  out.title = title;
  out.subtitle = subtitle;
  return out;
}

}  // namespace

SceneRenderResult renderScene(const SceneDocument& document, const Catalogue& catalogue,
                              const SceneRenderOptions& options) {
  SceneRenderResult result;
  const std::string scene = document.name();
  const std::vector<SkinnedPrimitive>& primitives = skinnedPrimitives(document);
  if (primitives.empty()) {
    result.diagnostics.push_back(
        errorDiagnostic(scene + ": the scene has no skinned triangle mesh to render"));
    return result;
  }
  const std::vector<AnimationInfo> clips = animations(document);
  int animation = options.animation.value_or(clips.empty() ? -1 : 0);
  if (animation < -1 || animation >= static_cast<int>(clips.size())) {
    result.diagnostics.push_back(errorDiagnostic(scene + ": there is no animation " +
                                                 std::to_string(animation) + " (the scene has " +
                                                 std::to_string(clips.size()) + ")"));
    return result;
  }
  if (!std::isfinite(options.time)) {
    result.diagnostics.push_back(errorDiagnostic(scene + ": the time is not a finite number"));
    return result;
  }

  ThreadPool pool(0);
  CharacterBind bind = bindCharacter(document, catalogue, &pool, BindPurpose::kFrames);
  result.diagnostics = bind.diagnostics;
  if (!bind.ok()) return result;
  const Character& character = bind.character;

  const CharacterPose bulged = deformCharacter(character, animation, options.time, pool);
  const std::vector<Mat4> posed_globals = nodeGlobalTransforms(document, animation, options.time);
  const std::vector<Mat4> rest_globals = nodeGlobalTransforms(document, -1, 0);

  // Normals are kept only when every primitive has them, so that the merged
  // mesh is lit one way throughout.
  bool all_normals = true;
  for (const BoundPrimitive& bound : character.primitives) {
    all_normals = all_normals && !primitives[bound.primitive].geometry.normals.empty();
  }
  for (const DeformedPrimitive& d : bulged.primitives)
    all_normals = all_normals && !d.normals.empty();

  auto global = [](const std::vector<Mat4>& globals, int node) {
    return node >= 0 && node < static_cast<int>(globals.size()) ? globals[node] : kIdentity;
  };
  MergedMesh bulged_mesh;
  for (std::size_t i = 0; i < bulged.primitives.size(); ++i) {
    const DeformedPrimitive& d = bulged.primitives[i];
    const SkinnedPrimitive& p = primitives[d.primitive];
    append(bulged_mesh, d.positions, d.normals, p.geometry.indices, global(posed_globals, p.node),
           all_normals);
  }
  result.vertices = bulged_mesh.positions.size() / 3;

  const std::string title = options.title.empty() ? sceneLabel(document) : options.title;
  std::string pose = animation >= 0 ? clips[static_cast<std::size_t>(animation)].name +
                                          " at t = " + formatTime(options.time) + " s"
                                    : std::string("rest transforms");
  pose += " · view " + std::string(viewName(options.view));
  if (character.bulgeCount() > 0) {
    pose += " · " + std::to_string(character.bulgeCount()) +
            (character.bulgeCount() == 1 ? " bulged joint" : " bulged joints");
  }

  const CharacterPose skinned =
      deformCharacterWithAmount(character, animation, options.time, 0.0f, pool);
  MergedMesh skinned_mesh;
  for (const DeformedPrimitive& d : skinned.primitives) {
    const SkinnedPrimitive& p = primitives[d.primitive];
    append(skinned_mesh, d.positions, d.normals, p.geometry.indices, global(posed_globals, p.node),
           all_normals);
  }
  for (float m : displacementMagnitudes(skinned_mesh.positions, bulged_mesh.positions)) {
    result.max_displacement = std::max(result.max_displacement, double{m});
  }

  PngResult png;
  if (options.compare) {
    MergedMesh rest_mesh;
    for (const BoundPrimitive& bound : character.primitives) {
      const SkinnedPrimitive& p = primitives[bound.primitive];
      // The bind pose: the mesh as modelled, where the skinning matrices are the identity.
      append(rest_mesh, p.geometry.positions, p.geometry.normals, p.geometry.indices,
             global(rest_globals, p.node), all_normals);
    }
    png = renderCompare(rest_mesh.view(), skinned_mesh.view(), bulged_mesh.view(),
                        framing<CompareOptions>(options, title, pose));
  } else {
    png = renderPicture(bulged_mesh.view(), framing<PictureOptions>(options, title, pose));
  }
  if (!png.ok()) {
    for (Diagnostic& failure : png.diagnostics) {
      failure.message = scene + ": " + failure.message;
      result.diagnostics.push_back(std::move(failure));
    }
    return result;
  }
  result.png = std::move(png.bytes);
  return result;
}

}  // namespace bulgekit
