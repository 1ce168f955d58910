// bulge section CODE --angle A (--keypoints "p x y; ..." | --remove): sets or drops a section.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct SectionOptions {
  ProjectOptions project;
  std::string code;
  std::string angle;
  std::string keypoints;
  bool remove = false;
  bool yes = false;
};

int runSection(const SectionOptions& options, bool keypoints_given) {
  if (keypoints_given == options.remove) {
    printError("section: give exactly one of --keypoints \"p x y; ...\" and --remove");
    return kExitUsage;
  }
  const CodeArgument code = parseCode(options.code, "CODE");
  if (!code.code) return code.exit_code;
  const std::optional<std::int64_t> angle = parseInteger(options.angle, "--angle");
  if (!angle) return kExitUsage;
  bulgekit::KeypointParse keypoints;
  if (keypoints_given) {
    keypoints = bulgekit::parseKeypoints(options.keypoints);
    if (!keypoints.ok()) {
      printError(fmt::format("refused: --keypoints: {}; nothing was changed",
                             bulgekit::firstError(keypoints.diagnostics)->message));
      return kExitFaulty;
    }
  }
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;

  EditSpec spec;
  spec.touched_codes = {*code.code};
  bool replaced = false;
  spec.change =
      options.remove
          ? fmt::format("removing the section at angle {} of bulge {}", *angle, *code.code)
          : fmt::format("setting the section at angle {} of bulge {}", *angle, *code.code);
  spec.apply = [&](bulgekit::Catalogue& catalogue) {
    if (options.remove) return bulgekit::removeSection(catalogue, *code.code, *angle);
    replaced = false;
    if (const bulgekit::Definition* definition = bulgekit::findDefinition(catalogue, *code.code)) {
      for (const bulgekit::Section& section : definition->sections) {
        if (section.angle == *angle) replaced = true;
      }
    }
    return bulgekit::setSection(catalogue, *code.code, *angle, keypoints.keypoints);
  };
  spec.done = [&](const bulgekit::EditReport&, const bulgekit::EditResult& result) {
    if (result.status == bulgekit::EditStatus::kUnchanged) {
      std::cout << "the section is already as given; nothing changed\n";
    } else if (options.remove) {
      std::cout << fmt::format("removed the section at angle {} of bulge {} in {}\n", *angle,
                               *code.code, target->file.path.string());
    } else {
      std::cout << fmt::format("{} the section at angle {} of bulge {} ({} keypoints) in {}\n",
                               replaced ? "replaced" : "added", *angle, *code.code,
                               keypoints.keypoints.size(), target->file.path.string());
    }
    return kExitOk;
  };
  return runCatalogueEdit(*target, spec, options.yes);
}

void setupSection(CLI::App& app) {
  auto options = std::make_shared<SectionOptions>();
  CLI::App* command = app.add_subcommand("section", "Set, replace or remove a section of a bulge");
  command->footer(
      "--keypoints sets the section at --angle (replacing the one at that angle, or\n"
      "adding it in angle order); each keypoint is `p x y`, separated by `;`, p from 0\n"
      "(the joint) to 1 (the child joint), never decreasing. --remove drops the section,\n"
      "but never a bulge's last one. The edit is checked by the rules of the format.\n\n"
      "Examples:\n"
      "  bulge section 5 --angle 90 --keypoints \"0 0 0; 0.5 0.5 0.2; 1 1 0\"\n"
      "  bulge section 5 --angle 90 --remove --yes");
  command->add_option("CODE", options->code, "The bulge's code")->required();
  command->add_option("--angle", options->angle, "The section's angle, 0..360")->required();
  CLI::Option* keypoints = command->add_option("--keypoints", options->keypoints,
                                               "The keypoints: \"p x y; p x y; ...\"");
  command->add_flag("--remove", options->remove, "Remove the section at --angle");
  command->add_flag("--yes,-y", options->yes, "Change referenced bulges without asking");
  addProjectOptions(command, options->project);
  command->callback(
      [options, keypoints] { exitCode() = runSection(*options, keypoints->count() > 0); });
}

BULGE_COMMAND(113, setupSection);

}  // namespace
}  // namespace bulge
