// The shape math of docs/deformer.md: monotone cubics in p, smoothstep around the bone.
#include "bulgekit/profile.h"

#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace bulgekit {
namespace {

Section sectionOf(int angle, std::vector<Keypoint> keypoints) {
  return {angle, std::move(keypoints)};
}

// The default catalogue's "Generic" (docs/catalogue.md, "5 Generic").
Definition generic() {
  return {"Generic",
          5,
          {sectionOf(0, {{0, 0, 0.008335}, {0.5, 0.5, 0.25}, {1, 1, 0}}),
           sectionOf(180, {{0, 0, 0}, {1, 1, 0}})}};
}

TEST(MonotoneCubic, PassesThroughEveryKnotAndHoldsTheEnds) {
  const std::vector<double> x = {0.1, 0.3, 0.35, 0.8, 0.9};
  const std::vector<double> y = {1.0, -2.0, 0.5, 0.5, 4.0};
  const MonotoneCubic curve = makeMonotoneCubic(x, y);
  for (std::size_t k = 0; k < x.size(); ++k) EXPECT_EQ(evaluateCubic(curve, x[k]), y[k]);
  EXPECT_EQ(evaluateCubic(curve, -5), 1.0);
  EXPECT_EQ(evaluateCubic(curve, 0.0), 1.0);
  EXPECT_EQ(evaluateCubic(curve, 0.95), 4.0);
  EXPECT_EQ(evaluateCubic(curve, 7), 4.0);
  // Flat between equal values, and flat tangents at the turning knots.
  EXPECT_EQ(evaluateCubic(curve, 0.6), 0.5);
  EXPECT_EQ(curve.slope[1], 0.0);
}

TEST(MonotoneCubic, TwoKnotsAreAStraightLine) {
  const std::vector<double> x = {0.2, 0.7};
  const std::vector<double> y = {1.0, 3.0};
  const MonotoneCubic curve = makeMonotoneCubic(x, y);
  for (double at : {0.2, 0.3, 0.45, 0.6, 0.7}) {
    EXPECT_NEAR(evaluateCubic(curve, at), 1.0 + 4.0 * (at - 0.2), 1e-14);
  }
}

TEST(MonotoneCubic, EqualXIsAStep) {
  const std::vector<double> x = {0, 0.5, 0.5, 1};
  const std::vector<double> y = {0, 1, 3, 4};
  const MonotoneCubic curve = makeMonotoneCubic(x, y);
  // Each side of the step is its own two-knot run: straight lines.
  EXPECT_NEAR(evaluateCubic(curve, 0.25), 0.5, 1e-14);
  EXPECT_NEAR(evaluateCubic(curve, 0.4999999), 1.0, 1e-6);
  EXPECT_EQ(evaluateCubic(curve, 0.5), 3.0);  // continuous from the right
  EXPECT_NEAR(evaluateCubic(curve, 0.75), 3.5, 1e-14);
  // A step at the very start: below it the first value, from it the second.
  const std::vector<double> x2 = {0, 0, 1};
  const std::vector<double> y2 = {5, 1, 2};
  const MonotoneCubic start = makeMonotoneCubic(x2, y2);
  EXPECT_EQ(evaluateCubic(start, -0.1), 5.0);
  EXPECT_EQ(evaluateCubic(start, 0.0), 1.0);
  EXPECT_NEAR(evaluateCubic(start, 0.5), 1.5, 1e-14);
}

TEST(MonotoneCubic, EmptyAndSingleKnot) {
  EXPECT_EQ(evaluateCubic(makeMonotoneCubic({}, {}), 0.5), 0.0);
  const std::vector<double> x = {0.5};
  const std::vector<double> y = {2.0};
  const MonotoneCubic one = makeMonotoneCubic(x, y);
  EXPECT_EQ(evaluateCubic(one, 0.0), 2.0);
  EXPECT_EQ(evaluateCubic(one, 1.0), 2.0);
}

// Knots with non-decreasing x in [0, 1] (repeats allowed) and any y.
rc::Gen<std::pair<std::vector<double>, std::vector<double>>> knots() {
  return rc::gen::mapcat(rc::gen::inRange<std::size_t>(2, 12), [](std::size_t n) {
    return rc::gen::map(
        rc::gen::pair(rc::gen::container<std::vector<int>>(n, rc::gen::inRange(0, 1001)),
                      rc::gen::container<std::vector<int>>(n, rc::gen::inRange(-1000, 1001))),
        [](const std::pair<std::vector<int>, std::vector<int>>& raw) {
          std::vector<double> x;
          std::vector<double> y;
          for (int v : raw.first) x.push_back(v / 1000.0);
          std::sort(x.begin(), x.end());
          for (int v : raw.second) y.push_back(v / 100.0);
          return std::pair{x, y};
        });
  });
}

RC_GTEST_PROP(MonotoneCubic, NeverOvershootsBetweenTwoKnots, ()) {
  const auto [x, y] = *knots();
  const MonotoneCubic curve = makeMonotoneCubic(x, y);
  const int fraction = *rc::gen::inRange(0, 1001);
  for (std::size_t k = 0; k + 1 < x.size(); ++k) {
    if (!(x[k + 1] > x[k])) continue;
    const double at = x[k] + (x[k + 1] - x[k]) * fraction / 1000.0;
    const double value = evaluateCubic(curve, at);
    if (at >= x[k + 1]) continue;  // already the next piece
    RC_ASSERT(value >= std::min(y[k], y[k + 1]));
    RC_ASSERT(value <= std::max(y[k], y[k + 1]));
  }
  for (std::size_t k = 0; k < x.size(); ++k) {
    // At a knot: its own value, or the last of a run of equal x.
    std::size_t last = k;
    while (last + 1 < x.size() && x[last + 1] == x[k]) ++last;
    RC_ASSERT(evaluateCubic(curve, x[k]) == y[last]);
  }
}

RC_GTEST_PROP(MonotoneCubic, MonotoneKnotsGiveAMonotoneCurve, ()) {
  auto [x, y] = *knots();
  std::sort(y.begin(), y.end());
  const MonotoneCubic curve = makeMonotoneCubic(x, y);
  double previous = evaluateCubic(curve, -0.01);
  for (int i = 0; i <= 1000; ++i) {
    const double value = evaluateCubic(curve, i / 1000.0);
    RC_ASSERT(value >= previous);
    previous = value;
  }
}

RC_GTEST_PROP(Profile, SectionCurvesNeverOvershoot, ()) {
  const auto [p, y] = *knots();
  const auto x = *rc::gen::container<std::vector<int>>(p.size(), rc::gen::inRange(-1000, 2001));
  Section section{0, {}};
  for (std::size_t k = 0; k < p.size(); ++k)
    section.keypoints.push_back({p[k], x[k] / 1000.0, y[k]});
  const SectionProfile profile = compileSection(section);
  const int fraction = *rc::gen::inRange(0, 1000);
  for (std::size_t k = 0; k + 1 < p.size(); ++k) {
    if (!(p[k + 1] > p[k])) continue;
    const double at = p[k] + (p[k + 1] - p[k]) * fraction / 1000.0;
    if (at >= p[k + 1]) continue;
    const ShapeSample s = sampleSection(profile, at);
    const double along0 = section.keypoints[k].x - p[k];
    const double along1 = section.keypoints[k + 1].x - p[k + 1];
    RC_ASSERT(s.out >= std::min(y[k], y[k + 1]));
    RC_ASSERT(s.out <= std::max(y[k], y[k + 1]));
    RC_ASSERT(s.along >= std::min(along0, along1));
    RC_ASSERT(s.along <= std::max(along0, along1));
    // The same curve as the general monotone cubic, up to rounding.
    const MonotoneCubic out = makeMonotoneCubic(p, y);
    RC_ASSERT(std::abs(s.out - evaluateCubic(out, at)) <= 1e-12 * (1 + std::abs(s.out)));
  }
}

TEST(Profile, SectionGivesAlongAsXMinusPAndOutAsY) {
  const SectionProfile profile =
      compileSection(sectionOf(360, {{0, 0.1, 0.0}, {0.3, 0.5, 0.2}, {1, 0.9, 0.05}}));
  EXPECT_EQ(profile.angle, 0.0);
  EXPECT_NEAR(sectionAlong(profile, 0.0), 0.1, 1e-15);
  EXPECT_NEAR(sectionAlong(profile, 0.3), 0.2, 1e-15);
  EXPECT_NEAR(sectionAlong(profile, 1.0), -0.1, 1e-15);
  EXPECT_EQ(sectionOut(profile, 0.3), 0.2);
  EXPECT_EQ(sectionOut(profile, 1.5), 0.05);
  const ShapeSample sample = sampleSection(profile, 0.6);
  EXPECT_EQ(sample.along, sectionAlong(profile, 0.6));
  EXPECT_EQ(sample.out, sectionOut(profile, 0.6));
  EXPECT_GT(sample.out, 0.05);
  EXPECT_LT(sample.out, 0.2);
}

TEST(Profile, GenericAtItsSections) {
  const CompiledDefinition compiled = compileDefinition(generic());
  EXPECT_EQ(compiled.code, 5);
  for (double p : {0.0, 0.5, 1.0}) {
    EXPECT_EQ(sampleDefinition(compiled, p, 180).out, 0.0);
    EXPECT_EQ(sampleDefinition(compiled, p, 180).along, 0.0);
  }
  EXPECT_EQ(sampleDefinition(compiled, 0.0, 0).out, 0.008335);
  EXPECT_EQ(sampleDefinition(compiled, 0.5, 0).out, 0.25);
  EXPECT_EQ(sampleDefinition(compiled, 0.5, 360).out, 0.25);
  EXPECT_EQ(sampleDefinition(compiled, 0.5, 720).out, 0.25);
  // Halfway round, either way, smoothstep(1/2) = 1/2.
  EXPECT_NEAR(sampleDefinition(compiled, 0.5, 90).out, 0.125, 1e-15);
  EXPECT_NEAR(sampleDefinition(compiled, 0.5, 270).out, 0.125, 1e-15);
  EXPECT_NEAR(sampleDefinition(compiled, 0.5, -90).out, 0.125, 1e-15);
  // The raw and compiled forms agree.
  EXPECT_EQ(sampleDefinition(generic(), 0.37, 33.0), sampleDefinition(compiled, 0.37, 33.0));
}

TEST(Profile, SmoothstepBlendWrapsThrough360) {
  const Definition d{
      "wrap", 1, {sectionOf(300, {{0, 0, 1}, {1, 1, 1}}), sectionOf(60, {{0, 0, 3}, {1, 1, 3}})}};
  const CompiledDefinition compiled = compileDefinition(d);
  ASSERT_EQ(compiled.sections.size(), 2u);
  EXPECT_EQ(compiled.sections[0].angle, 60.0);  // sorted
  auto expected = [](double from, double to, double t) {
    return from + t * t * (3 - 2 * t) * (to - from);
  };
  for (double theta : {300.0, 310.0, 330.0, 0.0, 15.0, 45.0, 60.0, 100.0, 180.0, 250.0}) {
    double value = 0;
    if (theta >= 300 || theta <= 60) {
      const double offset = theta >= 300 ? theta - 300 : theta + 60;
      value = expected(1, 3, offset / 120);
    } else {
      value = expected(3, 1, (theta - 60) / 240);
    }
    EXPECT_NEAR(sampleDefinition(compiled, 0.5, theta).out, value, 1e-14) << theta;
  }
}

TEST(Profile, SingleSectionIsTheSameAllRound) {
  const Definition d{"one", 1, {sectionOf(90, {{0, 0, 0.1}, {0.5, 0.75, 0.3}, {1, 1, 0}})}};
  const CompiledDefinition compiled = compileDefinition(d);
  for (double theta : {0.0, 45.0, 90.0, 200.0, 359.0}) {
    EXPECT_EQ(sampleDefinition(compiled, 0.5, theta), (ShapeSample{0.25, 0.3}));
  }
  EXPECT_EQ(sampleDefinition(Definition{}, 0.5, 0), ShapeSample{});
}

TEST(Profile, MirrorAndWrap) {
  EXPECT_EQ(mirrorAngle(0), 0.0);
  EXPECT_EQ(mirrorAngle(360), 0.0);
  EXPECT_EQ(mirrorAngle(90), 270.0);
  EXPECT_EQ(mirrorAngle(270), 90.0);
  EXPECT_EQ(mirrorAngle(-90), 90.0);
  EXPECT_EQ(mirrorAngle(1e-300), 0.0);
  EXPECT_EQ(wrapAngle(360), 0.0);
  EXPECT_EQ(wrapAngle(-1e-300), 0.0);
  EXPECT_EQ(wrapAngle(725), 5.0);
  EXPECT_EQ(wrapAngle(-30), 330.0);
}

TEST(Profile, ToleratesSectionsTheRulesReject) {
  EXPECT_EQ(sampleSection(sectionOf(0, {}), 0.5), ShapeSample{});
  EXPECT_EQ(sampleSection(sectionOf(0, {{0.5, 0.75, 0.2}}), 0.9), (ShapeSample{0.25, 0.2}));
  // p going backwards is read as a step.
  const ShapeSample back =
      sampleSection(sectionOf(0, {{0.5, 0.5, 1}, {0.2, 0.2, 2}, {1, 1, 3}}), 0.5);
  EXPECT_EQ(back.out, 2.0);
}

}  // namespace
}  // namespace bulgekit
