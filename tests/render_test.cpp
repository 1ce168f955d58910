// The software renderer: silhouettes measured in pixels against the analytic
// width of a bulged cylinder, bulged and rest renders compared row by row,
// and the scene-level pictures (compare layout, refusals).
#include "bulgekit/render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/format.h"
#include "bulgekit/profile.h"
#include "bulgekit/scene.h"
#include "bulgekit/scene_render.h"
#include "png_decode.h"
#include "test_support.h"

namespace bulgekit {
namespace {

using Decoded = testing::DecodedPng;
using testing::decodePng;
using testing::defaultCatalogue;

// The result's error, empty when there is none.
template <typename Result>
std::string errorOf(const Result& result) {
  const Diagnostic* error = firstError(result.diagnostics);
  return error ? error->message : std::string();
}

Decoded decodeRender(const Image& image) {
  const PngResult png = encodePng(image);
  EXPECT_TRUE(png.ok()) << errorOf(png);
  return decodePng(png.bytes);
}

// A tube along +Y from y = 0 to y = length, `around` segments (a vertex at
// θ = 0, so the silhouette seen from the front is exactly 2·radius wide), with
// radius(p) at p = y / length.
struct Tube {
  std::vector<float> positions;
  std::vector<std::uint32_t> indices;
  [[nodiscard]] MeshView view() const { return {positions, {}, indices, {}}; }
};

template <class Radius>
Tube makeTube(int around, int rings, double length, Radius radius) {
  Tube tube;
  for (int j = 0; j <= rings; ++j) {
    const double p = static_cast<double>(j) / rings;
    const double r = radius(p);
    for (int i = 0; i < around; ++i) {
      const double t = 2 * std::numbers::pi * i / around;
      tube.positions.push_back(static_cast<float>(r * std::cos(t)));
      tube.positions.push_back(static_cast<float>(p * length));
      tube.positions.push_back(static_cast<float>(r * std::sin(t)));
    }
  }
  for (int j = 0; j < rings; ++j) {
    for (int i = 0; i < around; ++i) {
      const auto a = static_cast<std::uint32_t>(j * around + i);
      const auto b = static_cast<std::uint32_t>(j * around + (i + 1) % around);
      const auto c = a + static_cast<std::uint32_t>(around);
      const auto d = b + static_cast<std::uint32_t>(around);
      tube.indices.insert(tube.indices.end(), {a, c, b, b, c, d});
    }
  }
  return tube;
}

// A bulge that lives between p = 0.35 and 0.65 only: outside it the profile
// is exactly zero (flat tangents at equal keypoints), so rows there must not change.
Section localBulge() {
  return {0, {{0, 0, 0}, {0.35, 0.35, 0}, {0.5, 0.5, 0.06}, {0.65, 0.65, 0}, {1, 1, 0}}};
}

constexpr double kRadius = 0.2;

// The coverage of a row, in pixels: each pixel's alpha is the fraction of its samples covered.
double rowCoverage(const Decoded& image, int y) {
  double sum = 0;
  for (int x = 0; x < image.width; ++x) sum += image.at(x, y)[3] / 255.0;
  return sum;
}

int rowPixels(const Decoded& image, int y) {
  int count = 0;
  for (int x = 0; x < image.width; ++x) count += image.at(x, y)[3] >= 128 ? 1 : 0;
  return count;
}

TEST(Render, CylinderSilhouetteMatchesTheAnalyticWidthAtTheBulge) {
  const SectionProfile profile = compileSection(localBulge());
  // The bulge moves the skin outward by out(p) bone lengths; the bone is 1 long.
  auto radius = [&](double p) { return kRadius + sectionOut(profile, p); };
  const Tube tube = makeTube(96, 400, 1.0, radius);
  const MeshView meshes[] = {tube.view()};
  const Camera camera = fitCamera(View::kFront, meshes, 512, 512);
  const RenderResult render = renderMesh(tube.view(), camera);
  ASSERT_TRUE(render.ok()) << errorOf(render);
  const Decoded image = decodeRender(render.image);
  ASSERT_EQ(image.width, 512);

  int checked = 0;
  for (double p : {0.2, 0.4, 0.45, 0.5, 0.55, 0.6, 0.8}) {
    // The row whose centre sees height p (rounded to the nearest row), and the
    // analytic width there.
    const Point3 at = camera.project({0, p, 0});
    const int row = static_cast<int>(std::floor(at[1]));
    const double world_y = p + (at[1] - (row + 0.5)) / camera.pixels_per_unit;
    const double width = 2 * radius(world_y) * camera.pixels_per_unit;
    EXPECT_NEAR(rowCoverage(image, row), width, 1.0) << "p = " << p;
    EXPECT_NEAR(rowPixels(image, row), width, 1.0) << "p = " << p;
    ++checked;
  }
  // The bulge really is wider than the tube, by 2·0.06 bone lengths at its peak.
  const int peak = static_cast<int>(std::floor(camera.project({0, 0.5, 0})[1]));
  const int plain = static_cast<int>(std::floor(camera.project({0, 0.2, 0})[1]));
  EXPECT_NEAR(rowCoverage(image, peak) - rowCoverage(image, plain),
              2 * 0.06 * camera.pixels_per_unit, 1.5);
  EXPECT_EQ(checked, 7);
}

TEST(Render, BulgedRenderDiffersFromTheRestOnlyAroundTheBulge) {
  const SectionProfile profile = compileSection(localBulge());
  const Tube rest = makeTube(64, 200, 1.0, [](double) { return kRadius; });
  const Tube bulged =
      makeTube(64, 200, 1.0, [&](double p) { return kRadius + sectionOut(profile, p); });
  // One camera for both, as the comparison uses.
  const MeshView meshes[] = {rest.view(), bulged.view()};
  const Camera camera = fitCamera(View::kThreeQuarter, meshes, 400, 400);
  const RenderResult a = renderMesh(rest.view(), camera);
  const RenderResult b = renderMesh(bulged.view(), camera);
  ASSERT_TRUE(a.ok() && b.ok());
  const Decoded ia = decodeRender(a.image);
  const Decoded ib = decodeRender(b.image);
  ASSERT_EQ(ia.rgba.size(), ib.rgba.size());

  // In the 3/4 view a ring at height p spans a band of rows (it is seen from
  // above): the rows that can change lie between the bands of p = 0.33 and 0.67
  // (a ring's normals change when its neighbour moves, and the bulge is wider
  // than the tube).
  auto rowOf = [&](double p, double sign) {
    return camera.project({0, p, 0})[1] + sign * (kRadius + 0.06) * camera.pixels_per_unit;
  };
  const double top = rowOf(0.67, -1) - 2;    // the bulge's upper edge, seen from above
  const double bottom = rowOf(0.33, 1) + 2;  // its lower edge
  int changed_far = 0, changed_near = 0;
  for (int y = 0; y < ia.height; ++y) {
    const bool same = std::equal(ia.at(0, y), ia.at(0, y) + 4 * ia.width, ib.at(0, y));
    if (y < top || y > bottom) {
      changed_far += same ? 0 : 1;
    } else {
      changed_near += same ? 0 : 1;
    }
  }
  EXPECT_EQ(changed_far, 0) << "rows outside [" << top << ", " << bottom << "] changed";
  EXPECT_GT(changed_near, 20);
}

TEST(Render, IsDepthCorrectAndLitOnBothSides) {
  // Two squares facing the camera, the nearer one smaller and drawn first:
  // the depth buffer, not the order, decides what shows.
  const std::vector<float> positions = {-1,    -1,   0,    1,    -1,    0,     1,    1,
                                        0,     -1,   1,    0,    -0.5f, -0.5f, 0.5f, 0.5f,
                                        -0.5f, 0.5f, 0.5f, 0.5f, 0.5f,  -0.5f, 0.5f, 0.5f};
  const std::vector<std::uint32_t> indices = {4, 5, 6, 4, 6, 7, 0, 1, 2, 0, 2, 3};
  std::vector<float> tint = {0, 0, 0, 0, 1, 1, 1, 1};
  const MeshView mesh{positions, {}, indices, tint};
  const MeshView meshes[] = {mesh};
  const Camera camera = fitCamera(View::kFront, meshes, 100, 100);
  RenderOptions options;
  options.tint_full = 1;
  const RenderResult render = renderMesh(mesh, camera, options);
  ASSERT_TRUE(render.ok()) << errorOf(render);
  const auto centre = render.image.pixel(50, 50);
  const auto edge = render.image.pixel(10, 50);
  EXPECT_EQ(centre[3], 255);
  EXPECT_EQ(edge[3], 255);
  // The near square is tinted red; the far one keeps the clay colour.
  EXPECT_GT(centre[0], centre[2] + 60);
  EXPECT_LT(std::abs(int{edge[0]} - int{edge[2]}), 60);
  // Corners outside the mesh are transparent.
  EXPECT_EQ(render.image.pixel(0, 0)[3], 0);

  // Seen from behind (the squares face +Z), the back faces are lit, not black.
  const Camera back = [&] {
    Camera c = camera;
    c.forward = {0, 0, 1};
    c.right = {-1, 0, 0};
    return c;
  }();
  const RenderResult behind = renderMesh(mesh, back, options);
  ASSERT_TRUE(behind.ok());
  const auto seen = behind.image.pixel(10, 50);
  EXPECT_EQ(seen[3], 255);
  EXPECT_GT(seen[0] + seen[1] + seen[2], 150);
}

TEST(Render, FitCameraKeepsEveryVertexInsideTheMargin) {
  const Tube tube = makeTube(32, 20, 2.0, [](double p) { return 0.3 + 0.1 * p; });
  const MeshView meshes[] = {tube.view()};
  for (View view : {View::kFront, View::kSide, View::kTop, View::kThreeQuarter}) {
    const Camera camera = fitCamera(view, meshes, 300, 200, 0.1);
    double lo_x = 1e9, hi_x = -1e9, lo_y = 1e9, hi_y = -1e9;
    for (std::size_t i = 0; i < tube.positions.size(); i += 3) {
      const Point3 p =
          camera.project({tube.positions[i], tube.positions[i + 1], tube.positions[i + 2]});
      lo_x = std::min(lo_x, p[0]);
      hi_x = std::max(hi_x, p[0]);
      lo_y = std::min(lo_y, p[1]);
      hi_y = std::max(hi_y, p[1]);
    }
    EXPECT_GE(lo_x, 30 - 1e-6) << viewName(view);
    EXPECT_LE(hi_x, 270 + 1e-6) << viewName(view);
    EXPECT_GE(lo_y, 20 - 1e-6) << viewName(view);
    EXPECT_LE(hi_y, 180 + 1e-6) << viewName(view);
    // The fit is tight along at least one axis.
    EXPECT_TRUE(std::abs(hi_x - lo_x - 240) < 1e-6 || std::abs(hi_y - lo_y - 160) < 1e-6)
        << viewName(view);
    EXPECT_EQ(parseView(viewName(view)), view);
  }
  EXPECT_EQ(parseView("back"), std::nullopt);
}

TEST(Render, RefusesMalformedInput) {
  const Tube tube = makeTube(8, 2, 1.0, [](double) { return 1.0; });
  const MeshView meshes[] = {tube.view()};
  const Camera camera = fitCamera(View::kFront, meshes, 32, 32);
  RenderOptions three;
  three.samples = 3;
  EXPECT_NE(errorOf(renderMesh(tube.view(), camera, three)).find("samples"), std::string::npos);

  std::vector<std::uint32_t> bad = tube.indices;
  bad[4] = 100000;
  const RenderResult out_of_range = renderMesh({tube.positions, {}, bad, {}}, camera);
  EXPECT_FALSE(out_of_range.ok());
  EXPECT_NE(errorOf(out_of_range).find("out of range"), std::string::npos);
  EXPECT_TRUE(out_of_range.image.rgba.empty());

  std::vector<float> nan_positions = tube.positions;
  nan_positions[5] = std::nanf("");
  EXPECT_FALSE(renderMesh({nan_positions, {}, tube.indices, {}}, camera).ok());

  Camera huge = camera;
  huge.width = kMaxRenderSize + 1;
  EXPECT_FALSE(renderMesh(tube.view(), huge).ok());
  PictureOptions picture;
  picture.size = 4;
  EXPECT_FALSE(renderPicture(tube.view(), picture).ok());
  const Tube other = makeTube(8, 3, 1.0, [](double) { return 1.0; });
  EXPECT_FALSE(renderCompare(tube.view(), tube.view(), other.view()).ok());
}

TEST(Render, CompareHasThreePanelsAndTintsOnlyTheBulgedOne) {
  const SectionProfile profile = compileSection(localBulge());
  const Tube rest = makeTube(48, 100, 1.0, [](double) { return kRadius; });
  const Tube bulged =
      makeTube(48, 100, 1.0, [&](double p) { return kRadius + sectionOut(profile, p); });
  CompareOptions options;
  options.size = 240;
  options.title = "tube";
  options.unit = "units";
  options.unit_scale = 1;
  const PngResult png = renderCompare(rest.view(), rest.view(), bulged.view(), options);
  ASSERT_TRUE(png.ok()) << errorOf(png);
  const Decoded image = decodePng(png.bytes);
  EXPECT_EQ(image.width, 3 * 240);
  EXPECT_GT(image.height, 240);
  // Strongly red pixels (the tint's far end) only in the third panel.
  int red[3] = {0, 0, 0};
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.at(x, y);
      if (p[0] > 120 && p[0] > p[1] + 70 && p[0] > p[2] + 70) ++red[std::min(2, x / 240)];
    }
  }
  EXPECT_EQ(red[0], 0);
  EXPECT_EQ(red[1], 0);
  EXPECT_GT(red[2], 100);
  const std::vector<float> moved = displacementMagnitudes(rest.positions, bulged.positions);
  EXPECT_NEAR(*std::max_element(moved.begin(), moved.end()), 0.06, 1e-6);
}

// The scene glue, on the built-in demo arm.
TEST(RenderScene, RefusesASceneWithNoMesh) {
  const SceneDocument empty;
  const SceneRenderResult result = renderScene(empty, defaultCatalogue());
  EXPECT_FALSE(result.ok());
  EXPECT_TRUE(result.png.empty());
  ASSERT_FALSE(result.diagnostics.empty());
  EXPECT_NE(result.diagnostics.back().message.find("no skinned triangle mesh"), std::string::npos);
}

TEST(RenderScene, RefusesAnUnknownCode) {
  SceneDocument arm = makeDemoArmScene();
  BulgeAttributes attributes;
  attributes.code = 987654;
  ASSERT_TRUE(assignBulge(arm, "shoulder", attributes).ok());
  SceneRenderOptions options;
  options.size = 64;
  const SceneRenderResult result = renderScene(arm, defaultCatalogue(), options);
  EXPECT_FALSE(result.ok());
  bool named = false;
  for (const Diagnostic& d : result.diagnostics) {
    named =
        named || (d.severity == Severity::kError && d.message.find("987654") != std::string::npos);
  }
  EXPECT_TRUE(named);
}

TEST(RenderScene, ComparesTheDemoArmAtFullBend) {
  SceneDocument arm = makeDemoArmScene();
  BulgeAttributes attributes;
  attributes.code = 2;  // Biceps
  ASSERT_TRUE(assignBulge(arm, "shoulder", attributes).ok());
  SceneRenderOptions options;
  options.size = 200;
  options.time = 1.0;  // the elbow at 120°, past bulge_angle: the bulge is full
  options.view = View::kThreeQuarter;
  options.compare = true;
  const SceneRenderResult result = renderScene(arm, defaultCatalogue(), options);
  ASSERT_TRUE(result.ok()) << (result.diagnostics.empty() ? "" : result.diagnostics[0].message);
  EXPECT_GT(result.max_displacement, 0.0);
  const Decoded image = decodePng(result.png);
  EXPECT_EQ(image.width, 600);

  // At rest (t = 0, no bend) nothing bulges.
  options.time = 0;
  const SceneRenderResult rest = renderScene(arm, defaultCatalogue(), options);
  ASSERT_TRUE(rest.ok());
  EXPECT_EQ(rest.max_displacement, 0.0);

  SceneRenderOptions bad = options;
  bad.animation = 5;
  EXPECT_FALSE(renderScene(arm, defaultCatalogue(), bad).ok());
}

}  // namespace
}  // namespace bulgekit
