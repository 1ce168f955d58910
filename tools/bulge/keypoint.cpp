// bulge keypoint CODE --angle A (--set I "p x y" | --add "p x y" | --remove I): one keypoint.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct KeypointOptions {
  ProjectOptions project;
  std::string code;
  std::string angle;
  std::vector<std::string> set;  // I, "p x y"
  std::string add;
  std::string at;  // --at I for --add
  std::string remove;
  bool yes = false;
};

std::optional<std::size_t> parseIndex(const std::string& text, std::string_view what) {
  const std::optional<std::int64_t> value = parseInteger(text, what);
  if (!value) return std::nullopt;
  if (*value < 0) {
    printError(fmt::format("{} {}: keypoints are numbered from 0", what, *value));
    return std::nullopt;
  }
  return static_cast<std::size_t>(*value);
}

int runKeypoint(const KeypointOptions& options) {
  const int chosen = (options.set.empty() ? 0 : 1) + (options.add.empty() ? 0 : 1) +
                     (options.remove.empty() ? 0 : 1);
  if (chosen != 1) {
    printError("keypoint: give exactly one of --set I \"p x y\", --add \"p x y\" and --remove I");
    return kExitUsage;
  }
  if (!options.at.empty() && options.add.empty()) {
    printError("keypoint: --at goes with --add");
    return kExitUsage;
  }
  const CodeArgument code = parseCode(options.code, "CODE");
  if (!code.code) return code.exit_code;
  const std::optional<std::int64_t> angle = parseInteger(options.angle, "--angle");
  if (!angle) return kExitUsage;
  std::optional<std::size_t> index;
  std::optional<bulgekit::Keypoint> keypoint;
  const std::string* keypoint_text = nullptr;
  if (!options.set.empty()) {
    index = parseIndex(options.set[0], "--set");
    if (!index) return kExitUsage;
    keypoint_text = &options.set[1];
  } else if (!options.add.empty()) {
    keypoint_text = &options.add;
    if (!options.at.empty()) {
      index = parseIndex(options.at, "--at");
      if (!index) return kExitUsage;
    }
  } else {
    index = parseIndex(options.remove, "--remove");
    if (!index) return kExitUsage;
  }
  if (keypoint_text) {
    const bulgekit::KeypointParse parse = bulgekit::parseKeypoint(*keypoint_text);
    if (!parse.ok()) {
      printError(fmt::format("refused: {}; nothing was changed",
                             bulgekit::firstError(parse.diagnostics)->message));
      return kExitFaulty;
    }
    keypoint = parse.keypoints.front();
  }
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;

  EditSpec spec;
  spec.touched_codes = {*code.code};
  std::string what;
  if (!options.set.empty()) {
    what = fmt::format("setting keypoint {}", *index);
  } else if (!options.add.empty()) {
    what =
        index ? fmt::format("adding a keypoint at {}", *index) : std::string("adding a keypoint");
  } else {
    what = fmt::format("removing keypoint {}", *index);
  }
  spec.change = fmt::format("{} of the section at angle {} of bulge {}", what, *angle, *code.code);
  spec.apply = [&](bulgekit::Catalogue& catalogue) {
    if (!options.set.empty()) {
      return bulgekit::setKeypoint(catalogue, *code.code, *angle, *index, *keypoint);
    }
    if (!options.add.empty()) {
      return bulgekit::addKeypoint(catalogue, *code.code, *angle, *keypoint, index);
    }
    return bulgekit::removeKeypoint(catalogue, *code.code, *angle, *index);
  };
  spec.done = [&](const bulgekit::EditReport&, const bulgekit::EditResult& result) {
    if (result.status == bulgekit::EditStatus::kUnchanged) {
      std::cout << "the keypoint is already as given; nothing changed\n";
      return kExitOk;
    }
    std::string keypoints;
    if (const bulgekit::Definition* definition =
            bulgekit::findDefinition(result.catalogue, *code.code)) {
      for (const bulgekit::Section& section : definition->sections) {
        if (section.angle != *angle) continue;
        for (const bulgekit::Keypoint& k : section.keypoints) {
          // Shortest form: this line is for reading, not the file's canonical spelling.
          keypoints += fmt::format("{}{} {} {}", keypoints.empty() ? "" : "; ", k.p, k.x, k.y);
        }
      }
    }
    std::cout << fmt::format("done {}; the section is now: {}\n", spec.change, keypoints);
    return kExitOk;
  };
  return runCatalogueEdit(*target, spec, options.yes);
}

void setupKeypoint(CLI::App& app) {
  auto options = std::make_shared<KeypointOptions>();
  CLI::App* command =
      app.add_subcommand("keypoint", "Set, add or remove one keypoint of a section");
  command->footer(
      "Keypoints are numbered from 0 (the one nearest the joint), as `bulge show` lists\n"
      "them. --add inserts the keypoint where its p belongs, or at --at I. A section\n"
      "keeps at least two keypoints, and p never decreases along it.\n\n"
      "Examples:\n"
      "  bulge keypoint 5 --angle 0 --set 1 \"0.5 0.5 0.3\"\n"
      "  bulge keypoint 5 --angle 0 --add \"0.75 0.75 0.1\"\n"
      "  bulge keypoint 5 --angle 0 --remove 1 --yes");
  command->add_option("CODE", options->code, "The bulge's code")->required();
  command->add_option("--angle", options->angle, "The section's angle")->required();
  command->add_option("--set", options->set, "Replace keypoint I with \"p x y\"")
      ->expected(2)
      ->type_name("I \"p x y\"");
  command->add_option("--add", options->add, "Insert the keypoint \"p x y\"");
  command->add_option("--at", options->at, "With --add: insert at index I");
  command->add_option("--remove", options->remove, "Remove keypoint I");
  command->add_flag("--yes,-y", options->yes, "Change referenced bulges without asking");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runKeypoint(*options); });
}

BULGE_COMMAND(114, setupKeypoint);

}  // namespace
}  // namespace bulge
