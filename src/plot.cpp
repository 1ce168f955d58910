#include "bulgekit/plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "bulgekit/profile.h"
#include "picture_common.h"
#include "plot_internal.h"
#include "status.h"

namespace bulgekit {
namespace {

using picture::appendBytes;
using picture::cairoError;

using CairoPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;
using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;

struct DataRange {
  double x_min, x_max, y_min, y_max;
};

// One range for every section panel: the bone [0, 1], every keypoint, both
// icons and the whole interpolated profile, with room around them.
DataRange sectionRange(const Definition& definition) {
  double x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 0;
  for (const Section& section : definition.sections) {
    const SectionProfile profile = compileSection(section);
    for (const Keypoint& k : section.keypoints) {
      x_lo = std::min({x_lo, k.p, k.x});
      x_hi = std::max({x_hi, k.p, k.x});
      y_lo = std::min(y_lo, k.y);
      y_hi = std::max(y_hi, k.y);
    }
    for (int i = 0; i <= 64; ++i) {
      const double p = i / 64.0;
      const ShapeSample s = sampleSection(profile, p);
      x_lo = std::min(x_lo, p + s.along);
      x_hi = std::max(x_hi, p + s.along);
      y_lo = std::min(y_lo, s.out);
      y_hi = std::max(y_hi, s.out);
    }
  }
  double y_span = y_hi - y_lo;
  // A flat definition still gets a readable vertical axis.
  if (y_span < 1e-6) {
    y_span = 0.05;
    y_hi = y_lo + y_span;
  }
  const double x_span = x_hi - x_lo;
  return {x_lo - 0.045 * x_span, x_hi + 0.045 * x_span, y_lo - 0.14 * y_span, y_hi + 0.16 * y_span};
}

// The largest |out| over the cross-section panel's rings.
double maxRingOffset(const CompiledDefinition& compiled) {
  double largest = 0;
  for (double p : kCrossSectionP) {
    for (int i = 0; i < 360; ++i) {
      largest = std::max(largest, std::abs(sampleDefinition(compiled, p, i).out));
    }
  }
  return largest;
}

// The largest ring radius as drawn, so that the cross-section panel holds every ring.
double maxRingRadius(const Definition& definition, double magnification) {
  const CompiledDefinition compiled = compileDefinition(definition);
  double r = 1.0;
  for (double p : kCrossSectionP) {
    for (int i = 0; i < 360; ++i) {
      r = std::max(r, 1.0 + magnification * sampleDefinition(compiled, p, i).out);
    }
  }
  return r;
}

// Room inside a section panel's frame for its title, tick labels and axis labels.
struct PanelInsets {
  double top, left, bottom, right;
};

PanelInsets sectionInsets(const Metrics& m) {
  return {30 * m.scale, 62 * m.scale, 44 * m.scale, 14 * m.scale};
}

PlotRect inset(const PlotRect& r, const PanelInsets& in) {
  return {r.x + in.left, r.y + in.top, std::max(1.0, r.width - in.left - in.right),
          std::max(1.0, r.height - in.top - in.bottom)};
}

PanelInsets crossInsets(const Metrics& m) {
  return {30 * m.scale, 12 * m.scale, 58 * m.scale, 12 * m.scale};
}

bool finiteDefinition(const Definition& definition) {
  for (const Section& section : definition.sections) {
    for (const Keypoint& k : section.keypoints) {
      if (!std::isfinite(k.p) || !std::isfinite(k.x) || !std::isfinite(k.y)) return false;
    }
  }
  return true;
}

}  // namespace

Metrics metricsFor(const PlotOptions& options) {
  const double scale =
      std::clamp(std::min(options.width / 1200.0, options.height / 800.0), 0.35, 6.0);
  return {scale, 18 * scale};
}

std::optional<PlotFormat> plotFormatForPath(std::string_view path) {
  if (path.size() < 4) return std::nullopt;
  std::string ext(path.substr(path.size() - 4));
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".png") return PlotFormat::kPng;
  if (ext == ".svg") return PlotFormat::kSvg;
  return std::nullopt;
}

std::array<double, 2> PlotPanel::toPixel(double x, double y) const {
  return {area.x + (x - x_min) / (x_max - x_min) * area.width,
          area.y + (y_max - y) / (y_max - y_min) * area.height};
}

PlotLayout plotLayout(const Definition& definition, const PlotOptions& options) {
  const Metrics m = metricsFor(options);
  const double width = options.width, height = options.height;
  PlotLayout layout;
  layout.title = {m.margin, m.margin * 0.6, width - 2 * m.margin, 62 * m.scale};
  const double top = layout.title.y + layout.title.height + m.margin * 0.6;
  const double content_height = std::max(1.0, height - top - m.margin);
  const double content_width = width - 2 * m.margin;

  // The cross-section panel is square in its plotting area; it takes at most
  // a third of the width so the profiles keep most of the room.
  const PanelInsets cin = crossInsets(m);
  const double cross_side = std::max(40.0, std::min(content_width * 0.34 - cin.left - cin.right,
                                                    content_height - cin.top - cin.bottom));
  const double cross_frame_width = cross_side + cin.left + cin.right;
  const double cross_frame_x = m.margin + content_width - cross_frame_width;

  const std::size_t n = definition.sections.size();
  const std::size_t columns = n <= 2 ? 1 : (n <= 6 ? 2 : (n <= 12 ? 3 : 4));
  const std::size_t rows = n == 0 ? 1 : (n + columns - 1) / columns;
  const double grid_width = std::max(1.0, cross_frame_x - m.margin - m.margin);
  const double cell_width = (grid_width - (columns - 1) * m.margin) / columns;
  const double cell_height = (content_height - (rows - 1) * m.margin) / rows;

  const DataRange range = sectionRange(definition);
  const PanelInsets in = sectionInsets(m);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t row = i / columns, column = i % columns;
    const PlotRect frame = {m.margin + column * (cell_width + m.margin),
                            top + row * (cell_height + m.margin), cell_width, cell_height};
    PlotPanel panel;
    panel.section = static_cast<int>(i);
    panel.frame = frame;
    panel.area = inset(frame, in);
    panel.x_min = range.x_min;
    panel.x_max = range.x_max;
    panel.y_min = range.y_min;
    panel.y_max = range.y_max;
    layout.sections.push_back(panel);
  }

  PlotPanel& cross = layout.cross_section;
  cross.section = -1;
  // The frame spans the content's height, level with the section grid; the
  // square plotting area sits in its middle.
  const double room = content_height - cin.top - cin.bottom;
  cross.frame = {cross_frame_x, top, cross_frame_width, content_height};
  cross.area = {cross_frame_x + cin.left, top + cin.top + std::max(0.0, (room - cross_side) / 2),
                cross_side, cross_side};
  // Room beyond the largest ring for the angle labels.
  const double extent = maxRingRadius(definition, crossSectionMagnification(definition)) * 1.13;
  cross.x_min = -extent;
  cross.x_max = extent;
  cross.y_min = -extent;
  cross.y_max = extent;
  return layout;
}

double crossSectionMagnification(const Definition& definition) {
  const double largest = maxRingOffset(compileDefinition(definition));
  if (largest >= 0.15 || !(largest > 0)) return 1.0;
  double chosen = 1.0;
  for (double k : {2.0, 5.0, 10.0, 20.0, 50.0, 100.0}) {
    if (k * largest < 0.4) chosen = k;
  }
  return chosen;
}

std::vector<double> crossSectionRadii(const Definition& definition, double p,
                                      const std::vector<double>& theta_degrees,
                                      double magnification) {
  const CompiledDefinition compiled = compileDefinition(definition);
  std::vector<double> radii;
  radii.reserve(theta_degrees.size());
  for (double theta : theta_degrees) {
    radii.push_back(std::max(0.0, 1.0 + magnification * sampleDefinition(compiled, p, theta).out));
  }
  return radii;
}

PlotResult plotDefinition(const Definition& definition, const PlotOptions& options) {
  PlotResult result;
  const auto fail = [&result](std::string message) {
    result.diagnostics.push_back(errorDiagnostic(std::move(message)));
    return result;
  };
  if (options.width < kMinPlotSize || options.width > kMaxPlotSize ||
      options.height < kMinPlotSize || options.height > kMaxPlotSize) {
    return fail("the plot size " + std::to_string(options.width) + "x" +
                std::to_string(options.height) + " is outside " + std::to_string(kMinPlotSize) +
                ".." + std::to_string(kMaxPlotSize) + " pixels");
  }
  if (definition.sections.empty()) {
    return fail("bulge \"" + definition.name + "\" (code " + std::to_string(definition.code) +
                ") has no section to plot");
  }
  if (!finiteDefinition(definition)) {
    return fail("bulge \"" + definition.name + "\" (code " + std::to_string(definition.code) +
                ") has a keypoint value that is not finite");
  }
  const PlotLayout layout = plotLayout(definition, options);

  std::vector<std::uint8_t> bytes;
  SurfacePtr surface(nullptr, cairo_surface_destroy);
  if (options.format == PlotFormat::kSvg) {
    surface.reset(
        cairo_svg_surface_create_for_stream(appendBytes, &bytes, options.width, options.height));
    cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_PX);
  } else {
    surface.reset(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, options.width, options.height));
  }
  if (const cairo_status_t status = cairo_surface_status(surface.get());
      status != CAIRO_STATUS_SUCCESS) {
    return fail(cairoError(status));
  }
  {
    CairoPtr cr(cairo_create(surface.get()), cairo_destroy);
    drawPlot(cr.get(), definition, layout, options);
    if (const cairo_status_t status = cairo_status(cr.get()); status != CAIRO_STATUS_SUCCESS) {
      return fail(cairoError(status));
    }
  }
  if (options.format == PlotFormat::kSvg) {
    // Finishing flushes the document's last bytes into `bytes`.
    cairo_surface_finish(surface.get());
  } else {
    cairo_surface_flush(surface.get());
    if (const cairo_status_t status =
            cairo_surface_write_to_png_stream(surface.get(), appendBytes, &bytes);
        status != CAIRO_STATUS_SUCCESS) {
      return fail(cairoError(status));
    }
  }
  if (const cairo_status_t status = cairo_surface_status(surface.get());
      status != CAIRO_STATUS_SUCCESS) {
    return fail(cairoError(status));
  }
  result.bytes = std::move(bytes);
  return result;
}

}  // namespace bulgekit