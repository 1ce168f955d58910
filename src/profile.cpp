#include "bulgekit/profile.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace bulgekit {
namespace {

// Fritsch–Carlson tangents for the knots [first, last] of one run of strictly
// increasing x (last > first).
void fritschCarlson(std::span<const double> x, std::span<const double> y, std::span<double> m,
                    std::size_t first, std::size_t last) {
  auto secant = [&](std::size_t k) { return (y[k + 1] - y[k]) / (x[k + 1] - x[k]); };
  m[first] = secant(first);
  m[last] = secant(last - 1);
  for (std::size_t k = first + 1; k < last; ++k) {
    const double before = secant(k - 1);
    const double after = secant(k);
    // A knot where the data turns is an extremum: a flat tangent keeps it one.
    m[k] = before * after > 0 ? (before + after) / 2 : 0.0;
  }
  for (std::size_t k = first; k < last; ++k) {
    const double delta = secant(k);
    if (delta == 0) {
      m[k] = 0;
      m[k + 1] = 0;
      continue;
    }
    const double alpha = m[k] / delta;
    const double beta = m[k + 1] / delta;
    const double radius2 = alpha * alpha + beta * beta;
    // Inside the circle of radius 3 the Hermite piece is monotone; shrinking a
    // tangent never breaks a piece already fixed, so one pass suffices.
    if (radius2 > 9) {
      const double tau = 3 / std::sqrt(radius2);
      m[k] = tau * alpha * delta;
      m[k + 1] = tau * beta * delta;
    }
  }
}

// Tangents for knots that may contain steps (equal x): each run of strictly
// increasing x is its own spline; a lone knot between two steps is never
// evaluated inside a piece, so its tangent does not matter.
void monotoneSlopes(std::span<const double> x, std::span<const double> y, std::span<double> m) {
  const std::size_t n = x.size();
  std::fill(m.begin(), m.end(), 0.0);
  std::size_t first = 0;
  for (std::size_t k = 1; k <= n; ++k) {
    if (k == n || !(x[k] > x[k - 1])) {
      if (k - 1 > first) fritschCarlson(x, y, m, first, k - 1);
      first = k;
    }
  }
}

// Index of the last knot with x <= at, or -1 when at lies before every knot.
// Sections hold a handful of keypoints, so a linear scan beats a binary search.
std::ptrdiff_t findKnot(const std::vector<double>& x, double at) {
  std::ptrdiff_t k = -1;
  const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(x.size());
  if (n > 16) {
    return (std::upper_bound(x.begin(), x.end(), at) - x.begin()) - 1;
  }
  while (k + 1 < n && x[static_cast<std::size_t>(k + 1)] <= at) ++k;
  return k;
}

double hermite(double x0, double x1, double y0, double y1, double m0, double m1, double at) {
  const double h = x1 - x0;
  const double t = (at - x0) / h;
  const double u = 1 - t;
  const double value =
      (1 + 2 * t) * u * u * y0 + t * u * u * h * m0 + t * t * (3 - 2 * t) * y1 - t * t * u * h * m1;
  // Exact arithmetic keeps the piece within its end values; the clamp keeps
  // rounding from stepping one ulp outside them.
  return std::clamp(value, std::min(y0, y1), std::max(y0, y1));
}

double evaluateKnots(const std::vector<double>& x, const std::vector<double>& y,
                     const std::vector<double>& m, std::ptrdiff_t k, double at) {
  if (x.empty()) return 0;
  if (k < 0) return y.front();
  const auto i = static_cast<std::size_t>(k);
  if (i + 1 >= x.size()) return y.back();
  return hermite(x[i], x[i + 1], y[i], y[i + 1], m[i], m[i + 1], at);
}

// The Hermite piece from (0, y0) to (1, y1) with slopes h·m0 and h·m1, in
// the power basis, so that evaluating it is three multiply-adds.
void powerBasis(double y0, double y1, double m0, double m1, double h, double* c) {
  c[0] = y0;
  c[1] = h * m0;
  c[2] = 3 * (y1 - y0) - h * (2 * m0 + m1);
  c[3] = 2 * (y0 - y1) + h * (m0 + m1);
}

double evaluatePiece(const double* c, double t, double low, double high) {
  return std::clamp(c[0] + t * (c[1] + t * (c[2] + t * c[3])), low, high);
}

// Along and out of a section at p, with k = findKnot(section.p, p).
ShapeSample evaluateSection(const SectionProfile& section, std::ptrdiff_t k, double p) {
  if (section.p.empty()) return {};
  if (k < 0) return {section.along.front(), section.out.front()};
  const auto i = static_cast<std::size_t>(k);
  if (i + 1 >= section.p.size()) return {section.along.back(), section.out.back()};
  const SectionPiece& piece = section.pieces[i];
  const double t = (p - section.p[i]) * piece.inverse_width;
  return {evaluatePiece(piece.along, t, piece.along_low, piece.along_high),
          evaluatePiece(piece.out, t, piece.out_low, piece.out_high)};
}

ShapeSample blend(const ShapeSample& a, const ShapeSample& b, double s) {
  return {a.along + s * (b.along - a.along), a.out + s * (b.out - a.out)};
}

}  // namespace

MonotoneCubic makeMonotoneCubic(std::span<const double> x, std::span<const double> y) {
  const std::size_t n = std::min(x.size(), y.size());
  MonotoneCubic curve;
  curve.x.assign(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(n));
  curve.y.assign(y.begin(), y.begin() + static_cast<std::ptrdiff_t>(n));
  for (std::size_t k = 1; k < n; ++k) curve.x[k] = std::max(curve.x[k], curve.x[k - 1]);
  curve.slope.resize(n);
  monotoneSlopes(curve.x, curve.y, curve.slope);
  return curve;
}

double evaluateCubic(const MonotoneCubic& curve, double at) {
  return evaluateKnots(curve.x, curve.y, curve.slope, findKnot(curve.x, at), at);
}

SectionProfile compileSection(const Section& section) {
  SectionProfile profile;
  profile.angle = wrapAngle(section.angle);
  const std::size_t n = section.keypoints.size();
  profile.p.resize(n);
  profile.along.resize(n);
  profile.out.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Keypoint& keypoint = section.keypoints[k];
    profile.p[k] = k > 0 ? std::max(keypoint.p, profile.p[k - 1]) : keypoint.p;
    profile.along[k] = keypoint.x - keypoint.p;
    profile.out[k] = keypoint.y;
  }
  profile.along_slope.resize(n);
  profile.out_slope.resize(n);
  monotoneSlopes(profile.p, profile.along, profile.along_slope);
  monotoneSlopes(profile.p, profile.out, profile.out_slope);
  profile.pieces.resize(n > 0 ? n - 1 : 0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    SectionPiece& piece = profile.pieces[k];
    const double h = profile.p[k + 1] - profile.p[k];
    if (!(h > 0)) continue;
    piece.inverse_width = 1 / h;
    powerBasis(profile.along[k], profile.along[k + 1], profile.along_slope[k],
               profile.along_slope[k + 1], h, piece.along);
    powerBasis(profile.out[k], profile.out[k + 1], profile.out_slope[k], profile.out_slope[k + 1],
               h, piece.out);
    piece.along_low = std::min(profile.along[k], profile.along[k + 1]);
    piece.along_high = std::max(profile.along[k], profile.along[k + 1]);
    piece.out_low = std::min(profile.out[k], profile.out[k + 1]);
    piece.out_high = std::max(profile.out[k], profile.out[k + 1]);
  }
  return profile;
}

double sectionAlong(const SectionProfile& section, double p) {
  return evaluateSection(section, findKnot(section.p, p), p).along;
}

double sectionOut(const SectionProfile& section, double p) {
  return evaluateSection(section, findKnot(section.p, p), p).out;
}

ShapeSample sampleSection(const SectionProfile& section, double p) {
  return evaluateSection(section, findKnot(section.p, p), p);
}

ShapeSample sampleSection(const Section& section, double p) {
  return sampleSection(compileSection(section), p);
}

CompiledDefinition compileDefinition(const Definition& definition) {
  CompiledDefinition compiled;
  compiled.code = definition.code;
  compiled.sections.reserve(definition.sections.size());
  for (const Section& section : definition.sections) {
    compiled.sections.push_back(compileSection(section));
  }
  std::stable_sort(
      compiled.sections.begin(), compiled.sections.end(),
      [](const SectionProfile& a, const SectionProfile& b) { return a.angle < b.angle; });
  return compiled;
}

ShapeSample sampleDefinition(const CompiledDefinition& definition, double p, double theta_degrees) {
  const std::vector<SectionProfile>& sections = definition.sections;
  if (sections.empty()) return {};
  if (sections.size() == 1) return sampleSection(sections.front(), p);
  const double theta = wrapAngle(theta_degrees);
  // `low` is the last section at or before theta, wrapping to the last one
  // when theta lies before the first; `high` is the one after it.
  std::size_t low = sections.size() - 1;
  for (std::size_t i = 0; i < sections.size() && sections[i].angle <= theta; ++i) low = i;
  const std::size_t high = low + 1 == sections.size() ? 0 : low + 1;
  double gap = sections[high].angle - sections[low].angle;
  if (gap <= 0) gap += 360;
  double offset = theta - sections[low].angle;
  if (offset < 0) offset += 360;
  const double t = std::clamp(offset / gap, 0.0, 1.0);
  const double s = t * t * (3 - 2 * t);
  const ShapeSample a = sampleSection(sections[low], p);
  if (s == 0) return a;
  return blend(a, sampleSection(sections[high], p), s);
}

ShapeSample sampleDefinition(const Definition& definition, double p, double theta_degrees) {
  return sampleDefinition(compileDefinition(definition), p, theta_degrees);
}

double wrapAngle(double theta_degrees) {
  if (theta_degrees >= 0 && theta_degrees < 360) return theta_degrees;
  double wrapped = std::fmod(theta_degrees, 360.0);
  if (wrapped < 0) wrapped += 360;
  // fmod of a tiny negative number plus 360 rounds to 360 itself.
  return wrapped >= 360 ? 0.0 : wrapped;
}

double mirrorAngle(double theta_degrees) {
  const double mirrored = 360 - wrapAngle(theta_degrees);
  // 360 - 0 is 360, and 360 - (a tiny angle) rounds to it: both mean 0.
  return mirrored >= 360 ? 0.0 : mirrored;
}

}  // namespace bulgekit
