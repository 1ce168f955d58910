// The import (docs/import.md): assimp's node animations as glTF channels.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "import_impl.h"

namespace bulgekit {

namespace {

class AnimationBuilder {
 public:
  AnimationBuilder(const BuildInput& input, const std::map<std::string, int>& by_name,
                   SceneImpl& impl, ImportResult& result)
      : in_(input), scene_(*input.scene), result_(result), impl_(impl), by_name_(by_name) {}

  template <typename Key, typename Value>
  void addSampler(tinygltf::Animation& animation, int node, const char* path, const Key* keys,
                  unsigned count, double tps, double shift, int type, Value value) {
    if (count == 0 || keys == nullptr) return;
    std::vector<float> times;
    std::vector<float> values;
    std::array<float, 4> previous{0, 0, 0, 1};
    for (unsigned k = 0; k < count; ++k) {
      const double time = keys[k].mTime / tps + shift;
      if (!std::isfinite(time)) continue;
      const float t = static_cast<float>(std::max(0.0, time));
      if (!times.empty() && t <= times.back()) continue;  // glTF keys strictly increase
      std::array<float, 4> v{};
      const int width = value(keys[k], v);
      if (width == 4) {
        // Keep consecutive quaternions in one hemisphere: the same rotation,
        // and linear interpolation then takes the short way as assimp does.
        if (!values.empty() &&
            v[0] * previous[0] + v[1] * previous[1] + v[2] * previous[2] + v[3] * previous[3] < 0)
          for (float& c : v) c = -c;
        previous = v;
      }
      bool finite = true;
      for (int i = 0; i < width; ++i)
        finite = finite && std::isfinite(v[static_cast<std::size_t>(i)]);
      if (!finite) continue;
      times.push_back(t);
      values.insert(values.end(), v.begin(), v.begin() + width);
    }
    if (times.empty()) return;
    const int input = addFloatAccessor(impl_, times, TINYGLTF_TYPE_SCALAR, true, 0);
    addLinearChannel(animation, input, addFloatAccessor(impl_, values, type, false, 0), node, path);
  }

  void addAnimations() {
    for (unsigned a = 0; a < scene_.mNumAnimations; ++a) {
      const aiAnimation& source = *scene_.mAnimations[a];
      const double tps = source.mTicksPerSecond > 0 ? source.mTicksPerSecond : 25.0;
      double earliest = 0;
      for (unsigned c = 0; c < source.mNumChannels; ++c) {
        const aiNodeAnim& channel = *source.mChannels[c];
        if (channel.mNumPositionKeys)
          earliest = std::min(earliest, channel.mPositionKeys[0].mTime / tps);
        if (channel.mNumRotationKeys)
          earliest = std::min(earliest, channel.mRotationKeys[0].mTime / tps);
        if (channel.mNumScalingKeys)
          earliest = std::min(earliest, channel.mScalingKeys[0].mTime / tps);
      }
      tinygltf::Animation animation;
      animation.name = importName(source.mName, "animation", a);
      if (earliest < 0)
        result_.diagnostics.push_back(importWarning(
            in_.name, fmt::format("animation '{}' starts at {} s; it was shifted to start at 0",
                                  animation.name, earliest)));
      const double shift = -earliest;
      const double scale = in_.scale;
      for (unsigned c = 0; c < source.mNumChannels; ++c) {
        const aiNodeAnim& channel = *source.mChannels[c];
        const std::string name(channel.mNodeName.C_Str(), channel.mNodeName.length);
        const auto it = by_name_.find(name);
        if (it == by_name_.end()) {
          result_.diagnostics.push_back(importWarning(
              in_.name, fmt::format("animation '{}' moves '{}', which is no node; that channel "
                                    "was dropped",
                                    animation.name, name)));
          continue;
        }
        addSampler(animation, it->second, "translation", channel.mPositionKeys,
                   channel.mNumPositionKeys, tps, shift, TINYGLTF_TYPE_VEC3,
                   [scale](const aiVectorKey& key, std::array<float, 4>& v) {
                     v = {static_cast<float>(key.mValue.x * scale),
                          static_cast<float>(key.mValue.y * scale),
                          static_cast<float>(key.mValue.z * scale), 0};
                     return 3;
                   });
        addSampler(animation, it->second, "rotation", channel.mRotationKeys,
                   channel.mNumRotationKeys, tps, shift, TINYGLTF_TYPE_VEC4,
                   [](const aiQuatKey& key, std::array<float, 4>& v) {
                     const aiQuaternion& q = key.mValue;
                     double n = std::sqrt(double(q.x) * q.x + double(q.y) * q.y +
                                          double(q.z) * q.z + double(q.w) * q.w);
                     if (!(n > 0)) n = 1;
                     v = {static_cast<float>(q.x / n), static_cast<float>(q.y / n),
                          static_cast<float>(q.z / n), static_cast<float>(q.w / n)};
                     return 4;
                   });
        addSampler(animation, it->second, "scale", channel.mScalingKeys, channel.mNumScalingKeys,
                   tps, shift, TINYGLTF_TYPE_VEC3,
                   [](const aiVectorKey& key, std::array<float, 4>& v) {
                     v = {static_cast<float>(key.mValue.x), static_cast<float>(key.mValue.y),
                          static_cast<float>(key.mValue.z), 0};
                     return 3;
                   });
      }
      if (!animation.channels.empty()) impl_.model.animations.push_back(std::move(animation));
    }
  }

 private:
  const BuildInput& in_;
  const aiScene& scene_;
  ImportResult& result_;
  SceneImpl& impl_;
  const std::map<std::string, int>& by_name_;
};

}  // namespace

void addImportedAnimations(const BuildInput& input, const std::map<std::string, int>& node_by_name,
                           SceneImpl& impl, ImportResult& result) {
  AnimationBuilder(input, node_by_name, impl, result).addAnimations();
}

}  // namespace bulgekit
