// Shared by every subcommand that works on a project's catalogue: the
// --project and --catalogue options and the load that follows them.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "bulgekit/journal.h"
#include "bulgekit/project.h"
#include "command.h"

namespace bulge {

struct ProjectOptions {
  std::string project;    // --project DIR
  std::string catalogue;  // --catalogue FILE
};

// Adds --project DIR and --catalogue FILE to `command`.
void addProjectOptions(CLI::App* command, ProjectOptions& options);

// Which catalogue the options (and, when given, the scene being worked on) name.
// Prints the error and returns nullopt when none can be found. Every command
// that opens a project comes through here: an edit of several files that was
// interrupted (docs/projects.md) is finished or undone first
// (bulgekit::recoverProject), and what was done is printed; when it can be
// neither, the error is printed and nullopt returned.
std::optional<bulgekit::CatalogueLookup> lookUpCatalogue(
    const ProjectOptions& options, const std::optional<std::filesystem::path>& scene = {});

// The catalogue file a reading command (check, list, show, fmt) works on:
// FILE when given, else the catalogue of the project, found by the rules of
// every other command (--project, --catalogue, BULGE_PROJECT, the nearest
// misc_data/). FILE together with --project or --catalogue is a usage error.
// Prints the error and returns nullopt when no catalogue can be named.
std::optional<std::string> catalogueToRead(const std::string& file, const ProjectOptions& options);

// The catalogue of catalogueToRead() read and parsed (loadCatalogueFile()), its
// diagnostics printed on stderr. nullopt, with the error printed, when it cannot be
// named or read: the command then exits kExitUsage.
std::optional<LoadedCatalogue> readCatalogueToRead(const std::string& file,
                                                   const ProjectOptions& options);

// Adds the optional FILE argument of a reading command (check, list, show, fmt).
void addCatalogueFileArgument(CLI::App* command, std::string& file);

// Prints what recoverProject() did, one line each, on stderr. False when it failed.
bool reportRecovery(const bulgekit::RecoveryReport& recovery);

// recoverProject() for the project `root` names, reported; false when it failed.
bool recoverProjectAt(const std::filesystem::path& root);

struct ProjectCatalogue {
  bulgekit::CatalogueLookup lookup;
  bulgekit::LoadResult load;
};

// Looks the catalogue up and loads it (installing the default, writing the
// errlog), printing its diagnostics on stderr. nullopt, with the error
// printed, when it cannot be read.
std::optional<ProjectCatalogue> loadProjectCatalogue(
    const ProjectOptions& options, const std::optional<std::filesystem::path>& scene = {});

}  // namespace bulge
