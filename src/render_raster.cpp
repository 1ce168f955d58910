// The rasterizer behind renderMesh: sRGB colour, sample patterns, the
// camera-fixed lights, per-sample depth and colour, the resolve to pixels.
#include "bulgekit/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "linear_algebra.h"
#include "status.h"

namespace bulgekit {
namespace {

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

}  // namespace

RenderResult renderMesh(const MeshView& mesh, const Camera& camera, const RenderOptions& options) {
  RenderResult result;
  const auto fail = [&result](std::string message) {
    result.diagnostics.push_back(errorDiagnostic(std::move(message)));
    return result;
  };
  if (camera.width < 1 || camera.height < 1 || camera.width > kMaxRenderSize ||
      camera.height > kMaxRenderSize) {
    return fail("the picture size " + std::to_string(camera.width) + "x" +
                std::to_string(camera.height) + " is outside 1.." + std::to_string(kMaxRenderSize) +
                " pixels");
  }
  std::optional<std::vector<SampleOffset>> pattern = samplePattern(options.samples);
  if (!pattern) {
    return fail("cannot render with " + std::to_string(options.samples) +
                " samples per pixel (1, 4, 8 or 16)");
  }
  if (std::string fault = checkMesh(mesh); !fault.empty()) {
    return fail("cannot render the mesh: " + fault);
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

}  // namespace bulgekit
