#include "bulgekit/render.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>

#include "linear_algebra.h"
#include "picture_common.h"
#include "render_internal.h"
#include "status.h"

namespace bulgekit {

using picture::drawText;
using picture::setFont;
using picture::Weight;

namespace {

struct Basis {
  Point3 right, up, forward;
};

Basis viewBasis(View view) {
  switch (view) {
    case View::kFront:
      return {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}};
    case View::kSide:
      return {{0, 0, -1}, {0, 1, 0}, {-1, 0, 0}};
    case View::kTop:
      return {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}};
    case View::kThreeQuarter:
      break;
  }
  const double azimuth = 35 * std::numbers::pi / 180;
  const double elevation = 25 * std::numbers::pi / 180;
  const Point3 eye = {std::sin(azimuth) * std::cos(elevation), std::sin(elevation),
                      std::cos(azimuth) * std::cos(elevation)};
  const Point3 right = unit(cross({0, 1, 0}, eye));
  return {right, cross(eye, right), scale(eye, -1)};
}

}  // namespace

// Cairo wants premultiplied, native-endian ARGB words.
SurfacePtr surfaceFromImage(const Image& image) {
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, image.width, image.height),
                     cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) return surface;
  cairo_surface_flush(surface.get());
  unsigned char* data = cairo_image_surface_get_data(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  for (int y = 0; y < image.height; ++y) {
    auto* row = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
      const std::uint32_t a = p[3];
      auto premultiply = [a](std::uint32_t c) { return (c * a + 127) / 255; };
      row[x] = (a << 24) | (premultiply(p[0]) << 16) | (premultiply(p[1]) << 8) | premultiply(p[2]);
    }
  }
  cairo_surface_mark_dirty(surface.get());
  return surface;
}

PngResult writePng(cairo_surface_t* surface) {
  PngResult result;
  cairo_surface_flush(surface);
  if (const cairo_status_t status =
          cairo_surface_write_to_png_stream(surface, picture::appendBytes, &result.bytes);
      status != CAIRO_STATUS_SUCCESS) {
    result.bytes.clear();
    result.diagnostics.push_back(errorDiagnostic(picture::cairoError(status)));
  }
  return result;
}

// The backdrop of every shaded picture: a soft studio gradient, light at the top.
void paintBackdrop(cairo_t* cr, double width, double height) {
  cairo_pattern_t* gradient = cairo_pattern_create_linear(0, 0, 0, height);
  cairo_pattern_add_color_stop_rgb(gradient, 0, 0.965, 0.969, 0.976);
  cairo_pattern_add_color_stop_rgb(gradient, 1, 0.845, 0.855, 0.875);
  cairo_set_source(cr, gradient);
  cairo_rectangle(cr, 0, 0, width, height);
  cairo_fill(cr);
  cairo_pattern_destroy(gradient);
}

void drawHeading(cairo_t* cr, const std::string& title, const std::string& subtitle, double x,
                 double y, double size, double max_width) {
  if (!title.empty()) {
    setFont(cr, size, Weight::kBold);
    cairo_set_source_rgb(cr, 0.13, 0.14, 0.17);
    drawText(cr, picture::fitText(cr, title, max_width), x, y);
  }
  if (!subtitle.empty()) {
    setFont(cr, size * 0.62);
    cairo_set_source_rgb(cr, 0.36, 0.38, 0.43);
    drawText(cr, picture::fitText(cr, subtitle, max_width), x, y + size * 1.05);
  }
}

std::string checkSize(int size) {
  if (size < 16 || size > kMaxRenderSize) {
    return "the picture size " + std::to_string(size) + " is outside 16.." +
           std::to_string(kMaxRenderSize) + " pixels";
  }
  return {};
}

std::optional<View> parseView(std::string_view name) {
  if (name == "front") return View::kFront;
  if (name == "side") return View::kSide;
  if (name == "top") return View::kTop;
  if (name == "3q") return View::kThreeQuarter;
  return std::nullopt;
}

std::string_view viewName(View view) {
  switch (view) {
    case View::kFront:
      return "front";
    case View::kSide:
      return "side";
    case View::kTop:
      return "top";
    case View::kThreeQuarter:
      return "3q";
  }
  return "front";
}

Point3 Camera::project(const Point3& point) const {
  const Point3 d = sub(point, center);
  return {width / 2.0 + dot(d, right) * pixels_per_unit,
          height / 2.0 - dot(d, up) * pixels_per_unit, dot(d, forward)};
}

Camera fitCamera(View view, std::span<const MeshView> meshes, int width, int height,
                 double margin) {
  const Basis basis = viewBasis(view);
  Camera camera;
  camera.right = basis.right;
  camera.up = basis.up;
  camera.forward = basis.forward;
  camera.width = std::max(1, width);
  camera.height = std::max(1, height);
  double lo[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (const MeshView& mesh : meshes) {
    for (std::size_t i = 0; i + 2 < mesh.positions.size(); i += 3) {
      const Point3 p = {mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]};
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
      const double c[3] = {dot(p, basis.right), dot(p, basis.up), dot(p, basis.forward)};
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], c[k]);
        hi[k] = std::max(hi[k], c[k]);
      }
    }
  }
  if (!(lo[0] <= hi[0])) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = -0.5;
      hi[k] = 0.5;
    }
  }
  const double mid[3] = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  camera.center =
      add(add(scale(basis.right, mid[0]), scale(basis.up, mid[1])), scale(basis.forward, mid[2]));
  const double free = std::clamp(1 - 2 * margin, 0.05, 1.0);
  const double extent_x = std::max(hi[0] - lo[0], 1e-12);
  const double extent_y = std::max(hi[1] - lo[1], 1e-12);
  camera.pixels_per_unit =
      std::min(camera.width * free / extent_x, camera.height * free / extent_y);
  return camera;
}

std::array<std::uint8_t, 4> Image::pixel(int x, int y) const {
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 4;
  return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
}

PngResult encodePng(const Image& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgba.size() != static_cast<std::size_t>(image.width) * image.height * 4) {
    return {{}, {errorDiagnostic("cannot encode an empty or malformed image")}};
  }
  SurfacePtr surface = surfaceFromImage(image);
  if (const cairo_status_t status = cairo_surface_status(surface.get());
      status != CAIRO_STATUS_SUCCESS) {
    return {{}, {errorDiagnostic(picture::cairoError(status))}};
  }
  return writePng(surface.get());
}

PngResult renderPicture(const MeshView& mesh, const PictureOptions& options) {
  if (std::string fault = checkSize(options.size); !fault.empty())
    return {{}, {errorDiagnostic(fault)}};
  const double size = options.size;
  const bool has_heading = !options.title.empty() || !options.subtitle.empty();
  // Room at the top for the heading, so the mesh never runs under the text.
  const double heading = has_heading ? 0.09 * size : 0;
  const int render_height = std::max(1, options.size - static_cast<int>(heading));
  const MeshView meshes[] = {mesh};
  const Camera camera = fitCamera(options.view, meshes, options.size, render_height);
  RenderOptions render_options;
  render_options.samples = options.samples;
  RenderResult render = renderMesh(mesh, camera, render_options);
  if (!render.ok()) return {{}, std::move(render.diagnostics)};

  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, options.size, options.size),
                     cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    return {{}, {errorDiagnostic(picture::cairoError(cairo_surface_status(surface.get())))}};
  }
  SurfacePtr layer = surfaceFromImage(render.image);
  {
    CairoPtr cr(cairo_create(surface.get()), cairo_destroy);
    paintBackdrop(cr.get(), size, size);
    cairo_set_source_surface(cr.get(), layer.get(), 0, heading);
    cairo_paint(cr.get());
    drawHeading(cr.get(), options.title, options.subtitle, 0.03 * size, 0.045 * size, 0.032 * size,
                0.94 * size);
    if (cairo_status(cr.get()) != CAIRO_STATUS_SUCCESS) {
      return {{}, {errorDiagnostic(picture::cairoError(cairo_status(cr.get())))}};
    }
  }
  return writePng(surface.get());
}

}  // namespace bulgekit
