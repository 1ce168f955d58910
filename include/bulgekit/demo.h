// bulgekit/demo.h: the main job on the built-in default, for `bulge demo`.
//
// Makes a project with the default catalogue, puts the built-in arm scene in
// its wire/ folder with the upper-arm joint assigned the "Biceps" definition,
// and bakes it to a glTF that Blender, three.js or any viewer plays: the biceps
// swells as the elbow bends. It also draws the Biceps definition and renders
// the arm at full bend beside its rest pose and its plain skinning.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "bulgekit/diagnostic.h"

namespace bulgekit {

inline constexpr std::string_view kDemoJoint = "shoulder";  // its bone runs to the elbow
inline constexpr std::int32_t kDemoBicepsCode = 2;          // "Biceps" in data/bulge_types

struct DemoResult {
  std::filesystem::path project;   // the project folder
  std::filesystem::path scene;     // PROJECT/wire/arm.gltf, the scene with its assignment
  std::filesystem::path baked;     // PROJECT/out/arm_bulged.glb
  std::filesystem::path deformed;  // PROJECT/out/arm_full_bend.obj, the arm at full bend
  std::filesystem::path plot;      // PROJECT/out/biceps_plot.png, the Biceps definition drawn
  std::filesystem::path render;    // PROJECT/out/arm_compare.png: rest | skinned | bulged
  double full_bend_degrees = 0;    // the largest elbow bend of the animation
  double max_displacement = 0;     // how far the bulge moves a vertex at full bend, scene units (m)
  std::vector<std::filesystem::path> written;  // every file written, in order
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Runs the demo in `dir` (created when missing; an existing project there is
// reused, its catalogue kept).
[[nodiscard]] DemoResult runDemo(const std::filesystem::path& dir);

}  // namespace bulgekit
