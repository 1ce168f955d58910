// Scenes in Python: load a glTF scene, list its joints and animations, assign
// bulges, bake and deform with the options of `bulge bake` and `bulge deform`
// (docs/python.md, "Scenes").
#include <pybind11/numpy.h>
#include <pybind11/operators.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "bindings.h"
#include "bulgekit/character.h"
#include "bulgekit/scene.h"
#include "bulgekit/thread_pool.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace bulgekit::python {
namespace {

struct SceneJoint {
  std::string name;
  int node = -1;
  int skin = -1;
  std::optional<BulgeAttributes> bulge;
};

// A skinned primitive's arrays, copied out of the document.
struct ScenePrimitive {
  std::string name;
  int node = -1;
  int skin = -1;
  int influences = 4;
  py::array_t<float> positions;
  py::array_t<float> normals;
  py::array_t<std::uint16_t> joints;
  py::array_t<float> weights;
  py::array_t<std::uint32_t> indices;
};

template <class T>
py::array_t<T> rows(const std::vector<T>& values, std::size_t columns) {
  py::array_t<T> array(
      {static_cast<py::ssize_t>(values.size() / columns), static_cast<py::ssize_t>(columns)});
  std::copy(values.begin(), values.end(), array.mutable_data());
  return array;
}

struct DeformedMesh {
  std::string name;  // "MESH[PRIMITIVE]"
  py::array_t<float> positions;
  py::array_t<float> normals;
};

// The first error of `diagnostics` as SceneError, naming the scene once.
void raiseOnError(const std::string& scene, const std::vector<Diagnostic>& diagnostics) {
  for (const Diagnostic& d : diagnostics) {
    if (d.severity == Severity::kError) raise(exceptions().scene_error, formatDiagnostic(scene, d));
  }
}

void raiseIf(const Status& status) {
  if (!status.ok()) raise(exceptions().scene_error, std::string(status.message()));
}

// `bulge deform --animation`: a name or an index; none = the first animation,
// or the rest pose of a scene that has none.
int chooseAnimation(const SceneDocument& document, const std::optional<std::string>& key) {
  if (!key) return animations(document).empty() ? -1 : 0;
  std::optional<int> found = findAnimation(document, *key);
  if (!found) {
    std::string names;
    for (const AnimationInfo& info : animations(document)) names += " '" + info.name + "'";
    raise(exceptions().scene_error, "no animation '" + *key + "' in " + document.name() +
                                        (names.empty() ? " (it has none)" : "; it has" + names));
  }
  return *found;
}

py::array_t<float> copyToArray(const std::vector<float>& xyz) {
  return rows(xyz, 3);
}

// A pose as numpy's (n, 4, 4) row-major matrices.
py::array_t<double> poseArray(const Pose& pose) {
  py::array_t<double> array(
      {static_cast<py::ssize_t>(pose.skinning.size()), py::ssize_t{4}, py::ssize_t{4}});
  double* at = array.mutable_data();
  for (const Mat4& m : pose.skinning) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) *at++ = m[static_cast<std::size_t>(c * 4 + r)];
    }
  }
  return array;
}

std::vector<DeformedMesh> deform(const SceneDocument& document, const Catalogue& catalogue,
                                 const std::optional<std::string>& animation_key,
                                 std::optional<double> time, std::optional<int> frame, double fps,
                                 unsigned threads, bool bulges) {
  if (fps <= 0) raise(exceptions().scene_error, "fps must be greater than 0");
  const int animation = chooseAnimation(document, animation_key);
  const double at = time ? *time : frame ? *frame / fps : 0.0;
  CharacterPose pose;
  std::vector<std::string> names;
  std::vector<Diagnostic> diagnostics;
  {
    py::gil_scoped_release released;
    ThreadPool pool(threads);
    CharacterBind bind = bindCharacter(document, catalogue, &pool, BindPurpose::kFrames);
    diagnostics = bind.diagnostics;
    if (bind.ok()) {
      pose = bulges ? deformCharacter(bind.character, animation, at, pool)
                    : deformCharacterWithAmount(bind.character, animation, at, 0.0f, pool);
    }
  }
  raiseOnError(document.name(), diagnostics);
  std::vector<DeformedMesh> meshes;
  const std::vector<SkinnedPrimitive>& primitives = skinnedPrimitives(document);
  for (const DeformedPrimitive& p : pose.primitives) {
    meshes.push_back(
        {primitives[p.primitive].name, copyToArray(p.positions), copyToArray(p.normals)});
  }
  return meshes;
}

}  // namespace

void bindScene(py::module_& m) {
  py::class_<BulgeAttributes>(m, "Bulge",
                              "What a joint stores about its bulge (its glTF node's extras).")
      .def(py::init(
               [](std::int32_t code, double factor, double angle, bool mirror, std::string driver) {
                 return BulgeAttributes{code, factor, angle, mirror, std::move(driver)};
               }),
           py::arg("code"), py::arg("factor") = 1.0, py::arg("angle") = 90.0,
           py::arg("mirror") = false, py::arg("driver") = "")
      .def_readwrite("code", &BulgeAttributes::code)
      .def_readwrite("factor", &BulgeAttributes::factor)
      .def_readwrite("angle", &BulgeAttributes::angle, "Bend (degrees) at which it is full.")
      .def_readwrite("mirror", &BulgeAttributes::mirror)
      .def_readwrite("driver", &BulgeAttributes::driver, "Empty: the joint's first child.")
      .def(py::self == py::self);

  py::class_<SceneJoint>(m, "Joint", "A joint of one of the scene's skins.")
      .def_readonly("name", &SceneJoint::name)
      .def_readonly("node", &SceneJoint::node, "Its glTF node index.")
      .def_readonly("skin", &SceneJoint::skin, "Its glTF skin index.")
      .def_readonly("bulge", &SceneJoint::bulge, "Its bulge attributes, or None.");

  py::class_<AnimationInfo>(m, "Animation", "One of the scene's animations.")
      .def_readonly("name", &AnimationInfo::name)
      .def_readonly("start", &AnimationInfo::start)
      .def_readonly("duration", &AnimationInfo::duration)
      .def_readonly("times", &AnimationInfo::times, "Every keyframe time, sorted.");

  py::class_<DeformedMesh>(m, "DeformedMesh",
                           "One skinned primitive at a pose, in its mesh node's space (as `bulge "
                           "deform -o x.glb` writes it).")
      .def_readonly("name", &DeformedMesh::name)
      .def_readonly("positions", &DeformedMesh::positions, "(n, 3) float32")
      .def_readonly("normals", &DeformedMesh::normals, "(n, 3) float32, or (0, 3)");

  py::class_<ScenePrimitive>(m, "Primitive",
                             "A skinned primitive's arrays (copies), ready for bulgekit.bind.")
      .def_readonly("name", &ScenePrimitive::name)
      .def_readonly("node", &ScenePrimitive::node)
      .def_readonly("skin", &ScenePrimitive::skin, "Index into Scene.skeleton(skin).")
      .def_readonly("influences", &ScenePrimitive::influences)
      .def_readonly("positions", &ScenePrimitive::positions, "(n, 3) float32, bind space")
      .def_readonly("normals", &ScenePrimitive::normals, "(n, 3) float32, or (0, 3)")
      .def_readonly("joints", &ScenePrimitive::joints, "(n, influences) uint16")
      .def_readonly("weights", &ScenePrimitive::weights, "(n, influences) float32")
      .def_readonly("indices", &ScenePrimitive::indices, "(m, 3) uint32, or (0, 3)");

  py::class_<BakeResult>(m, "BakeResult", "What Scene.bake added.")
      .def_readonly("animations", &BakeResult::animations, "Animations that got a weights channel.")
      .def_readonly("samples", &BakeResult::samples, "Weight keyframes written.")
      .def_readonly("max_displacement", &BakeResult::max_displacement)
      .def_property_readonly("targets", [](const BakeResult& r) {
        py::list targets;
        for (const BakedTarget& t : r.targets) {
          py::dict d;
          d["primitive"] = t.primitive;
          d["joint"] = t.joint;
          d["code"] = t.code;
          d["max_delta"] = t.max_delta;
          targets.append(d);
        }
        return targets;
      });

  py::class_<SceneDocument>(m, "Scene", "A glTF 2.0 scene (.gltf or .glb).")
      .def_property_readonly("name", &SceneDocument::name)
      .def_property_readonly("joints",
                             [](const SceneDocument& d) {
                               std::vector<SceneJoint> joints;
                               const std::vector<SceneSkin>& skins = sceneSkins(d);
                               for (std::size_t s = 0; s < skins.size(); ++s) {
                                 for (std::size_t j = 0; j < skins[s].joint_nodes.size(); ++j) {
                                   const RigJoint& joint = skins[s].skeleton.joints[j];
                                   joints.push_back({joint.name, skins[s].joint_nodes[j],
                                                     static_cast<int>(s), joint.bulge});
                                 }
                               }
                               return joints;
                             })
      .def_property_readonly("animations", [](const SceneDocument& d) { return animations(d); })
      .def_property_readonly(
          "primitives",
          [](const SceneDocument& d) {
            std::vector<ScenePrimitive> out;
            for (const SkinnedPrimitive& p : skinnedPrimitives(d)) {
              const SkinnedMesh& g = p.geometry;
              const auto k = static_cast<std::size_t>(g.influences);
              out.push_back({p.name, p.node, p.skin, g.influences, rows(g.positions, 3),
                             rows(g.normals, 3), rows(g.joints, k), rows(g.weights, k),
                             rows(g.indices, 3)});
            }
            return out;
          })
      .def(
          "skeleton",
          [](const SceneDocument& d, std::size_t skin) {
            const std::vector<SceneSkin>& skins = sceneSkins(d);
            if (skin >= skins.size()) raise(exceptions().scene_error, "no such skin");
            return skins[skin].skeleton;
          },
          py::arg("skin"), "The skeleton of a skin, with the bulges of its joints' extras.")
      .def(
          "pose",
          [](const SceneDocument& d, std::size_t primitive,
             const std::optional<std::string>& animation, double time) {
            if (primitive >= skinnedPrimitives(d).size()) {
              raise(exceptions().scene_error, "no such primitive");
            }
            return poseArray(poseAt(d, primitive, chooseAnimation(d, animation), time));
          },
          py::arg("primitive"), py::arg("animation") = py::none(), py::arg("time") = 0.0,
          "The skinning matrices of a primitive at a time of an animation, (joints, 4, 4).")
      .def(
          "assign",
          [](SceneDocument& d, const std::string& joint, std::int32_t code, double factor,
             double angle, bool mirror, std::string driver) {
            raiseIf(assignBulge(d, joint, {code, factor, angle, mirror, std::move(driver)}));
          },
          py::arg("joint"), py::arg("code"), py::arg("factor") = 1.0, py::arg("angle") = 90.0,
          py::arg("mirror") = false, py::arg("driver") = "",
          "Gives a joint a bulge (as `bulge assign`); save() writes it.")
      .def(
          "unassign",
          [](SceneDocument& d, const std::string& joint) { raiseIf(unassignBulge(d, joint)); },
          py::arg("joint"))
      .def(
          "save", [](const SceneDocument& d, const fs::path& path) { raiseIf(saveScene(d, path)); },
          py::arg("path"), "Writes the scene atomically (.gltf or .glb, by the extension).")
      .def(
          "bake",
          [](SceneDocument& d, const Catalogue& catalogue, double fps) {
            if (fps < 0) raise(exceptions().scene_error, "fps must not be negative");
            BakeOptions options;
            options.fps = fps;
            BakeResult result;
            {
              py::gil_scoped_release released;
              result = bakeCharacter(d, catalogue, options);
            }
            raiseOnError(d.name(), result.diagnostics);
            return result;
          },
          py::arg("catalogue"), py::arg("fps") = 0.0,
          "Bakes the bulges into morph targets with animated weights (as `bulge bake`); the "
          "scene is changed only on success. save() writes it.")
      .def("deform", &deform, py::arg("catalogue"), py::arg("animation") = py::none(),
           py::arg("time") = py::none(), py::arg("frame") = py::none(), py::arg("fps") = 24.0,
           py::arg("threads") = 0u, py::arg("bulges") = true,
           "Every skinned primitive at `time` (or `frame` / `fps`) of `animation` (a name or "
           "index; default the first), as `bulge deform` computes it; bulges=False gives "
           "skinning alone. threads=0 uses every core.");

  m.def(
      "load_scene",
      [](const fs::path& path) {
        SceneLoadResult loaded = loadScene(path);
        raiseOnError(path.string(), loaded.diagnostics);
        if (!loaded.document) raise(exceptions().scene_error, "cannot read " + path.string());
        return std::move(*loaded.document);
      },
      py::arg("path"), "Reads a .gltf or .glb scene; SceneError names the fault.");
  m.def("demo_arm_scene", &makeDemoArmScene,
        "The built-in arm of `bulge demo`: three joints, an elbow_bend animation.");
}

}  // namespace bulgekit::python
