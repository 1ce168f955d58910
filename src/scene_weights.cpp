// Skin weights written back normalised, so that what bulgekit writes passes
// the Khronos validator even when the file it read (e.g. an assimp export) did not.
#include <cmath>
#include <string>

#include "bulgekit/scene.h"
#include "scene_impl.h"

namespace bulgekit {

namespace {

// The validator's test: the weights summed in float32, within 2e-7 per
// non-zero weight of 1.
bool validatorAccepts(const float* weights, int count) {
  float sum = 0;
  double tolerance = 0;
  for (int i = 0; i < count; ++i) {
    if (weights[i] != 0) {
      sum += weights[i];
      tolerance += 2e-7;
    }
  }
  return std::fabs(static_cast<double>(sum) - 1.0) <= tolerance;
}

// Divides by the sum, then puts what float rounding left over on the largest
// weight, where it changes the shape least.
void normalise(float* weights, int count) {
  double sum = 0;
  int largest = 0;
  for (int i = 0; i < count; ++i) {
    sum += weights[i];
    if (weights[i] > weights[largest]) largest = i;
  }
  if (!(sum > 0)) return;
  for (int i = 0; i < count; ++i) weights[i] = static_cast<float>(weights[i] / sum);
  for (int attempt = 0; attempt < 4 && !validatorAccepts(weights, count); ++attempt) {
    float rounded = 0;
    for (int i = 0; i < count; ++i) rounded += weights[i];
    weights[largest] += 1.0f - rounded;
  }
}

}  // namespace

std::size_t normaliseSkinWeights(SceneDocument& document) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  std::size_t fixed = 0;
  for (std::size_t m = 0; m < model.meshes.size(); ++m) {
    bool mesh_changed = false;
    for (auto& primitive : model.meshes[m].primitives) {
      std::vector<int> sets;
      for (int set = 0;; ++set) {
        const auto found = primitive.attributes.find("WEIGHTS_" + std::to_string(set));
        if (found == primitive.attributes.end()) break;
        sets.push_back(found->second);
      }
      if (sets.empty()) continue;
      std::vector<std::vector<double>> decoded(sets.size());
      bool readable = true;
      for (std::size_t s = 0; s < sets.size(); ++s) {
        readable = readable && !decodeAccessor(model, sets[s], decoded[s]).has_value();
      }
      const std::size_t vertices = decoded[0].size() / 4;
      for (const auto& d : decoded) readable = readable && d.size() == vertices * 4;
      if (!readable || vertices == 0) continue;  // the loader has reported it

      const int per_vertex = static_cast<int>(4 * sets.size());
      std::vector<float> weights(vertices * static_cast<std::size_t>(per_vertex));
      std::size_t off = 0;
      for (std::size_t v = 0; v < vertices; ++v) {
        float* w = &weights[v * static_cast<std::size_t>(per_vertex)];
        for (std::size_t s = 0; s < sets.size(); ++s) {
          for (int c = 0; c < 4; ++c) w[4 * s + c] = static_cast<float>(decoded[s][4 * v + c]);
        }
        if (!validatorAccepts(w, per_vertex)) {
          normalise(w, per_vertex);
          ++off;
        }
      }
      if (off == 0) continue;
      fixed += off;
      for (std::size_t s = 0; s < sets.size(); ++s) {
        std::vector<float> values(vertices * 4);
        for (std::size_t v = 0; v < vertices; ++v) {
          for (int c = 0; c < 4; ++c) values[4 * v + c] = weights[v * per_vertex + 4 * s + c];
        }
        primitive.attributes["WEIGHTS_" + std::to_string(s)] =
            addFloatAccessor(impl, values, TINYGLTF_TYPE_VEC4, false, TINYGLTF_TARGET_ARRAY_BUFFER);
      }
      mesh_changed = true;
    }
    if (mesh_changed) markDirty(impl, "meshes", static_cast<int>(m));
  }
  return fixed;
}

}  // namespace bulgekit
