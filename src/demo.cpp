#include "bulgekit/demo.h"

#include <algorithm>

#include <fmt/format.h>

#include "bulgekit/character.h"
#include "bulgekit/file_io.h"
#include "bulgekit/plot.h"
#include "bulgekit/project.h"
#include "bulgekit/scene.h"
#include "bulgekit/scene_render.h"
#include "status.h"

namespace bulgekit {

DemoResult runDemo(const std::filesystem::path& dir) {
  DemoResult result;
  InitResult init = initProject(dir);
  if (!init.ok()) {
    result.diagnostics = std::move(init.diagnostics);
    return result;
  }
  result.project = init.project.root;
  LoadResult load = loadCatalogue(projectCatalogue(init.project));
  if (!load.ok()) {
    result.diagnostics = std::move(load.diagnostics);
    return result;
  }
  const Catalogue& catalogue = load.read.catalogue;
  if (!findDefinition(catalogue, kDemoBicepsCode)) {
    result.diagnostics.push_back(errorDiagnostic(fmt::format(
        "{}: the project's catalogue has no bulge with code {} (\"Biceps\" in the default)",
        init.project.catalogue().string(), kDemoBicepsCode)));
    return result;
  }

  SceneDocument scene = makeDemoArmScene();
  BulgeAttributes biceps;
  biceps.code = kDemoBicepsCode;
  biceps.angle = 90;
  if (Status failure = assignBulge(scene, kDemoJoint, biceps); !failure.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), failure.diagnostics.begin(),
                              failure.diagnostics.end());
    return result;
  }
  result.scene = init.project.wire() / "arm.gltf";
  if (Status failure = saveScene(scene, result.scene); !failure.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), failure.diagnostics.begin(),
                              failure.diagnostics.end());
    return result;
  }
  result.written.push_back(result.scene);

  const std::filesystem::path out = result.project / "out";
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    result.diagnostics.push_back(
        errorDiagnostic(fmt::format("cannot create '{}': {}", out.string(), ec.message())));
    return result;
  }

  // The pose of fullest bend: the keyframe where the bulge amount peaks.
  ThreadPool pool;
  CharacterBind bind = bindCharacter(scene, catalogue, &pool, BindPurpose::kFrames);
  result.diagnostics.insert(result.diagnostics.end(), bind.diagnostics.begin(),
                            bind.diagnostics.end());
  if (!bind.ok()) return result;
  const std::vector<AnimationInfo> infos = animations(scene);
  double full_time = 0;
  if (!infos.empty()) {
    for (double t : infos[0].times) {
      CharacterPose pose = deformCharacter(bind.character, 0, t, pool);
      if (pose.max_bend > result.full_bend_degrees) {
        result.full_bend_degrees = pose.max_bend;
        full_time = t;
      }
    }
  }
  CharacterPose bulged = deformCharacter(bind.character, 0, full_time, pool);
  CharacterPose skinned = deformCharacterWithAmount(bind.character, 0, full_time, 0.0f, pool);
  for (std::size_t p = 0; p < bulged.primitives.size(); ++p) {
    const auto& a = bulged.primitives[p].positions;
    const auto& b = skinned.primitives[p].positions;
    for (std::size_t i = 0; i + 2 < a.size(); i += 3) {
      const double dx = a[i] - b[i], dy = a[i + 1] - b[i + 1], dz = a[i + 2] - b[i + 2];
      result.max_displacement =
          std::max(result.max_displacement, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
  }
  result.deformed = out / "arm_full_bend.obj";
  if (Status failure = writeObj(scene, bulged.primitives, result.deformed); !failure.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), failure.diagnostics.begin(),
                              failure.diagnostics.end());
    return result;
  }
  result.written.push_back(result.deformed);

  // Pictures: the biceps' shape, and the arm at full bend with and without it.
  const PlotResult plot = plotDefinition(*findDefinition(catalogue, kDemoBicepsCode));
  if (!plot.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), plot.diagnostics.begin(),
                              plot.diagnostics.end());
    return result;
  }
  result.plot = out / "biceps_plot.png";
  if (Status written = writeFileAtomically(
          result.plot.string(),
          std::string_view(reinterpret_cast<const char*>(plot.bytes.data()), plot.bytes.size()));
      !written.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), written.diagnostics.begin(),
                              written.diagnostics.end());
    return result;
  }
  result.written.push_back(result.plot);
  SceneRenderOptions picture;
  picture.animation = 0;
  picture.time = full_time;
  picture.view =
      View::kTop;  // the elbow folds in the horizontal plane: the bulge shows in silhouette
  picture.compare = true;
  picture.title = "Biceps bulge at full bend";
  const SceneRenderResult render = renderScene(scene, catalogue, picture);
  result.diagnostics.insert(result.diagnostics.end(), render.diagnostics.begin(),
                            render.diagnostics.end());
  if (!render.ok()) return result;
  result.render = out / "arm_compare.png";
  if (Status written = writeFileAtomically(
          result.render.string(),
          std::string_view(reinterpret_cast<const char*>(render.png.data()), render.png.size()));
      !written.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), written.diagnostics.begin(),
                              written.diagnostics.end());
    return result;
  }
  result.written.push_back(result.render);

  SceneDocument baked = scene;
  // A second clip, for the example page that blends two (docs/runtime.md).
  if (addDemoArmWave(baked) < 0) {
    result.diagnostics.push_back(errorDiagnostic("the demo arm has no shoulder and elbow"));
    return result;
  }
  BakeResult bake = bakeCharacter(baked, catalogue);
  result.diagnostics.insert(result.diagnostics.end(), bake.diagnostics.begin(),
                            bake.diagnostics.end());
  if (!bake.ok()) return result;
  result.baked = out / "arm_bulged.glb";
  if (Status failure = saveScene(baked, result.baked); !failure.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), failure.diagnostics.begin(),
                              failure.diagnostics.end());
    return result;
  }
  result.written.push_back(result.baked);
  return result;
}

}  // namespace bulgekit
