// The vector and matrix toolbox (src/linear_algebra.h) against values worked
// out by hand.
#include "../src/linear_algebra.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace bulgekit {
namespace {

void expectNear(const Vec3& actual, const Vec3& expected, double tolerance = 1e-12) {
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(actual[c], expected[c], tolerance) << "component " << c;
}

void expectNear(const Mat4& actual, const Mat4& expected, double tolerance = 1e-12) {
  for (int e = 0; e < 16; ++e) EXPECT_NEAR(actual[e], expected[e], tolerance) << "element " << e;
}

TEST(LinearAlgebra, VectorArithmetic) {
  const Vec3 a = {1, 2, 3};
  const Vec3 b = {-4, 0.5, 2};
  expectNear(add(a, b), {-3, 2.5, 5});
  expectNear(sub(a, b), {5, 1.5, 1});
  expectNear(scale(a, -2), {-2, -4, -6});
  EXPECT_DOUBLE_EQ(dot(a, b), -4 + 1 + 6);
  // x × y = z, and a × b by the determinant rule.
  expectNear(cross({1, 0, 0}, {0, 1, 0}), {0, 0, 1});
  expectNear(cross(a, b), {2 * 2 - 3 * 0.5, 3 * -4 - 1 * 2, 1 * 0.5 - 2 * -4});
  EXPECT_DOUBLE_EQ(norm({3, 4, 12}), 13);
  expectNear(unit({0, 3, 4}), {0, 0.6, 0.8});
  expectNear(unit({0, 0, 0}), {0, 0, 0});
}

TEST(LinearAlgebra, MatrixProductIsColumnMajor) {
  // A translation by (1, 2, 3) after a scale by 2: the scale applies first.
  const Mat4 scale2 = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1};
  const Mat4 move = fromColumns({1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 2, 3});
  expectNear(transformPoint(multiply(move, scale2), {1, 1, 1}), {3, 4, 5});
  expectNear(transformPoint(multiply(scale2, move), {1, 1, 1}), {4, 6, 8});
}

TEST(LinearAlgebra, InverseUndoesAnAffineMatrixAndIsIdentityWhenSingular) {
  const Mat4 m = composeTrs({1, -2, 0.5}, {0, std::sin(0.4), 0, std::cos(0.4)}, {2, 3, 0.5});
  expectNear(multiply(m, inverse(m)), kIdentity, 1e-12);
  expectNear(multiply(inverse(m), m), kIdentity, 1e-12);
  const Mat4 flat = {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // y scaled to 0
  expectNear(inverse(flat), kIdentity);
}

TEST(LinearAlgebra, ComposeTrsAppliesScaleThenRotationThenTranslation) {
  // 90° about z (q = (0, 0, sin 45°, cos 45°)): x goes to y.
  const double h = std::sqrt(0.5);
  const Mat4 m = composeTrs({10, 0, 0}, {0, 0, h, h}, {2, 1, 1});
  expectNear(transformPoint(m, {1, 0, 0}), {10, 2, 0}, 1e-12);
  expectNear(transformPoint(m, {0, 1, 0}), {9, 0, 0}, 1e-12);
}

TEST(LinearAlgebra, RotationAboutAPointKeepsItAndTurnsTheRest) {
  const Vec3 centre = {1, 1, 0};
  const Mat4 m = rotationAbout(centre, {0, 0, 1}, std::numbers::pi / 2);
  expectNear(transformPoint(m, centre), centre);
  // (2, 1, 0) is one unit along +x from the centre; a quarter turn about +z
  // takes it one unit along +y.
  expectNear(transformPoint(m, {2, 1, 0}), {1, 2, 0});
  expectNear(transformPoint(m, {1, 1, 5}), {1, 1, 5});
}

}  // namespace
}  // namespace bulgekit
