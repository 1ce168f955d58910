#include "bulgekit/catalogue_json.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "status.h"

namespace bulgekit {

namespace {

using json = nlohmann::ordered_json;

// Whole numbers print as integers ([1,1,0]), as the documented shape shows.
json number(double value) {
  if (std::trunc(value) == value && std::fabs(value) < 1e15 &&
      !(value == 0 && std::signbit(value))) {
    return static_cast<std::int64_t>(value);
  }
  return value;
}

json definitionValue(const Definition& definition) {
  json sections = json::array();
  for (const Section& section : definition.sections) {
    json keypoints = json::array();
    for (const Keypoint& k : section.keypoints) {
      keypoints.push_back(json::array({number(k.p), number(k.x), number(k.y)}));
    }
    sections.push_back({{"angle", section.angle}, {"keypoints", std::move(keypoints)}});
  }
  return {{"name", definition.name}, {"code", definition.code}, {"sections", std::move(sections)}};
}

json diagnosticValue(const Diagnostic& d) {
  return {{"severity", severityName(d.severity)},
          {"line", d.line},
          {"column", d.column},
          {"message", d.message},
          {"bulge", d.bulge ? json(*d.bulge) : json(nullptr)},
          {"code", d.code ? json(*d.code) : json(nullptr)}};
}

json diagnosticsValue(const std::vector<Diagnostic>& diagnostics) {
  json out = json::array();
  for (const Diagnostic& d : diagnostics) out.push_back(diagnosticValue(d));
  return out;
}

std::string dump(const json& value) {
  // Replace, not throw, on bytes that are not UTF-8: a name is ASCII by the
  // rules, but a skipped text may hold anything the user typed.
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace

std::string listingToJson(const Catalogue& catalogue, const std::vector<Diagnostic>& diagnostics,
                          bool include_skipped) {
  json bulges = json::array();
  for (const Definition& definition : catalogue.definitions) {
    bulges.push_back(definitionValue(definition));
  }
  json out = {{"bulges", std::move(bulges)}, {"diagnostics", diagnosticsValue(diagnostics)}};
  if (include_skipped) {
    json skipped = json::array();
    for (const SkippedText& s : catalogue.skipped) {
      json entry = diagnosticValue(s.reason);
      entry["text"] = s.text;
      skipped.push_back(std::move(entry));
    }
    out["skipped"] = std::move(skipped);
  }
  return dump(out);
}

std::string definitionToJson(const Definition& definition) {
  return dump(definitionValue(definition));
}

std::string diagnosticsToJson(const std::vector<Diagnostic>& diagnostics) {
  return dump(diagnosticsValue(diagnostics));
}

DefinitionParse definitionFromJson(std::string_view text) {
  DefinitionParse result;
  const auto fail = [&result](std::string message) {
    result.diagnostics.push_back(errorDiagnostic(std::move(message)));
    return result;
  };
  const json value = json::parse(text.begin(), text.end(), nullptr, false);
  if (value.is_discarded()) {
    return fail("the body is not valid JSON");
  }
  if (!value.is_object()) {
    return fail("a definition must be a JSON object");
  }
  Definition definition;
  if (!value.contains("name") || !value["name"].is_string()) {
    return fail("field 'name' must be a string");
  }
  definition.name = value["name"].get<std::string>();
  if (value.contains("code")) {
    const json& code = value["code"];
    if (!code.is_number_integer() || code.get<std::int64_t>() < 0 ||
        code.get<std::int64_t>() > kMaxCode) {
      return fail("field 'code' must be an integer from 0 to 2147483647");
    }
    definition.code = static_cast<std::int32_t>(code.get<std::int64_t>());
  }
  if (!value.contains("sections") || !value["sections"].is_array()) {
    return fail("field 'sections' must be an array");
  }
  const json& sections = value["sections"];
  for (std::size_t s = 0; s < sections.size(); ++s) {
    const json& section_value = sections[s];
    const std::string where = "sections[" + std::to_string(s) + "]";
    if (!section_value.is_object() || !section_value.contains("angle") ||
        !section_value["angle"].is_number_integer()) {
      return fail("field '" + where + ".angle' must be an integer");
    }
    const std::int64_t angle = section_value["angle"].get<std::int64_t>();
    if (angle < 0 || angle > kMaxAngle) {
      return fail("field '" + where + ".angle' must be from 0 to 360");
    }
    Section section;
    section.angle = static_cast<int>(angle);
    if (!section_value.contains("keypoints") || !section_value["keypoints"].is_array()) {
      return fail("field '" + where + ".keypoints' must be an array");
    }
    const json& keypoints = section_value["keypoints"];
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      const json& triple = keypoints[k];
      if (!triple.is_array() || triple.size() != 3 || !triple[0].is_number() ||
          !triple[1].is_number() || !triple[2].is_number()) {
        return fail("field '" + where + ".keypoints[" + std::to_string(k) +
                    "]' must be an array of 3 numbers [p, x, y]");
      }
      section.keypoints.push_back(
          {triple[0].get<double>(), triple[1].get<double>(), triple[2].get<double>()});
    }
    definition.sections.push_back(std::move(section));
  }
  result.definition = std::move(definition);
  return result;
}

}  // namespace bulgekit
