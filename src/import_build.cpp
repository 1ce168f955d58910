// The import (docs/import.md): an aiScene turned into a glTF SceneDocument,
// built from scratch as the demo arm is.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include "import_impl.h"
#include "scene_impl.h"

namespace bulgekit {

namespace {

// assimp matrices are row-major with the translation in the fourth column;
// glTF's are column-major. Uniform scaling of the whole scene only scales
// translations (every matrix is conjugated by the same scale).
Mat4 toMat4(const aiMatrix4x4& m, double scale) {
  const ai_real* rows[4] = {&m.a1, &m.b1, &m.c1, &m.d1};
  Mat4 out{};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[static_cast<std::size_t>(c * 4 + r)] = rows[r][c];
  out[12] *= scale;
  out[13] *= scale;
  out[14] *= scale;
  return out;
}

bool nearlyEqual(const Mat4& a, const Mat4& b, double tolerance) {
  for (std::size_t i = 0; i < 16; ++i)
    if (std::abs(a[i] - b[i]) > tolerance * (1 + std::abs(a[i]))) return false;
  return true;
}

struct MeshInstance {
  int node = -1;  // the glTF node that shows it
  unsigned mesh = 0;
  int skin = -1;  // index into Builder::skins
};

struct SkinGroup {
  int root = -1;
  Mat4 host_global = kIdentity;
  std::map<int, Mat4> inverse_binds;  // joint node -> inverse bind matrix
  std::set<int> bones;                // joints that carry weights somewhere
};

class Builder {
 public:
  Builder(const BuildInput& input, ImportResult& result, SceneImpl& impl)
      : in_(input), scene_(*input.scene), result_(result), impl_(impl) {}

  void run() {
    impl_.model.asset.version = "2.0";
    impl_.model.asset.generator = "bulgekit import";
    addNode(scene_.mRootNode, -1);
    globals_.resize(impl_.model.nodes.size());
    for (std::size_t i = 0; i < locals_.size(); ++i)
      globals_[i] = parents_[i] < 0
                        ? locals_[i]
                        : multiply(globals_[static_cast<std::size_t>(parents_[i])], locals_[i]);
    textured_materials_ = addImportedMaterials(in_, impl_, result_);
    collectInstances();
    for (const MeshInstance& instance : instances_) addMesh(instance);
    writeSkins();
    addImportedAnimations(in_, by_name_, impl_, result_);
    tinygltf::Scene gltf_scene;
    gltf_scene.name = importName(scene_.mRootNode->mName, "scene", 0);
    gltf_scene.nodes = {0};
    impl_.model.scenes.push_back(std::move(gltf_scene));
    impl_.model.defaultScene = 0;
    if (lost_weight_ > 0)
      result_.diagnostics.push_back(importWarning(
          in_.name, fmt::format("{} vertices had more than {} joint influences; the smallest were "
                                "dropped and the rest renormalised",
                                lost_weight_, in_.max_influences)));
    result_.vertices_lost_weight = lost_weight_;
  }

 private:
  void addNode(const aiNode* node, int parent) {
    const int index = static_cast<int>(impl_.model.nodes.size());
    tinygltf::Node gltf;
    gltf.name = importName(node->mName, "node", static_cast<unsigned>(index));
    aiVector3D scaling, position;
    aiQuaternion rotation;
    node->mTransformation.Decompose(scaling, rotation, position);
    const std::array<double, 3> t{position.x * in_.scale, position.y * in_.scale,
                                  position.z * in_.scale};
    const double qn = std::sqrt(rotation.x * rotation.x + rotation.y * rotation.y +
                                rotation.z * rotation.z + rotation.w * rotation.w);
    const std::array<double, 4> r = qn > 0 ? std::array<double, 4>{rotation.x / qn, rotation.y / qn,
                                                                   rotation.z / qn, rotation.w / qn}
                                           : std::array<double, 4>{0, 0, 0, 1};
    const std::array<double, 3> s{scaling.x, scaling.y, scaling.z};
    if (t != std::array<double, 3>{0, 0, 0}) gltf.translation = {t[0], t[1], t[2]};
    if (r != std::array<double, 4>{0, 0, 0, 1}) gltf.rotation = {r[0], r[1], r[2], r[3]};
    if (s != std::array<double, 3>{1, 1, 1}) gltf.scale = {s[0], s[1], s[2]};
    const Mat4 local = composeTrs(t, r, s);
    if (!nearlyEqual(local, toMat4(node->mTransformation, in_.scale), 1e-4))
      result_.diagnostics.push_back(importWarning(
          in_.name, fmt::format("node '{}' has a sheared transform, which glTF cannot hold; its "
                                "nearest translation, rotation and scale were kept",
                                gltf.name)));
    impl_.model.nodes.push_back(std::move(gltf));
    locals_.push_back(local);
    parents_.push_back(parent);
    ai_nodes_.push_back(node);
    const std::string name = impl_.model.nodes.back().name;
    if (!by_name_.emplace(name, index).second) duplicate_names_.insert(name);
    if (parent >= 0) impl_.model.nodes[static_cast<std::size_t>(parent)].children.push_back(index);
    for (unsigned i = 0; i < node->mNumChildren; ++i) addNode(node->mChildren[i], index);
  }

  // --- meshes and skins ----------------------------------------------------

  void collectInstances() {
    for (std::size_t n = 0; n < ai_nodes_.size(); ++n) {
      const aiNode* node = ai_nodes_[n];
      for (unsigned k = 0; k < node->mNumMeshes; ++k) {
        const unsigned mesh = node->mMeshes[k];
        if (mesh >= scene_.mNumMeshes) continue;
        if ((scene_.mMeshes[mesh]->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;
        int host = static_cast<int>(n);
        if (impl_.model.nodes[n].mesh >= 0 || k > 0) {
          // A glTF node shows one mesh: the others go on children without a transform.
          tinygltf::Node child;
          child.name = fmt::format("{}_mesh{}", impl_.model.nodes[n].name, k);
          host = static_cast<int>(impl_.model.nodes.size());
          impl_.model.nodes.push_back(std::move(child));
          impl_.model.nodes[n].children.push_back(host);
          locals_.push_back(kIdentity);
          parents_.push_back(static_cast<int>(n));
          globals_.push_back(globals_[n]);
        }
        impl_.model.nodes[static_cast<std::size_t>(host)].mesh = -2;  // placeholder, set later
        MeshInstance instance{host, mesh, -1};
        if (scene_.mMeshes[mesh]->mNumBones > 0) instance.skin = skinFor(instance);
        instances_.push_back(instance);
      }
    }
  }

  std::vector<int> ancestry(int node) const {
    std::vector<int> chain;
    for (int n = node; n >= 0; n = parents_[static_cast<std::size_t>(n)]) chain.push_back(n);
    std::reverse(chain.begin(), chain.end());
    return chain;
  }

  int boneNode(const aiBone& bone) {
    const std::string name(bone.mName.C_Str(), bone.mName.length);
    const auto it = by_name_.find(name);
    if (it == by_name_.end()) return -1;
    if (duplicate_names_.count(name) && warned_duplicates_.insert(name).second)
      result_.diagnostics.push_back(importWarning(
          in_.name,
          fmt::format("several nodes are called '{}'; its bone was bound to the first", name)));
    return it->second;
  }

  int skinFor(const MeshInstance& instance) {
    const aiMesh& mesh = *scene_.mMeshes[instance.mesh];
    const Mat4 host_global = globals_[static_cast<std::size_t>(instance.node)];
    SkinGroup group;
    group.host_global = host_global;
    std::vector<int> bones;
    for (unsigned b = 0; b < mesh.mNumBones; ++b) {
      const int node = boneNode(*mesh.mBones[b]);
      if (node < 0) continue;
      bones.push_back(node);
      group.bones.insert(node);
      group.inverse_binds[node] = toMat4(mesh.mBones[b]->mOffsetMatrix, in_.scale);
    }
    if (bones.empty()) return -1;
    // The skeleton: every bone, the path from each up to their common ancestor,
    // and the bones' descendants without meshes (end joints give the last bones
    // their length).
    std::vector<int> common = ancestry(bones.front());
    for (int bone : bones) {
      const std::vector<int> chain = ancestry(bone);
      std::size_t i = 0;
      while (i < common.size() && i < chain.size() && common[i] == chain[i]) ++i;
      common.resize(i);
    }
    group.root = common.back();
    std::set<int> joints;
    for (int bone : bones) {
      for (int n = bone; n >= 0; n = parents_[static_cast<std::size_t>(n)]) {
        joints.insert(n);
        if (n == group.root) break;
      }
    }
    std::vector<int> stack(bones.begin(), bones.end());
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      joints.insert(n);
      for (int child : impl_.model.nodes[static_cast<std::size_t>(n)].children)
        if (static_cast<std::size_t>(child) < ai_nodes_.size() &&
            ai_nodes_[static_cast<std::size_t>(child)]->mNumMeshes == 0)
          stack.push_back(child);
    }
    // Joints without a bone: their bind pose follows their parent's, else their rest.
    std::map<int, Mat4> bind_global;
    for (int joint : joints) {  // ascending node index: parents first
      if (const auto it = group.inverse_binds.find(joint); it != group.inverse_binds.end()) {
        bind_global[joint] = multiply(host_global, inverse(it->second));
        continue;
      }
      const int parent = parents_[static_cast<std::size_t>(joint)];
      const auto p = bind_global.find(parent);
      bind_global[joint] = p != bind_global.end()
                               ? multiply(p->second, locals_[static_cast<std::size_t>(joint)])
                               : globals_[static_cast<std::size_t>(joint)];
      group.inverse_binds[joint] = multiply(inverse(bind_global[joint]), host_global);
    }
    for (std::size_t s = 0; s < skins_.size(); ++s) {
      SkinGroup& other = skins_[s];
      if (!nearlyEqual(other.host_global, host_global, 1e-6)) continue;
      // Meshes of one character share a skeleton: their roots meet below the scene root.
      const std::vector<int> a = ancestry(other.root);
      const std::vector<int> b = ancestry(group.root);
      std::size_t depth = 0;
      while (depth < a.size() && depth < b.size() && a[depth] == b[depth]) ++depth;
      const int root = a[depth - 1];
      if (root != other.root && root != group.root && depth < 2) continue;
      bool agree = true;
      for (int bone : group.bones)
        if (const auto it = other.inverse_binds.find(bone);
            it != other.inverse_binds.end() && other.bones.count(bone) &&
            !nearlyEqual(it->second, group.inverse_binds[bone], 1e-5))
          agree = false;
      if (!agree) continue;
      for (int top : {other.root, group.root})
        for (int n = parents_[static_cast<std::size_t>(top)]; n >= 0 && top != root;
             n = parents_[static_cast<std::size_t>(n)]) {
          if (!group.inverse_binds.count(n))
            group.inverse_binds[n] =
                multiply(inverse(globals_[static_cast<std::size_t>(n)]), host_global);
          if (n == root) break;
        }
      other.root = root;
      for (const auto& [joint, matrix] : group.inverse_binds) {
        if (group.bones.count(joint)) {
          other.inverse_binds[joint] = matrix;
          other.bones.insert(joint);
        } else {
          other.inverse_binds.emplace(joint, matrix);
        }
      }
      return static_cast<int>(s);
    }
    skins_.push_back(std::move(group));
    return static_cast<int>(skins_.size() - 1);
  }

  void addMesh(const MeshInstance& instance) {
    const aiMesh& mesh = *scene_.mMeshes[instance.mesh];
    const std::string mesh_name = importName(mesh.mName, "mesh", instance.mesh);
    auto& node = impl_.model.nodes[static_cast<std::size_t>(instance.node)];
    if (instance.skin < 0) {
      if (const auto it = static_meshes_.find(instance.mesh); it != static_meshes_.end()) {
        node.mesh = it->second;
        return;
      }
    }
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    const std::size_t vertices = mesh.mNumVertices;
    std::vector<float> positions;
    positions.reserve(vertices * 3);
    for (std::size_t v = 0; v < vertices; ++v) {
      const aiVector3D& p = mesh.mVertices[v];
      positions.insert(positions.end(),
                       {static_cast<float>(p.x * in_.scale), static_cast<float>(p.y * in_.scale),
                        static_cast<float>(p.z * in_.scale)});
    }
    primitive.attributes["POSITION"] =
        addFloatAccessor(impl_, positions, TINYGLTF_TYPE_VEC3, true, TINYGLTF_TARGET_ARRAY_BUFFER);
    if (mesh.mNormals != nullptr) {
      std::vector<float> normals;
      normals.reserve(vertices * 3);
      for (std::size_t v = 0; v < vertices; ++v) {
        const aiVector3D& n = mesh.mNormals[v];
        const double length = std::sqrt(double(n.x) * n.x + double(n.y) * n.y + double(n.z) * n.z);
        if (!(length > 1e-12) || !std::isfinite(length)) {
          normals.insert(normals.end(), {0.0f, 0.0f, 1.0f});  // glTF demands unit normals
        } else {
          normals.insert(normals.end(),
                         {static_cast<float>(n.x / length), static_cast<float>(n.y / length),
                          static_cast<float>(n.z / length)});
        }
      }
      primitive.attributes["NORMAL"] =
          addFloatAccessor(impl_, normals, TINYGLTF_TYPE_VEC3, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    if (mesh.mTextureCoords[0] != nullptr) {
      std::vector<float> uvs;
      uvs.reserve(vertices * 2);
      for (std::size_t v = 0; v < vertices; ++v) {
        const aiVector3D& uv = mesh.mTextureCoords[0][v];
        // glTF's texture origin is the top left, assimp's the bottom left.
        uvs.insert(uvs.end(),
                   {std::isfinite(uv.x) ? uv.x : 0.0f, std::isfinite(uv.y) ? 1.0f - uv.y : 0.0f});
      }
      primitive.attributes["TEXCOORD_0"] =
          addFloatAccessor(impl_, uvs, TINYGLTF_TYPE_VEC2, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    if (instance.skin >= 0) addWeights(instance, mesh, mesh_name, primitive);
    std::vector<std::uint32_t> indices;
    indices.reserve(static_cast<std::size_t>(mesh.mNumFaces) * 3);
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;
      indices.insert(indices.end(), face.mIndices, face.mIndices + 3);
    }
    if (vertices <= 65535) {
      std::vector<std::uint16_t> small(indices.begin(), indices.end());
      primitive.indices =
          addAccessor(impl_, small.data(), small.size() * 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                      TINYGLTF_TYPE_SCALAR, small.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    } else {
      primitive.indices = addAccessor(impl_, indices.data(), indices.size() * 4,
                                      TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                      indices.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    }
    if (mesh.mMaterialIndex < impl_.model.materials.size())
      primitive.material = static_cast<int>(mesh.mMaterialIndex);
    if (textured_materials_.count(primitive.material) && mesh.mTextureCoords[0] == nullptr)
      primitive.material = -1;  // glTF forbids a texture without coordinates
    tinygltf::Mesh gltf_mesh;
    gltf_mesh.name = mesh_name;
    gltf_mesh.primitives.push_back(std::move(primitive));
    impl_.model.meshes.push_back(std::move(gltf_mesh));
    const int index = static_cast<int>(impl_.model.meshes.size() - 1);
    impl_.model.nodes[static_cast<std::size_t>(instance.node)].mesh = index;
    if (instance.skin < 0) {
      static_meshes_[instance.mesh] = index;
    } else {
      skinned_nodes_.emplace_back(instance.node, instance.skin);
    }
  }

  // The joints of skin group `skin` in node order: what JOINTS_n index.
  const std::vector<int>& jointOrder(int skin) {
    auto& order = joint_orders_[skin];
    if (order.empty())
      for (const auto& entry : skins_[static_cast<std::size_t>(skin)].inverse_binds)
        order.push_back(entry.first);
    return order;
  }

  void addWeights(const MeshInstance& instance, const aiMesh& mesh, const std::string& mesh_name,
                  tinygltf::Primitive& primitive) {
    const std::vector<int>& joints = jointOrder(instance.skin);
    if (joints.size() > 65536) {
      Diagnostic d;
      d.message =
          fmt::format("cannot import '{}': mesh '{}' has {} joints; glTF indexes at most 65536",
                      in_.name, mesh_name, joints.size());
      result_.diagnostics.push_back(std::move(d));
      return;
    }
    const auto slot = [&](int node) {
      return static_cast<int>(std::lower_bound(joints.begin(), joints.end(), node) -
                              joints.begin());
    };
    const std::size_t vertices = mesh.mNumVertices;
    std::vector<std::vector<std::pair<int, double>>> influences(vertices);
    for (unsigned b = 0; b < mesh.mNumBones; ++b) {
      const aiBone& bone = *mesh.mBones[b];
      const int node = boneNode(bone);
      if (node < 0) {
        result_.diagnostics.push_back(importWarning(
            in_.name, fmt::format("bone '{}' of mesh '{}' names no node; its weights were dropped",
                                  bone.mName.C_Str(), mesh_name)));
        continue;
      }
      const int joint = slot(node);
      for (unsigned w = 0; w < bone.mNumWeights; ++w) {
        const aiVertexWeight& weight = bone.mWeights[w];
        if (weight.mVertexId >= vertices || !(weight.mWeight > 0) || !std::isfinite(weight.mWeight))
          continue;
        auto& list = influences[weight.mVertexId];
        const auto it = std::find_if(list.begin(), list.end(),
                                     [&](const auto& entry) { return entry.first == joint; });
        if (it != list.end()) {
          it->second += weight.mWeight;
        } else {
          list.emplace_back(joint, weight.mWeight);
        }
      }
    }
    const std::size_t width = static_cast<std::size_t>(in_.max_influences);
    std::vector<std::uint16_t> joint_values(vertices * width, 0);
    std::vector<float> weight_values(vertices * width, 0.0f);
    std::size_t unweighted = 0;
    const int fallback = slot(skins_[static_cast<std::size_t>(instance.skin)].root);
    for (std::size_t v = 0; v < vertices; ++v) {
      auto& list = influences[v];
      std::stable_sort(list.begin(), list.end(),
                       [](const auto& a, const auto& b) { return a.second > b.second; });
      if (list.size() > width) {
        ++lost_weight_;
        list.resize(width);
      }
      double sum = 0;
      for (const auto& entry : list) sum += entry.second;
      if (list.empty() || !(sum > 0)) {
        ++unweighted;
        list = {{fallback, 1.0}};
        sum = 1;
      }
      // Normalised in float so that the sum the validator takes is 1.
      float total = 0;
      for (std::size_t i = 0; i < list.size(); ++i) {
        joint_values[v * width + i] = static_cast<std::uint16_t>(list[i].first);
        const float w = i + 1 == list.size() ? std::max(0.0f, 1.0f - total)
                                             : static_cast<float>(list[i].second / sum);
        weight_values[v * width + i] = w;
        total += w;
      }
    }
    if (unweighted > 0)
      result_.diagnostics.push_back(importWarning(
          in_.name, fmt::format("{} vertices of mesh '{}' had no weights; they were bound to the "
                                "skeleton's root joint '{}'",
                                unweighted, mesh_name,
                                impl_.model
                                    .nodes[static_cast<std::size_t>(
                                        skins_[static_cast<std::size_t>(instance.skin)].root)]
                                    .name)));
    const bool bytes = joints.size() <= 256;
    for (std::size_t set = 0; set * 4 < width; ++set) {
      std::vector<float> weights4(vertices * 4);
      std::vector<std::uint16_t> joints4(vertices * 4);
      for (std::size_t v = 0; v < vertices; ++v)
        for (std::size_t i = 0; i < 4; ++i) {
          weights4[v * 4 + i] = weight_values[v * width + set * 4 + i];
          joints4[v * 4 + i] = joint_values[v * width + set * 4 + i];
        }
      const std::string suffix = std::to_string(set);
      if (bytes) {
        std::vector<std::uint8_t> small(joints4.begin(), joints4.end());
        primitive.attributes["JOINTS_" + suffix] =
            addAccessor(impl_, small.data(), small.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                        TINYGLTF_TYPE_VEC4, vertices, TINYGLTF_TARGET_ARRAY_BUFFER);
      } else {
        primitive.attributes["JOINTS_" + suffix] = addAccessor(
            impl_, joints4.data(), joints4.size() * 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
            TINYGLTF_TYPE_VEC4, vertices, TINYGLTF_TARGET_ARRAY_BUFFER);
      }
      primitive.attributes["WEIGHTS_" + suffix] = addFloatAccessor(
          impl_, weights4, TINYGLTF_TYPE_VEC4, false, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
  }

  void writeSkins() {
    std::vector<int> gltf_skin(skins_.size(), -1);
    result_.inventory.skeletons.clear();
    for (const auto& [node, skin] : skinned_nodes_) {
      auto& slot = gltf_skin[static_cast<std::size_t>(skin)];
      if (slot < 0) {
        const SkinGroup& group = skins_[static_cast<std::size_t>(skin)];
        tinygltf::Skin gltf;
        gltf.name = impl_.model.nodes[static_cast<std::size_t>(group.root)].name;
        std::vector<float> matrices;
        for (const auto& [joint, matrix] : group.inverse_binds) {
          gltf.joints.push_back(joint);
          for (double value : matrix) matrices.push_back(static_cast<float>(value));
        }
        gltf.skeleton = group.root;
        gltf.inverseBindMatrices = addFloatAccessor(impl_, matrices, TINYGLTF_TYPE_MAT4, false, 0);
        result_.inventory.skeletons.push_back({gltf.name, static_cast<int>(gltf.joints.size()),
                                               static_cast<int>(group.bones.size())});
        impl_.model.skins.push_back(std::move(gltf));
        slot = static_cast<int>(impl_.model.skins.size() - 1);
      }
      impl_.model.nodes[static_cast<std::size_t>(node)].skin = slot;
    }
  }

  const BuildInput& in_;
  const aiScene& scene_;
  ImportResult& result_;
  SceneImpl& impl_;
  std::vector<const aiNode*> ai_nodes_;  // per glTF node read from the tree
  std::vector<Mat4> locals_;
  std::vector<Mat4> globals_;
  std::vector<int> parents_;
  std::map<std::string, int> by_name_;
  std::set<std::string> duplicate_names_;
  std::set<std::string> warned_duplicates_;
  std::set<int> textured_materials_;
  std::vector<MeshInstance> instances_;
  std::vector<SkinGroup> skins_;
  std::map<int, std::vector<int>> joint_orders_;
  std::map<unsigned, int> static_meshes_;
  std::vector<std::pair<int, int>> skinned_nodes_;  // glTF node, skin group
  std::size_t lost_weight_ = 0;
};

}  // namespace

Diagnostic importWarning(const std::string& name, std::string message) {
  Diagnostic d;
  d.severity = Severity::kWarning;
  d.message = name + ": " + std::move(message);
  return d;
}

std::string importName(const aiString& name, const char* fallback, unsigned index) {
  if (name.length > 0) return std::string(name.C_Str(), name.length);
  return fmt::format("{}{}", fallback, index);
}

void buildDocument(const BuildInput& input, ImportResult& result) {
  SceneDocument document;
  auto& impl = SceneAccess::get(document);
  impl.name = input.name;
  Builder builder(input, result, impl);
  builder.run();
  if (hasErrors(result.diagnostics)) return;
  if (impl.model.meshes.empty()) {
    Diagnostic d;
    d.message = fmt::format("cannot import '{}': it has no triangle mesh", input.name);
    result.diagnostics.push_back(std::move(d));
    return;
  }
  if (impl.own_buffer >= 0)
    impl.model.buffers[static_cast<std::size_t>(impl.own_buffer)].name = "import";
  std::vector<Diagnostic> diagnostics;
  if (!readScene(impl, diagnostics)) {
    for (Diagnostic& d : diagnostics) result.diagnostics.push_back(std::move(d));
    return;
  }
  for (Diagnostic& d : diagnostics) result.diagnostics.push_back(std::move(d));
  result.document = std::move(document);
}

}  // namespace bulgekit
