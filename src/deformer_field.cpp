// A bulge's field at one vertex: the displacement at A = 1 (docs/deformer.md,
// "Around the bone").
#include "deformer_bind.h"

namespace bulgekit::detail {

namespace {

// Vertices this close to the bone's axis (relative to its length) are on it:
// floats place them no closer, and their outward direction is undefined.
constexpr double kOnAxis = 1e-6;

}  // namespace

FieldValue evaluateField(const FieldSetup& setup, const Vec3& vertex, double w) {
  const BulgeField& f = setup.field;
  const Vec3 e = sub(vertex, f.origin);
  const double along_bone = dot(e, f.axis);
  const double p = along_bone / f.length;
  const Vec3 d = sub(e, scale(f.axis, along_bone));
  const double rho = norm(d);
  const bool on_axis = rho <= kOnAxis * f.length;
  double theta = 0;
  // θ only matters between sections; a single section skips the atan2.
  if (setup.definition.sections.size() > 1 && !on_axis) {
    theta = std::atan2(dot(d, f.binormal), dot(d, f.reference)) * kDegrees;
    if (theta < 0) theta += 360;
    if (theta >= 360) theta = 0;
    if (f.mirror) theta = mirrorAngle(theta);
  }
  const ShapeSample shape = sampleDefinition(setup.definition, p, theta);
  const double gain = w * f.length;
  FieldValue value;
  value.rho = rho;
  value.delta = scale(f.axis, gain * shape.along);
  if (!on_axis) {
    value.outward = gain * shape.out;
    value.delta = add(value.delta, scale(d, value.outward / rho));
  }
  return value;
}

}  // namespace bulgekit::detail
