// The scene layer: writing deformed meshes into the scene, and OBJ.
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
#include "status.h"

namespace bulgekit {

namespace {

Status checkDeformed(const SceneImpl& impl, std::span<const DeformedPrimitive> deformed) {
  std::set<std::size_t> seen;
  for (const auto& d : deformed) {
    if (d.primitive >= impl.primitives.size()) {
      return errorStatus(sceneError(impl, "deformed primitive " + std::to_string(d.primitive) +
                                              " does not exist (the scene has " +
                                              std::to_string(impl.primitives.size()) +
                                              " skinned primitives)"));
    }
    const auto& p = impl.primitives[d.primitive];
    const std::size_t values = p.geometry.vertexCount() * 3;
    if (d.positions.size() != values) {
      return errorStatus(sceneError(impl, p.name + ": " + std::to_string(d.positions.size()) +
                                              " position values for " + std::to_string(values / 3) +
                                              " vertices"));
    }
    if (!d.normals.empty() && d.normals.size() != values) {
      return errorStatus(sceneError(impl, p.name + ": " + std::to_string(d.normals.size()) +
                                              " normal values for " + std::to_string(values / 3) +
                                              " vertices"));
    }
    if (!allFinite(d.positions) || !allFinite(d.normals))
      return errorStatus(sceneError(impl, p.name + ": " + std::string(kNonFiniteResultMessage)));
    if (!seen.insert(d.primitive).second)
      return errorStatus(sceneError(impl, p.name + " is listed twice"));
  }
  return {};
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

Status replaceWithDeformedMeshes(SceneDocument& document,
                                 std::span<const DeformedPrimitive> deformed, int animation,
                                 double time) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  try {
    if (Status checked = checkDeformed(impl, deformed); !checked.ok()) return checked;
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
    return {};
  } catch (const std::exception& e) {
    return errorStatus(
        sceneError(impl, std::string("internal error while replacing meshes: ") + e.what()));
  }
}

std::vector<DeformedPrimitive> deformedInWorldSpace(const SceneDocument& document,
                                                    std::span<const DeformedPrimitive> deformed,
                                                    int animation, double time) {
  const auto& impl = SceneAccess::get(document);
  const std::vector<Mat4> globals = nodeGlobalTransforms(document, animation, time);
  std::vector<DeformedPrimitive> out;
  out.reserve(deformed.size());
  for (const auto& d : deformed) {
    DeformedPrimitive world = d;
    if (d.primitive < impl.primitives.size()) {
      const int node = impl.primitives[d.primitive].node;
      const Mat4& m = globals[static_cast<std::size_t>(node)];
      // The inverse transpose carries normals; its linear part is enough.
      const Mat4 inv = inverse(m);
      for (std::size_t i = 0; i + 2 < world.positions.size(); i += 3) {
        const double x = d.positions[i], y = d.positions[i + 1], z = d.positions[i + 2];
        for (std::size_t r = 0; r < 3; ++r)
          world.positions[i + r] =
              static_cast<float>(m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r]);
      }
      for (std::size_t i = 0; i + 2 < world.normals.size(); i += 3) {
        const double x = d.normals[i], y = d.normals[i + 1], z = d.normals[i + 2];
        double n[3];
        for (std::size_t r = 0; r < 3; ++r)
          n[r] = inv[r * 4] * x + inv[r * 4 + 1] * y + inv[r * 4 + 2] * z;
        const double length = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (std::size_t r = 0; r < 3; ++r)
          world.normals[i + r] = static_cast<float>(length > 0 ? n[r] / length : 0.0);
      }
    }
    out.push_back(std::move(world));
  }
  return out;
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

Status writeObj(const SceneDocument& document, std::span<const DeformedPrimitive> deformed,
                const std::filesystem::path& path) {
  const auto& impl = SceneAccess::get(document);
  try {
    if (Status checked = checkDeformed(impl, deformed); !checked.ok()) return checked;
    const std::string text = formatObj(document, deformed);
    if (auto error = writeSceneBytes(path, text.data(), text.size()))
      return errorStatus(path.string() + ": " + *error);
    return {};
  } catch (const std::exception& e) {
    return errorStatus(path.string() + ": internal error while writing: " + e.what());
  }
}

}  // namespace bulgekit
