// Reading the skinned primitives of a scene: their attributes, indices and
// skin influences, checked and normalised into SkinnedMesh.
#include <algorithm>
#include <cmath>

#include "quoting.h"
#include "scene_impl.h"
#include "scene_read.h"

namespace bulgekit {

namespace {

// |sum of weights - 1| above which a vertex counts as not normalised. Float
// weights that were normalised in single precision are well inside it.
constexpr double kWeightTolerance = 1e-4;

struct AttributeRead {
  std::vector<double> values;
  bool present = false;
};

class PrimitiveReader {
 public:
  PrimitiveReader(SceneImpl& impl, std::vector<Diagnostic>& out)
      : impl_(impl), model_(impl.model), out_(out) {
    quantized_ = std::find(model_.extensionsUsed.begin(), model_.extensionsUsed.end(),
                           "KHR_mesh_quantization") != model_.extensionsUsed.end();
  }

  bool read() {
    impl_.primitives.clear();
    for (std::size_t n = 0; n < model_.nodes.size(); ++n) {
      const auto& node = model_.nodes[n];
      if (node.mesh < 0 || node.skin < 0) continue;
      const auto& mesh = model_.meshes[static_cast<std::size_t>(node.mesh)];
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
        readPrimitive(static_cast<int>(n), node.mesh, static_cast<int>(p));
      }
    }
    if (renormalised_ > 0) {
      out_.push_back(sceneWarning(impl_, "skin weights of " + std::to_string(renormalised_) +
                                             (renormalised_ == 1 ? " vertex do" : " vertices do") +
                                             " not sum to 1 and were renormalised"));
    }
    if (unweighted_ > 0) {
      out_.push_back(sceneWarning(
          impl_,
          std::to_string(unweighted_) + (unweighted_ == 1 ? " vertex has" : " vertices have") +
              " no skin weight and " + (unweighted_ == 1 ? "was" : "were") +
              " bound to the first joint of " + (unweighted_ == 1 ? "its" : "their") + " skin"));
    }
    return ok_;
  }

 private:
  void error(const std::string& where, std::string message) {
    out_.push_back(sceneError(impl_, where + ": " + std::move(message)));
    ok_ = false;
  }

  // Reads attribute `name`, checking type and component type; nullopt on error.
  std::optional<AttributeRead> attribute(const tinygltf::Primitive& primitive,
                                         const std::string& where, const std::string& name,
                                         int type, const std::vector<std::pair<int, bool>>& allowed,
                                         const std::string& allowed_text) {
    AttributeRead read;
    const auto it = primitive.attributes.find(name);
    if (it == primitive.attributes.end()) return read;
    read.present = true;
    const auto& accessor = model_.accessors[static_cast<std::size_t>(it->second)];
    const std::string what = name + " (accessor " + std::to_string(it->second) + ")";
    if (accessor.type != type) {
      error(where, what + " is " + typeName(accessor.type) + ", not " + typeName(type));
      return std::nullopt;
    }
    const bool allowed_type =
        std::any_of(allowed.begin(), allowed.end(), [&](const std::pair<int, bool>& a) {
          return a.first == accessor.componentType && a.second == accessor.normalized;
        });
    if (!allowed_type) {
      error(where, what + " has component type " + componentName(accessor.componentType) +
                       (accessor.normalized ? " (normalized)" : "") + "; " + name + " must be " +
                       allowed_text);
      return std::nullopt;
    }
    if (auto e = decodeAccessor(model_, it->second, read.values)) {
      error(where, *e);
      return std::nullopt;
    }
    if (!allFinite(read.values)) {
      error(where, what + " holds NaN or infinity");
      return std::nullopt;
    }
    return read;
  }

  // One primitive, in four phases: its mode, its attributes, its indices, its influences. Each
  // phase reports what it finds wrong and says whether to go on.
  void readPrimitive(int node, int mesh_index, int primitive_index) {
    const auto& mesh = model_.meshes[static_cast<std::size_t>(mesh_index)];
    const auto& primitive = mesh.primitives[static_cast<std::size_t>(primitive_index)];
    const int skin_index = model_.nodes[static_cast<std::size_t>(node)].skin;
    const std::string mesh_name = nameOr(mesh.name, "mesh", mesh_index);
    const std::string where =
        "mesh " + quoteValue(mesh_name) + " primitive " + std::to_string(primitive_index);
    if (!isTriangles(primitive, where)) return;
    const auto attributes = readAttributes(primitive, where, node);
    if (!attributes) return;

    SkinnedPrimitive out;
    out.node = node;
    out.mesh = mesh_index;
    out.primitive = primitive_index;
    out.skin = skin_index;
    out.name = mesh_name + "[" + std::to_string(primitive_index) + "]";
    SkinnedMesh& geometry = out.geometry;
    geometry.positions.assign(attributes->position.values.begin(),
                              attributes->position.values.end());
    geometry.normals.assign(attributes->normal.values.begin(), attributes->normal.values.end());
    const std::size_t vertices = attributes->vertices();
    if (!readIndices(primitive, where, vertices, geometry)) return;
    if (!readInfluences(*attributes, skin_index, where, geometry)) return;
    impl_.primitives.push_back(std::move(out));
  }

  // Phase 1: only triangles are read; any other mode is skipped with a warning.
  bool isTriangles(const tinygltf::Primitive& primitive, const std::string& where) {
    const int mode = primitive.mode == -1 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode == TINYGLTF_MODE_TRIANGLES) return true;
    static const char* const kModes[] = {"POINTS",    "LINES",          "LINE_LOOP",   "LINE_STRIP",
                                         "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
    out_.push_back(sceneWarning(
        impl_, where + ": mode " + kModes[mode] + " is not supported (only TRIANGLES); skipped"));
    return false;
  }

  struct Attributes {
    AttributeRead position, normal, joints0, weights0, joints1, weights1;
    std::size_t vertices() const { return position.values.size() / 3; }
  };

  // Phase 2: the vertex attributes, each of a type glTF allows (KHR_mesh_quantization widens
  // POSITION and NORMAL), with the joints and weights a skinned primitive needs, all of one count.
  std::optional<Attributes> readAttributes(const tinygltf::Primitive& primitive,
                                           const std::string& where, int node) {
    using Allowed = std::vector<std::pair<int, bool>>;
    Allowed position_types = {{kFloat, false}};
    Allowed normal_types = {{kFloat, false}};
    std::string position_text = "FLOAT";
    std::string normal_text = "FLOAT";
    if (quantized_) {
      position_types.insert(position_types.end(), {{kByte, false},
                                                   {kByte, true},
                                                   {kUnsignedByte, false},
                                                   {kUnsignedByte, true},
                                                   {kShort, false},
                                                   {kShort, true},
                                                   {kUnsignedShort, false},
                                                   {kUnsignedShort, true}});
      normal_types.insert(normal_types.end(), {{kByte, true}, {kShort, true}});
      position_text = "FLOAT, or (KHR_mesh_quantization) a byte or short";
      normal_text = "FLOAT, or (KHR_mesh_quantization) a normalized byte or short";
    }
    const Allowed joint_types = {{kUnsignedByte, false}, {kUnsignedShort, false}};
    const Allowed weight_types = {{kFloat, false}, {kUnsignedByte, true}, {kUnsignedShort, true}};
    const std::string joint_text = "UNSIGNED_BYTE or UNSIGNED_SHORT";
    const std::string weight_text = "FLOAT, or normalized UNSIGNED_BYTE or UNSIGNED_SHORT";

    auto position =
        attribute(primitive, where, "POSITION", TINYGLTF_TYPE_VEC3, position_types, position_text);
    if (!position) return std::nullopt;
    if (!position->present) {
      error(where, "has no POSITION attribute");
      return std::nullopt;
    }
    auto normal =
        attribute(primitive, where, "NORMAL", TINYGLTF_TYPE_VEC3, normal_types, normal_text);
    auto joints0 =
        attribute(primitive, where, "JOINTS_0", TINYGLTF_TYPE_VEC4, joint_types, joint_text);
    auto weights0 =
        attribute(primitive, where, "WEIGHTS_0", TINYGLTF_TYPE_VEC4, weight_types, weight_text);
    auto joints1 =
        attribute(primitive, where, "JOINTS_1", TINYGLTF_TYPE_VEC4, joint_types, joint_text);
    auto weights1 =
        attribute(primitive, where, "WEIGHTS_1", TINYGLTF_TYPE_VEC4, weight_types, weight_text);
    if (!normal || !joints0 || !weights0 || !joints1 || !weights1) return std::nullopt;
    const std::size_t vertices = position->values.size() / 3;
    if (!joints0->present || !weights0->present) {
      error(where, std::string("is used with a skin by node ") + quoteValue(nodeNameOf(node)) +
                       " but has no " + (joints0->present ? "WEIGHTS_0" : "JOINTS_0") +
                       " attribute");
      return std::nullopt;
    }
    if (joints1->present != weights1->present) {
      error(where, std::string("has ") + (joints1->present ? "JOINTS_1 without WEIGHTS_1"
                                                           : "WEIGHTS_1 without JOINTS_1"));
      return std::nullopt;
    }
    if (primitive.attributes.count("JOINTS_2") || primitive.attributes.count("WEIGHTS_2")) {
      out_.push_back(sceneWarning(
          impl_, where + ": more than 8 influences per vertex; JOINTS_2 and above are ignored"));
    }
    const auto same_count = [&](const AttributeRead& read, int width, const char* what) {
      if (read.present && read.values.size() / static_cast<std::size_t>(width) != vertices) {
        error(where, std::string(what) + " has " +
                         std::to_string(read.values.size() / static_cast<std::size_t>(width)) +
                         " elements but POSITION has " + std::to_string(vertices));
        return false;
      }
      return true;
    };
    if (!same_count(*normal, 3, "NORMAL") || !same_count(*joints0, 4, "JOINTS_0") ||
        !same_count(*weights0, 4, "WEIGHTS_0") || !same_count(*joints1, 4, "JOINTS_1") ||
        !same_count(*weights1, 4, "WEIGHTS_1")) {
      return std::nullopt;
    }
    return Attributes{std::move(*position), std::move(*normal),  std::move(*joints0),
                      std::move(*weights0), std::move(*joints1), std::move(*weights1)};
  }

  // Phase 3: the triangle indices, each naming a vertex; without them, the vertices in threes.
  bool readIndices(const tinygltf::Primitive& primitive, const std::string& where,
                   std::size_t vertices, SkinnedMesh& geometry) {
    if (primitive.indices < 0) {
      if (vertices % 3 == 0) return true;
      error(where,
            "has no indices and " + std::to_string(vertices) + " vertices, not a multiple of 3");
      return false;
    }
    const auto& accessor = model_.accessors[static_cast<std::size_t>(primitive.indices)];
    const std::string what = "indices (accessor " + std::to_string(primitive.indices) + ")";
    if (accessor.type != TINYGLTF_TYPE_SCALAR || accessor.normalized ||
        (accessor.componentType != kUnsignedByte && accessor.componentType != kUnsignedShort &&
         accessor.componentType != kUnsignedInt)) {
      error(where, what + " must be SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT, not " +
                       typeName(accessor.type) + " " + componentName(accessor.componentType));
      return false;
    }
    std::vector<double> indices;
    if (auto e = decodeAccessor(model_, primitive.indices, indices)) {
      error(where, *e);
      return false;
    }
    if (indices.size() % 3 != 0) {
      error(where,
            what + " holds " + std::to_string(indices.size()) + " indices, not a multiple of 3");
      return false;
    }
    geometry.indices.resize(indices.size());
    for (std::size_t i = 0; i < indices.size(); ++i) {
      if (indices[i] >= static_cast<double>(vertices)) {
        error(where, what + ": index " + std::to_string(static_cast<std::uint64_t>(indices[i])) +
                         " at position " + std::to_string(i) + " is out of range (" +
                         std::to_string(vertices) + " vertices)");
        return false;
      }
      geometry.indices[i] = static_cast<std::uint32_t>(indices[i]);
    }
    return true;
  }

  // Phase 4: 4 or 8 influences per vertex, with weights that are not negative, name a joint of
  // the skin, and sum to 1 (renormalised, or all on the first joint when they sum to 0).
  bool readInfluences(const Attributes& attributes, int skin_index, const std::string& where,
                      SkinnedMesh& geometry) {
    const std::size_t vertices = attributes.vertices();
    const auto& skin = model_.skins[static_cast<std::size_t>(skin_index)];
    const std::size_t joint_count = skin.joints.size();
    const int influences = attributes.joints1.present ? 8 : 4;
    geometry.influences = influences;
    geometry.joints.resize(vertices * static_cast<std::size_t>(influences));
    geometry.weights.resize(vertices * static_cast<std::size_t>(influences));
    for (std::size_t v = 0; v < vertices; ++v) {
      double w[8];
      double j[8];
      for (int k = 0; k < influences; ++k) {
        const std::size_t at = v * 4 + static_cast<std::size_t>(k % 4);
        w[k] = k < 4 ? attributes.weights0.values[at] : attributes.weights1.values[at];
        j[k] = k < 4 ? attributes.joints0.values[at] : attributes.joints1.values[at];
      }
      double sum = 0;
      for (int k = 0; k < influences; ++k) {
        if (w[k] < 0) {
          error(where, "vertex " + std::to_string(v) + " has a negative skin weight");
          return false;
        }
        if (j[k] >= static_cast<double>(joint_count)) {
          if (w[k] > 0) {
            error(where, "vertex " + std::to_string(v) + " refers to joint " +
                             std::to_string(static_cast<std::uint64_t>(j[k])) + " but skin " +
                             quoteValue(skinNameOf(skin_index)) + " has " +
                             std::to_string(joint_count) + " joints");
            return false;
          }
          j[k] = 0;  // an unused slot; any valid joint will do
        }
        sum += w[k];
      }
      if (sum <= 0) {
        ++unweighted_;
        w[0] = 1;
        j[0] = 0;
        for (int k = 1; k < influences; ++k) w[k] = 0;
      } else if (std::abs(sum - 1.0) > kWeightTolerance) {
        ++renormalised_;
        for (int k = 0; k < influences; ++k) w[k] /= sum;
      }
      for (int k = 0; k < influences; ++k) {
        const std::size_t at =
            v * static_cast<std::size_t>(influences) + static_cast<std::size_t>(k);
        geometry.weights[at] = static_cast<float>(w[k]);
        geometry.joints[at] = static_cast<std::uint16_t>(j[k]);
      }
    }
    return true;
  }

  std::string nodeNameOf(int node) const { return nodeNameIn(model_, node); }
  std::string skinNameOf(int skin) const {
    return nameOr(model_.skins[static_cast<std::size_t>(skin)].name, "skin", skin);
  }

  SceneImpl& impl_;
  const tinygltf::Model& model_;
  std::vector<Diagnostic>& out_;
  bool quantized_ = false;
  bool ok_ = true;
  std::size_t renormalised_ = 0;
  std::size_t unweighted_ = 0;
};

}  // namespace

bool readPrimitives(SceneImpl& impl, std::vector<Diagnostic>& out) {
  return PrimitiveReader(impl, out).read();
}

}  // namespace bulgekit
