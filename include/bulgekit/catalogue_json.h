// bulgekit/catalogue_json.h: the catalogue as JSON, shared by `bulge list --json`
// and the browser API (GET /api/bulges), so both speak one shape:
//
//   {"bulges":[{"name":"Generic","code":5,"sections":[{"angle":0,
//     "keypoints":[[0,0,0.008335],[0.5,0.5,0.25],[1,1,0]]}]}],
//    "diagnostics":[{"severity":"error","line":3,"column":1,"message":"...",
//                    "bulge":"name or null","code":5 or null}]}
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"

namespace bulgekit {

// The listing above. `skipped` adds a "skipped" array ({line, column, message,
// bulge, code, text}) for the browser's Lister, which shows what was left out.
[[nodiscard]] std::string listingToJson(const Catalogue& catalogue,
                                        const std::vector<Diagnostic>& diagnostics,
                                        bool include_skipped = false);

// One definition: {"name":..,"code":..,"sections":[..]}.
[[nodiscard]] std::string definitionToJson(const Definition& definition);

// Just the diagnostics array, for `bulge check --json`.
[[nodiscard]] std::string diagnosticsToJson(const std::vector<Diagnostic>& diagnostics);

struct DefinitionParse {
  std::optional<Definition> definition;  // nullopt when the JSON does not have the shape
  std::vector<Diagnostic> diagnostics;   // the error, naming the field at fault
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Reads one definition in the shape definitionToJson writes. Only the shape is
// checked here; the catalogue rules are checkDefinition()'s.
[[nodiscard]] DefinitionParse definitionFromJson(std::string_view json);

}  // namespace bulgekit
