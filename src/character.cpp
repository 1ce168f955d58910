#include "bulgekit/character.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>

#include <fmt/format.h>

#include "bake_runtime.h"

namespace bulgekit {

namespace {

// Diagnostics from the binder speak of the mesh; name the scene as well, since
// a project holds many.
void appendNamed(const SceneDocument& document, const SkinnedPrimitive& primitive,
                 std::vector<Diagnostic> from, std::vector<Diagnostic>& into) {
  for (Diagnostic& d : from) {
    d.message = fmt::format("{}: mesh {}: {}", document.name(), primitive.name, d.message);
    into.push_back(std::move(d));
  }
}

std::vector<float> amountsAt(const BoundPrimitive& bound, const SceneDocument& document,
                             int animation, double time, CharacterPose* pose_report) {
  const Pose pose = poseAt(document, bound.primitive, animation, time);
  std::vector<BulgeAmount> amounts = computeAmounts(bound.bound, pose);
  std::vector<float> out(amounts.size());
  for (std::size_t i = 0; i < amounts.size(); ++i) {
    out[i] = static_cast<float>(amounts[i].amount);
    if (pose_report) {
      pose_report->max_bend = std::max(pose_report->max_bend, amounts[i].bend);
      pose_report->max_amount = std::max(pose_report->max_amount, amounts[i].amount);
    }
  }
  return out;
}

CharacterPose deformWith(const Character& character, int animation, double time,
                         const std::optional<float>& forced_amount, ThreadPool& pool) {
  CharacterPose result;
  const auto& primitives = skinnedPrimitives(*character.document);
  for (const BoundPrimitive& bound : character.primitives) {
    const SkinnedPrimitive& source = primitives[bound.primitive];
    std::vector<float> amounts = amountsAt(bound, *character.document, animation, time, &result);
    if (forced_amount) std::fill(amounts.begin(), amounts.end(), *forced_amount);
    DeformedPrimitive deformed;
    deformed.primitive = bound.primitive;
    deformed.positions.resize(source.geometry.positions.size());
    if (!source.geometry.normals.empty()) deformed.normals.resize(source.geometry.normals.size());
    const Pose pose = poseAt(*character.document, bound.primitive, animation, time);
    if (!deformFrame(bound.bound, pose, amounts, deformed.positions, deformed.normals, pool)) {
      deformed.positions = source.geometry.positions;  // unreachable for a bound mesh
    }
    result.primitives.push_back(std::move(deformed));
  }
  return result;
}

std::vector<double> sampleTimes(const AnimationInfo& info, double fps) {
  std::vector<double> times;
  const double end = std::max(info.duration, info.start);
  const auto steps = static_cast<std::size_t>(std::ceil((end - info.start) * fps - 1e-9));
  for (std::size_t i = 0; i <= steps; ++i) {
    times.push_back(std::min(end, info.start + static_cast<double>(i) / fps));
  }
  times.erase(std::unique(times.begin(), times.end()), times.end());
  return times;
}

// Keys are written as 32-bit floats; every time the bake evaluates is one, so
// that what it checks is what a viewer plays.
double asFloat(double t) {
  return static_cast<double>(static_cast<float>(t));
}

// The weight keys of one channel (docs/baking.md, "Where the keys go"): the
// true bend and amount of each bulge at any time, and the instants checked.
class KeyPlacer {
 public:
  using Evaluate = std::function<std::vector<BulgeAmount>(double)>;

  KeyPlacer(Evaluate evaluate, std::vector<double> angles, std::vector<double> tolerances)
      : evaluate_(std::move(evaluate)),
        angles_(std::move(angles)),
        tolerances_(std::move(tolerances)) {}

  const std::vector<BulgeAmount>& at(double t) {
    auto it = samples_.find(t);
    if (it == samples_.end()) it = samples_.emplace(t, evaluate_(t)).first;
    return it->second;
  }

  // Keys within tolerance over [front, back] of `breakpoints` (sorted float
  // times: the animation's own keyframes, where its samplers change piece).
  std::vector<double> place(const std::vector<double>& breakpoints) {
    std::set<double> candidates(breakpoints.begin(), breakpoints.end());
    for (std::size_t k = 0; k + 1 < breakpoints.size(); ++k) {
      const double a = breakpoints[k], b = breakpoints[k + 1];
      // A STEP sampler jumps at b: the instant just before it holds the old value.
      const double before = std::nextafter(static_cast<float>(b), -INFINITY);
      if (before > a) candidates.insert(before);
      findKinks(a, b, candidates);
    }
    std::vector<double> keys(candidates.begin(), candidates.end());
    for (double t : keys) (void)at(t);  // a single keyframe is a single key
    for (std::size_t k = 0; k + 1 < keys.size(); ++k) refine(keys[k], keys[k + 1], 0);
    return simplify();
  }

  // The largest error of linear interpolation through `keys`, as a fraction
  // of each bulge's tolerance unit, over every instant evaluated and the
  // middle and quarters of every key interval.
  std::pair<double, double> largestError(const std::vector<double>& keys) {
    for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
      for (double f : {0.25, 0.5, 0.75}) {
        const double t = asFloat(keys[k] + f * (keys[k + 1] - keys[k]));
        if (t > keys[k] && t < keys[k + 1]) (void)at(t);
      }
    }
    double worst = 0, when = keys.empty() ? 0 : keys.front();
    std::size_t k = 0;
    for (const auto& [t, values] : samples_) {
      if (keys.size() < 2 || t < keys.front() || t > keys.back()) continue;
      while (k + 2 < keys.size() && keys[k + 1] < t) ++k;
      const double e = errorAt(keys[k], keys[k + 1], t, values);
      if (e > worst) {
        worst = e;
        when = t;
      }
    }
    return {worst, when};
  }

 private:
  // Largest |lerp - A| over the bulges at t, each over its tolerance.
  double errorAt(double a, double b, double t, const std::vector<BulgeAmount>& truth) {
    return lineError(a, at(a), b, at(b), t, truth);
  }

  // Instants in (a, b) where a bend crosses its bulge_angle or leaves 0: the
  // amount has a corner there, which a key must sit on.
  void findKinks(double a, double b, std::set<double>& out) {
    constexpr int kSteps = 8;
    std::vector<double> grid;
    for (int i = 0; i <= kSteps; ++i) grid.push_back(asFloat(a + (b - a) * i / kSteps));
    grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
    for (std::size_t f = 0; f < angles_.size(); ++f) {
      const auto above = [&](double t) { return at(t)[f].bend > angles_[f]; };
      const auto moving = [&](double t) { return at(t)[f].bend > kStill; };
      for (std::size_t i = 0; i + 1 < grid.size(); ++i) {
        if (angles_[f] > 0 && above(grid[i]) != above(grid[i + 1]))
          out.insert(bisect(grid[i], grid[i + 1], above));
        if (moving(grid[i]) != moving(grid[i + 1]))
          out.insert(bisect(grid[i], grid[i + 1], moving));
      }
    }
  }

  // The float time nearest to where `predicate` changes between a and b.
  template <typename Predicate>
  double bisect(double a, double b, const Predicate& predicate) {
    const bool at_a = predicate(a);
    for (int i = 0; i < 60; ++i) {
      const double m = asFloat(0.5 * (a + b));
      if (m <= a || m >= b) break;
      (predicate(m) == at_a ? a : b) = m;
    }
    return b;  // a, on the other side of the corner, is evaluated too
  }

  // Splits [a, b] until interpolation between its ends is within tolerance at
  // its middle and quarters.
  void refine(double a, double b, int depth) {
    double worst = 0, split = 0;
    for (double f : {0.25, 0.5, 0.75}) {
      const double t = asFloat(a + f * (b - a));
      if (t <= a || t >= b) continue;
      const double e = errorAt(a, b, t, at(t));
      if (e > worst) {
        worst = e;
        split = t;
      }
    }
    if (worst <= 1 || depth >= kMaxDepth) return;
    const double m = asFloat(0.5 * (a + b));
    const double s = m > a && m < b ? m : split;
    refine(a, s, depth + 1);
    refine(s, b, depth + 1);
  }

  // Few keys, taken from the instants evaluated, whose interpolation stays
  // within tolerance at every one of them: from each key, the next is found by
  // doubling the reach while the line fits and then halving between the last
  // fit and the first miss, so a long still stretch costs its length times a
  // logarithm, not its square.
  std::vector<double> simplify() {
    std::vector<double> times;
    std::vector<const std::vector<BulgeAmount>*> values;
    times.reserve(samples_.size());
    for (const auto& [t, v] : samples_) {
      times.push_back(t);
      values.push_back(&v);
    }
    const auto fits = [&](std::size_t i, std::size_t j) {
      for (std::size_t m = i + 1; m < j; ++m) {
        if (lineError(times[i], *values[i], times[j], *values[j], times[m], *values[m]) > 1)
          return false;
      }
      return true;
    };
    std::vector<double> keys;
    if (times.empty()) return keys;
    const std::size_t last = times.size() - 1;
    std::size_t i = 0;
    keys.push_back(times[0]);
    while (i < last) {
      std::size_t good = i + 1, step = 1;
      std::size_t bad = last + 1;
      while (good < last) {
        const std::size_t probe = std::min(last, i + 1 + 2 * step);
        if (!fits(i, probe)) {
          bad = probe;
          break;
        }
        good = probe;
        step *= 2;
      }
      while (bad - good > 1) {
        const std::size_t middle = good + (bad - good) / 2;
        (fits(i, middle) ? good : bad) = middle;
      }
      keys.push_back(times[good]);
      i = good;
    }
    return keys;
  }

  // errorAt with the values at hand.
  double lineError(double a, const std::vector<BulgeAmount>& va, double b,
                   const std::vector<BulgeAmount>& vb, double t,
                   const std::vector<BulgeAmount>& truth) const {
    const double s = b > a ? (t - a) / (b - a) : 0;
    double worst = 0;
    for (std::size_t f = 0; f < truth.size(); ++f) {
      const double lerp = va[f].amount + s * (vb[f].amount - va[f].amount);
      worst = std::max(worst, std::fabs(lerp - truth[f].amount) / tolerances_[f]);
    }
    return worst;
  }

  static constexpr double kStill = 1e-9;  // degrees: a bend below this is no bend
  static constexpr int kMaxDepth = 24;
  Evaluate evaluate_;
  std::vector<double> angles_;
  std::vector<double> tolerances_;
  std::map<double, std::vector<BulgeAmount>> samples_;
};

}  // namespace

std::size_t Character::bulgeCount() const {
  std::size_t count = 0;
  for (const BoundPrimitive& p : primitives) count += p.bound.fields.size();
  return count;
}

CharacterBind bindCharacter(const SceneDocument& document, const Catalogue& catalogue,
                            ThreadPool* pool, BindPurpose purpose) {
  CharacterBind result;
  result.character.document = &document;
  const auto& primitives = skinnedPrimitives(document);
  const auto& skins = sceneSkins(document);
  if (primitives.empty()) {
    result.diagnostics.push_back(
        {Severity::kError, 0, 0, 0,
         fmt::format("{}: the scene has no skinned triangle mesh to deform", document.name()),
         std::nullopt, std::nullopt});
    return result;
  }
  BindOptions options;
  options.pool = pool;
  options.dense_fields = purpose == BindPurpose::kBake;
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    const SkinnedPrimitive& primitive = primitives[i];
    BindResult bind = bindMesh(skins[static_cast<std::size_t>(primitive.skin)].skeleton,
                               primitive.geometry, catalogue, options);
    appendNamed(document, primitive, std::move(bind.diagnostics), result.diagnostics);
    if (!bind.bound.valid()) continue;
    result.character.primitives.push_back({i, std::move(bind.bound)});
  }
  return result;
}

CharacterPose deformCharacter(const Character& character, int animation, double time,
                              ThreadPool& pool) {
  return deformWith(character, animation, time, std::nullopt, pool);
}

CharacterPose deformCharacterWithAmount(const Character& character, int animation, double time,
                                        float amount, ThreadPool& pool) {
  return deformWith(character, animation, time, amount, pool);
}

BakeResult bakeCharacter(SceneDocument& document, const Catalogue& catalogue,
                         const BakeOptions& options) {
  BakeResult result;
  if (!(options.fps >= 0) || !std::isfinite(options.fps) ||
      (options.fps == 0 && !(options.tolerance > 0 && std::isfinite(options.tolerance)))) {
    result.diagnostics.push_back(
        {Severity::kError, 0, 0, 0,
         fmt::format("{}: a bake needs fps >= 0 and, without fps, a tolerance > 0 (fps {}, "
                     "tolerance {})",
                     document.name(), options.fps, options.tolerance),
         std::nullopt, std::nullopt});
    return result;
  }
  CharacterBind bind = bindCharacter(document, catalogue, nullptr, BindPurpose::kBake);
  result.diagnostics = std::move(bind.diagnostics);
  if (!result.ok()) return result;
  const Character& character = bind.character;
  const auto& primitives = skinnedPrimitives(document);

  // Targets go into a copy, so that a failure halfway leaves the caller's document whole.
  SceneDocument baked = document;
  if (const std::size_t normalised = normaliseSkinWeights(baked); normalised > 0) {
    result.diagnostics.push_back(
        {Severity::kWarning, 0, 0, 0,
         fmt::format("{}: the skin weights of {} vertices did not sum to 1 closely enough for the "
                     "glTF validator; they are written normalised",
                     document.name(), normalised),
         std::nullopt, std::nullopt});
  }
  struct Driven {
    const BoundPrimitive* bound;
    std::size_t field;
    double weight_scale;  // the weight written is A times this
  };
  std::map<int, std::vector<Driven>> by_node;  // mesh node -> our targets, in target order
  std::map<int, int> node_of_mesh;
  std::map<int, int> first_target;  // mesh node -> index of its first bulge target
  std::map<int, std::vector<RuntimeTarget>> runtime;  // mesh -> its record (docs/runtime.md)
  MorphTargetOptions target_options;
  target_options.quantize = options.quantize;
  for (const BoundPrimitive& bound : character.primitives) {
    const SkinnedPrimitive& primitive = primitives[bound.primitive];
    if (std::none_of(bound.bound.fields.begin(), bound.bound.fields.end(),
                     [](const BulgeField& f) { return f.vertex_count > 0; })) {
      continue;
    }
    const auto [it, inserted] = node_of_mesh.try_emplace(primitive.mesh, primitive.node);
    if (!inserted && it->second != primitive.node) {
      result.diagnostics.push_back(
          {Severity::kWarning, 0, 0, 0,
           fmt::format("{}: mesh {} is used by more than one skinned node; its bulges are baked "
                       "for the first only",
                       document.name(), primitive.name),
           std::nullopt, std::nullopt});
      continue;
    }
    std::vector<MorphTarget> targets;
    std::vector<std::size_t> fields;
    const auto& joints =
        sceneSkins(document)[static_cast<std::size_t>(primitive.skin)].skeleton.joints;
    for (std::size_t f = 0; f < bound.bound.fields.size(); ++f) {
      const BulgeField& field = bound.bound.fields[f];
      // A joint that weighs on no vertex of this mesh would make a target that moves nothing.
      if (field.vertex_count == 0) continue;
      const std::string& joint = joints[static_cast<std::size_t>(field.joint)].name;
      targets.push_back({fmt::format("bulge_{}_{}", joint, field.code), field.position_deltas,
                         field.normal_deltas});
      if (primitive.geometry.normals.empty()) targets.back().normal_deltas.clear();
      BakedTarget report{primitive.name, joint, field.code, field.max_delta, 0, 0, {}};
      report.vertex_count = primitive.geometry.vertexCount();
      for (std::size_t v = 0; v + 2 < field.position_deltas.size(); v += 3) {
        if (field.position_deltas[v] != 0 || field.position_deltas[v + 1] != 0 ||
            field.position_deltas[v + 2] != 0)
          ++report.moved_vertices;
      }
      result.targets.push_back(std::move(report));
      fields.push_back(f);
    }
    MorphTargetsAdded added = addMorphTargets(baked, bound.primitive, targets, target_options);
    if (!added.ok()) {
      result.diagnostics.insert(result.diagnostics.end(), added.diagnostics.begin(),
                                added.diagnostics.end());
      return result;
    }
    for (std::size_t t = 0; t < fields.size(); ++t) {
      result.targets[result.targets.size() - fields.size() + t].encoding = added.encodings[t];
      by_node[primitive.node].push_back({&bound, fields[t], added.weight_scales[t]});
      runtime[primitive.mesh].push_back(runtimeTarget(
          document, catalogue, primitive, bound.bound.fields[fields[t]],
          added.first_target + static_cast<int>(t), targets[t].name, added.weight_scales[t]));
    }
    first_target.try_emplace(primitive.node, added.first_target);
  }
  for (const auto& [mesh, record] : runtime) {
    if (Status written = writeRuntimeRecord(baked, mesh, record); !written.ok()) {
      result.diagnostics.insert(result.diagnostics.end(), written.diagnostics.begin(),
                                written.diagnostics.end());
      return result;
    }
  }

  const std::vector<AnimationInfo> infos = animations(document);
  const std::size_t total = infos.size() * by_node.size();
  std::size_t done = 0;
  for (std::size_t a = 0; a < infos.size(); ++a) {
    const int animation = static_cast<int>(a);
    if (infos[a].times.empty()) continue;
    bool any = false;
    for (const auto& [node, driven] : by_node) {
      const int ours_first = first_target[node];
      const auto evaluate = [&, &driven = driven](double t) {
        std::vector<BulgeAmount> out;
        std::map<const BoundPrimitive*, std::vector<BulgeAmount>> amounts;
        for (const Driven& d : driven) {
          auto [it, fresh] = amounts.try_emplace(d.bound);
          if (fresh)
            it->second =
                computeAmounts(d.bound->bound, poseAt(document, d.bound->primitive, animation, t));
          out.push_back(it->second[d.field]);
        }
        return out;
      };
      std::vector<double> angles, factors, tolerances;
      for (const Driven& d : driven) {
        const BulgeField& field = d.bound->bound.fields[d.field];
        angles.push_back(field.angle);
        // A zero factor never moves; any tolerance holds it.
        factors.push_back(std::max(std::fabs(field.factor), 1e-12));
        tolerances.push_back(options.tolerance * factors.back());
      }
      // Errors are measured in units of the tolerance when placing keys, of
      // the factor at a fixed rate; either way reported as a fraction of the factor.
      const bool fixed_rate = options.fps > 0;
      KeyPlacer placer(evaluate, angles, fixed_rate ? factors : tolerances);
      std::vector<double> keys;
      if (fixed_rate) {
        for (double t : sampleTimes(infos[a], options.fps)) keys.push_back(asFloat(t));
        keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
      } else {
        std::vector<double> breakpoints;
        for (double t : infos[a].times) breakpoints.push_back(asFloat(t));
        breakpoints.erase(std::unique(breakpoints.begin(), breakpoints.end()), breakpoints.end());
        keys = placer.place(breakpoints);
      }
      auto [error, error_time] = placer.largestError(keys);
      if (!fixed_rate) error *= options.tolerance;

      std::vector<float> weights;
      weights.reserve(keys.size() * (static_cast<std::size_t>(ours_first) + driven.size()));
      for (double t : keys) {
        // The mesh's own targets keep the weights the animation gave them.
        const std::vector<double> existing = morphWeightsAt(document, node, animation, t);
        for (int k = 0; k < ours_first; ++k) {
          weights.push_back(k < static_cast<int>(existing.size()) ? static_cast<float>(existing[k])
                                                                  : 0.f);
        }
        const std::vector<BulgeAmount>& amounts = placer.at(t);
        for (std::size_t i = 0; i < driven.size(); ++i) {
          const Driven& d = driven[i];
          weights.push_back(static_cast<float>(amounts[i].amount * d.weight_scale));
          result.max_displacement =
              std::max(result.max_displacement,
                       amounts[i].amount * d.bound->bound.fields[d.field].max_delta);
        }
      }
      result.samples += keys.size();
      MorphAnimationAdded added = addMorphWeightAnimation(baked, node, keys, weights, animation);
      if (!added.ok()) {
        Diagnostic warning = *firstError(added.diagnostics);
        warning.severity = Severity::kWarning;
        warning.message += "; this animation plays without its bulges";
        result.diagnostics.push_back(std::move(warning));
      } else {
        any = true;
        result.channels.push_back(
            {infos[a].name, nodeName(document, node), keys.size(), error, error_time});
      }
      ++done;
      if (options.progress && total > 0) options.progress(static_cast<double>(done) / total);
    }
    if (any) ++result.animations;
  }
  document = std::move(baked);
  return result;
}

}  // namespace bulgekit
