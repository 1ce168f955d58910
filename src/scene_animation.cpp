// The scene layer: node transforms, animation sampling and skinning poses.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>

#include "bulgekit/scene.h"
#include "linear_algebra.h"
#include "quoting.h"
#include "scene_impl.h"

namespace bulgekit {

namespace {

std::array<double, 4> normalized(std::array<double, 4> q) {
  const double length = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (length == 0 || !std::isfinite(length)) return {0, 0, 0, 1};
  for (double& v : q) v /= length;
  return q;
}

// glTF 2.0, Appendix C: spherical linear interpolation along the shorter arc.
std::array<double, 4> slerp(std::array<double, 4> a, std::array<double, 4> b, double t) {
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (dot < 0) {
    for (double& v : b) v = -v;
    dot = -dot;
  }
  std::array<double, 4> out;
  if (dot > 0.9995) {
    // Nearly parallel: sin(angle) vanishes, and nlerp is exact to rounding here.
    for (int i = 0; i < 4; ++i)
      out[static_cast<std::size_t>(i)] =
          a[static_cast<std::size_t>(i)] +
          t * (b[static_cast<std::size_t>(i)] - a[static_cast<std::size_t>(i)]);
    return normalized(out);
  }
  const double angle = std::acos(std::min(dot, 1.0));
  const double sa = std::sin(angle);
  const double wa = std::sin((1 - t) * angle) / sa;
  const double wb = std::sin(t * angle) / sa;
  for (int i = 0; i < 4; ++i)
    out[static_cast<std::size_t>(i)] =
        wa * a[static_cast<std::size_t>(i)] + wb * b[static_cast<std::size_t>(i)];
  return normalized(out);
}

}  // namespace

void decodeRestPose(SceneImpl& impl) {
  const auto& nodes = impl.model.nodes;
  impl.rest.assign(nodes.size(), NodeRest{});
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const auto& node = nodes[i];
    NodeRest& rest = impl.rest[i];
    if (node.matrix.size() == 16) {
      rest.has_matrix = true;
      std::copy(node.matrix.begin(), node.matrix.end(), rest.matrix.begin());
      continue;
    }
    if (node.translation.size() == 3)
      std::copy(node.translation.begin(), node.translation.end(), rest.translation.begin());
    if (node.rotation.size() == 4) {
      std::array<double, 4> q;
      std::copy(node.rotation.begin(), node.rotation.end(), q.begin());
      rest.rotation = normalized(q);
    }
    if (node.scale.size() == 3) std::copy(node.scale.begin(), node.scale.end(), rest.scale.begin());
  }
}

bool decodeAnimations(SceneImpl& impl, std::vector<Diagnostic>& diagnostics) {
  const auto& model = impl.model;
  impl.animations.clear();
  bool ok = true;
  for (std::size_t a = 0; a < model.animations.size(); ++a) {
    const auto& animation = model.animations[a];
    const std::string animation_name =
        nameOr(animation.name, "animation", static_cast<std::int64_t>(a));
    DecodedAnimation decoded;
    std::set<std::pair<int, int>> targets;  // (node, path) already animated
    for (std::size_t c = 0; c < animation.channels.size(); ++c) {
      const auto& channel = animation.channels[c];
      if (channel.target_node < 0) continue;  // targets defined by an extension
      DecodedChannel out;
      out.node = channel.target_node;
      int width = 0;
      if (channel.target_path == "translation") {
        out.path = DecodedChannel::Path::kTranslation;
        width = 3;
      } else if (channel.target_path == "rotation") {
        out.path = DecodedChannel::Path::kRotation;
        width = 4;
      } else if (channel.target_path == "scale") {
        out.path = DecodedChannel::Path::kScale;
        width = 3;
      } else if (channel.target_path == "weights") {
        out.path = DecodedChannel::Path::kWeights;
      } else {
        continue;  // a path of some extension: nothing bulgekit evaluates
      }
      const std::string where =
          "animation " + quoteValue(animation_name) + " channel " + std::to_string(c);
      const auto fail = [&](const std::string& message) {
        diagnostics.push_back(sceneError(impl, where + ": " + message));
        ok = false;
      };
      const auto& node = model.nodes[static_cast<std::size_t>(out.node)];
      const std::string node_name = nodeNameIn(model, out.node);
      if (out.path != DecodedChannel::Path::kWeights && node.matrix.size() == 16) {
        fail("animates node " + quoteValue(node_name) +
             ", which has a matrix (glTF animates only translation/rotation/scale)");
        continue;
      }
      if (!targets.insert({out.node, static_cast<int>(out.path)}).second) {
        fail("animates the " + channel.target_path + " of node " + quoteValue(node_name) +
             " a second time");
        continue;
      }
      const auto& sampler = animation.samplers[static_cast<std::size_t>(channel.sampler)];
      DecodedSampler s;
      s.interpolation = sampler.interpolation == "STEP" ? DecodedSampler::Interpolation::kStep
                        : sampler.interpolation == "CUBICSPLINE"
                            ? DecodedSampler::Interpolation::kCubicSpline
                            : DecodedSampler::Interpolation::kLinear;
      const auto& input = model.accessors[static_cast<std::size_t>(sampler.input)];
      if (input.type != TINYGLTF_TYPE_SCALAR ||
          input.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
        fail("its keyframe times (accessor " + std::to_string(sampler.input) +
             ") must be SCALAR FLOAT");
        continue;
      }
      if (auto e = decodeAccessor(model, sampler.input, s.times)) {
        fail(*e);
        continue;
      }
      if (!std::all_of(s.times.begin(), s.times.end(), [](double t) { return std::isfinite(t); })) {
        fail("its keyframe times hold NaN or infinity");
        continue;
      }
      bool increasing = true;
      for (std::size_t k = 1; k < s.times.size() && increasing; ++k)
        increasing = s.times[k] > s.times[k - 1];
      if (!increasing) {
        fail("its keyframe times do not strictly increase");
        continue;
      }
      const auto& output = model.accessors[static_cast<std::size_t>(sampler.output)];
      const bool float_or_normalized =
          output.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
          (output.normalized && output.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
      const int expected_type = out.path == DecodedChannel::Path::kWeights ? TINYGLTF_TYPE_SCALAR
                                : width == 4                               ? TINYGLTF_TYPE_VEC4
                                                                           : TINYGLTF_TYPE_VEC3;
      const bool normalized_allowed =
          out.path == DecodedChannel::Path::kRotation || out.path == DecodedChannel::Path::kWeights;
      if (output.type != expected_type || !(output.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                                            (normalized_allowed && float_or_normalized))) {
        fail("its values (accessor " + std::to_string(sampler.output) +
             ") have the wrong type for " + channel.target_path);
        continue;
      }
      if (auto e = decodeAccessor(model, sampler.output, s.values)) {
        fail(*e);
        continue;
      }
      if (!std::all_of(s.values.begin(), s.values.end(),
                       [](double v) { return std::isfinite(v); })) {
        fail("its values hold NaN or infinity");
        continue;
      }
      const std::size_t per_key =
          s.interpolation == DecodedSampler::Interpolation::kCubicSpline ? 3 : 1;
      if (out.path == DecodedChannel::Path::kWeights) {
        std::size_t targets_count = 0;
        if (node.mesh >= 0 &&
            !model.meshes[static_cast<std::size_t>(node.mesh)].primitives.empty()) {
          targets_count =
              model.meshes[static_cast<std::size_t>(node.mesh)].primitives[0].targets.size();
        }
        if (targets_count == 0) {
          fail("animates morph weights of node " + quoteValue(node_name) +
               ", whose mesh has no morph targets");
          continue;
        }
        width = static_cast<int>(targets_count);
      }
      if (s.values.size() != s.times.size() * per_key * static_cast<std::size_t>(width)) {
        fail("has " + std::to_string(s.times.size()) + " keyframe times but " +
             std::to_string(s.values.size() / static_cast<std::size_t>(width)) + " values (" +
             std::to_string(per_key * s.times.size()) + " expected for " + sampler.interpolation +
             ")");
        continue;
      }
      s.width = width;
      out.sampler = static_cast<int>(decoded.samplers.size());
      decoded.samplers.push_back(std::move(s));
      decoded.channels.push_back(out);
    }
    impl.animations.push_back(std::move(decoded));
  }
  return ok;
}

std::vector<double> sampleChannel(const DecodedSampler& sampler, double time, bool is_rotation) {
  const std::size_t width = static_cast<std::size_t>(sampler.width);
  const std::size_t keys = sampler.times.size();
  const bool cubic = sampler.interpolation == DecodedSampler::Interpolation::kCubicSpline;
  const std::size_t stride = cubic ? 3 * width : width;
  const std::size_t offset = cubic ? width : 0;  // the value sits between the two tangents
  const auto value = [&](std::size_t key) {
    return sampler.values.begin() + static_cast<std::ptrdiff_t>(key * stride + offset);
  };
  std::vector<double> out(width);
  if (keys == 0) return out;
  if (time <= sampler.times.front() || keys == 1) {
    std::copy(value(0), value(0) + static_cast<std::ptrdiff_t>(width), out.begin());
    return out;
  }
  if (time >= sampler.times.back()) {
    std::copy(value(keys - 1), value(keys - 1) + static_cast<std::ptrdiff_t>(width), out.begin());
    return out;
  }
  const auto upper = std::upper_bound(sampler.times.begin(), sampler.times.end(), time);
  const std::size_t k = static_cast<std::size_t>(upper - sampler.times.begin()) - 1;
  const double t0 = sampler.times[k];
  const double t1 = sampler.times[k + 1];
  const double dt = t1 - t0;
  const double s = (time - t0) / dt;
  switch (sampler.interpolation) {
    case DecodedSampler::Interpolation::kStep:
      std::copy(value(k), value(k) + static_cast<std::ptrdiff_t>(width), out.begin());
      break;
    case DecodedSampler::Interpolation::kLinear:
      if (is_rotation && width == 4) {
        std::array<double, 4> a, b;
        std::copy(value(k), value(k) + 4, a.begin());
        std::copy(value(k + 1), value(k + 1) + 4, b.begin());
        const auto q = slerp(a, b, s);
        std::copy(q.begin(), q.end(), out.begin());
      } else {
        for (std::size_t i = 0; i < width; ++i)
          out[i] = value(k)[static_cast<std::ptrdiff_t>(i)] +
                   s * (value(k + 1)[static_cast<std::ptrdiff_t>(i)] -
                        value(k)[static_cast<std::ptrdiff_t>(i)]);
      }
      break;
    case DecodedSampler::Interpolation::kCubicSpline: {
      // glTF 2.0, Appendix C: Hermite spline with tangents scaled by the key gap.
      const double s2 = s * s;
      const double s3 = s2 * s;
      const double h00 = 2 * s3 - 3 * s2 + 1;
      const double h10 = s3 - 2 * s2 + s;
      const double h01 = -2 * s3 + 3 * s2;
      const double h11 = s3 - s2;
      const auto base0 = sampler.values.begin() + static_cast<std::ptrdiff_t>(k * stride);
      const auto base1 = sampler.values.begin() + static_cast<std::ptrdiff_t>((k + 1) * stride);
      for (std::size_t i = 0; i < width; ++i) {
        const double v0 = base0[static_cast<std::ptrdiff_t>(width + i)];
        const double b0 =
            base0[static_cast<std::ptrdiff_t>(2 * width + i)];  // out-tangent of key k
        const double v1 = base1[static_cast<std::ptrdiff_t>(width + i)];
        const double a1 = base1[static_cast<std::ptrdiff_t>(i)];  // in-tangent of key k+1
        out[i] = h00 * v0 + h10 * dt * b0 + h01 * v1 + h11 * dt * a1;
      }
      if (is_rotation && width == 4) {
        std::array<double, 4> q;
        std::copy(out.begin(), out.end(), q.begin());
        q = normalized(q);
        std::copy(q.begin(), q.end(), out.begin());
      }
      break;
    }
  }
  return out;
}

std::vector<NodeRest> evaluateNodes(const SceneImpl& impl, int animation, double time) {
  std::vector<NodeRest> nodes = impl.rest;
  if (animation < 0 || static_cast<std::size_t>(animation) >= impl.animations.size()) return nodes;
  const auto& decoded = impl.animations[static_cast<std::size_t>(animation)];
  for (const auto& channel : decoded.channels) {
    if (channel.path == DecodedChannel::Path::kWeights) continue;
    const bool rotation = channel.path == DecodedChannel::Path::kRotation;
    const auto v =
        sampleChannel(decoded.samplers[static_cast<std::size_t>(channel.sampler)], time, rotation);
    NodeRest& node = nodes[static_cast<std::size_t>(channel.node)];
    switch (channel.path) {
      case DecodedChannel::Path::kTranslation:
        std::copy(v.begin(), v.end(), node.translation.begin());
        break;
      case DecodedChannel::Path::kRotation: {
        std::array<double, 4> q;
        std::copy(v.begin(), v.end(), q.begin());
        node.rotation = normalized(q);
        break;
      }
      case DecodedChannel::Path::kScale:
        std::copy(v.begin(), v.end(), node.scale.begin());
        break;
      case DecodedChannel::Path::kWeights:
        break;
    }
  }
  return nodes;
}

std::vector<Mat4> globalTransforms(const SceneImpl& impl, const std::vector<Mat4>& locals) {
  std::vector<Mat4> globals(locals.size(), kIdentity);
  for (int node : impl.node_order) {
    const int parent = impl.parent[static_cast<std::size_t>(node)];
    globals[static_cast<std::size_t>(node)] =
        parent < 0 ? locals[static_cast<std::size_t>(node)]
                   : multiply(globals[static_cast<std::size_t>(parent)],
                              locals[static_cast<std::size_t>(node)]);
  }
  return globals;
}

// --- public API ---------------------------------------------------------------------

std::vector<AnimationInfo> animations(const SceneDocument& document) {
  const auto& impl = SceneAccess::get(document);
  std::vector<AnimationInfo> infos;
  for (std::size_t a = 0; a < impl.animations.size(); ++a) {
    AnimationInfo info;
    const auto& name = impl.model.animations[a].name;
    info.name = nameOr(name, "animation", static_cast<std::int64_t>(a));
    for (const auto& sampler : impl.animations[a].samplers) {
      info.times.insert(info.times.end(), sampler.times.begin(), sampler.times.end());
    }
    std::sort(info.times.begin(), info.times.end());
    info.times.erase(std::unique(info.times.begin(), info.times.end()), info.times.end());
    if (!info.times.empty()) {
      info.start = info.times.front();
      info.duration = info.times.back();
    }
    infos.push_back(std::move(info));
  }
  return infos;
}

std::optional<int> findAnimation(const SceneDocument& document, std::string_view name_or_index) {
  const auto& impl = SceneAccess::get(document);
  for (std::size_t a = 0; a < impl.model.animations.size(); ++a) {
    const auto& name = impl.model.animations[a].name;
    if (nameOr(name, "animation", static_cast<std::int64_t>(a)) == name_or_index)
      return static_cast<int>(a);
  }
  int index = -1;
  const char* end = name_or_index.data() + name_or_index.size();
  const auto [ptr, ec] = std::from_chars(name_or_index.data(), end, index);
  if (ec == std::errc() && ptr == end && index >= 0 &&
      static_cast<std::size_t>(index) < impl.model.animations.size()) {
    return index;
  }
  return std::nullopt;
}

std::vector<Mat4> nodeLocalTransforms(const SceneDocument& document, int animation, double time) {
  const auto& impl = SceneAccess::get(document);
  const auto nodes = evaluateNodes(impl, animation, time);
  std::vector<Mat4> locals(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    locals[i] = nodes[i].has_matrix
                    ? nodes[i].matrix
                    : composeTrs(nodes[i].translation, nodes[i].rotation, nodes[i].scale);
  }
  return locals;
}

std::vector<Mat4> nodeGlobalTransforms(const SceneDocument& document, int animation, double time) {
  return globalTransforms(SceneAccess::get(document),
                          nodeLocalTransforms(document, animation, time));
}

Pose skinPose(const SceneDocument& document, int skin, int mesh_node, int animation, double time) {
  const auto& impl = SceneAccess::get(document);
  Pose pose;
  if (skin < 0 || static_cast<std::size_t>(skin) >= impl.skins.size() || mesh_node < 0 ||
      static_cast<std::size_t>(mesh_node) >= impl.model.nodes.size()) {
    return pose;
  }
  const auto globals = nodeGlobalTransforms(document, animation, time);
  const Mat4 to_mesh = inverse(globals[static_cast<std::size_t>(mesh_node)]);
  const auto& scene_skin = impl.skins[static_cast<std::size_t>(skin)];
  pose.skinning.reserve(scene_skin.joint_nodes.size());
  for (std::size_t j = 0; j < scene_skin.joint_nodes.size(); ++j) {
    pose.skinning.push_back(
        multiply(multiply(to_mesh, globals[static_cast<std::size_t>(scene_skin.joint_nodes[j])]),
                 scene_skin.skeleton.joints[j].inverse_bind));
  }
  return pose;
}

Pose poseAt(const SceneDocument& document, std::size_t primitive, int animation, double time) {
  const auto& primitives = SceneAccess::get(document).primitives;
  if (primitive >= primitives.size()) return {};
  return skinPose(document, primitives[primitive].skin, primitives[primitive].node, animation,
                  time);
}

std::vector<double> morphWeightsAt(const SceneDocument& document, int node, int animation,
                                   double time) {
  const auto& impl = SceneAccess::get(document);
  const auto& model = impl.model;
  if (node < 0 || static_cast<std::size_t>(node) >= model.nodes.size()) return {};
  const auto& n = model.nodes[static_cast<std::size_t>(node)];
  if (n.mesh < 0) return {};
  const auto& mesh = model.meshes[static_cast<std::size_t>(n.mesh)];
  const std::size_t targets = mesh.primitives.empty() ? 0 : mesh.primitives[0].targets.size();
  if (targets == 0) return {};
  std::vector<double> weights(targets, 0.0);
  if (n.weights.size() == targets) {
    weights = n.weights;
  } else if (mesh.weights.size() == targets) {
    weights = mesh.weights;
  }
  if (animation >= 0 && static_cast<std::size_t>(animation) < impl.animations.size()) {
    const auto& decoded = impl.animations[static_cast<std::size_t>(animation)];
    for (const auto& channel : decoded.channels) {
      if (channel.node != node || channel.path != DecodedChannel::Path::kWeights) continue;
      const auto& sampler = decoded.samplers[static_cast<std::size_t>(channel.sampler)];
      if (static_cast<std::size_t>(sampler.width) == targets)
        weights = sampleChannel(sampler, time, false);
    }
  }
  return weights;
}

}  // namespace bulgekit
