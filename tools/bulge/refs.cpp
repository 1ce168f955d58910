// bulge refs [CODE] [--json]: which scene joints reference which bulge codes.
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct RefsOptions {
  ProjectOptions project;
  std::string code;
  bool json = false;
};

int runRefs(const RefsOptions& options) {
  std::optional<std::int32_t> code;
  if (!options.code.empty()) {
    const CodeArgument argument = parseCode(options.code, "CODE");
    if (!argument.code) return argument.exit_code;
    code = argument.code;
  }
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;
  if (!target->wire) {
    printError(
        fmt::format("{} belongs to no project, so there are no scenes to look in; use "
                    "--project DIR",
                    target->file.path.string()));
    return kExitUsage;
  }
  const bulgekit::LoadResult load = bulgekit::loadCatalogue(target->file);
  if (!load.ok()) {
    printError(bulgekit::firstErrorMessage(load.diagnostics));
    return kExitUsage;
  }
  reportLoad(target->file, load);
  const bulgekit::Catalogue& catalogue = load.read.catalogue;

  bulgekit::ReferenceScan scan = scanTargetReferences(*target);
  if (code) scan.references = bulgekit::referencesTo(scan, *code);
  const std::vector<std::int32_t> dangling = bulgekit::danglingCodes(scan, catalogue);
  const bool missing = code && !bulgekit::findDefinition(catalogue, *code);

  if (options.json) {
    nlohmann::ordered_json json;
    json["references"] = nlohmann::ordered_json::array();
    for (const bulgekit::SceneReference& reference : scan.references) {
      const bulgekit::Definition* definition = bulgekit::findDefinition(catalogue, reference.code);
      json["references"].push_back(
          {{"scene", displayScene(*target, reference.scene)},
           {"joint", reference.joint},
           {"code", reference.code},
           {"bulge", definition ? nlohmann::ordered_json(definition->name) : nullptr}});
    }
    json["dangling"] = dangling;
    if (code) json["missing"] = missing;
    json["unreadable_scenes"] = nlohmann::ordered_json::array();
    for (const bulgekit::Diagnostic& diagnostic : scan.diagnostics) {
      json["unreadable_scenes"].push_back(diagnostic.message);
    }
    std::cout << json.dump(2) << '\n';
  } else {
    for (const bulgekit::SceneReference& reference : scan.references) {
      const bulgekit::Definition* definition = bulgekit::findDefinition(catalogue, reference.code);
      std::cout << fmt::format(
          "{}\t{}\t{}\t{}\n", displayScene(*target, reference.scene), reference.joint,
          reference.code,
          definition ? fmt::format("\"{}\"", definition->name) : std::string("(missing)"));
    }
    if (code && scan.references.empty()) {
      std::cout << fmt::format("no scene in {} references code {}\n",
                               displayScene(*target, *target->wire), *code);
    }
    if (!dangling.empty()) {
      std::string list;
      for (std::int32_t c : dangling) list += fmt::format("{}{}", list.empty() ? "" : " ", c);
      std::cout << fmt::format("dangling: {} (used by scenes, missing from {})\n", list,
                               target->file.path.string());
    }
  }
  if (missing && dangling.empty()) {
    printError(fmt::format("no bulge with code {} in {}", *code, target->file.path.string()));
  }
  return dangling.empty() && !missing ? kExitOk : kExitFaulty;
}

void setupRefs(CLI::App& app) {
  auto options = std::make_shared<RefsOptions>();
  CLI::App* command =
      app.add_subcommand("refs", "List the scene joints that reference bulge codes");
  command->footer(
      "Scans wire/*.gltf and wire/*.glb. Each line is SCENE, JOINT, CODE and the bulge's\n"
      "name (or \"(missing)\"), separated by tabs. A last line lists the dangling codes:\n"
      "used by scenes but missing from the catalogue. Exit 1 when there are dangling\n"
      "codes, or when CODE is not in the catalogue.\n\n"
      "Examples:\n  bulge refs\n  bulge refs 5 --json");
  command->add_option("CODE", options->code, "Only the references to this code");
  command->add_flag("--json", options->json, "Print the references as JSON");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runRefs(*options); });
}

BULGE_COMMAND(120, setupRefs);

}  // namespace
}  // namespace bulge
