// The library's one vector and matrix toolbox (internal): 3-vectors and
// column-major 4x4 matrices in double, as bulgekit/rig.h spells them (Vec3 of
// bulgekit/deformer.h and Point3 of bulgekit/render.h are the same type).
// The deformer, the renderer, the preview, the scene's animation and the
// tests all use these, so that each rule is written once.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "bulgekit/rig.h"

namespace bulgekit {

using Vec3 = std::array<double, 3>;

inline Vec3 add(const Vec3& a, const Vec3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
inline Vec3 sub(const Vec3& a, const Vec3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline Vec3 scale(const Vec3& a, double s) {
  return {a[0] * s, a[1] * s, a[2] * s};
}
inline double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) {
  return std::sqrt(dot(a, a));
}
// `v` scaled to length 1; the zero vector stays zero.
inline Vec3 unit(const Vec3& v) {
  const double size = norm(v);
  return size > 0 ? scale(v, 1 / size) : Vec3{};
}

// a · b.
[[nodiscard]] Mat4 multiply(const Mat4& a, const Mat4& b);
// The inverse by cofactors; the identity for a singular (or non-finite)
// matrix, which keeps the numbers finite.
[[nodiscard]] Mat4 inverse(const Mat4& m);
// T · R · S from a translation, a unit quaternion (x y z w) and a scale.
[[nodiscard]] Mat4 composeTrs(const std::array<double, 3>& t, const std::array<double, 4>& q,
                              const std::array<double, 3>& s);
// The matrix with columns x, y, z (the linear part) and translation t.
[[nodiscard]] Mat4 fromColumns(const Vec3& x, const Vec3& y, const Vec3& z, const Vec3& t);
// m · (p, 1).
[[nodiscard]] Vec3 transformPoint(const Mat4& m, const Vec3& p);
// T(centre) · R(axis, radians) · T(−centre): a rotation about a point
// (Rodrigues); `axis` must be of length 1.
[[nodiscard]] Mat4 rotationAbout(const Vec3& centre, const Vec3& axis, double radians);

}  // namespace bulgekit
