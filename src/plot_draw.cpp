// The drawing of a plot (bulgekit/plot.h): the palette, the section panels,
// the cross-section panel, the key and the title, inside a computed layout.
#include "bulgekit/plot.h"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "bulgekit/profile.h"
#include "picture_common.h"
#include "plot_internal.h"

namespace bulgekit {
namespace {

using picture::drawText;
using picture::drawTextRotated;
using picture::fitText;
using picture::niceTicks;
using picture::setFont;
using picture::textWidth;
using picture::tickLabel;
using picture::Weight;

struct Rgb {
  double r, g, b;
};

// One palette for every plot, so that pictures from different runs read alike.
constexpr Rgb kBackground = {1.0, 1.0, 1.0};
constexpr Rgb kPanelFill = {0.985, 0.985, 0.99};
constexpr Rgb kPanelBorder = {0.80, 0.81, 0.84};
constexpr Rgb kGrid = {0.91, 0.915, 0.93};
constexpr Rgb kText = {0.13, 0.14, 0.17};
constexpr Rgb kMutedText = {0.38, 0.40, 0.45};
constexpr Rgb kBone = {0.62, 0.64, 0.68};
constexpr Rgb kCircle = {0.20, 0.22, 0.27};
constexpr Rgb kCross = {0.80, 0.16, 0.16};
constexpr Rgb kArrow = {0.45, 0.47, 0.52};
constexpr Rgb kProfile = {0.10, 0.36, 0.72};
constexpr std::array<Rgb, 3> kRingColours = {Rgb{0.05, 0.55, 0.48}, Rgb{0.50, 0.24, 0.66},
                                             Rgb{0.85, 0.40, 0.05}};

constexpr int kProfileSamples = 480;
constexpr int kRingSamples = 720;

void setColour(cairo_t* cr, Rgb c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
}

// ---------------------------------------------------------------------------
// Drawing

void fillRect(cairo_t* cr, const PlotRect& r, Rgb fill) {
  cairo_rectangle(cr, r.x, r.y, r.width, r.height);
  setColour(cr, fill);
  cairo_fill(cr);
}

void drawPanelFrame(cairo_t* cr, const PlotRect& frame, const Metrics& m) {
  const double radius = 6 * m.scale;
  const double x = frame.x, y = frame.y, w = frame.width, h = frame.height;
  cairo_new_sub_path(cr);
  cairo_arc(cr, x + w - radius, y + radius, radius, -std::numbers::pi / 2, 0);
  cairo_arc(cr, x + w - radius, y + h - radius, radius, 0, std::numbers::pi / 2);
  cairo_arc(cr, x + radius, y + h - radius, radius, std::numbers::pi / 2, std::numbers::pi);
  cairo_arc(cr, x + radius, y + radius, radius, std::numbers::pi, 1.5 * std::numbers::pi);
  cairo_close_path(cr);
  setColour(cr, kPanelFill);
  cairo_fill_preserve(cr);
  setColour(cr, kPanelBorder);
  cairo_set_line_width(cr, 1.0 * m.scale);
  cairo_stroke(cr);
}

void drawCircleIcon(cairo_t* cr, double x, double y, const Metrics& m) {
  cairo_new_path(cr);
  cairo_arc(cr, x, y, 5.5 * m.scale, 0, 2 * std::numbers::pi);
  setColour(cr, {1, 1, 1});
  cairo_fill_preserve(cr);
  setColour(cr, kCircle);
  cairo_set_line_width(cr, 1.8 * m.scale);
  cairo_stroke(cr);
}

void drawCrossIcon(cairo_t* cr, double x, double y, const Metrics& m) {
  const double h = 5.5 * m.scale;
  cairo_new_path(cr);
  cairo_move_to(cr, x - h, y - h);
  cairo_line_to(cr, x + h, y + h);
  cairo_move_to(cr, x - h, y + h);
  cairo_line_to(cr, x + h, y - h);
  setColour(cr, kCross);
  cairo_set_line_width(cr, 2.4 * m.scale);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_stroke(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
}

// An arrow from (x0, y0) to (x1, y1), stopping short of both icons; nothing
// when the icons (nearly) touch, since an arrow there would only be a smudge.
void drawArrow(cairo_t* cr, double x0, double y0, double x1, double y1, const Metrics& m) {
  const double dx = x1 - x0, dy = y1 - y0;
  const double length = std::hypot(dx, dy);
  const double gap = 9 * m.scale;
  if (length < 2 * gap + 4 * m.scale) return;
  const double ux = dx / length, uy = dy / length;
  const double sx = x0 + ux * gap, sy = y0 + uy * gap;
  const double ex = x1 - ux * gap, ey = y1 - uy * gap;
  const double head = std::min(9 * m.scale, (length - 2 * gap) * 0.6);
  setColour(cr, kArrow);
  cairo_set_line_width(cr, 1.5 * m.scale);
  cairo_new_path(cr);
  cairo_move_to(cr, sx, sy);
  cairo_line_to(cr, ex - ux * head * 0.8, ey - uy * head * 0.8);
  cairo_stroke(cr);
  cairo_new_path(cr);
  cairo_move_to(cr, ex, ey);
  cairo_line_to(cr, ex - ux * head - uy * head * 0.45, ey - uy * head + ux * head * 0.45);
  cairo_line_to(cr, ex - ux * head + uy * head * 0.45, ey - uy * head - ux * head * 0.45);
  cairo_close_path(cr);
  cairo_fill(cr);
}

void drawSectionPanel(cairo_t* cr, const Section& section, const PlotPanel& panel,
                      const Metrics& m) {
  const PlotRect& frame = panel.frame;
  drawPanelFrame(cr, frame, m);
  const PlotRect& a = panel.area;

  setFont(cr, 14 * m.scale, Weight::kBold);
  setColour(cr, kText);
  drawText(cr, "angle " + std::to_string(section.angle) + "°", frame.x + 12 * m.scale,
           frame.y + 20 * m.scale);
  setFont(cr, 12 * m.scale);
  setColour(cr, kMutedText);
  drawText(cr, std::to_string(section.keypoints.size()) + " keypoints",
           frame.x + frame.width - 12 * m.scale, frame.y + 20 * m.scale, 1.0);

  // Grid and tick labels.
  const int x_count = std::max(2, static_cast<int>(a.width / (70 * m.scale)));
  const int y_count = std::max(2, static_cast<int>(a.height / (42 * m.scale)));
  const std::vector<double> x_ticks = niceTicks(panel.x_min, panel.x_max, x_count);
  const std::vector<double> y_ticks = niceTicks(panel.y_min, panel.y_max, y_count);
  cairo_set_line_width(cr, 1.0 * m.scale);
  setColour(cr, kGrid);
  for (double t : x_ticks) {
    const auto [px, py] = panel.toPixel(t, panel.y_min);
    cairo_move_to(cr, px, a.y);
    cairo_line_to(cr, px, a.y + a.height);
  }
  for (double t : y_ticks) {
    const auto [px, py] = panel.toPixel(panel.x_min, t);
    cairo_move_to(cr, a.x, py);
    cairo_line_to(cr, a.x + a.width, py);
  }
  cairo_stroke(cr);
  setFont(cr, 11 * m.scale);
  setColour(cr, kMutedText);
  const double x_step = x_ticks.size() > 1 ? x_ticks[1] - x_ticks[0] : 1;
  const double y_step = y_ticks.size() > 1 ? y_ticks[1] - y_ticks[0] : 1;
  for (double t : x_ticks) {
    const auto [px, py] = panel.toPixel(t, panel.y_min);
    drawText(cr, tickLabel(t, x_step), px, a.y + a.height + 15 * m.scale, 0.5);
  }
  for (double t : y_ticks) {
    const auto [px, py] = panel.toPixel(panel.x_min, t);
    drawText(cr, tickLabel(t, y_step), a.x - 6 * m.scale, py, 1.0, false);
  }
  setFont(cr, 12 * m.scale);
  drawText(cr, "p along the bone  (0 joint → 1 child)", a.x + a.width / 2,
           a.y + a.height + 34 * m.scale, 0.5);
  drawTextRotated(cr, "outward (bone lengths)", frame.x + 13 * m.scale, a.y + a.height / 2);

  cairo_save(cr);
  cairo_rectangle(cr, a.x, a.y, a.width, a.height);
  cairo_clip(cr);

  // The bone: the undeformed skin line y = 0 from the joint to the child joint.
  {
    const auto [x0, y0] = panel.toPixel(0, 0);
    const auto [x1, y1] = panel.toPixel(1, 0);
    setColour(cr, kBone);
    cairo_set_line_width(cr, 4 * m.scale);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_move_to(cr, x0, y0);
    cairo_line_to(cr, x1, y1);
    cairo_stroke(cr);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  }

  // The profile: where each point of the bone's skin line moves, the
  // deformer's own interpolation (profile.h), drawn before the icons so they
  // stay on top.
  const SectionProfile profile = compileSection(section);
  cairo_new_path(cr);
  for (int i = 0; i <= kProfileSamples; ++i) {
    const double p = static_cast<double>(i) / kProfileSamples;
    const ShapeSample s = sampleSection(profile, p);
    const auto [px, py] = panel.toPixel(p + s.along, s.out);
    if (i == 0) {
      cairo_move_to(cr, px, py);
    } else {
      cairo_line_to(cr, px, py);
    }
  }
  setColour(cr, kProfile);
  cairo_set_line_width(cr, 2.6 * m.scale);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke(cr);

  for (const Keypoint& k : section.keypoints) {
    const auto [cx, cy] = panel.toPixel(k.p, 0);
    const auto [xx, xy] = panel.toPixel(k.x, k.y);
    drawArrow(cr, cx, cy, xx, xy, m);
  }
  for (const Keypoint& k : section.keypoints) {
    const auto [cx, cy] = panel.toPixel(k.p, 0);
    drawCircleIcon(cr, cx, cy, m);
  }
  for (const Keypoint& k : section.keypoints) {
    const auto [xx, xy] = panel.toPixel(k.x, k.y);
    drawCrossIcon(cr, xx, xy, m);
  }
  cairo_restore(cr);
}

void drawCrossSectionPanel(cairo_t* cr, const Definition& definition, const PlotPanel& panel,
                           const Metrics& m) {
  const PlotRect& frame = panel.frame;
  drawPanelFrame(cr, frame, m);
  setFont(cr, 14 * m.scale, Weight::kBold);
  setColour(cr, kText);
  drawText(cr, "around the bone", frame.x + 12 * m.scale, frame.y + 20 * m.scale);
  setFont(cr, 12 * m.scale);
  setColour(cr, kMutedText);
  const double magnification = crossSectionMagnification(definition);
  drawText(cr,
           magnification == 1.0 ? std::string("unit ring, bulged")
                                : "unit ring, offsets ×" + picture::formatFixed(magnification, 0),
           frame.x + frame.width - 12 * m.scale, frame.y + 20 * m.scale, 1.0);

  const auto [cx, cy] = panel.toPixel(0, 0);
  const double unit = panel.area.width / (panel.x_max - panel.x_min);

  // Spokes at every section's angle, labelled, so the eye can match a bump to
  // the section panel that makes it.
  const double spoke = std::min(panel.x_max, panel.y_max) * 0.97;
  std::vector<int> spokes = {0, 90, 180, 270};
  for (const Section& section : definition.sections) spokes.push_back(section.angle % 360);
  std::sort(spokes.begin(), spokes.end());
  spokes.erase(std::unique(spokes.begin(), spokes.end()), spokes.end());
  for (int angle : spokes) {
    const bool has_section = std::any_of(definition.sections.begin(), definition.sections.end(),
                                         [&](const Section& s) { return s.angle % 360 == angle; });
    const double t = angle * std::numbers::pi / 180;
    const auto [ex, ey] = panel.toPixel(spoke * 0.9 * std::sin(t), spoke * 0.9 * std::cos(t));
    setColour(cr, has_section ? kPanelBorder : kGrid);
    cairo_set_line_width(cr, 1.0 * m.scale);
    cairo_move_to(cr, cx, cy);
    cairo_line_to(cr, ex, ey);
    cairo_stroke(cr);
    const auto [lx, ly] = panel.toPixel(spoke * std::sin(t), spoke * std::cos(t));
    setFont(cr, 11 * m.scale, has_section ? Weight::kBold : Weight::kNormal);
    setColour(cr, has_section ? kText : kMutedText);
    drawText(cr, std::to_string(angle) + "°", lx, ly, 0.5, false);
  }

  // The unit ring: the undeformed skin, dashed.
  const double dash[] = {5 * m.scale, 4 * m.scale};
  cairo_set_dash(cr, dash, 2, 0);
  setColour(cr, kBone);
  cairo_set_line_width(cr, 1.4 * m.scale);
  cairo_new_path(cr);
  cairo_arc(cr, cx, cy, unit, 0, 2 * std::numbers::pi);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);

  // The bone itself, seen end on.
  cairo_new_path(cr);
  cairo_arc(cr, cx, cy, 4.5 * m.scale, 0, 2 * std::numbers::pi);
  setColour(cr, kBone);
  cairo_fill(cr);

  std::vector<double> thetas(kRingSamples);
  for (int i = 0; i < kRingSamples; ++i) thetas[i] = 360.0 * i / kRingSamples;
  for (std::size_t ring = 0; ring < kCrossSectionP.size(); ++ring) {
    const std::vector<double> radii =
        crossSectionRadii(definition, kCrossSectionP[ring], thetas, magnification);
    cairo_new_path(cr);
    for (int i = 0; i < kRingSamples; ++i) {
      const double t = thetas[i] * std::numbers::pi / 180;
      const auto [px, py] = panel.toPixel(radii[i] * std::sin(t), radii[i] * std::cos(t));
      if (i == 0) {
        cairo_move_to(cr, px, py);
      } else {
        cairo_line_to(cr, px, py);
      }
    }
    cairo_close_path(cr);
    setColour(cr, kRingColours[ring]);
    cairo_set_line_width(cr, 2.2 * m.scale);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    // The last ring is dashed, so that a symmetric bulge (whose rings at 0.25
    // and 0.75 coincide) still shows both.
    if (ring + 1 == kCrossSectionP.size()) cairo_set_dash(cr, dash, 2, 0);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }

  // Key under the rings.
  setFont(cr, 12 * m.scale);
  const double key_y = frame.y + frame.height - 34 * m.scale;
  const double slot = frame.width / 3;
  for (std::size_t ring = 0; ring < kCrossSectionP.size(); ++ring) {
    const double x = frame.x + slot * ring + slot / 2 - 34 * m.scale;
    setColour(cr, kRingColours[ring]);
    cairo_set_line_width(cr, 3 * m.scale);
    if (ring + 1 == kCrossSectionP.size()) cairo_set_dash(cr, dash, 2, 0);
    cairo_move_to(cr, x, key_y - 4 * m.scale);
    cairo_line_to(cr, x + 20 * m.scale, key_y - 4 * m.scale);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    setColour(cr, kText);
    drawText(cr, "p = " + picture::formatFixed(kCrossSectionP[ring], 2), x + 24 * m.scale, key_y);
  }
  setFont(cr, 11 * m.scale);
  setColour(cr, kMutedText);
  drawText(cr, "seen from the joint, down the bone; 0° = the joint's +Z", frame.x + frame.width / 2,
           key_y + 20 * m.scale, 0.5);
}

void drawKey(cairo_t* cr, const PlotRect& band, const Metrics& m) {
  setFont(cr, 12 * m.scale);
  double x = band.x + band.width;
  const double y = band.y + band.height - 14 * m.scale;
  // Laid out from the right so the key stays clear of a long title.
  struct Item {
    int icon;
    std::string label;
  };
  const Item items[] = {{0, "cluster on the bone (p)"},
                        {1, "where it moves (x, y)"},
                        {2, "its motion"},
                        {3, "profile (the deformer's interpolation)"}};
  std::vector<double> starts;
  for (auto it = std::rbegin(items); it != std::rend(items); ++it) {
    x -= textWidth(cr, it->label) + 30 * m.scale + 20 * m.scale;
    starts.push_back(x);
  }
  std::reverse(starts.begin(), starts.end());
  for (std::size_t i = 0; i < std::size(items); ++i) {
    const double ix = starts[i] + 10 * m.scale;
    const double iy = y - 4 * m.scale;
    switch (items[i].icon) {
      case 0:
        drawCircleIcon(cr, ix, iy, m);
        break;
      case 1:
        drawCrossIcon(cr, ix, iy, m);
        break;
      case 2:
        drawArrow(cr, ix - 18 * m.scale, iy, ix + 22 * m.scale, iy, m);
        break;
      default:
        setColour(cr, kProfile);
        cairo_set_line_width(cr, 2.6 * m.scale);
        cairo_move_to(cr, ix - 10 * m.scale, iy);
        cairo_line_to(cr, ix + 12 * m.scale, iy);
        cairo_stroke(cr);
    }
    setColour(cr, kText);
    drawText(cr, items[i].label, starts[i] + 28 * m.scale, y);
  }
}

}  // namespace

void drawPlot(cairo_t* cr, const Definition& definition, const PlotLayout& layout,
              const PlotOptions& options) {
  const Metrics m = metricsFor(options);
  fillRect(cr, {0, 0, static_cast<double>(options.width), static_cast<double>(options.height)},
           kBackground);

  // Title: the name, then the code, as the Lister shows them.
  const PlotRect& band = layout.title;
  setFont(cr, 26 * m.scale, Weight::kBold);
  const std::string code = "code " + std::to_string(definition.code);
  const std::string sections = std::to_string(definition.sections.size()) +
                               (definition.sections.size() == 1 ? " section" : " sections");
  setFont(cr, 16 * m.scale);
  const double code_width = textWidth(cr, "   " + code + "  ·  " + sections);
  setFont(cr, 26 * m.scale, Weight::kBold);
  const std::string name =
      fitText(cr, definition.name, std::max(40.0, band.width - code_width - 10 * m.scale));
  setColour(cr, kText);
  const double title_y = band.y + 32 * m.scale;
  drawText(cr, name, band.x, title_y);
  const double name_width = textWidth(cr, name);
  setFont(cr, 16 * m.scale);
  setColour(cr, kMutedText);
  drawText(cr, "   " + code + "  ·  " + sections, band.x + name_width, title_y);
  drawKey(cr, band, m);

  for (std::size_t i = 0; i < layout.sections.size(); ++i) {
    const PlotPanel& panel = layout.sections[i];
    drawSectionPanel(cr, definition.sections[static_cast<std::size_t>(panel.section)], panel, m);
  }
  drawCrossSectionPanel(cr, definition, layout.cross_section, m);
}

}  // namespace bulgekit
