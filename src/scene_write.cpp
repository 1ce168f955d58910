// The scene layer: writing results (morph targets and their weight animation).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>

#include "bulgekit/deformer.h"
#include "bulgekit/scene.h"
#include "scene_impl.h"
#include "scene_write.h"

namespace bulgekit {

int morphTargetCount(const SceneDocument& document, int mesh) {
  const auto& model = SceneAccess::get(document).model;
  if (mesh < 0 || static_cast<std::size_t>(mesh) >= model.meshes.size()) return 0;
  const auto& primitives = model.meshes[static_cast<std::size_t>(mesh)].primitives;
  return primitives.empty() ? 0 : static_cast<int>(primitives[0].targets.size());
}

namespace {

std::vector<std::string> targetNames(const SceneImpl& impl, int mesh, std::size_t count) {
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

namespace {

// The extension named in extensionsUsed and extensionsRequired, in the model
// and in the source JSON, which the writer copies over the model's lists.
void requireExtension(SceneImpl& impl, const std::string& name) {
  for (auto* list : {&impl.model.extensionsUsed, &impl.model.extensionsRequired}) {
    if (std::find(list->begin(), list->end(), name) == list->end()) list->push_back(name);
  }
  if (!impl.source.is_object()) return;
  for (const char* key : {"extensionsUsed", "extensionsRequired"}) {
    const auto it = impl.source.find(key);
    if (it == impl.source.end()) {
      // The source had none: the model's list is written as it is.
      continue;
    }
    if (!it->is_array()) *it = Json::array();
    if (std::find(it->begin(), it->end(), Json(name)) == it->end()) it->push_back(name);
  }
}

void appendRaw(std::vector<unsigned char>& out, const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  out.insert(out.end(), p, p + size);
}

// One attribute of a morph target (3 deltas per vertex) as an accessor:
// float or normalized int16 (`scale` > 0: the value written is delta/scale),
// dense or sparse, whichever is smaller (docs/baking.md).
int addDeltaAccessor(SceneImpl& impl, const std::vector<float>& deltas, bool with_bounds,
                     double scale, bool& sparse, int& index_type) {
  const std::size_t count = deltas.size() / 3;
  const bool quantized = scale > 0;
  std::vector<std::int16_t> q;
  if (quantized) {
    q.resize(deltas.size());
    for (std::size_t i = 0; i < deltas.size(); ++i) {
      const double v = std::clamp(deltas[i] / scale, -1.0, 1.0);
      q[i] = static_cast<std::int16_t>(std::lround(v * 32767.0));
    }
  }
  const auto zero = [&](std::size_t i) { return quantized ? q[i] == 0 : deltas[i] == 0.0f; };
  std::vector<std::uint32_t> moved;
  for (std::size_t v = 0; v < count; ++v) {
    if (!zero(3 * v) || !zero(3 * v + 1) || !zero(3 * v + 2))
      moved.push_back(static_cast<std::uint32_t>(v));
  }
  const std::size_t last = moved.empty() ? 0 : moved.back();
  index_type = last < 256     ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE
               : last < 65536 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                              : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  const std::size_t index_size = last < 256 ? 1 : last < 65536 ? 2 : 4;
  // A vertex attribute's elements start 4-aligned: int16 VEC3 takes 8 bytes
  // in a dense view; sparse values are packed.
  const std::size_t dense_bytes = count * (quantized ? 8 : 12);
  const std::size_t sparse_bytes = moved.size() * (index_size + (quantized ? 6 : 12)) + 8;
  sparse = sparse_bytes < dense_bytes;

  tinygltf::Accessor accessor;
  accessor.componentType =
      quantized ? TINYGLTF_COMPONENT_TYPE_SHORT : TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.normalized = quantized;
  accessor.type = TINYGLTF_TYPE_VEC3;
  accessor.count = count;
  const auto value = [&](std::size_t i) -> double {
    return quantized ? static_cast<double>(q[i]) : static_cast<double>(deltas[i]);
  };
  if (with_bounds && count > 0) {
    accessor.minValues.assign(3, std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(3, -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < deltas.size(); ++i) {
      accessor.minValues[i % 3] = std::min(accessor.minValues[i % 3], value(i));
      accessor.maxValues[i % 3] = std::max(accessor.maxValues[i % 3], value(i));
    }
  }
  if (!sparse) {
    if (quantized) {
      std::vector<std::int16_t> padded(count * 4, 0);
      for (std::size_t v = 0; v < count; ++v)
        std::copy_n(q.begin() + static_cast<std::ptrdiff_t>(3 * v), 3,
                    padded.begin() + static_cast<std::ptrdiff_t>(4 * v));
      accessor.bufferView = appendBufferView(
          impl, padded.data(), padded.size() * sizeof(std::int16_t), TINYGLTF_TARGET_ARRAY_BUFFER);
      impl.model.bufferViews[static_cast<std::size_t>(accessor.bufferView)].byteStride = 8;
    } else {
      accessor.bufferView = appendBufferView(impl, deltas.data(), deltas.size() * sizeof(float),
                                             TINYGLTF_TARGET_ARRAY_BUFFER);
    }
  } else if (!moved.empty()) {
    std::vector<unsigned char> indices;
    std::vector<unsigned char> values;
    for (const std::uint32_t v : moved) {
      if (index_size == 1) {
        const auto i = static_cast<std::uint8_t>(v);
        appendRaw(indices, &i, 1);
      } else if (index_size == 2) {
        const auto i = static_cast<std::uint16_t>(v);
        appendRaw(indices, &i, 2);
      } else {
        appendRaw(indices, &v, 4);
      }
      if (quantized) {
        appendRaw(values, &q[3 * v], 6);
      } else {
        appendRaw(values, &deltas[3 * v], 12);
      }
    }
    accessor.sparse.isSparse = true;
    accessor.sparse.count = static_cast<int>(moved.size());
    accessor.sparse.indices.bufferView = appendBufferView(impl, indices.data(), indices.size(), 0);
    accessor.sparse.indices.byteOffset = 0;
    accessor.sparse.indices.componentType = index_type;
    accessor.sparse.values.bufferView = appendBufferView(impl, values.data(), values.size(), 0);
    accessor.sparse.values.byteOffset = 0;
  }
  // else: nothing moves; an accessor without data is all zeros.
  impl.model.accessors.push_back(std::move(accessor));
  return static_cast<int>(impl.model.accessors.size() - 1);
}

}  // namespace

MorphTargetsAdded addMorphTargets(SceneDocument& document, std::size_t primitive,
                                  std::span<const MorphTarget> targets,
                                  const MorphTargetOptions& options) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  MorphTargetsAdded result;
  try {
    if (primitive >= impl.primitives.size()) {
      result.diagnostics.push_back(
          sceneError(impl, "skinned primitive " + std::to_string(primitive) + " does not exist"));
      return result;
    }
    const SkinnedPrimitive& p = impl.primitives[primitive];
    const std::size_t values = p.geometry.vertexCount() * 3;
    for (const auto& target : targets) {
      if (target.position_deltas.size() != values ||
          (!target.normal_deltas.empty() && target.normal_deltas.size() != values)) {
        result.diagnostics.push_back(
            sceneError(impl, p.name + ": morph target '" + target.name + "' has " +
                                 std::to_string(target.position_deltas.size()) + " position and " +
                                 std::to_string(target.normal_deltas.size()) +
                                 " normal values for " + std::to_string(values / 3) + " vertices"));
        return result;
      }
      if (!allFinite(target.position_deltas) || !allFinite(target.normal_deltas)) {
        result.diagnostics.push_back(sceneError(
            impl, p.name + ": morph target '" + target.name + "' holds NaN or infinity"));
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
      MorphTargetEncoding encoding;
      const bool normals = !target.normal_deltas.empty() && has_normals;
      double scale = 0;
      if (options.quantize) {
        // One scale for both attributes: they share the target's weight.
        for (float v : target.position_deltas) scale = std::max(scale, std::fabs(double(v)));
        if (normals) {
          for (float v : target.normal_deltas) scale = std::max(scale, std::fabs(double(v)));
        }
        if (scale == 0) scale = 1;
        encoding.quantized = true;
      }
      int index_type = 0;
      attributes["POSITION"] = addDeltaAccessor(impl, target.position_deltas, true, scale,
                                                encoding.sparse_positions, index_type);
      if (encoding.sparse_positions) encoding.index_component_type = index_type;
      if (normals) {
        attributes["NORMAL"] = addDeltaAccessor(impl, target.normal_deltas, false, scale,
                                                encoding.sparse_normals, index_type);
        if (encoding.sparse_normals)
          encoding.index_component_type = std::max(encoding.index_component_type, index_type);
      }
      own.targets.push_back(std::move(attributes));
      result.encodings.push_back(encoding);
      result.weight_scales.push_back(options.quantize ? scale : 1.0);
    }
    if (options.quantize) requireExtension(impl, "KHR_mesh_quantization");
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
      names.push_back(nameOr(targets[t].name, "target", static_cast<std::int64_t>(before + t)));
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
    result.diagnostics.push_back(
        sceneError(impl, std::string("internal error while adding morph targets: ") + e.what()));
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
    result.diagnostics.push_back(sceneError(impl, std::move(message)));
    return result;
  };
  try {
    if (mesh_node < 0 || static_cast<std::size_t>(mesh_node) >= model.nodes.size()) {
      return fail("node " + std::to_string(mesh_node) + " does not exist");
    }
    const auto& node = model.nodes[static_cast<std::size_t>(mesh_node)];
    const std::string node_name = nodeNameIn(model, mesh_node);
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
    const int key_times = addFloatAccessor(impl, input, TINYGLTF_TYPE_SCALAR, true, 0);
    const int key_values = addFloatAccessor(
        impl, std::vector<float>(weights.begin(), weights.end()), TINYGLTF_TYPE_SCALAR, false, 0);
    if (animation == -1) {
      tinygltf::Animation added;
      added.name = std::string(new_name);
      model.animations.push_back(std::move(added));
      animation = static_cast<int>(model.animations.size() - 1);
    }
    addLinearChannel(model.animations[static_cast<std::size_t>(animation)], key_times, key_values,
                     mesh_node, "weights");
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
