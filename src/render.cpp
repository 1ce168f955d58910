#include "bulgekit/render.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>

#include "linear_algebra.h"
#include "picture_common.h"

namespace bulgekit {
namespace {

using picture::drawText;
using picture::setFont;
using picture::Weight;

using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using CairoPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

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

Point3 vertex(std::span<const float> array, std::size_t i) {
  return {array[3 * i], array[3 * i + 1], array[3 * i + 2]};
}

// ---------------------------------------------------------------------------
// Colour: light is added in linear space, pictures are stored in sRGB.

double toLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
double toSrgb(double c) {
  c = std::clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? c * 12.92 : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
}

const std::array<float, 256>& srgbToLinearTable() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(toLinear(i / 255.0));
    return t;
  }();
  return table;
}

// 4096 steps: finer than 8-bit sRGB needs even in the darks.
const std::array<std::uint8_t, 4097>& linearToSrgbTable() {
  static const std::array<std::uint8_t, 4097> table = [] {
    std::array<std::uint8_t, 4097> t{};
    for (int i = 0; i <= 4096; ++i) {
      t[i] = static_cast<std::uint8_t>(std::lround(toSrgb(i / 4096.0) * 255));
    }
    return t;
  }();
  return table;
}

std::uint8_t encodeSrgb(double linear) {
  const double c = std::clamp(linear, 0.0, 1.0);
  return linearToSrgbTable()[static_cast<std::size_t>(std::lround(c * 4096))];
}

std::uint32_t pack(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  return std::uint32_t{r} | (std::uint32_t{g} << 8) | (std::uint32_t{b} << 16);
}

// ---------------------------------------------------------------------------
// Sample patterns: the standard D3D ones, in 1/16 pixel from the pixel centre.
// Rotated patterns resolve near-horizontal and near-vertical edges far better
// than a regular grid with the same number of samples.

struct SampleOffset {
  float x, y;
};

std::optional<std::vector<SampleOffset>> samplePattern(int samples) {
  auto scaled = [](std::initializer_list<std::array<int, 2>> points) {
    std::vector<SampleOffset> out;
    for (const auto& p : points) out.push_back({p[0] / 16.0f, p[1] / 16.0f});
    return out;
  };
  switch (samples) {
    case 1:
      return scaled({{0, 0}});
    case 4:
      return scaled({{-2, -6}, {6, -2}, {-6, 2}, {2, 6}});
    case 8:
      return scaled({{1, -3}, {-1, 3}, {5, 1}, {-3, -5}, {-5, 5}, {-7, -1}, {3, 7}, {7, -7}});
    case 16:
      return scaled({{1, 1},
                     {-1, -3},
                     {-3, 2},
                     {4, -1},
                     {-5, -2},
                     {2, 5},
                     {5, 3},
                     {3, -5},
                     {-2, 6},
                     {0, -7},
                     {-4, -6},
                     {-6, 4},
                     {-8, 0},
                     {7, -4},
                     {6, 7},
                     {-7, -8}});
    default:
      return std::nullopt;
  }
}

// ---------------------------------------------------------------------------
// Lighting, fixed to the camera so that every view reads the same way: a key
// light from the upper left, a cool fill from the lower right, a sky/ground
// hemisphere for soft shadows, a rim to separate the silhouette from the
// backdrop and a faint highlight to show curvature.

struct Lights {
  Point3 key, fill, half, view, sky;
};

Lights cameraLights(const Camera& camera) {
  const Point3 view = scale(camera.forward, -1);
  const Point3 key =
      unit(add(add(scale(camera.right, -0.55), scale(camera.up, 0.75)), scale(view, 0.6)));
  const Point3 fill =
      unit(add(add(scale(camera.right, 0.7), scale(camera.up, -0.25)), scale(view, 0.45)));
  return {key, fill, unit(add(key, view)), view, camera.up};
}

std::array<double, 3> shade(const Point3& n, const std::array<double, 3>& albedo,
                            const Lights& lights) {
  const double sky = 0.5 + 0.5 * dot(n, lights.sky);
  // Half-Lambert-like wrap: light reaches a little past the terminator, which
  // is what makes it read as soft.
  const double wrap = 0.3;
  const double key = std::max(0.0, (dot(n, lights.key) + wrap) / (1 + wrap));
  const double fill = std::max(0.0, dot(n, lights.fill));
  const double facing = std::max(0.0, dot(n, lights.view));
  const double rim = std::pow(1 - facing, 3.0);
  const double highlight = std::pow(std::max(0.0, dot(n, lights.half)), 40.0);
  const std::array<double, 3> sky_colour = {0.30, 0.32, 0.36};
  const std::array<double, 3> ground_colour = {0.07, 0.065, 0.06};
  const std::array<double, 3> key_colour = {1.10, 1.04, 0.96};
  const std::array<double, 3> fill_colour = {0.14, 0.17, 0.22};
  std::array<double, 3> out{};
  for (int c = 0; c < 3; ++c) {
    const double hemisphere = ground_colour[c] + (sky_colour[c] - ground_colour[c]) * sky;
    out[c] = albedo[c] * (hemisphere + key_colour[c] * key + fill_colour[c] * fill) +
             0.10 * highlight + 0.05 * rim * sky_colour[c];
  }
  return out;
}

// The tint ramp: the base colour, then light yellow, orange and red.
std::array<double, 3> rampColour(const std::array<float, 3>& base, double t) {
  struct Stop {
    double at;
    std::array<double, 3> colour;
  };
  const Stop stops[] = {{0.0, {base[0], base[1], base[2]}},
                        {0.25, {0.98, 0.86, 0.42}},
                        {0.6, {0.96, 0.55, 0.16}},
                        {1.0, {0.82, 0.13, 0.12}}};
  t = std::clamp(t, 0.0, 1.0);
  for (std::size_t i = 1; i < std::size(stops); ++i) {
    if (t <= stops[i].at) {
      const double f = (t - stops[i - 1].at) / (stops[i].at - stops[i - 1].at);
      std::array<double, 3> c{};
      for (int k = 0; k < 3; ++k) {
        c[k] = stops[i - 1].colour[k] + f * (stops[i].colour[k] - stops[i - 1].colour[k]);
      }
      return c;
    }
  }
  return stops[std::size(stops) - 1].colour;
}

std::vector<Point3> vertexNormals(const MeshView& mesh, std::size_t vertex_count) {
  std::vector<Point3> normals(vertex_count, Point3{0, 0, 0});
  if (!mesh.normals.empty()) {
    for (std::size_t i = 0; i < vertex_count; ++i) normals[i] = unit(vertex(mesh.normals, i));
    return normals;
  }
  const std::size_t corners = mesh.indices.empty() ? vertex_count : mesh.indices.size();
  for (std::size_t t = 0; t + 2 < corners; t += 3) {
    std::size_t id[3];
    for (int k = 0; k < 3; ++k) id[k] = mesh.indices.empty() ? t + k : mesh.indices[t + k];
    const Point3 a = vertex(mesh.positions, id[0]);
    // The cross product's length is twice the area: larger faces weigh more.
    const Point3 face =
        cross(sub(vertex(mesh.positions, id[1]), a), sub(vertex(mesh.positions, id[2]), a));
    for (int k = 0; k < 3; ++k) normals[id[k]] = add(normals[id[k]], face);
  }
  for (Point3& n : normals) n = unit(n);
  return normals;
}

std::string checkMesh(const MeshView& mesh) {
  if (mesh.positions.size() % 3 != 0) return "the positions are not x y z triplets";
  const std::size_t n = mesh.positions.size() / 3;
  if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size()) {
    return "there are " + std::to_string(mesh.normals.size() / 3) + " normals for " +
           std::to_string(n) + " vertices";
  }
  if (!mesh.tint.empty() && mesh.tint.size() != n) {
    return "there are " + std::to_string(mesh.tint.size()) + " tint values for " +
           std::to_string(n) + " vertices";
  }
  if (mesh.indices.empty() ? n % 3 != 0 : mesh.indices.size() % 3 != 0) {
    return "the triangle list does not hold a multiple of three corners";
  }
  for (std::uint32_t index : mesh.indices) {
    if (index >= n) {
      return "triangle index " + std::to_string(index) + " is out of range (" + std::to_string(n) +
             " vertices)";
    }
  }
  for (float v : mesh.positions) {
    if (!std::isfinite(v)) return "a vertex position is not finite";
  }
  return {};
}

// The multisampled frame: per sample its depth and its colour (sRGB, packed).
struct Frame {
  int width = 0;
  int height = 0;
  std::vector<SampleOffset> pattern;
  std::vector<float> depth;
  std::vector<std::uint32_t> colour;
};

void rasterize(const MeshView& mesh, const Camera& camera, const RenderOptions& options,
               Frame& frame) {
  const std::size_t vertex_count = mesh.positions.size() / 3;
  const std::vector<Point3> normals = vertexNormals(mesh, vertex_count);
  std::vector<Point3> screen(vertex_count);
  for (std::size_t i = 0; i < vertex_count; ++i) {
    screen[i] = camera.project(vertex(mesh.positions, i));
  }
  const Lights lights = cameraLights(camera);
  const std::array<double, 3> base = {toLinear(options.base_colour[0]),
                                      toLinear(options.base_colour[1]),
                                      toLinear(options.base_colour[2])};
  const bool tinted = !mesh.tint.empty() && options.tint_full > 0;
  const std::size_t samples = frame.pattern.size();
  const std::size_t corners = mesh.indices.empty() ? vertex_count : mesh.indices.size();

  for (std::size_t t = 0; t + 2 < corners; t += 3) {
    std::size_t id[3];
    for (int k = 0; k < 3; ++k) id[k] = mesh.indices.empty() ? t + k : mesh.indices[t + k];
    Point3 v0 = screen[id[0]], v1 = screen[id[1]], v2 = screen[id[2]];
    double area = (v1[0] - v0[0]) * (v2[1] - v0[1]) - (v2[0] - v0[0]) * (v1[1] - v0[1]);
    // Both windings are drawn (two-sided); a consistent sign keeps the edge
    // tests simple.
    if (area < 0) {
      std::swap(v1, v2);
      std::swap(id[1], id[2]);
      area = -area;
    }
    if (!(area > 1e-12)) continue;
    const int x_lo = std::max(0, static_cast<int>(std::floor(std::min({v0[0], v1[0], v2[0]}))));
    const int x_hi =
        std::min(frame.width - 1, static_cast<int>(std::floor(std::max({v0[0], v1[0], v2[0]}))));
    const int y_lo = std::max(0, static_cast<int>(std::floor(std::min({v0[1], v1[1], v2[1]}))));
    const int y_hi =
        std::min(frame.height - 1, static_cast<int>(std::floor(std::max({v0[1], v1[1], v2[1]}))));
    if (x_lo > x_hi || y_lo > y_hi) continue;

    auto edge = [](const Point3& a, const Point3& b, double x, double y) {
      return (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
    };
    const double inv_area = 1 / area;
    for (int py = y_lo; py <= y_hi; ++py) {
      for (int px = x_lo; px <= x_hi; ++px) {
        const std::size_t first = (static_cast<std::size_t>(py) * frame.width + px) * samples;
        std::uint32_t covered = 0;  // bit s: sample s passed coverage and depth
        for (std::size_t s = 0; s < samples; ++s) {
          const double sx = px + 0.5 + frame.pattern[s].x;
          const double sy = py + 0.5 + frame.pattern[s].y;
          const double w0 = edge(v1, v2, sx, sy);
          const double w1 = edge(v2, v0, sx, sy);
          const double w2 = edge(v0, v1, sx, sy);
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const float z = static_cast<float>((w0 * v0[2] + w1 * v1[2] + w2 * v2[2]) * inv_area);
          if (z < frame.depth[first + s]) {
            frame.depth[first + s] = z;
            covered |= 1u << s;
          }
        }
        if (!covered) continue;
        // One shade per pixel and triangle, at the pixel centre; the weights
        // are clamped into the triangle so that a sliver never extrapolates.
        const double cx = px + 0.5, cy = py + 0.5;
        double b0 = std::max(0.0, edge(v1, v2, cx, cy));
        double b1 = std::max(0.0, edge(v2, v0, cx, cy));
        double b2 = std::max(0.0, edge(v0, v1, cx, cy));
        const double sum = b0 + b1 + b2;
        if (sum > 0) {
          b0 /= sum;
          b1 /= sum;
          b2 /= sum;
        } else {
          b0 = b1 = b2 = 1.0 / 3;
        }
        Point3 n = unit(add(add(scale(normals[id[0]], b0), scale(normals[id[1]], b1)),
                            scale(normals[id[2]], b2)));
        if (dot(n, lights.view) < 0) n = scale(n, -1);
        std::array<double, 3> albedo = base;
        if (tinted) {
          const double value =
              b0 * mesh.tint[id[0]] + b1 * mesh.tint[id[1]] + b2 * mesh.tint[id[2]];
          if (value > 0) {
            const std::array<double, 3> c =
                rampColour(options.base_colour, value / options.tint_full);
            albedo = {toLinear(c[0]), toLinear(c[1]), toLinear(c[2])};
          }
        }
        const std::array<double, 3> lit = shade(n, albedo, lights);
        const std::uint32_t packed =
            pack(encodeSrgb(lit[0]), encodeSrgb(lit[1]), encodeSrgb(lit[2]));
        for (std::size_t s = 0; s < samples; ++s) {
          if (covered & (1u << s)) frame.colour[first + s] = packed;
        }
      }
    }
  }
}

Image resolve(const Frame& frame) {
  Image image;
  image.width = frame.width;
  image.height = frame.height;
  image.rgba.assign(static_cast<std::size_t>(frame.width) * frame.height * 4, 0);
  const std::size_t samples = frame.pattern.size();
  const auto& to_linear = srgbToLinearTable();
  for (std::size_t pixel = 0; pixel < static_cast<std::size_t>(frame.width) * frame.height;
       ++pixel) {
    double sum[3] = {0, 0, 0};
    std::size_t covered = 0;
    for (std::size_t s = 0; s < samples; ++s) {
      const std::size_t i = pixel * samples + s;
      if (frame.depth[i] == std::numeric_limits<float>::infinity()) continue;
      const std::uint32_t c = frame.colour[i];
      sum[0] += to_linear[c & 0xFF];
      sum[1] += to_linear[(c >> 8) & 0xFF];
      sum[2] += to_linear[(c >> 16) & 0xFF];
      ++covered;
    }
    if (covered == 0) continue;
    std::uint8_t* out = &image.rgba[pixel * 4];
    for (int k = 0; k < 3; ++k) out[k] = encodeSrgb(sum[k] / covered);
    out[3] = static_cast<std::uint8_t>((covered * 255 + samples / 2) / samples);
  }
  return image;
}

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
    result.error = picture::cairoError(status);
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

}  // namespace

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

RenderResult renderMesh(const MeshView& mesh, const Camera& camera, const RenderOptions& options) {
  RenderResult result;
  if (camera.width < 1 || camera.height < 1 || camera.width > kMaxRenderSize ||
      camera.height > kMaxRenderSize) {
    result.error = "the picture size " + std::to_string(camera.width) + "x" +
                   std::to_string(camera.height) + " is outside 1.." +
                   std::to_string(kMaxRenderSize) + " pixels";
    return result;
  }
  std::optional<std::vector<SampleOffset>> pattern = samplePattern(options.samples);
  if (!pattern) {
    result.error = "cannot render with " + std::to_string(options.samples) +
                   " samples per pixel (1, 4, 8 or 16)";
    return result;
  }
  if (std::string fault = checkMesh(mesh); !fault.empty()) {
    result.error = "cannot render the mesh: " + fault;
    return result;
  }
  Frame frame;
  frame.width = camera.width;
  frame.height = camera.height;
  frame.pattern = std::move(*pattern);
  const std::size_t count =
      static_cast<std::size_t>(frame.width) * frame.height * frame.pattern.size();
  frame.depth.assign(count, std::numeric_limits<float>::infinity());
  frame.colour.assign(count, 0);
  rasterize(mesh, camera, options, frame);
  result.image = resolve(frame);
  return result;
}

std::array<float, 3> tintColour(const std::array<float, 3>& base, float fraction) {
  const std::array<double, 3> c = rampColour(base, fraction);
  return {static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2])};
}

PngResult encodePng(const Image& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgba.size() != static_cast<std::size_t>(image.width) * image.height * 4) {
    return {{}, "cannot encode an empty or malformed image"};
  }
  SurfacePtr surface = surfaceFromImage(image);
  if (const cairo_status_t status = cairo_surface_status(surface.get());
      status != CAIRO_STATUS_SUCCESS) {
    return {{}, picture::cairoError(status)};
  }
  return writePng(surface.get());
}

PngResult renderPicture(const MeshView& mesh, const PictureOptions& options) {
  if (std::string fault = checkSize(options.size); !fault.empty()) return {{}, fault};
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
  if (!render.ok()) return {{}, render.error};

  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, options.size, options.size),
                     cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    return {{}, picture::cairoError(cairo_surface_status(surface.get()))};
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
      return {{}, picture::cairoError(cairo_status(cr.get()))};
    }
  }
  return writePng(surface.get());
}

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
  if (std::string fault = checkSize(options.size); !fault.empty()) return {{}, fault};
  if (skinned.positions.size() != bulged.positions.size()) {
    return {{},
            "the skinned and the bulged meshes have different vertex counts (" +
                std::to_string(skinned.positions.size() / 3) + " and " +
                std::to_string(bulged.positions.size() / 3) + ")"};
  }
  if (!(options.unit_scale > 0) || !std::isfinite(options.unit_scale)) {
    return {{}, "the legend's unit scale must be a positive number"};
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
    return {{}, picture::cairoError(cairo_surface_status(surface.get()))};
  }
  CairoPtr cr(cairo_create(surface.get()), cairo_destroy);
  paintBackdrop(cr.get(), width, height);
  const char* labels[] = {"rest pose", "skinning only", "skinning + bulges"};
  for (int panel = 0; panel < 3; ++panel) {
    render_options.tint_full = panel == 2 ? largest : 0;
    RenderResult render = renderMesh(all[panel], camera, render_options);
    if (!render.ok()) return {{}, render.error};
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
  if (cairo_status(c) != CAIRO_STATUS_SUCCESS) return {{}, picture::cairoError(cairo_status(c))};
  cr.reset();
  return writePng(surface.get());
}

}  // namespace bulgekit
