// The preview engine behind the editor's 3-D view (bulgekit/server.h).
//
// The page moves a keypoint many times a second; each move must come back
// within a frame. So the meshes, their skeletons and the thread pool are kept,
// the binding is redone only when the definition changed (and then only for
// the previewed joints, the only bulged ones in these skeletons), and a frame
// is one computeAmounts plus one deformFrame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "bulgekit/deformer.h"
#include "bulgekit/scene.h"
#include "bulgekit/server.h"
#include "linear_algebra.h"
#include "status.h"

namespace bulgekit {

namespace {

using Clock = std::chrono::steady_clock;

double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Where a joint stands in bind space: the translation of the inverse of its
// inverse bind matrix (docs/scenes.md, "What is read"), computed without a general 4x4 inverse.
Vec3 bindPosition(const Mat4& inverse_bind) {
  const auto m = [&](int r, int c) { return inverse_bind[c * 4 + r]; };
  const double det = m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1)) -
                     m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0)) +
                     m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
  if (std::fabs(det) < 1e-300) return {0, 0, 0};
  // The inverse's translation is -R^-1 t, R^-1 from the adjugate.
  double inv[3][3];
  inv[0][0] = (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1)) / det;
  inv[0][1] = (m(0, 2) * m(2, 1) - m(0, 1) * m(2, 2)) / det;
  inv[0][2] = (m(0, 1) * m(1, 2) - m(0, 2) * m(1, 1)) / det;
  inv[1][0] = (m(1, 2) * m(2, 0) - m(1, 0) * m(2, 2)) / det;
  inv[1][1] = (m(0, 0) * m(2, 2) - m(0, 2) * m(2, 0)) / det;
  inv[1][2] = (m(0, 2) * m(1, 0) - m(0, 0) * m(1, 2)) / det;
  inv[2][0] = (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0)) / det;
  inv[2][1] = (m(0, 1) * m(2, 0) - m(0, 0) * m(2, 1)) / det;
  inv[2][2] = (m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0)) / det;
  const double t[3] = {m(0, 3), m(1, 3), m(2, 3)};
  Vec3 out{};
  for (int r = 0; r < 3; ++r) out[r] = -(inv[r][0] * t[0] + inv[r][1] * t[1] + inv[r][2] * t[2]);
  return out;
}

struct Slot {
  PreviewMesh source;
  BoundMesh bound;
  std::string bind_error;  // why the mesh could not be bound, for the page
};

}  // namespace

struct PreviewEngine::Impl {
  std::vector<Slot> slots;
  ThreadPool pool;
  std::optional<Definition> bound_definition;
  std::vector<std::uint32_t> indices;
  std::size_t vertex_count = 0;

  explicit Impl(unsigned threads) : pool(std::max(1u, threads)) {}

  void rebind(const Definition& definition) {
    for (Slot& slot : slots) {
      // Every previewed joint gets the edited shape under its own code.
      Catalogue catalogue;
      std::set<std::int32_t> codes;
      for (const RigJoint& joint : slot.source.skeleton.joints) {
        if (joint.bulge) codes.insert(joint.bulge->code);
      }
      for (std::int32_t code : codes) {
        Definition copy = definition;
        copy.code = code;
        catalogue.definitions.push_back(std::move(copy));
      }
      BindOptions options;
      options.pool = &pool;
      options.dense_fields = false;
      BindResult result = bindMesh(slot.source.skeleton, slot.source.mesh, catalogue, options);
      slot.bind_error.clear();
      for (const Diagnostic& d : result.diagnostics) {
        if (d.severity == Severity::kError) {
          slot.bind_error = d.message;
          break;
        }
      }
      slot.bound = std::move(result.bound);
    }
    bound_definition = definition;
  }

  // Each field's driver turns by `degrees` about its own bind position,
  // folding its bone toward the bulged joint's θ = 0 side; nested drivers
  // compose from the root down, as forward kinematics does.
  static Pose bentPose(const Skeleton& skeleton, const BoundMesh& bound, double degrees) {
    const std::size_t count = std::max(skeleton.joints.size(), bound.joint_count);
    std::map<int, Mat4> turns;
    for (const BulgeField& field : bound.fields) {
      if (field.driver < 0 || static_cast<std::size_t>(field.driver) >= skeleton.joints.size() ||
          turns.count(field.driver)) {
        continue;
      }
      const Vec3 bone = field.driver_has_child ? field.driver_axis : field.axis;
      Vec3 axis = cross(bone, field.reference);
      double size = norm(axis);
      if (size < 1e-9) {
        axis = field.binormal;
        size = norm(axis);
      }
      if (size < 1e-9) continue;
      for (double& v : axis) v /= size;
      const Vec3 centre = bindPosition(skeleton.joints[field.driver].inverse_bind);
      turns[field.driver] = rotationAbout(centre, axis, degrees * M_PI / 180.0);
    }
    Pose pose;
    pose.skinning.assign(count, kIdentity);
    for (std::size_t j = 0; j < skeleton.joints.size(); ++j) {
      std::vector<int> chain;  // drivers at or above j, bottom up
      int at = static_cast<int>(j);
      for (std::size_t guard = 0; at >= 0 && guard <= skeleton.joints.size(); ++guard) {
        if (turns.count(at)) chain.push_back(at);
        at = skeleton.joints[at].parent;
      }
      Mat4 m = kIdentity;
      for (auto it = chain.rbegin(); it != chain.rend(); ++it) m = multiply(m, turns[*it]);
      pose.skinning[j] = m;
    }
    return pose;
  }
};

PreviewEngine::PreviewEngine(std::vector<PreviewMesh> meshes, unsigned threads)
    : impl_(std::make_unique<Impl>(threads)) {
  for (PreviewMesh& mesh : meshes) {
    const std::size_t base = impl_->vertex_count;
    const std::size_t vertices = mesh.mesh.vertexCount();
    if (mesh.mesh.indices.empty()) {
      for (std::size_t i = 0; i < vertices; ++i) {
        impl_->indices.push_back(static_cast<std::uint32_t>(base + i));
      }
    } else {
      for (std::uint32_t index : mesh.mesh.indices) {
        impl_->indices.push_back(static_cast<std::uint32_t>(base + index));
      }
    }
    impl_->vertex_count += vertices;
    impl_->slots.push_back(Slot{std::move(mesh), BoundMesh{}, {}});
  }
}

PreviewEngine::~PreviewEngine() = default;

std::size_t PreviewEngine::vertexCount() const {
  return impl_->vertex_count;
}

const std::vector<std::uint32_t>& PreviewEngine::indices() const {
  return impl_->indices;
}

std::vector<std::string> PreviewEngine::meshNames() const {
  std::vector<std::string> out;
  for (const Slot& slot : impl_->slots) out.push_back(slot.source.name);
  return out;
}

PreviewEngine::Frame PreviewEngine::compute(const Definition& definition, double bend_degrees) {
  Frame frame;
  if (!std::isfinite(bend_degrees)) {
    frame.diagnostics.push_back(errorDiagnostic("the bend must be a finite number of degrees"));
    return frame;
  }
  Definition shape = definition;
  shape.code = 0;  // the joints' codes are put in by rebind()
  if (!impl_->bound_definition || *impl_->bound_definition != shape) {
    const Clock::time_point start = Clock::now();
    impl_->rebind(shape);
    frame.rebound = true;
    frame.bind_ms = millisecondsSince(start);
  }
  const Clock::time_point start = Clock::now();
  frame.positions.resize(impl_->vertex_count * 3);
  std::size_t offset = 0;
  for (Slot& slot : impl_->slots) {
    const std::size_t floats = slot.source.mesh.vertexCount() * 3;
    std::span<float> out(frame.positions.data() + offset, floats);
    offset += floats;
    if (!slot.bound.valid()) {
      frame.diagnostics.push_back(errorDiagnostic(
          fmt::format("{}: {}", slot.source.name,
                      slot.bind_error.empty() ? "cannot be bound" : slot.bind_error)));
      frame.positions.clear();
      return frame;
    }
    const Pose pose = Impl::bentPose(slot.source.skeleton, slot.bound, bend_degrees);
    std::vector<float> amounts(slot.bound.fields.size());
    if (!computeAmounts(slot.bound, pose, amounts) ||
        !deformFrame(slot.bound, pose, amounts, out, {}, impl_->pool)) {
      frame.diagnostics.push_back(
          errorDiagnostic(fmt::format("{}: the deformer refused the frame", slot.source.name)));
      frame.positions.clear();
      return frame;
    }
    // What `bulge deform` refuses to write, the page must not draw as a null.
    if (!allFinite(out)) {
      frame.diagnostics.push_back(
          errorDiagnostic(fmt::format("{}: {}", slot.source.name, kNonFiniteResultMessage)));
      frame.positions.clear();
      frame.amounts.clear();
      return frame;
    }
    for (float a : amounts) frame.amounts.push_back(a);
  }
  frame.frame_ms = millisecondsSince(start);
  return frame;
}

std::vector<PreviewMesh> demoArmPreview(std::int32_t code) {
  std::vector<PreviewMesh> out;
  const SceneDocument document = makeDemoArmScene();
  const std::vector<SceneSkin>& skins = sceneSkins(document);
  for (const SkinnedPrimitive& primitive : skinnedPrimitives(document)) {
    if (primitive.skin < 0 || static_cast<std::size_t>(primitive.skin) >= skins.size()) continue;
    PreviewMesh mesh;
    mesh.name = fmt::format("{}: {}", kDemoArmName, primitive.name);
    mesh.skeleton = skins[primitive.skin].skeleton;
    for (RigJoint& joint : mesh.skeleton.joints) {
      joint.bulge.reset();
      if (joint.name == "shoulder") joint.bulge = BulgeAttributes{code, 1.0, 90.0, false, {}};
    }
    mesh.mesh = primitive.geometry;
    out.push_back(std::move(mesh));
  }
  return out;
}

}  // namespace bulgekit
