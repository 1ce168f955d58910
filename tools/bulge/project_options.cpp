#include "project_options.h"

#include <fmt/format.h>

#include "command.h"

namespace bulge {

void addProjectOptions(CLI::App* command, ProjectOptions& options) {
  command->add_option("--project", options.project,
                      "Project folder (else $BULGE_PROJECT, else the nearest misc_data/ above)");
  command->add_option("--catalogue", options.catalogue,
                      "A bulge_types file to use instead of the project's");
}

std::optional<bulgekit::CatalogueLookup> lookUpCatalogue(
    const ProjectOptions& options, const std::optional<std::filesystem::path>& scene) {
  bulgekit::ProjectQuery query;
  if (!options.project.empty()) query.project_dir = options.project;
  query.scene = scene;
  std::optional<std::filesystem::path> override_path;
  if (!options.catalogue.empty()) override_path = options.catalogue;
  bulgekit::CatalogueLookup lookup = bulgekit::resolveCatalogue(override_path, query);
  if (!lookup.ok()) {
    printError(bulgekit::firstErrorMessage(lookup.diagnostics));
    return std::nullopt;
  }
  // The project found, and the one whose misc_data/ holds the catalogue, when another.
  if (lookup.project && !recoverProjectAt(lookup.project->root)) return std::nullopt;
  if (lookup.file->errlog) {
    const std::filesystem::path owner = lookup.file->path.parent_path().parent_path();
    if ((!lookup.project || owner != lookup.project->root) && !recoverProjectAt(owner)) {
      return std::nullopt;
    }
  }
  return lookup;
}

std::optional<std::string> catalogueToRead(const std::string& file, const ProjectOptions& options) {
  if (!file.empty()) {
    if (!options.project.empty() || !options.catalogue.empty()) {
      printError(fmt::format("give the catalogue as FILE or with {}, not both ('{}')",
                             options.project.empty() ? "--catalogue" : "--project", file));
      return std::nullopt;
    }
    return file;
  }
  std::optional<bulgekit::CatalogueLookup> lookup = lookUpCatalogue(options);
  if (!lookup) return std::nullopt;
  return lookup->file->path.string();
}

std::optional<LoadedCatalogue> readCatalogueToRead(const std::string& file,
                                                   const ProjectOptions& options) {
  const std::optional<std::string> path = catalogueToRead(file, options);
  if (!path) return std::nullopt;
  LoadedCatalogue loaded = loadCatalogueFile(*path);
  if (!loaded.ok) return std::nullopt;
  printDiagnostics(loaded.display_name, loaded.read.diagnostics);
  return loaded;
}

void addCatalogueFileArgument(CLI::App* command, std::string& file) {
  command->add_option("FILE", file,
                      "The bulge_types file, or - for stdin (default: the project's catalogue)");
}

bool reportRecovery(const bulgekit::RecoveryReport& recovery) {
  for (const std::string& note : recovery.notes) printError(note);
  if (!recovery.ok()) {
    printError("error: " + bulgekit::firstErrorMessage(recovery.diagnostics));
    return false;
  }
  return true;
}

bool recoverProjectAt(const std::filesystem::path& root) {
  return reportRecovery(bulgekit::recoverProject(bulgekit::Project{root}));
}

std::optional<ProjectCatalogue> loadProjectCatalogue(
    const ProjectOptions& options, const std::optional<std::filesystem::path>& scene) {
  std::optional<bulgekit::CatalogueLookup> lookup = lookUpCatalogue(options, scene);
  if (!lookup) return std::nullopt;
  bulgekit::LoadResult load = bulgekit::loadCatalogue(*lookup->file);
  if (!load.ok()) {
    printError(bulgekit::firstErrorMessage(load.diagnostics));
    return std::nullopt;
  }
  if (load.installed_default) {
    printError("installed the default catalogue at " + lookup->file->path.string());
  }
  printDiagnostics(lookup->file->path.string(), load.read.diagnostics);
  for (const bulgekit::Diagnostic& warning : load.diagnostics) printError(warning.message);
  return ProjectCatalogue{std::move(*lookup), std::move(load)};
}

}  // namespace bulge
