// The Section editor's checks in `bulge serve` (docs/serve.md): /api/check,
// a definition's rules as the page edits it, and /api/profile, the curve of
// one section through profile.h.
#include <algorithm>

#include <fmt/format.h>

#include "bulgekit/catalogue_json.h"
#include "bulgekit/profile.h"
#include "server_api.h"
#include "status.h"

namespace bulgekit::server {

namespace {

constexpr int kMaxProfileSamples = 1024;

// A rule's message for a reply, null when the rule holds.
json ruleJson(const Status& rule) {
  return rule.ok() ? json(nullptr) : json(std::string(rule.message()));
}

}  // namespace

void check(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  json body = parseBody(req);
  const Definition definition = definitionField(body);
  json sections = json::array();
  for (const Section& section : definition.sections) {
    sections.push_back({{"angle", section.angle}, {"error", ruleJson(checkSection(section))}});
  }
  Status rule = checkDefinition(definition);
  if (rule.ok()) {
    // In the catalogue: its code must be free, except for the definition it replaces.
    std::optional<std::int32_t> original;
    if (body.contains("original_code") && body["original_code"].is_number_integer()) {
      original = static_cast<std::int32_t>(body["original_code"].get<std::int64_t>());
    }
    std::lock_guard lock(store.mutex);
    const Definition* other = findDefinition(store.current().catalogue, definition.code);
    if (other && (!original || *original != definition.code)) {
      rule = errorStatus(
          fmt::format("code {} is already used by \"{}\"", definition.code, other->name));
    }
  }
  sendJson(res, 200, {{"ok", rule.ok()}, {"error", ruleJson(rule)}, {"sections", sections}});
}

void profile(Api&, const httplib::Request& req, httplib::Response& res) {
  json body = parseBody(req);
  if (!body.contains("section") || !body["section"].is_object()) {
    throw HttpError{400, "field 'section' must be a section object {angle, keypoints}"};
  }
  // The shape of a section is the shape of one in a definition: let the
  // library's JSON reader check it.
  const json wrapped = {
      {"name", "profile"}, {"code", 0}, {"sections", json::array({body["section"]})}};
  DefinitionParse parsed = definitionFromJson(wrapped.dump());
  if (!parsed.definition) throw HttpError{400, firstError(parsed.diagnostics)->message};
  const Section& section = parsed.definition->sections.front();
  int samples = 64;
  if (body.contains("samples")) {
    if (!body["samples"].is_number_integer()) throw HttpError{400, "'samples' must be an integer"};
    const std::int64_t n = body["samples"].get<std::int64_t>();
    if (n < 2 || n > kMaxProfileSamples) {
      throw HttpError{400, fmt::format("'samples' must be from 2 to {}", kMaxProfileSamples)};
    }
    samples = static_cast<int>(n);
  }
  const SectionProfile compiled = compileSection(section);
  std::vector<double> ps;
  if (!section.keypoints.empty()) {
    double lo = section.keypoints.front().p, hi = lo;
    for (const Keypoint& k : section.keypoints) {
      lo = std::min(lo, k.p);
      hi = std::max(hi, k.p);
      ps.push_back(k.p);
    }
    for (int i = 0; i < samples; ++i) ps.push_back(lo + (hi - lo) * i / (samples - 1));
    std::sort(ps.begin(), ps.end());
    ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
  }
  json points = json::array();
  for (double p : ps) {
    const ShapeSample s = sampleSection(compiled, p);
    // The curve in the editor's plane: where the cluster at p is moved to.
    points.push_back(json::array({p, p + s.along, s.out}));
  }
  sendJson(res, 200, {{"points", std::move(points)}, {"error", ruleJson(checkSection(section))}});
}

}  // namespace bulgekit::server
