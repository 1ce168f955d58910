// Plots of bulge definitions: decoded back from PNG and checked for ink
// where the deformer's profile runs and for none far from it.
#include "bulgekit/plot.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/format.h"
#include "bulgekit/profile.h"
#include "png_decode.h"

namespace bulgekit {
namespace {

using Decoded = testing::DecodedPng;
using testing::decodePng;

// The plot's error, empty when there is none.
std::string errorOf(const PlotResult& plot) {
  const Diagnostic* error = firstError(plot.diagnostics);
  return error ? error->message : std::string();
}

Definition defaultDefinition(std::string_view name) {
  const ReadResult read = readCatalogue(defaultCatalogueText());
  const Definition* definition = findDefinition(read.catalogue, name);
  return definition ? *definition : Definition{};
}

// The profile's colour is a strong blue: blue well above red, and dark enough to be ink.
bool isProfileInk(const std::uint8_t* p) {
  return p[2] > p[0] + 70 && p[2] > 120 && p[0] < 120;
}

bool profileInkNear(const Decoded& image, double x, double y, int radius) {
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const int px = static_cast<int>(std::floor(x)) + dx;
      const int py = static_cast<int>(std::floor(y)) + dy;
      if (px < 0 || py < 0 || px >= image.width || py >= image.height) continue;
      if (isProfileInk(image.at(px, py))) return true;
    }
  }
  return false;
}

TEST(Plot, GenericHasInkAlongItsProfileInEverySection) {
  const Definition generic = defaultDefinition("Generic");
  ASSERT_EQ(generic.code, 5);
  const PlotResult plot = plotDefinition(generic);
  ASSERT_TRUE(plot.ok()) << errorOf(plot);
  const Decoded image = decodePng(plot.bytes);
  ASSERT_EQ(image.width, 1200);
  ASSERT_EQ(image.height, 800);
  const PlotLayout layout = plotLayout(generic);
  ASSERT_EQ(layout.sections.size(), generic.sections.size());

  for (const PlotPanel& panel : layout.sections) {
    const Section& section = generic.sections[static_cast<std::size_t>(panel.section)];
    const SectionProfile profile = compileSection(section);
    int checked = 0, inked = 0;
    for (int i = 1; i < 100; ++i) {
      const double p = i / 100.0;
      const ShapeSample s = sampleSection(profile, p);
      const auto [x, y] = panel.toPixel(p + s.along, s.out);
      // Icons sit on top of the profile at the keypoints: skip those places.
      bool near_icon = false;
      for (const Keypoint& k : section.keypoints) {
        const auto [kx, ky] = panel.toPixel(k.x, k.y);
        near_icon = near_icon || std::hypot(kx - x, ky - y) < 12;
      }
      if (near_icon) continue;
      ++checked;
      if (profileInkNear(image, x, y, 2)) ++inked;
    }
    EXPECT_GT(checked, 60) << "angle " << section.angle;
    EXPECT_EQ(inked, checked) << "angle " << section.angle;
  }
}

// Every pixel of a box is background or faint grid, never ink.
void expectNoInk(const Decoded& image, double x0, double y0, double x1, double y1) {
  int dark = 0;
  for (int y = static_cast<int>(std::ceil(std::min(y0, y1)));
       y <= static_cast<int>(std::floor(std::max(y0, y1))); ++y) {
    for (int x = static_cast<int>(std::ceil(std::min(x0, x1)));
         x <= static_cast<int>(std::floor(std::max(x0, x1))); ++x) {
      if (image.luminance(x, y) < 215) ++dark;
    }
  }
  EXPECT_EQ(dark, 0) << "ink in the box (" << x0 << ", " << y0 << ") - (" << x1 << ", " << y1
                     << ")";
}

TEST(Plot, GenericHasNoInkFarFromItsCurves) {
  const Definition generic = defaultDefinition("Generic");
  const PlotResult plot = plotDefinition(generic);
  ASSERT_TRUE(plot.ok()) << errorOf(plot);
  const Decoded image = decodePng(plot.bytes);
  const PlotLayout layout = plotLayout(generic);
  ASSERT_EQ(layout.sections.size(), 2u);

  // Angle 0: above the rising flank of the bulge, left of the arrow at p = 0.5.
  const PlotPanel& rising = layout.sections[0];
  const auto [ax, ay] = rising.toPixel(0.03, 0.21);
  const auto [bx, by] = rising.toPixel(0.2, 0.27);
  // The box is well away from the profile: it is a real "far from it" check.
  const SectionProfile profile = compileSection(generic.sections[0]);
  for (int i = 0; i <= 200; ++i) {
    const double p = i / 200.0;
    const ShapeSample s = sampleSection(profile, p);
    const auto [x, y] = rising.toPixel(p + s.along, s.out);
    const bool inside = x > ax - 15 && x < bx + 15 && y > by - 15 && y < ay + 15;
    ASSERT_FALSE(inside) << "the profile at p = " << p << " runs through the test box";
  }
  expectNoInk(image, ax, ay, bx, by);

  // Angle 180 is flat: nothing above the bone at all.
  const PlotPanel& flat = layout.sections[1];
  const auto [cx, cy] = flat.toPixel(0.05, 0.05);
  const auto [dx, dy] = flat.toPixel(0.95, flat.y_max);
  expectNoInk(image, cx, cy, dx, dy + 3);
}

TEST(Plot, CrossSectionRingsFollowTheBlendedDefinition) {
  const Definition biceps = defaultDefinition("Biceps");
  ASSERT_EQ(biceps.sections.size(), 4u);
  const PlotResult plot = plotDefinition(biceps);
  ASSERT_TRUE(plot.ok()) << errorOf(plot);
  const Decoded image = decodePng(plot.bytes);
  const PlotLayout layout = plotLayout(biceps);
  const PlotPanel& cross = layout.cross_section;
  EXPECT_EQ(cross.section, -1);
  EXPECT_NEAR(cross.area.width, cross.area.height, 1e-9);

  const double magnification = crossSectionMagnification(biceps);
  EXPECT_EQ(magnification, 5.0);  // the largest |out| is 0.075: ×5 keeps it under 0.4
  std::vector<double> thetas;
  for (int i = 0; i < 360; i += 5) thetas.push_back(i);
  const std::vector<double> radii = crossSectionRadii(biceps, 0.5, thetas, magnification);
  // The blend is the deformer's: the front (0°) bulges most, the back (180°) not at all.
  EXPECT_NEAR(radii[0], 1 + 5 * sampleDefinition(biceps, 0.5, 0).out, 1e-12);
  EXPECT_NEAR(radii[36], 1.0, 1e-12);
  EXPECT_GT(radii[0], radii[18]);
  int inked = 0;
  for (std::size_t i = 0; i < thetas.size(); ++i) {
    const double t = thetas[i] * 3.14159265358979323846 / 180;
    const auto [x, y] = cross.toPixel(radii[i] * std::sin(t), radii[i] * std::cos(t));
    bool found = false;
    for (int dy = -2; dy <= 2 && !found; ++dy) {
      for (int dx = -2; dx <= 2 && !found; ++dx) {
        const std::uint8_t* p =
            image.at(static_cast<int>(std::floor(x)) + dx, static_cast<int>(std::floor(y)) + dy);
        // The p = 0.5 ring is purple: red and blue both above green.
        found = p[0] > p[1] + 40 && p[2] > p[1] + 60;
      }
    }
    if (found) ++inked;
  }
  // The other rings cross this one where the bulge vanishes (near 180°).
  EXPECT_GE(inked, static_cast<int>(thetas.size()) * 8 / 10);
}

TEST(Plot, WritesSvgAndHonoursTheSize) {
  const Definition generic = defaultDefinition("Generic");
  PlotOptions options;
  options.format = PlotFormat::kSvg;
  options.width = 900;
  options.height = 600;
  const PlotResult svg = plotDefinition(generic, options);
  ASSERT_TRUE(svg.ok()) << errorOf(svg);
  const std::string text(svg.bytes.begin(), svg.bytes.end());
  EXPECT_NE(text.find("<svg"), std::string::npos);
  EXPECT_NE(text.find("width=\"900"), std::string::npos);
  EXPECT_NE(text.find("</svg>"), std::string::npos);

  options.format = PlotFormat::kPng;
  const Decoded png = decodePng(plotDefinition(generic, options).bytes);
  EXPECT_EQ(png.width, 900);
  EXPECT_EQ(png.height, 600);
}

TEST(Plot, RefusesWhatItCannotDraw) {
  const Definition generic = defaultDefinition("Generic");
  PlotOptions tiny;
  tiny.width = 10;
  const PlotResult small = plotDefinition(generic, tiny);
  EXPECT_FALSE(small.ok());
  EXPECT_TRUE(small.bytes.empty());
  EXPECT_NE(errorOf(small).find("outside"), std::string::npos);

  Definition empty;
  empty.name = "Nothing";
  empty.code = 77;
  const PlotResult none = plotDefinition(empty);
  EXPECT_FALSE(none.ok());
  EXPECT_NE(errorOf(none).find("Nothing"), std::string::npos);
  EXPECT_NE(errorOf(none).find("no section"), std::string::npos);

  Definition broken = generic;
  broken.sections[0].keypoints[1].y = std::nan("");
  EXPECT_FALSE(plotDefinition(broken).ok());
}

TEST(Plot, EveryDefaultDefinitionPlots) {
  const ReadResult read = readCatalogue(defaultCatalogueText());
  ASSERT_FALSE(read.catalogue.definitions.empty());
  for (const Definition& definition : read.catalogue.definitions) {
    const PlotResult plot = plotDefinition(definition);
    EXPECT_TRUE(plot.ok()) << definition.name << ": " << errorOf(plot);
    EXPECT_EQ(decodePng(plot.bytes).width, 1200) << definition.name;
  }
}

TEST(Plot, FormatFollowsTheExtension) {
  EXPECT_EQ(plotFormatForPath("a/b.png"), PlotFormat::kPng);
  EXPECT_EQ(plotFormatForPath("B.SVG"), PlotFormat::kSvg);
  EXPECT_EQ(plotFormatForPath("b.pdf"), std::nullopt);
  EXPECT_EQ(plotFormatForPath("png"), std::nullopt);
}

}  // namespace
}  // namespace bulgekit
