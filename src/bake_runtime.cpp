// The bake's runtime record (docs/runtime.md).
#include "bake_runtime.h"

#include <charconv>
#include <cmath>
#include <utility>

#include "scene_impl.h"
#include "status.h"

namespace bulgekit {

namespace {

// A bind-space number at the precision the scene holds it in: inverse bind matrices are float32
// accessors, so the shortest decimal that reads back as the same float32 says all there is, in
// about half the characters of a widened double's 17 digits (docs/runtime.md, "Numbers").
double asStoredFloat(double value) {
  const float narrow = static_cast<float>(value);
  if (!std::isfinite(narrow)) return value;
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, narrow);
  double shortest = value;
  std::from_chars(text, written.ptr, shortest);
  return shortest;
}

Json matrixJson(const Mat4& m) {
  Json out = Json::array();
  for (double v : m) out.push_back(asStoredFloat(v));
  return out;
}

int nodeOf(const SceneSkin& skin, int joint) {
  if (joint < 0 || static_cast<std::size_t>(joint) >= skin.joint_nodes.size()) return -1;
  return skin.joint_nodes[static_cast<std::size_t>(joint)];
}

Json targetJson(const RuntimeTarget& t) {
  Json out = Json::object();
  out["target"] = t.target;
  out["name"] = t.name;
  out["code"] = t.code;
  out["definition"] = t.definition;
  out["joint"] = t.joint;
  out["driver"] = t.driver;
  out["driver_parent"] = t.driver_parent >= 0 ? Json(t.driver_parent) : Json();
  out["skin"] = t.skin;
  out["driver_inverse_bind"] = matrixJson(t.driver_inverse_bind);
  out["parent_inverse_bind"] = t.parent_inverse_bind ? matrixJson(*t.parent_inverse_bind) : Json();
  out["axis"] = t.axis ? Json::array({asStoredFloat((*t.axis)[0]), asStoredFloat((*t.axis)[1]),
                                      asStoredFloat((*t.axis)[2])})
                       : Json();
  out["factor"] = t.factor;
  out["angle"] = t.angle;
  out["scale"] = t.scale;
  return out;
}

}  // namespace

RuntimeTarget runtimeTarget(const SceneDocument& document, const Catalogue& catalogue,
                            const SkinnedPrimitive& primitive, const BulgeField& field, int target,
                            std::string name, double scale) {
  const SceneSkin& skin = sceneSkins(document)[static_cast<std::size_t>(primitive.skin)];
  RuntimeTarget out;
  out.target = target;
  out.name = std::move(name);
  out.code = field.code;
  if (const Definition* definition = findDefinition(catalogue, field.code))
    out.definition = definition->name;
  out.joint = nodeOf(skin, field.joint);
  out.driver = nodeOf(skin, field.driver);
  out.driver_parent = nodeOf(skin, field.driver_parent);
  out.skin = primitive.skin;
  out.driver_inverse_bind =
      skin.skeleton.joints[static_cast<std::size_t>(field.driver)].inverse_bind;
  if (out.driver_parent >= 0)
    out.parent_inverse_bind =
        skin.skeleton.joints[static_cast<std::size_t>(field.driver_parent)].inverse_bind;
  if (field.driver_has_child) out.axis = field.driver_axis;
  out.factor = field.factor;
  out.angle = field.angle;
  out.scale = scale;
  return out;
}

Status writeRuntimeRecord(SceneDocument& document, int mesh,
                          std::span<const RuntimeTarget> targets) {
  auto& impl = SceneAccess::get(document);
  if (mesh < 0 || static_cast<std::size_t>(mesh) >= impl.model.meshes.size())
    return errorStatus(sceneError(impl, "mesh " + std::to_string(mesh) + " does not exist"));
  Json extras = objectExtras(impl, "meshes", mesh);
  if (!extras.is_object()) extras = Json::object();
  Json record = Json::object();
  record["version"] = kRuntimeRecordVersion;
  record["targets"] = Json::array();
  // A rebake of a baked file keeps the earlier targets' record: the targets stay too.
  if (const auto it = extras.find("bulgekit"); it != extras.end() && it->is_object()) {
    if (const auto old = it->find("targets"); old != it->end() && old->is_array())
      record["targets"] = *old;
  }
  for (const RuntimeTarget& t : targets) record["targets"].push_back(targetJson(t));
  extras["bulgekit"] = std::move(record);
  setObjectExtras(impl, "meshes", mesh, extras);
  return {};
}

}  // namespace bulgekit
