// Shared by the commands that change a catalogue (add, rename, recode,
// section, keypoint, rm, merge, copy) and by refs: finding the catalogue and
// the scenes that reference it, the confirmation rules of docs/editing.md ("Confirmations"), and
// one editing transaction with its messages. docs/editing.md describes the rules.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/editing.h"
#include "bulgekit/journal.h"
#include "bulgekit/merge.h"
#include "bulgekit/project.h"
#include "bulgekit/references.h"
#include "project_options.h"

namespace bulge {

// The catalogue a command edits and the scenes that depend on it.
struct EditTarget {
  bulgekit::CatalogueFile file;
  // The wire/ folder whose scenes reference the catalogue's codes: the
  // project's, or, for --catalogue PROJECT/misc_data/bulge_types, that
  // project's. nullopt when the catalogue belongs to no project.
  std::optional<std::filesystem::path> wire;
  std::optional<std::filesystem::path> root;  // the project folder, for short scene paths
};

// Resolves --project / --catalogue; prints the error and returns nullopt when
// no catalogue can be named.
std::optional<EditTarget> lookUpEditTarget(const ProjectOptions& options);

// A scene path as the user reads it: relative to the project root when inside it.
std::string displayScene(const EditTarget& target, const std::filesystem::path& scene);

// A CODE argument: a decimal integer 0..2147483647. On failure the error has
// been printed (naming `what`) and `exit_code` says how to exit: kExitUsage
// for what is not an integer, kExitFaulty for an integer out of range (the
// rule of checkCode()).
struct CodeArgument {
  std::optional<std::int32_t> code;
  int exit_code = 0;
};
CodeArgument parseCode(const std::string& text, std::string_view what);
// Any decimal 64-bit integer (the range is then the edit's rule to name);
// prints a usage error naming `what` and returns nullopt otherwise.
std::optional<std::int64_t> parseInteger(const std::string& text, std::string_view what);

// Every reference in the target's scenes (empty without a wire/ folder).
// Scenes that cannot be read are reported on stderr as warnings.
bulgekit::ReferenceScan scanTargetReferences(const EditTarget& target);

// The catalogue as it is on disk now, read without side effects (no errlog,
// no cleaning, no default installed): for previews and --dry-run. A missing
// catalogue that would be installed reads as the default one. nullopt (the
// error printed) when it cannot be read.
std::optional<bulgekit::ReadResult> peekCatalogue(const EditTarget& target);

// The confirmation rule (docs/editing.md, "Confirmations") for a change to definitions that scenes
// reference: lists the scenes and joints, then goes ahead with --yes; on a
// terminal (stdin and stderr both) asks y/N, default no; without a terminal
// refuses, saying to pass --yes. `change` says what will happen ("remove bulge
// 5 \"Generic\""). Returns true when the change may go ahead; when it may
// not, the reason has been printed.
bool confirmChange(const EditTarget& target,
                   const std::vector<bulgekit::SceneReference>& references, std::string_view change,
                   bool yes);

// One edit of the catalogue, as every editing command runs it:
//  1. the references to `touched_codes` are looked up in wire/;
//  2. when there are any, the edit is first tried on the catalogue as it is
//     (an invalid edit is refused before anyone is asked), then confirmed
//     with confirmChange();
//  3. the edit runs in one editCatalogue() transaction, refusing when a
//     confirmed definition changed on disk meanwhile;
//  4. diagnostics, removed temporary files and preserved skipped
//     definitions are reported, then `done` is called on success (saved or
//     unchanged) to print what was done; its return value is the exit code.
// Exit codes: kExitFaulty for a refused or invalid edit or a declined
// confirmation, kExitUsage for a system error, else `done`'s.
// An edit that changes scenes too (recode) sets `plan_scenes`: when the
// target has a wire/ folder, step 3 is then one journalled
// bulgekit::editProject() transaction (docs/projects.md, "Edits that change
// several files") that also writes the planned scenes, and `done_scenes` is
// called instead of `done`, once every scene was saved.
struct EditSpec {
  std::vector<std::int32_t> touched_codes;
  std::string change;  // for the confirmation
  std::function<bulgekit::EditReport(bulgekit::Catalogue&)> apply;
  std::function<int(const bulgekit::EditReport&, const bulgekit::EditResult&)> done;
  std::string description;  // the edit as the journal names it ("recode 5 -> 105")
  std::function<bulgekit::ScenePlan(const bulgekit::Catalogue& edited)> plan_scenes;
  std::function<int(const bulgekit::EditReport&, const bulgekit::ProjectEditResult&)> done_scenes;
};
int runCatalogueEdit(const EditTarget& target, const EditSpec& spec, bool yes);

// An edit of the one definition a CODE argument names (rename, rm): CODE parsed by
// parseCode(), the catalogue looked up by lookUpEditTarget(), then `describe` fills in
// the spec (touched_codes is already that code) and runCatalogueEdit() runs it. What
// `describe` stores in the spec may keep `target`, not `code`, by reference. Returns the
// exit code; when CODE or the catalogue fails, the error has been printed.
using DescribeDefinitionEdit =
    std::function<void(std::int32_t code, const EditTarget& target, EditSpec& spec)>;
int runDefinitionEdit(const std::string& code, const ProjectOptions& project, bool yes,
                      const DescribeDefinitionEdit& describe);

// The name of the definition `code` in `catalogue`; empty when there is none.
std::string definitionName(const bulgekit::Catalogue& catalogue, std::int32_t code);

// Prints what the load inside an edit saw (diagnostics, default installed,
// leftover temporary files removed, errlog trouble) on stderr.
void reportLoad(const bulgekit::CatalogueFile& file, const bulgekit::LoadResult& load);

// Prints the note that skipped definitions were kept verbatim, when there were any.
void reportPreserved(const bulgekit::CatalogueFile& file, std::size_t preserved);

// `definition name (code N)` for messages.
std::string describe(const bulgekit::Definition& definition);

// The merge and copy commands' shared tail: merges `incoming` (or the chosen
// `codes` of it) into the target catalogue in one transaction, copying the
// scenes of `scenes_from` along with the remap applied, and prints the entries,
// the remap table and the scenes (as JSON with `json`). Nothing is written
// with `dry_run`, or when a scene cannot be copied.
struct MergeSpec {
  std::string source_name;  // how the incoming catalogue is named in the output
  bulgekit::Catalogue incoming;
  std::optional<std::vector<std::int32_t>> codes;  // copy: only these
  std::optional<std::filesystem::path> scenes_from;
  bool dry_run = false;
  bool json = false;
};
int runMerge(const EditTarget& target, const MergeSpec& spec);

}  // namespace bulge
