// The node hierarchy and the skins of a scene: parents and depth-first order, and
// each skin's joints with their inverse bind matrices and bulge attributes.
#include <algorithm>
#include <map>

#include "quoting.h"
#include "scene_impl.h"
#include "scene_read.h"

namespace bulgekit {

bool readSkins(SceneImpl& impl, std::vector<Diagnostic>& out) {
  const auto& model = impl.model;
  bool ok = true;
  impl.skins.clear();
  std::map<int, std::optional<BulgeAttributes>> bulges;  // each node read (and reported) once
  for (std::size_t s = 0; s < model.skins.size(); ++s) {
    const auto& skin = model.skins[s];
    SceneSkin scene_skin;
    scene_skin.name = nameOr(skin.name, "skin", static_cast<std::int64_t>(s));
    scene_skin.joint_nodes = skin.joints;
    std::vector<double> matrices;
    if (skin.inverseBindMatrices >= 0) {
      const auto& accessor = model.accessors[static_cast<std::size_t>(skin.inverseBindMatrices)];
      const std::string what = "skin " + quoteValue(scene_skin.name) +
                               ": inverseBindMatrices (accessor " +
                               std::to_string(skin.inverseBindMatrices) + ")";
      if (accessor.type != TINYGLTF_TYPE_MAT4 || accessor.componentType != kFloat) {
        out.push_back(sceneError(impl, what + " must be MAT4 FLOAT, not " +
                                           typeName(accessor.type) + " " +
                                           componentName(accessor.componentType)));
        ok = false;
        continue;
      }
      if (auto e = decodeAccessor(model, skin.inverseBindMatrices, matrices)) {
        out.push_back(sceneError(impl, what + ": " + *e));
        ok = false;
        continue;
      }
      if (matrices.size() / 16 < skin.joints.size()) {
        out.push_back(sceneError(impl, what + " holds " + std::to_string(matrices.size() / 16) +
                                           " matrices for " + std::to_string(skin.joints.size()) +
                                           " joints"));
        ok = false;
        continue;
      }
      if (!allFinite(matrices)) {
        out.push_back(sceneError(impl, what + " holds NaN or infinity"));
        ok = false;
        continue;
      }
    }
    std::map<int, int> joint_of_node;
    for (std::size_t j = 0; j < skin.joints.size(); ++j)
      joint_of_node[skin.joints[j]] = static_cast<int>(j);
    auto& joints = scene_skin.skeleton.joints;
    joints.resize(skin.joints.size());
    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
      const int node = skin.joints[j];
      RigJoint& joint = joints[j];
      joint.name = nodeNameIn(model, node);
      if (!matrices.empty()) {
        std::copy(matrices.begin() + static_cast<std::ptrdiff_t>(j * 16),
                  matrices.begin() + static_cast<std::ptrdiff_t>(j * 16 + 16),
                  joint.inverse_bind.begin());
      }
      for (int up = impl.parent[static_cast<std::size_t>(node)]; up != -1;
           up = impl.parent[static_cast<std::size_t>(up)]) {
        if (const auto it = joint_of_node.find(up); it != joint_of_node.end()) {
          joint.parent = it->second;
          break;
        }
      }
      if (auto it = bulges.find(node); it != bulges.end()) {
        joint.bulge = it->second;
      } else {
        joint.bulge = bulges[node] = readBulge(impl, node, &out);
      }
    }
    // node_order is depth-first, children in array order: the first child of a
    // joint here is the first one met walking its subtree.
    for (int node : impl.node_order) {
      if (const auto it = joint_of_node.find(node); it != joint_of_node.end()) {
        const int parent = joints[static_cast<std::size_t>(it->second)].parent;
        if (parent >= 0) joints[static_cast<std::size_t>(parent)].children.push_back(it->second);
      }
    }
    impl.skins.push_back(std::move(scene_skin));
  }
  return ok;
}

bool readScene(SceneImpl& impl, std::vector<Diagnostic>& diagnostics) {
  const auto& model = impl.model;
  const std::size_t n = model.nodes.size();
  impl.parent.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    for (int child : model.nodes[i].children)
      impl.parent[static_cast<std::size_t>(child)] = static_cast<int>(i);
  }
  impl.node_order.clear();
  std::vector<int> stack;
  for (std::size_t i = n; i-- > 0;) {
    if (impl.parent[i] == -1) stack.push_back(static_cast<int>(i));
  }
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    impl.node_order.push_back(node);
    const auto& children = model.nodes[static_cast<std::size_t>(node)].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(*it);
  }
  decodeRestPose(impl);
  // Bad joint attributes are reported by readSkins but do not make the
  // document unusable (see scene.h), so they do not count here.
  bool ok = readSkins(impl, diagnostics);
  ok = readPrimitives(impl, diagnostics) && ok;
  ok = decodeAnimations(impl, diagnostics) && ok;
  return ok;
}

}  // namespace bulgekit
