// Joints' bulge attributes: parsed from a node's extras, and assigned or removed.
#include <algorithm>
#include <cmath>
#include <variant>

#include "quoting.h"
#include "scene_impl.h"
#include "scene_read.h"
#include "status.h"

namespace bulgekit {

// docs/scenes.md, "Joint attributes". Integral numbers are accepted for bulge_code even when
// written as 5.0, and 0/1 for bulge_mirror, because exporters (Blender's among them) do not always
// keep the JSON type of a custom property.
BulgeRead parseBulgeExtras(const Json& extras) {
  BulgeRead read;
  if (!extras.is_object()) return read;
  const auto code = extras.find("bulge_code");
  if (code == extras.end()) return read;
  BulgeAttributes attributes;
  const auto fail = [&](std::string message) {
    read.error = std::move(message);
    return read;
  };
  if (code->is_number_integer()) {
    if (code->is_number_unsigned()
            ? code->get<std::uint64_t>() > 2147483647u
            : (code->get<std::int64_t>() < 0 || code->get<std::int64_t>() > 2147483647)) {
      return fail("bulge_code " + code->dump() + " is outside 0..2147483647");
    }
    attributes.code = static_cast<std::int32_t>(code->get<std::int64_t>());
  } else if (code->is_number_float()) {
    const double v = code->get<double>();
    if (!std::isfinite(v) || v != std::floor(v)) {
      return fail("bulge_code must be an integer, not " + code->dump());
    }
    if (v < 0 || v > 2147483647.0)
      return fail("bulge_code " + code->dump() + " is outside 0..2147483647");
    attributes.code = static_cast<std::int32_t>(v);
  } else {
    return fail("bulge_code must be an integer, not " + code->dump());
  }
  read.code = attributes.code;
  if (const auto f = extras.find("bulge_factor"); f != extras.end()) {
    if (!f->is_number() || !std::isfinite(f->get<double>())) {
      return fail("bulge_factor must be a number, not " + f->dump());
    }
    attributes.factor = f->get<double>();
  }
  if (const auto a = extras.find("bulge_angle"); a != extras.end()) {
    if (!a->is_number() || !std::isfinite(a->get<double>())) {
      return fail("bulge_angle must be a number of degrees, not " + a->dump());
    }
    if (a->get<double>() < 0) return fail("bulge_angle must not be negative, not " + a->dump());
    attributes.angle = a->get<double>();
  }
  if (const auto m = extras.find("bulge_mirror"); m != extras.end()) {
    if (m->is_boolean()) {
      attributes.mirror = m->get<bool>();
    } else if (m->is_number_integer() &&
               (m->get<std::int64_t>() == 0 || m->get<std::int64_t>() == 1)) {
      attributes.mirror = m->get<std::int64_t>() == 1;
    } else {
      return fail("bulge_mirror must be true or false, not " + m->dump());
    }
  }
  if (const auto d = extras.find("bulge_driver"); d != extras.end()) {
    if (!d->is_string())
      return fail("bulge_driver must be a joint name (a string), not " + d->dump());
    attributes.driver = d->get<std::string>();
  }
  read.attributes = std::move(attributes);
  return read;
}

// Reads node `node`'s bulge attributes, reporting a bad value once.
std::optional<BulgeAttributes> readBulge(const SceneImpl& impl, int node,
                                         std::vector<Diagnostic>* out) {
  BulgeRead read = parseBulgeExtras(objectExtras(impl, "nodes", node));
  if (read.error && out) {
    out->push_back(sceneError(impl, "joint " + quoteValue(nodeNameIn(impl.model, node)) +
                                        " (node " + std::to_string(node) + "): " + *read.error));
  }
  return read.attributes;
}

namespace {

constexpr const char* kBulgeKeys[] = {"bulge_code", "bulge_factor", "bulge_angle", "bulge_mirror",
                                      "bulge_driver"};

bool isJoint(const tinygltf::Model& model, int node) {
  return std::any_of(model.skins.begin(), model.skins.end(), [&](const tinygltf::Skin& skin) {
    return std::find(skin.joints.begin(), skin.joints.end(), node) != skin.joints.end();
  });
}

// The joint node called `name`, or the error to report.
std::variant<int, Diagnostic> findJoint(const SceneImpl& impl, std::string_view name) {
  const auto& model = impl.model;
  std::vector<int> matches;
  bool named_node_exists = false;
  for (std::size_t i = 0; i < model.nodes.size(); ++i) {
    if (nodeNameIn(model, static_cast<int>(i)) != name) continue;
    named_node_exists = true;
    if (isJoint(model, static_cast<int>(i))) matches.push_back(static_cast<int>(i));
  }
  if (matches.size() == 1) return matches.front();
  if (matches.size() > 1) {
    return sceneError(impl, "joint name " + quoteValue(name) + " is ambiguous: nodes " +
                                std::to_string(matches[0]) + " and " + std::to_string(matches[1]) +
                                " are both called that");
  }
  return sceneError(impl, named_node_exists
                              ? "node " + quoteValue(name) + " is not a joint of any skin"
                              : "no joint called " + quoteValue(name) + " (no node has that name)");
}

void refreshBulge(SceneImpl& impl, int node) {
  const auto bulge = readBulge(impl, node, nullptr);
  for (auto& skin : impl.skins) {
    for (std::size_t j = 0; j < skin.joint_nodes.size(); ++j) {
      if (skin.joint_nodes[j] == node) skin.skeleton.joints[j].bulge = bulge;
    }
  }
}

}  // namespace

Status assignBulge(SceneDocument& document, std::string_view joint_name,
                   const BulgeAttributes& attributes) {
  auto& impl = SceneAccess::get(document);
  try {
    const auto found = findJoint(impl, joint_name);
    if (const auto* error = std::get_if<Diagnostic>(&found)) return errorStatus(*error);
    const int node = std::get<int>(found);
    const std::string joint = "joint " + quoteValue(joint_name) + ": ";
    if (attributes.code < 0) {
      return errorStatus(sceneError(impl, joint + "bulge code " + std::to_string(attributes.code) +
                                              " is outside 0..2147483647"));
    }
    if (!std::isfinite(attributes.factor))
      return errorStatus(sceneError(impl, joint + "the bulge factor must be a finite number"));
    if (!std::isfinite(attributes.angle) || attributes.angle < 0) {
      return errorStatus(sceneError(
          impl, joint + "the bulge angle must be a finite number of degrees, 0 or more"));
    }
    if (!attributes.driver.empty()) {
      bool found_driver = false;
      for (const auto& skin : impl.model.skins) {
        if (std::find(skin.joints.begin(), skin.joints.end(), node) == skin.joints.end()) continue;
        for (int other : skin.joints) {
          if (nodeNameIn(impl.model, other) == attributes.driver) found_driver = true;
        }
      }
      if (!found_driver) {
        return errorStatus(sceneError(impl, joint + "driver " + quoteValue(attributes.driver) +
                                                " is not a joint of the same skin"));
      }
    }
    Json extras = objectExtras(impl, "nodes", node);
    if (!extras.is_object()) extras = Json::object();  // a non-object extras cannot hold keys
    extras["bulge_code"] = attributes.code;
    extras["bulge_factor"] = attributes.factor;
    extras["bulge_angle"] = attributes.angle;
    extras["bulge_mirror"] = attributes.mirror;
    if (attributes.driver.empty()) {
      extras.erase("bulge_driver");
    } else {
      extras["bulge_driver"] = attributes.driver;
    }
    setObjectExtras(impl, "nodes", node, extras);
    refreshBulge(impl, node);
    return {};
  } catch (const std::exception& e) {
    return errorStatus(
        sceneError(impl, std::string("internal error while assigning: ") + e.what()));
  }
}

Status unassignBulge(SceneDocument& document, std::string_view joint_name) {
  auto& impl = SceneAccess::get(document);
  try {
    const auto found = findJoint(impl, joint_name);
    if (const auto* error = std::get_if<Diagnostic>(&found)) return errorStatus(*error);
    const int node = std::get<int>(found);
    Json extras = objectExtras(impl, "nodes", node);
    if (!extras.is_object()) return {};
    bool changed = false;
    for (const char* key : kBulgeKeys) changed = extras.erase(key) > 0 || changed;
    if (!changed) return {};
    // Extras that only held the bulge go away with it rather than stay as {}.
    setObjectExtras(impl, "nodes", node, extras.empty() ? Json() : extras);
    refreshBulge(impl, node);
    return {};
  } catch (const std::exception& e) {
    return errorStatus(
        sceneError(impl, std::string("internal error while unassigning: ") + e.what()));
  }
}

std::vector<BulgeReference> bulgeReferences(const SceneDocument& document) {
  const auto& impl = SceneAccess::get(document);
  std::vector<BulgeReference> references;
  for (std::size_t i = 0; i < impl.model.nodes.size(); ++i) {
    const int node = static_cast<int>(i);
    if (!isJoint(impl.model, node)) continue;
    // A joint whose other keys are bad still refers to its definition.
    const BulgeRead read = parseBulgeExtras(objectExtras(impl, "nodes", node));
    if (read.code) references.push_back({nodeNameIn(impl.model, node), node, *read.code});
  }
  return references;
}

}  // namespace bulgekit
