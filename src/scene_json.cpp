// JSON conversion between nlohmann::json and tinygltf::Value, and the tracking of
// which objects read from the file were changed and what extras they hold.
#include <limits>

#include "scene_impl.h"

namespace bulgekit {

tinygltf::Value jsonToValue(const Json& json) {
  switch (json.type()) {
    case Json::value_t::object: {
      tinygltf::Value::Object object;
      for (const auto& [key, value] : json.items()) object.emplace(key, jsonToValue(value));
      return tinygltf::Value(std::move(object));
    }
    case Json::value_t::array: {
      tinygltf::Value::Array array;
      for (const auto& value : json) array.push_back(jsonToValue(value));
      return tinygltf::Value(std::move(array));
    }
    case Json::value_t::string:
      return tinygltf::Value(json.get<std::string>());
    case Json::value_t::boolean:
      return tinygltf::Value(json.get<bool>());
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned: {
      const auto v = json.get<std::int64_t>();
      if (v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max()) {
        return tinygltf::Value(static_cast<int>(v));
      }
      return tinygltf::Value(static_cast<double>(v));
    }
    case Json::value_t::number_float:
      return tinygltf::Value(json.get<double>());
    default:
      return tinygltf::Value();
  }
}

Json valueToJson(const tinygltf::Value& value) {
  switch (value.Type()) {
    case tinygltf::OBJECT_TYPE: {
      Json object = Json::object();
      for (const auto& [key, v] : value.Get<tinygltf::Value::Object>())
        object[key] = valueToJson(v);
      return object;
    }
    case tinygltf::ARRAY_TYPE: {
      Json array = Json::array();
      for (const auto& v : value.Get<tinygltf::Value::Array>()) array.push_back(valueToJson(v));
      return array;
    }
    case tinygltf::STRING_TYPE:
      return value.Get<std::string>();
    case tinygltf::BOOL_TYPE:
      return value.Get<bool>();
    case tinygltf::INT_TYPE:
      return value.Get<int>();
    case tinygltf::REAL_TYPE:
      return value.Get<double>();
    default:
      return nullptr;
  }
}

std::size_t sourceCount(const SceneImpl& impl, const char* kind) {
  if (!impl.source.is_object()) return 0;
  const auto it = impl.source.find(kind);
  if (it == impl.source.end() || !it->is_array()) return 0;
  return it->size();
}

void markDirty(SceneImpl& impl, const char* kind, int index) {
  if (index >= 0 && static_cast<std::size_t>(index) < sourceCount(impl, kind)) {
    impl.dirty[kind].insert(index);
  }
}

namespace {

tinygltf::Value* modelExtras(tinygltf::Model& model, const std::string& kind, int index) {
  const auto at = [&](auto& array) -> tinygltf::Value* {
    if (index < 0 || static_cast<std::size_t>(index) >= array.size()) return nullptr;
    return &array[static_cast<std::size_t>(index)].extras;
  };
  if (kind == "nodes") return at(model.nodes);
  if (kind == "meshes") return at(model.meshes);
  if (kind == "skins") return at(model.skins);
  if (kind == "animations") return at(model.animations);
  return nullptr;
}

}  // namespace

Json objectExtras(const SceneImpl& impl, const char* kind, int index) {
  if (index >= 0 && static_cast<std::size_t>(index) < sourceCount(impl, kind)) {
    const Json& object = impl.source[kind][static_cast<std::size_t>(index)];
    if (!object.is_object()) return nullptr;
    const auto it = object.find("extras");
    return it == object.end() ? Json() : *it;
  }
  auto* extras = modelExtras(const_cast<tinygltf::Model&>(impl.model), kind, index);
  return extras ? valueToJson(*extras) : Json();
}

void setObjectExtras(SceneImpl& impl, const char* kind, int index, const Json& extras) {
  if (index >= 0 && static_cast<std::size_t>(index) < sourceCount(impl, kind)) {
    Json& object = impl.source[kind][static_cast<std::size_t>(index)];
    if (object.is_object()) {
      if (extras.is_null()) {
        object.erase("extras");
      } else {
        object["extras"] = extras;
      }
    }
  }
  if (auto* value = modelExtras(impl.model, kind, index)) {
    *value = extras.is_null() ? tinygltf::Value() : jsonToValue(extras);
  }
}

}  // namespace bulgekit
