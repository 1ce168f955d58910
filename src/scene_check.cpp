// The Checker: what tinygltf read, checked against glTF 2.0 before bulgekit uses
// any of it (references in range, buffer views inside their buffers, values finite).
#include <algorithm>
#include <set>

#include "quoting.h"
#include "scene_impl.h"
#include "scene_read.h"

namespace bulgekit {

namespace {

// Extensions that change how geometry or animation data is stored; a file that
// requires any other extension only changes looks, which bulgekit passes through.
bool isUnsupportedRequiredExtension(const std::string& name) {
  static const std::set<std::string> kPassThrough = {"KHR_mesh_quantization",
                                                     "KHR_texture_transform",
                                                     "KHR_texture_basisu",
                                                     "EXT_texture_webp",
                                                     "EXT_texture_avif",
                                                     "KHR_materials_unlit",
                                                     "KHR_materials_emissive_strength",
                                                     "KHR_materials_ior",
                                                     "KHR_materials_specular",
                                                     "KHR_materials_transmission",
                                                     "KHR_materials_volume",
                                                     "KHR_materials_clearcoat",
                                                     "KHR_materials_sheen",
                                                     "KHR_materials_iridescence",
                                                     "KHR_materials_anisotropy",
                                                     "KHR_materials_dispersion",
                                                     "KHR_materials_pbrSpecularGlossiness",
                                                     "KHR_lights_punctual",
                                                     "KHR_materials_variants"};
  return kPassThrough.count(name) == 0;
}

class Checker {
 public:
  Checker(const SceneImpl& impl, std::vector<Diagnostic>& out)
      : impl_(impl), model_(impl.model), out_(out) {}

  bool run() {
    checkExtensions();
    checkBufferViews();
    for (std::size_t i = 0; i < model_.accessors.size(); ++i) {
      if (auto e = checkAccessor(model_, static_cast<int>(i))) error(*e);
    }
    checkMeshes();
    checkNodes();
    checkSkins();
    checkScenes();
    checkAnimations();
    checkMaterials();
    return ok_;
  }

 private:
  void error(std::string message) {
    out_.push_back(sceneError(impl_, std::move(message)));
    ok_ = false;
  }

  bool inRange(int index, std::size_t size) const {
    return index >= 0 && static_cast<std::size_t>(index) < size;
  }

  // An optional reference (-1 = absent) that must be in range when present.
  void reference(int index, std::size_t size, const std::string& what, const char* kind) {
    if (index != -1 && !inRange(index, size)) {
      error(what + " refers to " + kind + " " + std::to_string(index) + ", but there are " +
            std::to_string(size));
    }
  }

  void checkExtensions() {
    for (const auto& name : model_.extensionsRequired) {
      if (isUnsupportedRequiredExtension(name)) {
        error("requires the extension " + name + ", which bulgekit does not support");
      }
    }
  }

  void checkBufferViews() {
    for (std::size_t i = 0; i < model_.bufferViews.size(); ++i) {
      const auto& view = model_.bufferViews[i];
      const std::string what = "bufferView " + std::to_string(i);
      if (!inRange(view.buffer, model_.buffers.size())) {
        error(what + " refers to buffer " + std::to_string(view.buffer) + ", but there are " +
              std::to_string(model_.buffers.size()));
        continue;
      }
      const auto& buffer = model_.buffers[static_cast<std::size_t>(view.buffer)];
      if (view.byteLength == 0) error(what + " has byteLength 0");
      if (Wide(view.byteOffset) + Wide(view.byteLength) > Wide(buffer.data.size())) {
        error(what + " runs past the end of buffer " + std::to_string(view.buffer) + " (bytes " +
              std::to_string(view.byteOffset) + " + " + std::to_string(view.byteLength) + " of " +
              std::to_string(buffer.data.size()) + ")");
      }
    }
  }

  void checkMeshes() {
    for (std::size_t m = 0; m < model_.meshes.size(); ++m) {
      const auto& mesh = model_.meshes[m];
      const std::string name = "mesh " + std::to_string(m);
      if (mesh.primitives.empty()) error(name + " has no primitives");
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
        const auto& primitive = mesh.primitives[p];
        const std::string what = name + " primitive " + std::to_string(p);
        for (const auto& [attribute, accessor] : primitive.attributes) {
          if (!inRange(accessor, model_.accessors.size())) {
            error(what + ": attribute " + attribute + " refers to accessor " +
                  std::to_string(accessor) + ", but there are " +
                  std::to_string(model_.accessors.size()));
          }
        }
        reference(primitive.indices, model_.accessors.size(), what + ": indices", "accessor");
        reference(primitive.material, model_.materials.size(), what, "material");
        for (std::size_t t = 0; t < primitive.targets.size(); ++t) {
          for (const auto& [attribute, accessor] : primitive.targets[t]) {
            if (!inRange(accessor, model_.accessors.size())) {
              error(what + ": morph target " + std::to_string(t) + " " + attribute +
                    " refers to accessor " + std::to_string(accessor) + ", but there are " +
                    std::to_string(model_.accessors.size()));
            }
          }
        }
        if (primitive.mode < -1 || primitive.mode > TINYGLTF_MODE_TRIANGLE_FAN) {
          error(what + " has an unknown mode " + std::to_string(primitive.mode));
        }
      }
    }
  }

  void checkNodes() {
    const std::size_t n = model_.nodes.size();
    std::vector<int> parent(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& node = model_.nodes[i];
      const std::string what =
          "node " + std::to_string(i) +
          (node.name.empty() ? std::string() : " (" + quoteValue(node.name) + ")");
      reference(node.mesh, model_.meshes.size(), what, "mesh");
      reference(node.skin, model_.skins.size(), what, "skin");
      reference(node.camera, model_.cameras.size(), what, "camera");
      for (int child : node.children) {
        if (!inRange(child, n)) {
          error(what + " has child " + std::to_string(child) + ", but there are " +
                std::to_string(n) + " nodes");
        } else if (parent[static_cast<std::size_t>(child)] != -1) {
          error("node " + std::to_string(child) + " has two parents (nodes " +
                std::to_string(parent[static_cast<std::size_t>(child)]) + " and " +
                std::to_string(i) + ")");
        } else if (static_cast<std::size_t>(child) == i) {
          error(what + " is its own child");
        } else {
          parent[static_cast<std::size_t>(child)] = static_cast<int>(i);
        }
      }
      const auto sized = [&](const std::vector<double>& v, std::size_t size, const char* key) {
        if (!v.empty() && v.size() != size) {
          error(what + ": " + key + " has " + std::to_string(v.size()) + " numbers, not " +
                std::to_string(size));
        } else if (!allFinite(v)) {
          error(what + ": " + key + " holds NaN or infinity");
        }
      };
      sized(node.matrix, 16, "matrix");
      sized(node.translation, 3, "translation");
      sized(node.rotation, 4, "rotation");
      sized(node.scale, 3, "scale");
      if (node.rotation.size() == 4 && allFinite(node.rotation)) {
        const double length2 =
            node.rotation[0] * node.rotation[0] + node.rotation[1] * node.rotation[1] +
            node.rotation[2] * node.rotation[2] + node.rotation[3] * node.rotation[3];
        if (length2 < 1e-12) error(what + ": rotation is a zero quaternion");
      }
      if (!allFinite(node.weights)) error(what + ": weights hold NaN or infinity");
    }
    if (!ok_) return;
    // With at most one parent each, the nodes not reachable from a root are
    // exactly those on or below a cycle.
    std::vector<char> seen(n, 0);
    std::vector<int> stack;
    for (std::size_t i = 0; i < n; ++i) {
      if (parent[i] == -1) stack.push_back(static_cast<int>(i));
    }
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      seen[static_cast<std::size_t>(node)] = 1;
      for (int child : model_.nodes[static_cast<std::size_t>(node)].children)
        stack.push_back(child);
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!seen[i]) {
        error("node " + std::to_string(i) + " is part of a cycle in the node hierarchy");
        break;
      }
    }
  }

  void checkSkins() {
    for (std::size_t s = 0; s < model_.skins.size(); ++s) {
      const auto& skin = model_.skins[s];
      const std::string what =
          "skin " + std::to_string(s) +
          (skin.name.empty() ? std::string() : " (" + quoteValue(skin.name) + ")");
      if (skin.joints.empty()) error(what + " has no joints");
      std::set<int> unique;
      for (int joint : skin.joints) {
        if (!inRange(joint, model_.nodes.size())) {
          error(what + " has joint " + std::to_string(joint) + ", but there are " +
                std::to_string(model_.nodes.size()) + " nodes");
        } else if (!unique.insert(joint).second) {
          error(what + " lists node " + std::to_string(joint) + " twice");
        }
      }
      reference(skin.skeleton, model_.nodes.size(), what + ": skeleton", "node");
      reference(skin.inverseBindMatrices, model_.accessors.size(), what + ": inverseBindMatrices",
                "accessor");
    }
  }

  void checkScenes() {
    for (std::size_t s = 0; s < model_.scenes.size(); ++s) {
      for (int node : model_.scenes[s].nodes) {
        if (!inRange(node, model_.nodes.size())) {
          error("scene " + std::to_string(s) + " refers to node " + std::to_string(node) +
                ", but there are " + std::to_string(model_.nodes.size()));
        }
      }
    }
    reference(model_.defaultScene, model_.scenes.size(), "the default scene", "scene");
  }

  void checkAnimations() {
    for (std::size_t a = 0; a < model_.animations.size(); ++a) {
      const auto& animation = model_.animations[a];
      const std::string what = "animation " + std::to_string(a);
      for (std::size_t c = 0; c < animation.channels.size(); ++c) {
        const auto& channel = animation.channels[c];
        const std::string where = what + " channel " + std::to_string(c);
        if (!inRange(channel.sampler, animation.samplers.size())) {
          error(where + " refers to sampler " + std::to_string(channel.sampler) +
                ", but there are " + std::to_string(animation.samplers.size()));
        }
        reference(channel.target_node, model_.nodes.size(), where, "node");
      }
      for (std::size_t s = 0; s < animation.samplers.size(); ++s) {
        const auto& sampler = animation.samplers[s];
        const std::string where = what + " sampler " + std::to_string(s);
        if (!inRange(sampler.input, model_.accessors.size())) {
          error(where + ": input refers to accessor " + std::to_string(sampler.input) +
                ", but there are " + std::to_string(model_.accessors.size()));
        }
        if (!inRange(sampler.output, model_.accessors.size())) {
          error(where + ": output refers to accessor " + std::to_string(sampler.output) +
                ", but there are " + std::to_string(model_.accessors.size()));
        }
        if (sampler.interpolation != "LINEAR" && sampler.interpolation != "STEP" &&
            sampler.interpolation != "CUBICSPLINE") {
          error(where + " has unknown interpolation " + quoteValue(sampler.interpolation));
        }
      }
    }
  }

  void checkMaterials() {
    for (std::size_t t = 0; t < model_.textures.size(); ++t) {
      const std::string what = "texture " + std::to_string(t);
      reference(model_.textures[t].source, model_.images.size(), what, "image");
      reference(model_.textures[t].sampler, model_.samplers.size(), what, "sampler");
    }
    for (std::size_t i = 0; i < model_.images.size(); ++i) {
      reference(model_.images[i].bufferView, model_.bufferViews.size(),
                "image " + std::to_string(i), "bufferView");
    }
    for (std::size_t m = 0; m < model_.materials.size(); ++m) {
      const auto& material = model_.materials[m];
      const std::string what = "material " + std::to_string(m);
      const std::size_t textures = model_.textures.size();
      reference(material.pbrMetallicRoughness.baseColorTexture.index, textures, what, "texture");
      reference(material.pbrMetallicRoughness.metallicRoughnessTexture.index, textures, what,
                "texture");
      reference(material.normalTexture.index, textures, what, "texture");
      reference(material.occlusionTexture.index, textures, what, "texture");
      reference(material.emissiveTexture.index, textures, what, "texture");
    }
  }

  const SceneImpl& impl_;
  const tinygltf::Model& model_;
  std::vector<Diagnostic>& out_;
  bool ok_ = true;
};

}  // namespace

bool checkModel(const SceneImpl& impl, std::vector<Diagnostic>& out) {
  return Checker(impl, out).run();
}

}  // namespace bulgekit
