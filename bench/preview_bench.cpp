// The editor's figure of docs/performance.md: one keypoint moved on a 100k-vertex
// preview, new positions in under 16 ms, server side.
//
//   BM_PreviewKeypointMoved   PreviewEngine::compute after a keypoint moved:
//                             the rebind of the bulged joint and one frame
//
// The rig is the one of server_test's PreviewEngine.RebindsOnlyWhenTheDefinitionChanges:
// a cylinder of 400 rings of 250 vertices along a two-joint bone, 60% of it
// weighing on the bulged joint, in an engine with the server's default pool
// of 2 threads. Every iteration moves the middle keypoint between two heights,
// so every iteration rebinds and deforms. Compare the Time column (wall clock).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

#include "bulgekit/server.h"
#include "preview_cylinder.h"

namespace {

using namespace bulgekit;

void BM_PreviewKeypointMoved(benchmark::State& state) {
  std::vector<PreviewMesh> meshes;
  meshes.push_back(testing::previewCylinder());
  PreviewEngine engine(std::move(meshes), 2);
  Definition d{"Cyl", 9, {Section{0, {{0, 0, 0}, {0.5, 0.5, 0.2}, {1, 1, 0}}}}};
  if (!engine.compute(d, 90).ok()) {
    state.SkipWithError("the preview could not be computed");
    return;
  }
  double bind_ms = 0;
  double frame_ms = 0;
  bool high = false;
  for (auto _ : state) {
    high = !high;
    d.sections[0].keypoints[1].y = high ? 0.25 : 0.2;
    PreviewEngine::Frame frame = engine.compute(d, 90);
    if (!frame.ok() || !frame.rebound) {
      state.SkipWithError("the keypoint's move did not rebind");
      return;
    }
    bind_ms += frame.bind_ms;
    frame_ms += frame.frame_ms;
    benchmark::DoNotOptimize(frame.positions.data());
  }
  // The engine's own split of the time (what the test prints).
  const auto iterations = static_cast<double>(state.iterations());
  state.counters["bind_ms"] = bind_ms / iterations;
  state.counters["frame_ms"] = frame_ms / iterations;
}

BENCHMARK(BM_PreviewKeypointMoved)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
