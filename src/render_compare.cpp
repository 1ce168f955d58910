// renderCompare: the rest, skinned and bulged meshes side by side, with the
// bulges' displacement as a tint and its legend.
#include "bulgekit/render.h"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "picture_common.h"
#include "render_internal.h"
#include "status.h"

namespace bulgekit {

using picture::drawText;
using picture::setFont;
using picture::Weight;

std::vector<float> displacementMagnitudes(std::span<const float> a, std::span<const float> b) {
  std::vector<float> out;
  if (a.size() != b.size() || a.size() % 3 != 0) return out;
  out.resize(a.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double dx = double{b[3 * i]} - a[3 * i];
    const double dy = double{b[3 * i + 1]} - a[3 * i + 1];
    const double dz = double{b[3 * i + 2]} - a[3 * i + 2];
    out[i] = static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  return out;
}

PngResult renderCompare(const MeshView& rest, const MeshView& skinned, const MeshView& bulged,
                        const CompareOptions& options) {
  if (std::string fault = checkSize(options.size); !fault.empty())
    return {{}, {errorDiagnostic(fault)}};
  if (skinned.positions.size() != bulged.positions.size()) {
    return {{},
            {errorDiagnostic("the skinned and the bulged meshes have different vertex counts (" +
                             std::to_string(skinned.positions.size() / 3) + " and " +
                             std::to_string(bulged.positions.size() / 3) + ")")}};
  }
  if (!(options.unit_scale > 0) || !std::isfinite(options.unit_scale)) {
    return {{}, {errorDiagnostic("the legend's unit scale must be a positive number")}};
  }
  const std::vector<float> displacement =
      displacementMagnitudes(skinned.positions, bulged.positions);
  const float largest =
      displacement.empty() ? 0.0f : *std::max_element(displacement.begin(), displacement.end());

  const double size = options.size;
  const double heading = 0.08 * size;
  const double band = 0.06 * size;  // the panel labels, above the meshes
  const double legend = 0.15 * size;

  MeshView plain_rest = rest, plain_skinned = skinned, tinted = bulged;
  plain_rest.tint = {};
  plain_skinned.tint = {};
  tinted.tint = displacement;
  const MeshView all[] = {plain_rest, plain_skinned, tinted};
  // One camera for the three panels, so that they compare pixel for pixel.
  // Panels are as tall as the meshes need (a limb lying across leaves a
  // square panel mostly empty), between 40 % and 100 % of their width.
  constexpr double kMargin = 0.07;
  const Camera square = fitCamera(options.view, all, options.size, options.size, kMargin);
  double lo = options.size, hi = 0;
  for (const MeshView& mesh : all) {
    for (std::size_t i = 0; i + 2 < mesh.positions.size(); i += 3) {
      const double y =
          square.project({mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]})[1];
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
  }
  const int panel_height = static_cast<int>(
      std::clamp(std::ceil(std::max(0.0, hi - lo) + 2 * kMargin * size), 0.4 * size, size));
  const Camera camera = fitCamera(options.view, all, options.size, panel_height, kMargin);
  const int width = 3 * options.size;
  const int height = panel_height + static_cast<int>(heading + band + legend);
  RenderOptions render_options;
  render_options.samples = options.samples;

  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width, height),
                     cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    return {{}, {errorDiagnostic(picture::cairoError(cairo_surface_status(surface.get())))}};
  }
  CairoPtr cr(cairo_create(surface.get()), cairo_destroy);
  paintBackdrop(cr.get(), width, height);
  const char* labels[] = {"rest pose", "skinning only", "skinning + bulges"};
  for (int panel = 0; panel < 3; ++panel) {
    render_options.tint_full = panel == 2 ? largest : 0;
    RenderResult render = renderMesh(all[panel], camera, render_options);
    if (!render.ok()) return {{}, std::move(render.diagnostics)};
    SurfacePtr layer = surfaceFromImage(render.image);
    cairo_set_source_surface(cr.get(), layer.get(), panel * size, heading + band);
    cairo_paint(cr.get());
    setFont(cr.get(), 0.03 * size, Weight::kBold);
    cairo_set_source_rgb(cr.get(), 0.20, 0.21, 0.25);
    drawText(cr.get(), labels[panel], panel * size + size / 2, heading + 0.04 * size, 0.5);
    if (panel > 0) {
      cairo_set_source_rgba(cr.get(), 0.55, 0.57, 0.62, 0.5);
      cairo_set_line_width(cr.get(), std::max(1.0, 0.002 * size));
      cairo_move_to(cr.get(), panel * size, heading + 0.01 * size);
      cairo_line_to(cr.get(), panel * size, heading + band + panel_height - 0.02 * size);
      cairo_stroke(cr.get());
    }
  }
  drawHeading(cr.get(), options.title, options.subtitle, 0.025 * size, 0.042 * size, 0.034 * size,
              width - 0.05 * size);

  // Legend: the tint ramp as a colour bar under the bulged panel's side.
  const double bar_width = 1.4 * size;
  const double bar_height = 0.028 * size;
  const double bar_x = width - bar_width - 0.12 * size;
  const double bar_y = heading + band + panel_height + 0.035 * size;
  cairo_t* c = cr.get();
  setFont(c, 0.026 * size);
  cairo_set_source_rgb(c, 0.20, 0.21, 0.25);
  const std::string caption = "displacement by the bulges (" + options.unit + ")";
  drawText(c, caption, bar_x - 0.05 * size, bar_y + bar_height * 0.5, 1.0, false);
  const double shown = largest * options.unit_scale;
  if (largest > 0) {
    cairo_pattern_t* ramp = cairo_pattern_create_linear(bar_x, 0, bar_x + bar_width, 0);
    for (int i = 0; i <= 32; ++i) {
      const std::array<float, 3> colour = tintColour(render_options.base_colour, i / 32.0f);
      cairo_pattern_add_color_stop_rgb(ramp, i / 32.0, colour[0], colour[1], colour[2]);
    }
    cairo_set_source(c, ramp);
    cairo_rectangle(c, bar_x, bar_y, bar_width, bar_height);
    cairo_fill(c);
    cairo_pattern_destroy(ramp);
    cairo_set_source_rgba(c, 0.3, 0.32, 0.36, 0.8);
    cairo_set_line_width(c, std::max(1.0, 0.0015 * size));
    cairo_rectangle(c, bar_x, bar_y, bar_width, bar_height);
    cairo_stroke(c);
    const std::vector<double> ticks = picture::niceTicks(0, shown, 6);
    const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : shown;
    setFont(c, 0.022 * size);
    for (double t : ticks) {
      const double x = bar_x + bar_width * (t / shown);
      cairo_set_source_rgb(c, 0.3, 0.32, 0.36);
      cairo_move_to(c, x, bar_y + bar_height);
      cairo_line_to(c, x, bar_y + bar_height + 0.012 * size);
      cairo_stroke(c);
      cairo_set_source_rgb(c, 0.20, 0.21, 0.25);
      drawText(c, picture::tickLabel(t, step), x, bar_y + bar_height + 0.04 * size, 0.5);
    }
    setFont(c, 0.022 * size);
    cairo_set_source_rgb(c, 0.36, 0.38, 0.43);
    drawText(c, "largest: " + picture::formatFixed(shown, shown >= 10 ? 1 : 2) + " " + options.unit,
             bar_x - 0.05 * size, bar_y + bar_height * 0.5 + 0.04 * size, 1.0, false);
  } else {
    setFont(c, 0.024 * size);
    cairo_set_source_rgb(c, 0.36, 0.38, 0.43);
    drawText(c, "none at this pose", bar_x, bar_y + bar_height * 0.5, 0, false);
  }
  if (cairo_status(c) != CAIRO_STATUS_SUCCESS)
    return {{}, {errorDiagnostic(picture::cairoError(cairo_status(c)))}};
  cr.reset();
  return writePng(surface.get());
}

}  // namespace bulgekit
