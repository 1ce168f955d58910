// bulgekit/profile.h: the shape of a bulge, as numbers (docs/deformer.md).
//
// A section's keypoints `p x y` become two curves of p: along(p), the offset
// along the bone (the interpolated x - p), and out(p), the offset away from it
// (the interpolated y). Both are monotone cubics (Fritsch–Carlson): they pass
// through every keypoint, never overshoot between two of them, and hold their
// end values outside the first and last keypoint. Around the bone, the profiles
// of the two sections either side of an angle are blended by smoothstep.
//
// Everything here is pure math on catalogue values: no I/O, no allocation when
// sampling. The deformer samples a CompiledDefinition once per vertex at bind
// time; the Section editor and the plots draw single sections with it.
#pragma once

#include <span>
#include <vector>

#include "bulgekit/catalogue.h"

namespace bulgekit {

// A monotone piecewise cubic Hermite curve through (x[i], y[i]).
//
// x does not decrease. Where two knots share an x the curve steps there: it
// takes the value of the later knot from that x on (it is continuous from the
// right). Each run of strictly increasing knots is one Fritsch–Carlson spline;
// a run of two knots is a straight line. Below x.front() the curve is
// y.front(), from x.back() on it is y.back(); with no knots it is 0.
struct MonotoneCubic {
  std::vector<double> x;
  std::vector<double> y;
  std::vector<double> slope;  // dy/dx at each knot, already limited so that no piece overshoots
};

// Builds the curve. `x` and `y` have the same length (extra values of the
// longer one are ignored) and `x` does not decrease; an x that does decrease is
// treated as equal to the one before it (a step), so the result is always valid.
[[nodiscard]] MonotoneCubic makeMonotoneCubic(std::span<const double> x, std::span<const double> y);

// The curve's value at `at`. Between two knots it lies between their values
// (never overshoots), so a monotone set of knots gives a monotone curve.
[[nodiscard]] double evaluateCubic(const MonotoneCubic& curve, double at);

// What a bulge asks of one point: offsets in units of the bone length.
struct ShapeSample {
  double along = 0;  // along the bone, toward the child joint
  double out = 0;    // away from the bone
  bool operator==(const ShapeSample&) const = default;
};

// The curves between keypoints k and k + 1 of a section, as cubics in
// t = (p − p[k]) · inverse_width (t in [0, 1)), with the interval they keep to.
struct SectionPiece {
  double inverse_width = 0;  // 0 for a step (equal p), which is never evaluated
  double along[4] = {};      // along = along[0] + t·(along[1] + t·(along[2] + t·along[3]))
  double out[4] = {};
  double along_low = 0, along_high = 0;
  double out_low = 0, out_high = 0;
};

// One section, ready to sample: both curves share the keypoints' p.
struct SectionProfile {
  double angle = 0;  // degrees in [0, 360); a section at 360 is stored at 0
  std::vector<double> p;
  std::vector<double> along;         // x - p at each keypoint
  std::vector<double> along_slope;   // d(along)/dp at each keypoint
  std::vector<double> out;           // y at each keypoint
  std::vector<double> out_slope;     // d(out)/dp at each keypoint
  std::vector<SectionPiece> pieces;  // one fewer than keypoints: derived from the above
};

// Compiles one section. Tolerates sections the catalogue rules reject: no
// keypoints gives a profile of zeros, one keypoint a constant, a p that
// decreases is treated as a step.
[[nodiscard]] SectionProfile compileSection(const Section& section);

// along(p) and out(p) of one section, as the editor draws them.
[[nodiscard]] double sectionAlong(const SectionProfile& section, double p);
[[nodiscard]] double sectionOut(const SectionProfile& section, double p);
[[nodiscard]] ShapeSample sampleSection(const SectionProfile& section, double p);
// The same, straight from a catalogue section (compiles it on each call).
[[nodiscard]] ShapeSample sampleSection(const Section& section, double p);

// A definition ready to be sampled many times: its sections compiled and
// sorted by angle. Sampling it allocates nothing.
struct CompiledDefinition {
  std::int32_t code = 0;
  std::vector<SectionProfile> sections;  // ascending angle, each in [0, 360)
};

[[nodiscard]] CompiledDefinition compileDefinition(const Definition& definition);

// The bulge at `p` along the bone and `theta_degrees` around it. Any finite
// angle is accepted and taken modulo 360. Between the two neighbouring
// sections (wrapping through 360) the profiles are blended with
// s = t²(3 − 2t), t the fraction of the angular gap covered; at a section's
// own angle its profile is returned exactly. A single section is the same all
// round; a definition without sections is zero everywhere.
[[nodiscard]] ShapeSample sampleDefinition(const CompiledDefinition& definition, double p,
                                           double theta_degrees);
// The same, straight from a catalogue definition (compiles it on each call).
[[nodiscard]] ShapeSample sampleDefinition(const Definition& definition, double p,
                                           double theta_degrees);

// The angle at which a mirrored joint reads its sections: 360 − θ, in [0, 360)
// (so 0 stays 0). `theta_degrees` is taken modulo 360 first.
[[nodiscard]] double mirrorAngle(double theta_degrees);

// `theta_degrees` taken modulo 360, in [0, 360).
[[nodiscard]] double wrapAngle(double theta_degrees);

}  // namespace bulgekit
