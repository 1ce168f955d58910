// Each bulged joint's bend and the amount A it gives, once per pose
// (docs/deformer.md, "The amount").
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "bulgekit/deformer.h"
#include "deformer_bind.h"

namespace bulgekit {

using detail::kDegrees;

double bulgeAmount(double bend_degrees, double factor, double angle_degrees) {
  if (angle_degrees == 0) return factor;
  return factor * std::clamp(bend_degrees / angle_degrees, 0.0, 1.0);
}

double bendAngle(const BulgeField& field, const Pose& pose) {
  const auto have = [&](int joint) {
    return joint >= 0 && static_cast<std::size_t>(joint) < pose.skinning.size();
  };
  if (!have(field.driver) || (field.driver_parent >= 0 && !have(field.driver_parent))) return 0;
  auto linear = [&](int joint) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    if (joint < 0) return m;
    const Mat4& s = pose.skinning[static_cast<std::size_t>(joint)];
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) m(r, c) = s[static_cast<std::size_t>(c * 4 + r)];
    }
    return m;
  };
  const Eigen::Matrix3d parent = linear(field.driver_parent);
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(parent);
  if (!lu.isInvertible()) return 0;
  const Eigen::Matrix3d q = lu.inverse() * linear(field.driver);
  if (!q.allFinite()) return 0;
  if (field.driver_has_child) {
    const Eigen::Vector3d a(field.driver_axis[0], field.driver_axis[1], field.driver_axis[2]);
    const Eigen::Vector3d swung = q * a;
    // atan2 of |a × b| and a · b stays accurate near 0 and 180, where acos does not.
    return std::atan2(a.cross(swung).norm(), a.dot(swung)) * kDegrees;
  }
  // The nearest rotation to Q (its polar factor), then its angle.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(q, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
  const Eigen::Matrix3d rotation = u * v.transpose();
  const double sine2 =
      Eigen::Vector3d(rotation(2, 1) - rotation(1, 2), rotation(0, 2) - rotation(2, 0),
                      rotation(1, 0) - rotation(0, 1))
          .norm();
  return std::atan2(sine2, rotation.trace() - 1) * kDegrees;
}

std::vector<BulgeAmount> computeAmounts(const BoundMesh& bound, const Pose& pose) {
  std::vector<BulgeAmount> amounts;
  amounts.reserve(bound.fields.size());
  for (const BulgeField& field : bound.fields) {
    const double bend = bendAngle(field, pose);
    amounts.push_back({bend, bulgeAmount(bend, field.factor, field.angle)});
  }
  return amounts;
}

bool computeAmounts(const BoundMesh& bound, const Pose& pose, std::span<float> amounts) {
  if (amounts.size() != bound.fields.size()) return false;
  for (std::size_t f = 0; f < amounts.size(); ++f) {
    const BulgeField& field = bound.fields[f];
    amounts[f] = static_cast<float>(bulgeAmount(bendAngle(field, pose), field.factor, field.angle));
  }
  return true;
}

}  // namespace bulgekit
