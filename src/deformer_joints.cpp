// The binding's joint set-up: each bulged joint's bone, frame and driver,
// resolved against the skeleton and the catalogue (docs/deformer.md,
// "Binding"), or the diagnostic that keeps it out.
#include <Eigen/Dense>

#include "deformer_bind.h"

namespace bulgekit::detail {

namespace {

int findJoint(const Skeleton& skeleton, const std::string& name) {
  for (std::size_t i = 0; i < skeleton.joints.size(); ++i) {
    if (skeleton.joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int firstChild(const Skeleton& skeleton, int joint) {
  for (int child : skeleton.joints[static_cast<std::size_t>(joint)].children) {
    if (child >= 0 && static_cast<std::size_t>(child) < skeleton.joints.size()) return child;
  }
  return -1;
}

}  // namespace

JointPose bindPose(const RigJoint& joint) {
  const Eigen::Map<const Eigen::Matrix4d> inverse_bind(joint.inverse_bind.data());
  const Eigen::FullPivLU<Eigen::Matrix4d> lu(inverse_bind);
  JointPose pose;
  if (!lu.isInvertible()) return pose;
  const Eigen::Matrix4d bind = lu.inverse();
  if (!bind.allFinite()) return pose;
  pose.valid = true;
  for (int r = 0; r < 3; ++r) {
    pose.x_axis[r] = bind(r, 0);
    pose.z_axis[r] = bind(r, 2);
    pose.position[r] = bind(r, 3);
  }
  return pose;
}

std::variant<FieldSetup, Diagnostic> setupField(const Skeleton& skeleton,
                                                const std::vector<JointPose>& poses,
                                                const Catalogue& catalogue, int j) {
  const RigJoint& joint = skeleton.joints[static_cast<std::size_t>(j)];
  const BulgeAttributes& attributes = *joint.bulge;
  const std::int32_t code = attributes.code;
  const std::string name = quoted(joint.name);
  const Definition* definition = findDefinition(catalogue, code);
  if (definition == nullptr) {
    return error("joint " + name + " references bulge code " + std::to_string(code) +
                     ", which the catalogue lacks",
                 code);
  }
  const int child = firstChild(skeleton, j);
  if (child < 0) {
    return error("joint " + name + " has a bulge but no child joint, so its bone has no end", code,
                 definition->name);
  }
  const JointPose& at = poses[static_cast<std::size_t>(j)];
  const JointPose& end = poses[static_cast<std::size_t>(child)];
  if (!at.valid || !end.valid) {
    const std::string& which =
        at.valid ? skeleton.joints[static_cast<std::size_t>(child)].name : joint.name;
    return error("joint " + name + " cannot be bound: joint " + quoted(which) +
                     " has a singular inverse bind matrix",
                 code, definition->name);
  }
  int driver = child;
  if (!attributes.driver.empty()) {
    driver = findJoint(skeleton, attributes.driver);
    if (driver < 0) {
      return error("joint " + name + " names driver " + quoted(attributes.driver) +
                       ", which is not a joint of the skin",
                   code, definition->name);
    }
  }
  const Vec3 bone = sub(end.position, at.position);
  const double length = norm(bone);
  const double extent = std::max({1.0, norm(at.position), norm(end.position)});
  if (!(length > 1e-12 * extent)) {
    return error("joint " + name + " has a bone of zero length: its child " +
                     quoted(skeleton.joints[static_cast<std::size_t>(child)].name) +
                     " sits on it in the bind pose",
                 code, definition->name);
  }

  FieldSetup setup;
  BulgeField& field = setup.field;
  field.joint = j;
  field.child = child;
  field.driver = driver;
  field.code = code;
  field.factor = attributes.factor;
  field.angle = attributes.angle;
  field.mirror = attributes.mirror;
  field.length = length;
  field.origin = at.position;
  field.axis = scale(bone, 1 / length);
  // The reference is J's local +Z, or +X where +Z runs along the bone.
  for (const Vec3& candidate : {at.z_axis, at.x_axis}) {
    const Vec3 perpendicular = sub(candidate, scale(field.axis, dot(candidate, field.axis)));
    const double size = norm(perpendicular);
    if (size > 1e-6 * norm(candidate)) {
      field.reference = scale(perpendicular, 1 / size);
      break;
    }
  }
  field.binormal = cross(field.axis, field.reference);

  const RigJoint& driver_joint = skeleton.joints[static_cast<std::size_t>(driver)];
  if (driver_joint.parent >= 0 &&
      static_cast<std::size_t>(driver_joint.parent) < skeleton.joints.size()) {
    field.driver_parent = driver_joint.parent;
  }
  const int driver_child = firstChild(skeleton, driver);
  if (driver_child >= 0 && poses[static_cast<std::size_t>(driver)].valid &&
      poses[static_cast<std::size_t>(driver_child)].valid) {
    const Vec3 driver_bone = sub(poses[static_cast<std::size_t>(driver_child)].position,
                                 poses[static_cast<std::size_t>(driver)].position);
    const double driver_length = norm(driver_bone);
    if (driver_length > 1e-12 * extent) {
      field.driver_has_child = true;
      field.driver_axis = scale(driver_bone, 1 / driver_length);
    }
  }
  setup.definition = compileDefinition(*definition);
  return setup;
}

}  // namespace bulgekit::detail
