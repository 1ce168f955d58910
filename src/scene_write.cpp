// The scene layer: writing results (deformed meshes, OBJ, morph targets).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>

#include "bulgekit/deformer.h"
#include "bulgekit/scene.h"
#include "scene_impl.h"

namespace bulgekit {

namespace {

bool finite(const std::vector<float>& values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

std::optional<Diagnostic> checkDeformed(const SceneDocument::Impl& impl,
                                        std::span<const DeformedPrimitive> deformed) {
  std::set<std::size_t> seen;
  for (const auto& d : deformed) {
    if (d.primitive >= impl.primitives.size()) {
      return sceneError(impl, "deformed primitive " + std::to_string(d.primitive) +
                                  " does not exist (the scene has " +
                                  std::to_string(impl.primitives.size()) + " skinned primitives)");
    }
    const auto& p = impl.primitives[d.primitive];
    const std::size_t values = p.geometry.vertexCount() * 3;
    if (d.positions.size() != values) {
      return sceneError(impl, p.name + ": " + std::to_string(d.positions.size()) +
                                  " position values for " + std::to_string(values / 3) +
                                  " vertices");
    }
    if (!d.normals.empty() && d.normals.size() != values) {
      return sceneError(impl, p.name + ": " + std::to_string(d.normals.size()) +
                                  " normal values for " + std::to_string(values / 3) + " vertices");
    }
    if (!finite(d.positions) || !finite(d.normals))
      return sceneError(impl, p.name + ": " + std::string(kNonFiniteResultMessage));
    if (!seen.insert(d.primitive).second) return sceneError(impl, p.name + " is listed twice");
  }
  return std::nullopt;
}

// The validator requires unit normals; blended normals are not.
std::vector<float> unitNormals(std::vector<float> normals) {
  for (std::size_t i = 0; i + 2 < normals.size(); i += 3) {
    const double length =
        std::sqrt(double(normals[i]) * normals[i] + double(normals[i + 1]) * normals[i + 1] +
                  double(normals[i + 2]) * normals[i + 2]);
    if (length > 0) {
      for (int k = 0; k < 3; ++k)
        normals[i + static_cast<std::size_t>(k)] =
            static_cast<float>(normals[i + static_cast<std::size_t>(k)] / length);
    }
  }
  return normals;
}

void appendNumber(std::string& out, float v) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  out.append(buffer, ec == std::errc() ? end : buffer);
}

}  // namespace

std::optional<Diagnostic> replaceWithDeformedMeshes(SceneDocument& document,
                                                    std::span<const DeformedPrimitive> deformed,
                                                    int animation, double time) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  try {
    if (auto error = checkDeformed(impl, deformed)) return error;
    // Freeze the pose: every node animated by `animation` takes its value at
    // `time`, so that the scene, without animations, shows that pose.
    const auto nodes = evaluateNodes(impl, animation, time);
    if (animation >= 0 && static_cast<std::size_t>(animation) < impl.animations.size()) {
      for (const auto& channel : impl.animations[static_cast<std::size_t>(animation)].channels) {
        auto& node = model.nodes[static_cast<std::size_t>(channel.node)];
        if (channel.path == DecodedChannel::Path::kWeights) {
          node.weights = morphWeightsAt(document, channel.node, animation, time);
        } else {
          const auto& pose = nodes[static_cast<std::size_t>(channel.node)];
          node.matrix.clear();
          node.translation.assign(pose.translation.begin(), pose.translation.end());
          node.rotation.assign(pose.rotation.begin(), pose.rotation.end());
          node.scale.assign(pose.scale.begin(), pose.scale.end());
        }
        markDirty(impl, "nodes", channel.node);
      }
    }
    model.animations.clear();
    impl.animations.clear();
    // Gone from the file too, so that an animation added later is not taken
    // for the file's first one when saving.
    if (impl.source.is_object()) impl.source.erase("animations");
    impl.dirty.erase("animations");

    std::map<int, std::vector<const DeformedPrimitive*>> by_node;
    for (const auto& d : deformed) by_node[impl.primitives[d.primitive].node].push_back(&d);
    for (const auto& [node_index, list] : by_node) {
      auto& node = model.nodes[static_cast<std::size_t>(node_index)];
      // A new mesh per node: the original may be shared with other nodes.
      tinygltf::Mesh mesh = model.meshes[static_cast<std::size_t>(node.mesh)];
      mesh.weights.clear();
      Json extras = objectExtras(impl, "meshes", node.mesh);
      if (extras.is_object()) {
        extras.erase("targetNames");
        if (extras.empty()) extras = nullptr;
      }
      mesh.extras = extras.is_null() ? tinygltf::Value() : jsonToValue(extras);
      for (auto& primitive : mesh.primitives) {
        for (auto it = primitive.attributes.begin(); it != primitive.attributes.end();) {
          const bool skinning =
              it->first.rfind("JOINTS_", 0) == 0 || it->first.rfind("WEIGHTS_", 0) == 0;
          it = skinning || it->first == "TANGENT" ? primitive.attributes.erase(it) : std::next(it);
        }
        primitive.targets.clear();
      }
      for (const DeformedPrimitive* d : list) {
        auto& primitive =
            mesh.primitives[static_cast<std::size_t>(impl.primitives[d->primitive].primitive)];
        primitive.attributes["POSITION"] = addFloatAccessor(impl, d->positions, TINYGLTF_TYPE_VEC3,
                                                            true, TINYGLTF_TARGET_ARRAY_BUFFER);
        if (d->normals.empty()) {
          primitive.attributes.erase("NORMAL");
        } else {
          primitive.attributes["NORMAL"] =
              addFloatAccessor(impl, unitNormals(d->normals), TINYGLTF_TYPE_VEC3, false,
                               TINYGLTF_TARGET_ARRAY_BUFFER);
        }
      }
      model.meshes.push_back(std::move(mesh));
      node.mesh = static_cast<int>(model.meshes.size() - 1);
      node.skin = -1;
      node.weights.clear();
      markDirty(impl, "nodes", node_index);
    }
    std::vector<Diagnostic> ignored;  // the same file was read before; only the list changes
    readScene(impl, ignored);
    return std::nullopt;
  } catch (const std::exception& e) {
    return sceneError(impl, std::string("internal error while replacing meshes: ") + e.what());
  }
}

std::string formatObj(const SceneDocument& document, std::span<const DeformedPrimitive> deformed) {
  const auto& impl = SceneAccess::get(document);
  std::string out = "# bulgekit: " + impl.name + "\n";
  std::size_t base = 1;
  for (const auto& d : deformed) {
    if (d.primitive >= impl.primitives.size()) continue;
    const auto& p = impl.primitives[d.primitive];
    const std::size_t vertices = p.geometry.vertexCount();
    if (d.positions.size() != vertices * 3) continue;
    const bool normals = d.normals.size() == vertices * 3;
    out += "o " + p.name + "\n";
    for (std::size_t v = 0; v < vertices; ++v) {
      out += "v";
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        appendNumber(out, d.positions[v * 3 + static_cast<std::size_t>(k)]);
      }
      out += '\n';
    }
    if (normals) {
      for (std::size_t v = 0; v < vertices; ++v) {
        out += "vn";
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          appendNumber(out, d.normals[v * 3 + static_cast<std::size_t>(k)]);
        }
        out += '\n';
      }
    }
    const auto& indices = p.geometry.indices;
    const std::size_t corners = indices.empty() ? vertices : indices.size();
    for (std::size_t c = 0; c + 2 < corners; c += 3) {
      out += "f";
      for (std::size_t k = 0; k < 3; ++k) {
        const std::size_t index = base + (indices.empty() ? c + k : indices[c + k]);
        out += ' ' + std::to_string(index);
        if (normals) out += "//" + std::to_string(index);
      }
      out += '\n';
    }
    base += vertices;
  }
  return out;
}

std::optional<Diagnostic> writeObj(const SceneDocument& document,
                                   std::span<const DeformedPrimitive> deformed,
                                   const std::filesystem::path& path) {
  const auto& impl = SceneAccess::get(document);
  try {
    if (auto error = checkDeformed(impl, deformed)) return error;
    const std::string text = formatObj(document, deformed);
    if (auto error = writeFileAtomically(path, text.data(), text.size())) {
      Diagnostic d;
      d.message = path.string() + ": " + *error;
      return d;
    }
    return std::nullopt;
  } catch (const std::exception& e) {
    Diagnostic d;
    d.message = path.string() + ": internal error while writing: " + e.what();
    return d;
  }
}

int morphTargetCount(const SceneDocument& document, int mesh) {
  const auto& model = SceneAccess::get(document).model;
  if (mesh < 0 || static_cast<std::size_t>(mesh) >= model.meshes.size()) return 0;
  const auto& primitives = model.meshes[static_cast<std::size_t>(mesh)].primitives;
  return primitives.empty() ? 0 : static_cast<int>(primitives[0].targets.size());
}

namespace {

std::vector<std::string> targetNames(const SceneDocument::Impl& impl, int mesh, std::size_t count) {
  std::vector<std::string> names(count);
  const Json extras = objectExtras(impl, "meshes", mesh);
  const Json* list = nullptr;
  if (extras.is_object()) {
    const auto it = extras.find("targetNames");
    if (it != extras.end() && it->is_array()) list = &*it;
  }
  for (std::size_t i = 0; i < count; ++i) {
    names[i] = list && i < list->size() && (*list)[i].is_string() ? (*list)[i].get<std::string>()
                                                                  : "target" + std::to_string(i);
  }
  return names;
}

}  // namespace

MorphTargetsAdded addMorphTargets(SceneDocument& document, std::size_t primitive,
                                  std::span<const MorphTarget> targets) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  MorphTargetsAdded result;
  try {
    if (primitive >= impl.primitives.size()) {
      result.error =
          sceneError(impl, "skinned primitive " + std::to_string(primitive) + " does not exist");
      return result;
    }
    const SkinnedPrimitive& p = impl.primitives[primitive];
    const std::size_t values = p.geometry.vertexCount() * 3;
    for (const auto& target : targets) {
      if (target.position_deltas.size() != values ||
          (!target.normal_deltas.empty() && target.normal_deltas.size() != values)) {
        result.error =
            sceneError(impl, p.name + ": morph target '" + target.name + "' has " +
                                 std::to_string(target.position_deltas.size()) + " position and " +
                                 std::to_string(target.normal_deltas.size()) +
                                 " normal values for " + std::to_string(values / 3) + " vertices");
        return result;
      }
      if (!finite(target.position_deltas) || !finite(target.normal_deltas)) {
        result.error =
            sceneError(impl, p.name + ": morph target '" + target.name + "' holds NaN or infinity");
        return result;
      }
    }
    const int mesh_index = p.mesh;
    auto& mesh = model.meshes[static_cast<std::size_t>(mesh_index)];
    const std::size_t before =
        mesh.primitives[static_cast<std::size_t>(p.primitive)].targets.size();
    const std::size_t added = targets.size();
    result.first_target = static_cast<int>(before);
    result.target_count = static_cast<int>(before + added);
    if (added == 0) return result;

    auto& own = mesh.primitives[static_cast<std::size_t>(p.primitive)];
    // glTF allows a target attribute only where the primitive has it.
    const bool has_normals = own.attributes.count("NORMAL") > 0;
    for (const auto& target : targets) {
      std::map<std::string, int> attributes;
      attributes["POSITION"] = addFloatAccessor(impl, target.position_deltas, TINYGLTF_TYPE_VEC3,
                                                true, TINYGLTF_TARGET_ARRAY_BUFFER);
      if (!target.normal_deltas.empty() && has_normals) {
        attributes["NORMAL"] = addFloatAccessor(impl, target.normal_deltas, TINYGLTF_TYPE_VEC3,
                                                false, TINYGLTF_TARGET_ARRAY_BUFFER);
      }
      own.targets.push_back(std::move(attributes));
    }
    // glTF: every primitive of a mesh has the same number of targets. The
    // others get targets that move nothing: an accessor without data is zeros.
    for (std::size_t k = 0; k < mesh.primitives.size(); ++k) {
      if (k == static_cast<std::size_t>(p.primitive)) continue;
      auto& other = mesh.primitives[k];
      const auto position = other.attributes.find("POSITION");
      std::size_t count = 1;
      if (position != other.attributes.end())
        count = model.accessors[static_cast<std::size_t>(position->second)].count;
      tinygltf::Accessor zeros;
      zeros.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      zeros.type = TINYGLTF_TYPE_VEC3;
      zeros.count = count;
      zeros.minValues = {0, 0, 0};
      zeros.maxValues = {0, 0, 0};
      model.accessors.push_back(zeros);
      const int zero_accessor = static_cast<int>(model.accessors.size() - 1);
      while (other.targets.size() < before + added)
        other.targets.push_back({{"POSITION", zero_accessor}});
    }
    mesh.weights.resize(before, 0.0);
    mesh.weights.resize(before + added, 0.0);

    std::vector<std::string> names = targetNames(impl, mesh_index, before);
    for (std::size_t t = 0; t < added; ++t) {
      names.push_back(targets[t].name.empty() ? "target" + std::to_string(before + t)
                                              : targets[t].name);
    }
    Json extras = objectExtras(impl, "meshes", mesh_index);
    if (!extras.is_object()) extras = Json::object();
    extras["targetNames"] = names;
    setObjectExtras(impl, "meshes", mesh_index, extras);
    markDirty(impl, "meshes", mesh_index);

    for (std::size_t n = 0; n < model.nodes.size(); ++n) {
      auto& node = model.nodes[n];
      if (node.mesh != mesh_index || node.weights.empty()) continue;
      node.weights.resize(before, 0.0);
      node.weights.resize(before + added, 0.0);
      markDirty(impl, "nodes", static_cast<int>(n));
    }

    // Existing morph-weight animations of this mesh now need a value for the
    // new targets too: pad every key with zeros.
    for (std::size_t a = 0; a < model.animations.size(); ++a) {
      auto& anim = model.animations[a];
      std::set<int> padded;
      for (const auto& channel : anim.channels) {
        if (channel.target_path != "weights" || channel.target_node < 0 ||
            model.nodes[static_cast<std::size_t>(channel.target_node)].mesh != mesh_index ||
            !padded.insert(channel.sampler).second) {
          continue;
        }
        auto& sampler = anim.samplers[static_cast<std::size_t>(channel.sampler)];
        std::vector<double> old;
        if (decodeAccessor(model, sampler.output, old) || before == 0) continue;
        const std::size_t groups = old.size() / before;
        std::vector<float> values;
        values.reserve(groups * (before + added));
        for (std::size_t g = 0; g < groups; ++g) {
          for (std::size_t i = 0; i < before; ++i)
            values.push_back(static_cast<float>(old[g * before + i]));
          values.insert(values.end(), added, 0.0f);
        }
        sampler.output = addFloatAccessor(impl, values, TINYGLTF_TYPE_SCALAR, false, 0);
      }
      if (!padded.empty()) markDirty(impl, "animations", static_cast<int>(a));
    }
    std::vector<Diagnostic> ignored;
    decodeAnimations(impl, ignored);
    return result;
  } catch (const std::exception& e) {
    result.error =
        sceneError(impl, std::string("internal error while adding morph targets: ") + e.what());
    return result;
  }
}

std::vector<MorphTarget> readMorphTargets(const SceneDocument& document, std::size_t primitive) {
  const auto& impl = SceneAccess::get(document);
  std::vector<MorphTarget> out;
  if (primitive >= impl.primitives.size()) return out;
  const auto& p = impl.primitives[primitive];
  const auto& gltf_primitive = impl.model.meshes[static_cast<std::size_t>(p.mesh)]
                                   .primitives[static_cast<std::size_t>(p.primitive)];
  const auto names = targetNames(impl, p.mesh, gltf_primitive.targets.size());
  for (std::size_t t = 0; t < gltf_primitive.targets.size(); ++t) {
    MorphTarget target;
    target.name = names[t];
    const auto read = [&](const char* attribute, std::vector<float>& into) {
      const auto it = gltf_primitive.targets[t].find(attribute);
      if (it == gltf_primitive.targets[t].end()) return;
      std::vector<double> values;
      if (decodeAccessor(impl.model, it->second, values)) return;
      into.assign(values.begin(), values.end());
    };
    read("POSITION", target.position_deltas);
    read("NORMAL", target.normal_deltas);
    out.push_back(std::move(target));
  }
  return out;
}

MorphAnimationAdded addMorphWeightAnimation(SceneDocument& document, int mesh_node,
                                            std::span<const double> times,
                                            std::span<const float> weights, int animation,
                                            std::string_view new_name) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  MorphAnimationAdded result;
  const auto fail = [&](std::string message) {
    result.error = sceneError(impl, std::move(message));
    return result;
  };
  try {
    if (mesh_node < 0 || static_cast<std::size_t>(mesh_node) >= model.nodes.size()) {
      return fail("node " + std::to_string(mesh_node) + " does not exist");
    }
    const auto& node = model.nodes[static_cast<std::size_t>(mesh_node)];
    const std::string node_name =
        node.name.empty() ? "node" + std::to_string(mesh_node) : node.name;
    const int targets = morphTargetCount(document, node.mesh);
    if (node.mesh < 0 || targets == 0)
      return fail("node '" + node_name + "' has no mesh with morph targets");
    if (times.empty()) return fail("a morph-weight animation needs at least one keyframe time");
    std::vector<float> input(times.begin(), times.end());
    for (std::size_t k = 0; k < input.size(); ++k) {
      if (!std::isfinite(times[k]) || times[k] < 0)
        return fail("keyframe time " + std::to_string(times[k]) + " is not a finite time >= 0");
      if (k > 0 && !(input[k] > input[k - 1]))
        return fail("keyframe times must strictly increase (as 32-bit floats)");
    }
    if (weights.size() != times.size() * static_cast<std::size_t>(targets)) {
      return fail(std::to_string(weights.size()) + " morph weights for " +
                  std::to_string(times.size()) + " keyframes of " + std::to_string(targets) +
                  " targets");
    }
    if (!std::all_of(weights.begin(), weights.end(), [](float w) { return std::isfinite(w); })) {
      return fail("morph weights hold NaN or infinity");
    }
    if (animation != -1) {
      if (animation < 0 || static_cast<std::size_t>(animation) >= model.animations.size()) {
        return fail("animation " + std::to_string(animation) + " does not exist");
      }
      for (const auto& channel : model.animations[static_cast<std::size_t>(animation)].channels) {
        if (channel.target_node == mesh_node && channel.target_path == "weights") {
          return fail("animation " + std::to_string(animation) +
                      " already animates the morph weights of node '" + node_name + "'");
        }
      }
    }
    tinygltf::AnimationSampler sampler;
    sampler.input = addFloatAccessor(impl, input, TINYGLTF_TYPE_SCALAR, true, 0);
    sampler.output = addFloatAccessor(impl, std::vector<float>(weights.begin(), weights.end()),
                                      TINYGLTF_TYPE_SCALAR, false, 0);
    sampler.interpolation = "LINEAR";
    if (animation == -1) {
      tinygltf::Animation added;
      added.name = std::string(new_name);
      model.animations.push_back(std::move(added));
      animation = static_cast<int>(model.animations.size() - 1);
    }
    auto& anim = model.animations[static_cast<std::size_t>(animation)];
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(anim.samplers.size());
    channel.target_node = mesh_node;
    channel.target_path = "weights";
    anim.samplers.push_back(std::move(sampler));
    anim.channels.push_back(std::move(channel));
    markDirty(impl, "animations", animation);
    std::vector<Diagnostic> ignored;
    decodeAnimations(impl, ignored);
    result.animation = animation;
    return result;
  } catch (const std::exception& e) {
    return fail(std::string("internal error while adding a morph-weight animation: ") + e.what());
  }
}

}  // namespace bulgekit
