// bulge recode CODE NEWCODE: gives a definition a new code, and every scene's joints with it.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct RecodeOptions {
  ProjectOptions project;
  std::string code;
  std::string new_code;
  bool yes = false;
};

int runRecode(const RecodeOptions& options) {
  const CodeArgument code = parseCode(options.code, "CODE");
  if (!code.code) return code.exit_code;
  const std::optional<std::int64_t> new_code = parseInteger(options.new_code, "NEWCODE");
  if (!new_code) return kExitUsage;
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;

  EditSpec spec;
  spec.touched_codes = {*code.code};
  // Joints that already reference NEWCODE (a missing code) will use this bulge too.
  if (bulgekit::checkCode(*new_code).ok() && *new_code != *code.code) {
    spec.touched_codes.push_back(static_cast<std::int32_t>(*new_code));
  }
  spec.change = fmt::format("recoding bulge {} to {}", *code.code, *new_code);
  spec.apply = [&](bulgekit::Catalogue& catalogue) {
    return bulgekit::recodeDefinition(catalogue, *code.code, *new_code);
  };
  spec.description = fmt::format("recode {} -> {}", *code.code, *new_code);
  if (*new_code != *code.code) {
    // The scenes are rewritten in the same journalled transaction as the
    // catalogue (docs/projects.md), so a kill or a full disk cannot leave them apart.
    spec.plan_scenes = [&](const bulgekit::Catalogue&) {
      return bulgekit::planSceneRecode(*target->wire, *code.code,
                                       static_cast<std::int32_t>(*new_code));
    };
  }
  spec.done_scenes = [&](const bulgekit::EditReport&, const bulgekit::ProjectEditResult& result) {
    if (result.status == bulgekit::EditStatus::kUnchanged) {
      std::cout << fmt::format("bulge {} already has code {}; nothing changed\n", *code.code,
                               *new_code);
      return kExitOk;
    }
    std::cout << fmt::format("recoded bulge {} to {} in {}\n", *code.code, *new_code,
                             target->file.path.string());
    // Only scenes whose save succeeded are in `written`.
    for (const bulgekit::SceneToWrite& scene : result.written) {
      for (const bulgekit::JointCodeChange& joint : scene.joints) {
        std::cout << fmt::format("rewrote {} joint {}: code {} -> {}\n",
                                 displayScene(*target, scene.path), joint.joint, joint.from,
                                 joint.to);
      }
    }
    return kExitOk;
  };
  spec.done = [&](const bulgekit::EditReport&, const bulgekit::EditResult& result) {
    if (result.status == bulgekit::EditStatus::kUnchanged) {
      std::cout << fmt::format("bulge {} already has code {}; nothing changed\n", *code.code,
                               *new_code);
      return kExitOk;
    }
    std::cout << fmt::format("recoded bulge {} to {} in {}\n", *code.code, *new_code,
                             target->file.path.string());
    if (!target->wire) return kExitOk;
    const bulgekit::ReferenceScan changed =
        bulgekit::recodeReferences(*target->wire, *code.code, static_cast<std::int32_t>(*new_code));
    for (const bulgekit::SceneReference& reference : changed.references) {
      std::cout << fmt::format("rewrote {} joint {}: code {} -> {}\n",
                               displayScene(*target, reference.scene), reference.joint, *code.code,
                               reference.code);
    }
    if (changed.diagnostics.empty()) return kExitOk;
    for (const bulgekit::Diagnostic& diagnostic : changed.diagnostics) {
      printError("error: " + diagnostic.message);
    }
    printError(fmt::format(
        "the catalogue has the new code, but the scenes above still reference {}; `bulge refs {}` "
        "lists them, and `bulge assign` can set their code to {}",
        *code.code, *code.code, *new_code));
    return kExitUsage;
  };
  return runCatalogueEdit(*target, spec, options.yes);
}

void setupRecode(CLI::App& app) {
  auto options = std::make_shared<RecodeOptions>();
  CLI::App* command =
      app.add_subcommand("recode", "Give a bulge definition a new code, rewriting the scenes");
  command->footer(
      "The catalogue gets the new code and every scene in wire/ whose joints reference\n"
      "CODE is rewritten to reference NEWCODE (other joint attributes kept), all in one\n"
      "journalled edit: after a crash or a full disk, the next bulge command finishes\n"
      "or undoes it, so the catalogue and the scenes always agree.\n"
      "A NEWCODE already used by another bulge is refused. When scenes reference CODE\n"
      "(or already reference NEWCODE) the joints are listed and the change confirmed.\n\n"
      "Example:\n  bulge recode 5 105\n  bulge recode 5 105 --yes --project my_character");
  command->add_option("CODE", options->code, "The bulge's code")->required();
  command->add_option("NEWCODE", options->new_code, "Its new code (0..2147483647, unused)")
      ->required();
  command->add_flag("--yes,-y", options->yes, "Change referenced bulges without asking");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runRecode(*options); });
}

BULGE_COMMAND(112, setupRecode);

}  // namespace
}  // namespace bulge
