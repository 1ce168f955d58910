// bulge rebake [PROJECT...] [--dry-run] [--json] [--plan FILE [--task N]]: bakes again every
// scene whose bake is stale (docs/rebake.md, docs/farm.md).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bulgekit/file_io.h"
#include "bulgekit/project.h"
#include "bulgekit/rebake.h"
#include "command.h"
#include "progress.h"

namespace bulge {
namespace {

using Json = nlohmann::ordered_json;

struct RebakeOptions {
  std::vector<std::string> projects;
  bool dry_run = false;
  bool json = false;
  std::string output_pattern{bulgekit::kDefaultOutputPattern};
  double tolerance = 0.001;
  double fps = 0;
  bool quantize = false;
  unsigned jobs = 0;
  std::string plan;
  std::size_t task = 0;  // 1-based; 0 = none
};

// A path as the user would type it from here: relative when below the current folder.
std::string shown(const std::filesystem::path& path) {
  std::error_code ec;
  const std::filesystem::path relative = path.lexically_relative(std::filesystem::current_path(ec));
  if (!ec && !relative.empty() && *relative.begin() != "..") return relative.string();
  return path.string();
}

Json reasonsJson(const std::vector<bulgekit::StaleReason>& reasons) {
  Json out = Json::array();
  for (const bulgekit::StaleReason& reason : reasons) {
    Json entry = {{"cause", bulgekit::staleCauseName(reason.cause)}, {"message", reason.message}};
    if (reason.code) entry["code"] = *reason.code;
    out.push_back(entry);
  }
  return out;
}

Json targetJson(const bulgekit::BakeTarget& target, std::string_view status) {
  return {{"project", target.project.string()},     {"scene", target.scene.string()},
          {"output", target.output.string()},       {"stale", target.stale()},
          {"reasons", reasonsJson(target.reasons)}, {"status", status}};
}

Json errorsJson(const std::vector<bulgekit::Diagnostic>& diagnostics) {
  Json out = Json::array();
  for (const bulgekit::Diagnostic& d : diagnostics) {
    if (d.severity == bulgekit::Severity::kError) out.push_back(d.message);
  }
  return out;
}

void printReasons(const bulgekit::BakeTarget& target) {
  std::cout << fmt::format("{} -> {}\n", shown(target.scene), shown(target.output));
  for (const bulgekit::StaleReason& reason : target.reasons) {
    std::cout << "  " << reason.message << '\n';
  }
}

void printBakeErrors(const bulgekit::TargetBake& bake) {
  for (const bulgekit::Diagnostic& d : bake.diagnostics) {
    if (d.severity == bulgekit::Severity::kError) printError(d.message);
  }
}

int runTask(const RebakeOptions& options) {
  const bulgekit::FileRead plan = bulgekit::readFile(options.plan);
  if (!plan.ok()) {
    printError(bulgekit::firstError(plan.diagnostics)->message);
    return kExitUsage;
  }
  const bulgekit::PlanTaskRead read =
      bulgekit::readPlanTask(plan.contents, options.plan, options.task);
  if (!read.task) {
    printError(bulgekit::firstError(read.diagnostics)->message);
    return kExitUsage;
  }
  const bulgekit::TargetBake bake = bulgekit::runPlanTask(*read.task);
  printBakeErrors(bake);
  const std::string_view status = !bake.ok ? "failed" : bake.skipped ? "fresh" : "baked";
  if (options.json) {
    Json json = targetJson(bake.target, status);
    json["errors"] = errorsJson(bake.diagnostics);
    std::cout << json.dump(2) << '\n';
  } else if (bake.ok) {
    std::cout << fmt::format("task {} of {}: {} {} -> {}\n", options.task, read.task_count,
                             bake.skipped ? "already fresh:" : "baked", shown(bake.target.scene),
                             shown(bake.target.output));
  }
  return bake.ok ? kExitOk : kExitFaulty;
}

int runRebake(const RebakeOptions& options) {
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance)) {
    printError("--tolerance must be greater than 0 (a fraction of each bulge's factor)");
    return kExitUsage;
  }
  if (!(options.fps >= 0) || !std::isfinite(options.fps)) {
    printError("--fps must not be negative");
    return kExitUsage;
  }
  if (options.task != 0) {
    if (options.plan.empty()) {
      printError("--task N runs task N of a plan: give the plan with --plan FILE");
      return kExitUsage;
    }
    if (!options.projects.empty() || options.dry_run) {
      printError("--task N takes everything from the plan: no PROJECT and no --dry-run");
      return kExitUsage;
    }
    return runTask(options);
  }

  bulgekit::RebakeSettings settings;
  settings.output_pattern = options.output_pattern;
  settings.tolerance = options.tolerance;
  settings.fps = options.fps;
  settings.quantize = options.quantize;
  settings.jobs = options.jobs;

  std::vector<std::filesystem::path> projects;
  for (const std::string& project : options.projects) projects.emplace_back(project);
  if (projects.empty()) {
    const bulgekit::ProjectLookup lookup = bulgekit::findProject();
    if (!lookup.project) {
      printError(bulgekit::firstErrorMessage(lookup.diagnostics));
      return kExitUsage;
    }
    projects.push_back(lookup.project->root);
  }
  const bulgekit::StaleScan scan = bulgekit::findBakes(projects, settings);
  for (const bulgekit::Diagnostic& d : scan.diagnostics) printError(d.message);
  const std::size_t stale = scan.staleCount();

  if (!options.plan.empty()) {
    const std::string text = bulgekit::writePlan(scan.targets, settings);
    if (const bulgekit::Status written = bulgekit::writeFileAtomically(options.plan, text);
        !written.ok()) {
      printError(written.message());
      return kExitUsage;
    }
    if (options.json) {
      Json json = {{"plan", options.plan}, {"tasks", stale}, {"scenes", Json::array()}};
      for (const bulgekit::BakeTarget& t : scan.targets) {
        if (t.stale()) json["scenes"].push_back(targetJson(t, "stale"));
      }
      json["errors"] = errorsJson(scan.diagnostics);
      std::cout << json.dump(2) << '\n';
    } else {
      for (const bulgekit::BakeTarget& t : scan.targets) {
        if (t.stale()) printReasons(t);
      }
      std::cout << fmt::format(
          "wrote {}: {} task{} (run each with bulge rebake --plan {} --task N, N from 1)\n",
          options.plan, stale, stale == 1 ? "" : "s", options.plan);
    }
    return scan.ok() ? kExitOk : kExitUsage;
  }

  if (options.dry_run) {
    if (options.json) {
      Json json = {{"scenes", Json::array()}};
      for (const bulgekit::BakeTarget& t : scan.targets) {
        json["scenes"].push_back(targetJson(t, t.stale() ? "stale" : "fresh"));
      }
      json["stale"] = stale;
      json["fresh"] = scan.targets.size() - stale;
      json["errors"] = errorsJson(scan.diagnostics);
      std::cout << json.dump(2) << '\n';
    } else {
      for (const bulgekit::BakeTarget& t : scan.targets) {
        if (t.stale()) printReasons(t);
      }
      std::cout << fmt::format("{} of {} bake{} stale; nothing was baked (--dry-run)\n", stale,
                               scan.targets.size(), scan.targets.size() == 1 ? " is" : "s are");
    }
    return scan.ok() ? kExitOk : kExitUsage;
  }

  const bool terminal = ::isatty(2) != 0;
  ProgressBar progress("rebake");
  const auto on_done = [&](std::size_t done, std::size_t total, const bulgekit::TargetBake& bake) {
    progress.finish();
    printBakeErrors(bake);
    if (!options.json) {
      std::cout << fmt::format("[{}/{}] {} {} -> {}\n", done, total, bake.ok ? "baked" : "FAILED",
                               shown(bake.target.scene), shown(bake.target.output));
      std::cout.flush();
    }
    if (terminal) progress.update(static_cast<double>(done) / static_cast<double>(total));
  };
  const bulgekit::RebakeResult result = bulgekit::rebake(scan.targets, settings, on_done);
  progress.finish();
  for (const bulgekit::Diagnostic& d : result.diagnostics) printError(d.message);
  std::size_t failed = 0;
  for (const bulgekit::TargetBake& bake : result.bakes) failed += bake.ok ? 0 : 1;
  if (options.json) {
    Json json = {{"scenes", Json::array()}};
    std::size_t b = 0;
    for (const bulgekit::BakeTarget& t : scan.targets) {
      if (!t.stale()) {
        json["scenes"].push_back(targetJson(t, "fresh"));
        continue;
      }
      if (b < result.bakes.size() && result.bakes[b].target.scene == t.scene) {
        Json entry = targetJson(t, result.bakes[b].ok ? "baked" : "failed");
        entry["errors"] = errorsJson(result.bakes[b].diagnostics);
        json["scenes"].push_back(entry);
        ++b;
      } else {
        json["scenes"].push_back(targetJson(t, "failed"));  // its catalogue could not be loaded
      }
    }
    json["stale"] = stale;
    json["fresh"] = scan.targets.size() - stale;
    json["baked"] = result.bakes.size() - failed;
    json["failed"] = failed;
    std::vector<bulgekit::Diagnostic> errors = scan.diagnostics;
    errors.insert(errors.end(), result.diagnostics.begin(), result.diagnostics.end());
    json["errors"] = errorsJson(errors);
    std::cout << json.dump(2) << '\n';
  } else if (stale == 0) {
    std::cout << fmt::format("nothing to rebake: {} bake{} fresh\n", scan.targets.size(),
                             scan.targets.size() == 1 ? " is" : "s are");
  } else {
    std::cout << fmt::format("rebaked {} of {} stale bake{}{}\n", result.bakes.size() - failed,
                             stale, stale == 1 ? "" : "s",
                             failed ? fmt::format(", {} failed", failed) : "");
  }
  if (!scan.ok() || bulgekit::hasErrors(result.diagnostics)) return kExitUsage;
  return failed == 0 ? kExitOk : kExitFaulty;
}

void setupRebake(CLI::App& app) {
  auto options = std::make_shared<RebakeOptions>();
  CLI::App* command =
      app.add_subcommand("rebake", "Bake again every scene whose bake is stale, on every core");
  command->footer(
      "Each scene of PROJECT/wire/ (the project found from here when none is given) has\n"
      "its bake at the output pattern. A bake records what it was made from in its\n"
      "asset.extras.bulgekit; it is stale when the scene, a definition it uses, the\n"
      "options or bulgekit's version changed, or when the output is missing or has no\n"
      "record (docs/rebake.md). Each output is replaced atomically: a killed rebake\n"
      "leaves it old or new, and the next run goes on with what is still stale.\n"
      "--plan FILE writes the stale bakes as one task per line; --plan FILE --task N\n"
      "runs task N, for a farm's job array (docs/farm.md). Exit 1 when a bake failed.\n\n"
      "Examples:\n  bulge rebake --dry-run\n  bulge rebake hero villain --quantize\n"
      "  bulge rebake --plan rebake.plan && sbatch --array=1-N job.sh");
  command->add_option("PROJECT", options->projects, "Project folders (default: this project)");
  command->add_flag("-n,--dry-run", options->dry_run, "List what would be baked and why");
  command->add_flag("--json", options->json, "Print JSON (docs/rebake.md gives its shape)");
  command->add_option("--output-pattern", options->output_pattern,
                      "Where each bake goes; {project} and {name} (default '" +
                          std::string(bulgekit::kDefaultOutputPattern) + "')");
  auto* fps = command->add_option("--fps", options->fps, "As bulge bake --fps");
  command->add_option("--tolerance", options->tolerance, "As bulge bake --tolerance (0.001)")
      ->excludes(fps);
  command->add_flag("--quantize", options->quantize, "As bulge bake --quantize");
  command->add_option("-j,--jobs", options->jobs, "Bakes at once (default: one per core)");
  command->add_option("--plan", options->plan,
                      "Write the stale bakes to FILE, one task per line (with --task: read it)");
  command->add_option("--task", options->task, "Run task N (from 1) of the --plan FILE")
      ->check(CLI::PositiveNumber);
  command->callback([options] { exitCode() = runRebake(*options); });
}

BULGE_COMMAND(235, setupRebake);

}  // namespace
}  // namespace bulge
