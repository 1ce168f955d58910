#include "bulgekit/character.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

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
  if (fps <= 0) return info.times;
  std::vector<double> times;
  const double end = std::max(info.duration, info.start);
  const auto steps = static_cast<std::size_t>(std::ceil((end - info.start) * fps - 1e-9));
  for (std::size_t i = 0; i <= steps; ++i) {
    times.push_back(std::min(end, info.start + static_cast<double>(i) / fps));
  }
  times.erase(std::unique(times.begin(), times.end()), times.end());
  return times;
}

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
  };
  std::map<int, std::vector<Driven>> by_node;  // mesh node -> our targets, in target order
  std::map<int, int> node_of_mesh;
  std::map<int, int> first_target;  // mesh node -> index of its first bulge target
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
      result.targets.push_back({primitive.name, joint, field.code, field.max_delta});
      by_node[primitive.node].push_back({&bound, f});
    }
    MorphTargetsAdded added = addMorphTargets(baked, bound.primitive, targets);
    if (added.error) {
      result.diagnostics.push_back(*added.error);
      return result;
    }
    first_target.try_emplace(primitive.node, added.first_target);
  }

  const std::vector<AnimationInfo> infos = animations(document);
  std::size_t total = 0;
  std::vector<std::vector<double>> times(infos.size());
  for (std::size_t a = 0; a < infos.size(); ++a) {
    times[a] = sampleTimes(infos[a], options.fps);
    total += times[a].size() * by_node.size();
  }
  std::size_t done = 0;
  for (std::size_t a = 0; a < infos.size(); ++a) {
    if (times[a].empty()) continue;
    bool any = false;
    for (const auto& [node, driven] : by_node) {
      const int ours_first = first_target[node];
      std::vector<float> weights;
      weights.reserve(times[a].size() * (static_cast<std::size_t>(ours_first) + driven.size()));
      for (double t : times[a]) {
        // The mesh's own targets keep the weights the animation gave them.
        const std::vector<double> existing = morphWeightsAt(document, node, static_cast<int>(a), t);
        for (int k = 0; k < ours_first; ++k) {
          weights.push_back(k < static_cast<int>(existing.size()) ? static_cast<float>(existing[k])
                                                                  : 0.f);
        }
        std::map<const BoundPrimitive*, std::vector<float>> amounts;
        for (const Driven& d : driven) {
          auto [it, fresh] = amounts.try_emplace(d.bound);
          if (fresh) it->second = amountsAt(*d.bound, document, static_cast<int>(a), t, nullptr);
          const float amount = it->second[d.field];
          weights.push_back(amount);
          result.max_displacement =
              std::max(result.max_displacement,
                       static_cast<double>(amount) * d.bound->bound.fields[d.field].max_delta);
        }
        ++result.samples;
      }
      MorphAnimationAdded added =
          addMorphWeightAnimation(baked, node, times[a], weights, static_cast<int>(a));
      if (added.error) {
        Diagnostic warning = *added.error;
        warning.severity = Severity::kWarning;
        warning.message += "; this animation plays without its bulges";
        result.diagnostics.push_back(std::move(warning));
      } else {
        any = true;
      }
      done += times[a].size();
      if (options.progress && total > 0) options.progress(static_cast<double>(done) / total);
    }
    if (any) ++result.animations;
  }
  document = std::move(baked);
  return result;
}

}  // namespace bulgekit
