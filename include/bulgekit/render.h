// bulgekit/render.h: a small software rasterizer for pictures of meshes.
//
// No GPU and no display: triangles are scan-converted on the CPU into a depth
// buffer with several samples per pixel (antialiasing), shaded with soft light
// (a sky/ground hemisphere light, a wrapped-Lambert key light, a fill, a rim
// and a faint highlight), and encoded as PNG with cairo. The camera is
// orthographic, so sizes in the picture are proportional to sizes in the scene
// and a silhouette can be measured in pixels. docs/pictures.md describes the
// model.
//
// Everything here works on plain arrays (no glTF): the scene layer's glue,
// bulgekit/scene_render.h, feeds it deformed characters. Nothing throws;
// failures are returned as a message.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/diagnostic.h"

namespace bulgekit {

// Where the camera looks from. Scenes are Y-up, the character facing +Z (glTF).
enum class View {
  kFront,         // from +Z, looking along −Z; +X to the right
  kSide,          // from +X, looking along −X; −Z to the right
  kTop,           // from +Y, looking down; +X to the right, +Z toward the bottom
  kThreeQuarter,  // from the front right and above (35° around, 25° up)
};

// "front", "side", "top" or "3q"; nullopt for anything else.
[[nodiscard]] std::optional<View> parseView(std::string_view name);
// The name parseView accepts for `view`.
[[nodiscard]] std::string_view viewName(View view);

// A triangle mesh, borrowed. Positions are x y z per vertex.
struct MeshView {
  std::span<const float> positions;
  // x y z per vertex, or empty: area-weighted vertex normals are computed.
  std::span<const float> normals;
  // Three per triangle; empty = consecutive vertices make the triangles.
  std::span<const std::uint32_t> indices;
  // One value per vertex that tints the surface (see RenderOptions::tint_full), or empty.
  std::span<const float> tint;
};

using Point3 = std::array<double, 3>;

// An orthographic camera: pixel (x, y) of the picture (y down, pixel centres
// at half-integers) sees the scene point center + ((x − width/2) · right −
// (y − height/2) · up) / pixels_per_unit, looking along `forward`.
struct Camera {
  Point3 right = {1, 0, 0};
  Point3 up = {0, 1, 0};
  Point3 forward = {0, 0, -1};  // into the scene; right × up = −forward
  Point3 center = {0, 0, 0};    // the scene point at the middle of the picture
  double pixels_per_unit = 1;
  int width = 1;
  int height = 1;

  // The picture position (x, y, in pixels) and depth (scene units along
  // `forward` from `center`; smaller is nearer) of scene point `point`.
  [[nodiscard]] Point3 project(const Point3& point) const;
};

// The camera for `view` that fits every vertex of `meshes` into a picture of
// width × height pixels, centred, leaving `margin` (a fraction of each side)
// free. With no vertices, a unit cube about the origin is fitted.
[[nodiscard]] Camera fitCamera(View view, std::span<const MeshView> meshes, int width, int height,
                               double margin = 0.06);

// An 8-bit RGBA picture, row by row from the top, colours in sRGB with
// straight (not premultiplied) alpha.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  // 4 · width · height bytes

  // The four bytes of pixel (x, y); requires 0 <= x < width, 0 <= y < height.
  [[nodiscard]] std::array<std::uint8_t, 4> pixel(int x, int y) const;
};

struct RenderOptions {
  // Samples per pixel: 1, 4, 8 or 16 (the standard rotated MSAA patterns).
  // Each pixel is shaded once per triangle; its samples decide coverage and depth.
  int samples = 8;
  std::array<float, 3> base_colour = {0.80f, 0.77f, 0.74f};  // sRGB, 0..1: a warm clay
  // The tint value shown at full strength. Where MeshView::tint is t > 0 the
  // surface turns from the base colour through yellow and orange to red as t
  // goes to tint_full (tintColour). <= 0: no tint.
  float tint_full = 0;
};

inline constexpr int kMaxRenderSize = 8192;

struct RenderResult {
  Image image;                          // empty on failure
  std::vector<Diagnostic> diagnostics;  // why it failed, when it did
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Renders `mesh` as `camera` sees it. The background is transparent: each
// pixel's alpha is the fraction of its samples the mesh covers, so that the
// silhouette can be measured and the picture laid over any background. Both
// sides of every triangle are lit (open meshes show their inside). Fails when
// the camera's size is outside 1..kMaxRenderSize, the sample count is not one
// of the above, an array has the wrong length, an index is out of range, or a
// position is not finite.
[[nodiscard]] RenderResult renderMesh(const MeshView& mesh, const Camera& camera,
                                      const RenderOptions& options = {});

// The colour (sRGB, 0..1) of the tint ramp at `fraction` of tint_full, clamped
// to [0, 1]; `base` at 0. The legend of renderCompare draws the same ramp.
[[nodiscard]] std::array<float, 3> tintColour(const std::array<float, 3>& base, float fraction);

struct PngResult {
  std::vector<std::uint8_t> bytes;      // the PNG file; empty on failure
  std::vector<Diagnostic> diagnostics;  // why it failed, when it did
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// The PNG file of `image` (RGBA, 8 bits per channel), encoded with cairo in memory.
[[nodiscard]] PngResult encodePng(const Image& image);

struct PictureOptions {
  View view = View::kFront;
  int size = 1024;  // the picture is size × size pixels (16..kMaxRenderSize)
  int samples = 8;
  std::string title;     // drawn at the top left when not empty
  std::string subtitle;  // drawn under the title when not empty
};

// One mesh, fitted to the frame, over a soft backdrop, as a PNG.
[[nodiscard]] PngResult renderPicture(const MeshView& mesh, const PictureOptions& options = {});

struct CompareOptions {
  View view = View::kFront;
  int size = 1024;  // each panel is size pixels wide and, as tall as the meshes need, 40 % to 100 %
                    // of that (16..kMaxRenderSize)
  int samples = 8;
  std::string title;         // the picture's heading
  std::string subtitle;      // under it (e.g. the pose)
  std::string unit = "mm";   // the legend's unit ...
  double unit_scale = 1000;  // ... and legend units per scene unit (glTF metres → mm)
};

// Three panels side by side with one camera fitted to all of them: `rest`
// (the bind pose), `skinned` (skinning only) and `bulged` (skinning with
// bulges), the last tinted by each vertex's displacement |bulged − skinned|,
// with a legend: a colour bar from 0 to the largest displacement, in
// options.unit. `skinned` and `bulged` must have the same vertex count;
// `rest` may differ. MeshView::tint of the inputs is ignored.
[[nodiscard]] PngResult renderCompare(const MeshView& rest, const MeshView& skinned,
                                      const MeshView& bulged, const CompareOptions& options = {});

// The per-vertex displacement |b − a| of two position arrays of the same length
// (empty when the lengths differ): the tint renderCompare uses.
[[nodiscard]] std::vector<float> displacementMagnitudes(std::span<const float> a,
                                                        std::span<const float> b);

}  // namespace bulgekit
