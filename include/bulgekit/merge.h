// bulgekit/merge.h: bringing definitions from one catalogue into another.
//
// The seed's point is that a catalogue is reused from project to project. A
// joint stores only a code, so when definitions move between catalogues whose
// codes clash, the incoming ones get new codes and the scenes that come along
// must be rewritten to match. This header does both: the catalogue side is
// pure (no files), the scene side copies scenes into a project's wire/ folder
// and rewrites their codes through bulgekit/scene.h. The rules are written
// for riggers in docs/editing.md ("Merge and copy").
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/scene.h"

namespace bulgekit {

// One entry of a remap table: scenes that came with the incoming catalogue
// and reference code `from` must reference `to` in the target.
struct CodeRemap {
  std::int32_t from = 0;
  std::int32_t to = 0;
  std::string name;  // the definition's name, for the table a person reads
  bool operator==(const CodeRemap&) const = default;
};

// What became of one incoming definition.
enum class MergeAction {
  kAdded,    // added under its own code
  kRecoded,  // added under a new code: its own is taken in the target
  kKept,     // the target already holds the same name and shape under the same code
  kMatched,  // the target holds the same name and shape under another code; scenes are remapped to
             // it
};

struct MergeEntry {
  MergeAction action = MergeAction::kAdded;
  std::string name;
  std::int32_t incoming_code = 0;
  std::int32_t code = 0;  // its code in the merged catalogue
  // kRecoded: the name of the target's definition that holds incoming_code.
  std::string clash_with;
  bool operator==(const MergeEntry&) const = default;
};

struct MergeResult {
  // The error when nothing was merged (e.g. a chosen code is missing).
  std::vector<Diagnostic> diagnostics;
  Catalogue catalogue;              // the target with the incoming definitions appended
  std::vector<MergeEntry> entries;  // one per incoming definition considered, in its order
  std::vector<CodeRemap> remap;     // every incoming code that changed, by incoming order
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
  // True when the merged catalogue differs from the target.
  [[nodiscard]] bool changed() const;
};

// Merges every definition of `incoming` into `target`, in incoming order:
//  - a definition with the same name and the same sections as one already in
//    the target (or merged before it) is kept once: under the same code it is
//    kKept; else kMatched, and its code is remapped to the one it matches
//    (a match under its own code is preferred);
//  - otherwise it is appended (after everything, skipped texts included)
//    under its own code when that is free (kAdded), or else under a new code
//    (kRecoded), remapped: the smallest code greater than every code of the
//    target and of `incoming`, so that a new code never takes a code that
//    scenes of either side may use.
// The target's definitions and skipped texts are left exactly where they
// were; incoming skipped texts are not merged (they are not definitions).
// Merging a catalogue into itself changes nothing and remaps nothing.
[[nodiscard]] MergeResult mergeCatalogues(const Catalogue& target, const Catalogue& incoming);

// The same for the definitions of `source` with the given codes only, in the
// order given (each code once). Refuses, merging nothing, when a code is not
// in `source`.
[[nodiscard]] MergeResult copyDefinitions(const Catalogue& target, const Catalogue& source,
                                          std::span<const std::int32_t> codes);

// The remap table as a person reads it, one line per entry: `FROM -> TO  "NAME"`.
[[nodiscard]] std::string formatRemap(std::span<const CodeRemap> remap);

// The code a joint with `code` must hold after `remap`: the remapped code,
// or `code` itself when the table does not name it. Entries apply at once,
// never one after another (2 -> 7 and 7 -> 9 send 2 to 7, not to 9).
[[nodiscard]] std::int32_t remapCode(std::span<const CodeRemap> remap, std::int32_t code);

// One joint whose code a remap changed.
struct RemappedJoint {
  std::filesystem::path scene;  // the scene as written (in the target's wire/)
  std::string joint;
  std::int32_t from = 0;
  std::int32_t to = 0;
  bool operator==(const RemappedJoint&) const = default;
};

struct SceneCopyPlan {
  struct Item {
    std::filesystem::path from;  // the scene read
    std::filesystem::path to;    // where it is written
  };
  std::vector<Item> scenes;  // the *.gltf and *.glb files directly in the source folder
  // Scenes left out because the target folder already holds the same bytes
  // and the remap changes nothing in them (merging a project into a copy of itself).
  std::vector<std::filesystem::path> identical;
  std::vector<RemappedJoint> joints;    // what the remap changes in them
  std::vector<Diagnostic> diagnostics;  // errors: unreadable scenes, targets that already exist
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Plans copying the scenes of `from_dir` (each *.gltf and *.glb directly in
// it) into `to_dir` with `remap` applied, without writing anything. A scene
// that cannot be read, or whose name already exists in `to_dir` (never
// overwritten: it is not ours), is an error, unless the existing file holds
// the same bytes and the remap changes nothing in it (then it is `identical`).
// Problems in a readable scene's joint attributes are warnings: the scene is
// copied as it is.
[[nodiscard]] SceneCopyPlan planSceneCopy(const std::filesystem::path& from_dir,
                                          const std::filesystem::path& to_dir,
                                          std::span<const CodeRemap> remap);

// planSceneCopy with the documents themselves: each scene to write, read and
// with the remap applied to its joints, for an edit that writes them itself
// (bulgekit/journal.h). `plan` is what planSceneCopy returns.
struct RemappedScene {
  SceneCopyPlan::Item item;
  SceneDocument document;
  std::vector<RemappedJoint> joints;
};
struct SceneCopyDocuments {
  SceneCopyPlan plan;
  std::vector<RemappedScene> scenes;  // empty when the plan has an error
};
[[nodiscard]] SceneCopyDocuments remapSceneCopy(const std::filesystem::path& from_dir,
                                                const std::filesystem::path& to_dir,
                                                std::span<const CodeRemap> remap);

struct SceneCopyResult {
  std::vector<std::filesystem::path> written;  // scenes written into the target folder
  std::vector<RemappedJoint> joints;           // joints whose code was rewritten
  std::vector<Diagnostic> diagnostics;         // errors; scenes not written
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Carries out planSceneCopy: writes each scene into `to_dir` (created when
// missing) with every joint whose code `remap` names rewritten (its other
// attributes kept), each saved atomically by saveScene. When the plan has an
// error nothing is written. Scenes are re-encoded by saveScene (a .gltf's
// external buffers become embedded, since they do not travel along).
[[nodiscard]] SceneCopyResult copyScenes(const std::filesystem::path& from_dir,
                                         const std::filesystem::path& to_dir,
                                         std::span<const CodeRemap> remap);

}  // namespace bulgekit
