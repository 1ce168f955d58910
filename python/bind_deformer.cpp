// The deformer on numpy arrays (docs/python.md, "The deformer"): a mesh's
// arrays are read in place when their layout allows, poses come as (n, 4, 4)
// arrays, frames are written straight into numpy memory, and the GIL is
// released while the C++ works.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "bindings.h"
#include "bulgekit/deformer.h"
#include "bulgekit/rig.h"
#include "bulgekit/thread_pool.h"

namespace py = pybind11;

namespace bulgekit::python {
namespace {

// A numpy array of T, C-contiguous, with `columns` values per row (0: any
// length), read in place when it already is one and converted (copied) once
// otherwise; `copied` then names it.
template <class T>
py::array_t<T> inPlaceOrConverted(const py::object& object, const char* name, py::ssize_t columns,
                                  std::vector<std::string>& copied) {
  constexpr int kExact = py::array::c_style;
  if (py::isinstance<py::array_t<T, kExact>>(object)) {
    auto array = py::reinterpret_borrow<py::array_t<T, kExact>>(object);
    if (array.dtype().is(py::dtype::of<T>()) && (array.flags() & py::array::c_style)) {
      return array;
    }
  }
  auto converted = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!converted) raise(exceptions().deform_error, fmt::format("{} is not a numeric array", name));
  copied.emplace_back(name);
  if (columns > 0 && converted.size() % columns != 0) {
    raise(exceptions().deform_error,
          fmt::format("{} has {} values, not {} per vertex", name, converted.size(), columns));
  }
  return converted;
}

template <class T>
std::span<const T> view(const py::array_t<T>& array) {
  return {array.data(), static_cast<std::size_t>(array.size())};
}

// An (n, 4, 4) array of matrices (numpy's row-major m[i, row, column]) as a Pose.
Pose poseFrom(const py::object& object) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 3 || array.shape(1) != 4 || array.shape(2) != 4) {
    raise(exceptions().deform_error, "a pose is an (n, 4, 4) array of skinning matrices");
  }
  Pose pose;
  pose.skinning.resize(static_cast<std::size_t>(array.shape(0)));
  const double* at = array.data();
  for (Mat4& m : pose.skinning) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(c * 4 + r)] = at[r * 4 + c];
    }
    at += 16;
  }
  return pose;
}

Skeleton makeSkeleton(const std::vector<std::string>& names, const std::vector<int>& parents,
                      const py::object& inverse_binds,
                      const std::map<std::string, BulgeAttributes>& bulges) {
  if (parents.size() != names.size()) {
    raise(exceptions().deform_error, "names and parents differ in length");
  }
  const Pose binds = poseFrom(inverse_binds);
  if (binds.skinning.size() != names.size()) {
    raise(exceptions().deform_error, "there must be one inverse bind matrix per joint");
  }
  Skeleton skeleton;
  skeleton.joints.resize(names.size());
  for (std::size_t j = 0; j < names.size(); ++j) {
    RigJoint& joint = skeleton.joints[j];
    joint.name = names[j];
    joint.parent = parents[j];
    joint.inverse_bind = binds.skinning[j];
    if (parents[j] >= static_cast<int>(names.size()) || parents[j] < -1 ||
        parents[j] == static_cast<int>(j)) {
      raise(exceptions().deform_error, fmt::format("joint {} has no valid parent", names[j]));
    }
    if (parents[j] >= 0)
      skeleton.joints[static_cast<std::size_t>(parents[j])].children.push_back(static_cast<int>(j));
  }
  for (const auto& [name, bulge] : bulges) {
    auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) raise(exceptions().deform_error, "no joint named '" + name + "'");
    skeleton.joints[static_cast<std::size_t>(it - names.begin())].bulge = bulge;
  }
  return skeleton;
}

// A bound mesh with what its frames need: a pool and a scratch of its own,
// and a lock so that two Python threads never share that scratch.
struct PyBoundMesh {
  BoundMesh bound;
  std::vector<Diagnostic> diagnostics;
  std::vector<std::string> copied;
  std::unique_ptr<ThreadPool> pool;
  FrameScratch scratch;
  std::unique_ptr<std::mutex> lock = std::make_unique<std::mutex>();
};

PyBoundMesh bind(const Skeleton& skeleton, const Catalogue& catalogue, const py::object& positions,
                 const py::object& joints, const py::object& weights, const py::object& indices,
                 const py::object& normals, int influences, unsigned threads) {
  PyBoundMesh result;
  const auto p = inPlaceOrConverted<float>(positions, "positions", 3, result.copied);
  const auto j = inPlaceOrConverted<std::uint16_t>(joints, "joints", influences, result.copied);
  const auto w = inPlaceOrConverted<float>(weights, "weights", influences, result.copied);
  std::optional<py::array_t<std::uint32_t>> i;
  std::optional<py::array_t<float>> n;
  if (!indices.is_none())
    i = inPlaceOrConverted<std::uint32_t>(indices, "indices", 3, result.copied);
  if (!normals.is_none()) n = inPlaceOrConverted<float>(normals, "normals", 3, result.copied);
  SkinnedMeshView mesh;
  mesh.positions = view(p);
  mesh.joints = view(j);
  mesh.weights = view(w);
  mesh.influences = influences;
  if (i) mesh.indices = view(*i);
  if (n) mesh.normals = view(*n);
  result.pool = std::make_unique<ThreadPool>(threads);
  {
    py::gil_scoped_release released;
    BindOptions options;
    options.pool = result.pool.get();
    options.dense_fields = false;
    BindResult bound = bindMesh(skeleton, mesh, catalogue, options);
    result.bound = std::move(bound.bound);
    result.diagnostics = std::move(bound.diagnostics);
  }
  for (const Diagnostic& d : result.diagnostics) {
    if (d.severity == Severity::kError) raise(exceptions().deform_error, d.message);
  }
  return result;
}

py::array_t<float> outputArray(const py::object& out, std::size_t vertices, const char* name) {
  if (out.is_none())
    return py::array_t<float>({static_cast<py::ssize_t>(vertices), py::ssize_t{3}});
  auto array = py::reinterpret_borrow<py::array>(out);
  if (!py::isinstance<py::array_t<float>>(out) || !array.dtype().is(py::dtype::of<float>()) ||
      !(array.flags() & py::array::c_style) || !array.writeable() ||
      static_cast<std::size_t>(array.size()) != 3 * vertices) {
    raise(
        exceptions().deform_error,
        fmt::format("{} must be a writable C-contiguous float32 array of {} x 3", name, vertices));
  }
  return py::reinterpret_borrow<py::array_t<float>>(out);
}

std::vector<float> amountsFor(const PyBoundMesh& mesh, const Pose& pose, const py::object& given) {
  std::vector<float> amounts(mesh.bound.fields.size());
  if (given.is_none()) {
    if (pose.skinning.size() < mesh.bound.joint_count) {
      raise(exceptions().deform_error, fmt::format("the pose has {} matrices; the mesh needs {}",
                                                   pose.skinning.size(), mesh.bound.joint_count));
    }
    (void)computeAmounts(mesh.bound, pose, amounts);
    return amounts;
  }
  const auto array = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(given);
  if (!array || static_cast<std::size_t>(array.size()) != amounts.size()) {
    raise(exceptions().deform_error,
          fmt::format("amounts must hold one value per bulged joint ({})", amounts.size()));
  }
  std::copy(array.data(), array.data() + array.size(), amounts.begin());
  return amounts;
}

py::object deformFrame(PyBoundMesh& mesh, const py::object& pose_object, const py::object& amounts,
                       const py::object& out, const py::object& normals_out) {
  const Pose pose = poseFrom(pose_object);
  const std::vector<float> a = amountsFor(mesh, pose, amounts);
  py::array_t<float> positions = outputArray(out, mesh.bound.vertex_count, "out");
  std::optional<py::array_t<float>> normals;
  if (!normals_out.is_none())
    normals = outputArray(normals_out, mesh.bound.vertex_count, "normals_out");
  const std::span<float> p(positions.mutable_data(), 3 * mesh.bound.vertex_count);
  const std::span<float> n =
      normals ? std::span<float>(normals->mutable_data(), p.size()) : std::span<float>();
  bool ok = false;
  {
    py::gil_scoped_release released;
    const std::lock_guard guard(*mesh.lock);
    ok = bulgekit::deformFrame(mesh.bound, pose, a, p, n, *mesh.pool, mesh.scratch);
  }
  if (!ok) {
    raise(exceptions().deform_error,
          fmt::format("the pose has {} matrices; the mesh needs at least {}", pose.skinning.size(),
                      mesh.bound.joint_count));
  }
  return positions;
}

}  // namespace

void bindDeformer(py::module_& m) {
  py::class_<Skeleton>(m, "Skeleton",
                       "The joints of one skin: names, parents (-1 for a root) and inverse bind "
                       "matrices ((n, 4, 4), numpy's row-major m[i, row, column]); `bulges` "
                       "maps joint names to Bulge.")
      .def(py::init(&makeSkeleton), py::arg("names"), py::arg("parents"), py::arg("inverse_binds"),
           py::arg("bulges") = std::map<std::string, BulgeAttributes>{})
      .def_property_readonly("names", [](const Skeleton& s) {
        std::vector<std::string> names;
        for (const RigJoint& joint : s.joints) names.push_back(joint.name);
        return names;
      });

  py::class_<PyBoundMesh>(m, "BoundMesh", "A mesh bound to a skeleton and a catalogue.")
      .def_property_readonly("vertex_count",
                             [](const PyBoundMesh& b) { return b.bound.vertex_count; })
      .def_property_readonly("joint_count",
                             [](const PyBoundMesh& b) { return b.bound.joint_count; })
      .def_readonly("copied", &PyBoundMesh::copied,
                    "The input arrays that had to be converted (copied) because their dtype or "
                    "layout was not the one the deformer reads; empty when all were read in "
                    "place.")
      .def_readonly("diagnostics", &PyBoundMesh::diagnostics, "The binder's warnings.")
      .def_property_readonly("fields",
                             [](const PyBoundMesh& b) {
                               py::list fields;
                               for (const BulgeField& f : b.bound.fields) {
                                 py::dict d;
                                 d["joint"] = f.joint;
                                 d["driver"] = f.driver;
                                 d["code"] = f.code;
                                 d["factor"] = f.factor;
                                 d["angle"] = f.angle;
                                 d["vertex_count"] = f.vertex_count;
                                 d["max_delta"] = f.max_delta;
                                 fields.append(d);
                               }
                               return fields;
                             })
      .def(
          "amounts",
          [](const PyBoundMesh& b, const py::object& pose) {
            const std::vector<float> a = amountsFor(b, poseFrom(pose), py::none());
            return py::array_t<float>(static_cast<py::ssize_t>(a.size()), a.data());
          },
          py::arg("pose"), "Each bulged joint's amount A at `pose` (the deformer's formula).")
      .def("deform", &deformFrame, py::arg("pose"), py::arg("amounts") = py::none(),
           py::arg("out") = py::none(), py::arg("normals_out") = py::none(),
           "Deforms one frame: `pose` is (joints, 4, 4) skinning matrices; amounts default to "
           "the pose's own (`amounts(pose)`). Writes into `out` (and `normals_out`) when given, "
           "else into a new (n, 3) float32 array, and returns it. The GIL is released.");

  m.def("bind", &bind, py::arg("skeleton"), py::arg("catalogue"), py::arg("positions"),
        py::arg("joints"), py::arg("weights"), py::arg("indices") = py::none(),
        py::arg("normals") = py::none(), py::arg("influences") = 4, py::arg("threads") = 1u,
        "Binds a mesh given as arrays: positions (n, 3) float32, joints (n, influences) "
        "uint16, weights (n, influences) float32, indices (m, 3) uint32 or None, normals (n, "
        "3) float32 or None. Arrays of those dtypes, C-contiguous, are read in place "
        "(BoundMesh.copied says which were not). threads=0 uses every core. The GIL is "
        "released while it binds.");
}

}  // namespace bulgekit::python
