// bulgekit/rebake.h: what a bake was made from, and the rebake of every stale bake.
//
// A joint stores only a bulge code, so an edit of one definition reaches every
// scene that uses it, and every baked output of those scenes is then stale.
// Each bake records its provenance in the output's `asset.extras.bulgekit`
// (docs/rebake.md gives the record field by field): the scene's content hash
// (SHA-256 of the scene file and of every external buffer and image it names),
// the code and the SHA-256 of the canonical text of each definition it used,
// the tool's version and the bake options. A bake is stale when any of these
// differs from now, when the output is missing, or when it has no readable
// record. rebake() bakes the stale ones again on a pool of threads; a plan file
// (one task per line) lets a farm scheduler run them as a job array
// (docs/farm.md).
//
// Nothing here throws; every failure is a Diagnostic naming the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/character.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/scene.h"

namespace bulgekit {

// The version of the provenance record's layout (docs/rebake.md); a record of
// another version is unreadable, so its bake is stale.
inline constexpr int kProvenanceVersion = 1;
// The version of bulgekit that a bake records (`bulge --version` says the same).
inline constexpr std::string_view kToolVersion = "0.1.0";
// The default place of a scene's bake (docs/rebake.md, "Where outputs go").
inline constexpr std::string_view kDefaultOutputPattern = "{project}/out/{name}_bulged.glb";

// SHA-256 of `bytes`, as 64 lowercase hexadecimal digits (what sha256sum prints).
[[nodiscard]] std::string sha256Hex(std::string_view bytes);

// The SHA-256 of a definition's canonical text (writeDefinition of
// bulgekit/format.h): the same for any spelling of the same values, so an edit
// of whitespace or of the way a number is written leaves bakes fresh, while a
// change of its name, code, angles or keypoints makes them stale.
[[nodiscard]] std::string definitionHash(const Definition& definition);

// One external file a scene names (a buffer or an image, by its uri).
struct ResourceHash {
  std::string uri;     // as the scene names it
  std::string sha256;  // of its bytes
  bool operator==(const ResourceHash&) const = default;
};

// The content of a scene as a bake read it.
struct SceneContent {
  std::string sha256;                   // of the scene file's bytes
  std::vector<ResourceHash> resources;  // external buffers, then external images, in file order
  bool operator==(const SceneContent&) const = default;
};

struct DefinitionHash {
  std::int32_t code = 0;
  std::string name;    // for people; the hash covers it
  std::string sha256;  // definitionHash()
  bool operator==(const DefinitionHash&) const = default;
};

// The record in a bake's asset.extras.bulgekit.
struct BakeProvenance {
  int version = kProvenanceVersion;
  std::string tool_version{kToolVersion};
  std::string scene;  // the scene's file name, for people; not compared
  SceneContent content;
  std::vector<DefinitionHash> definitions;  // each code the scene's joints use, ascending
  double tolerance = 0.001;
  double fps = 0;
  bool quantize = false;
  bool operator==(const BakeProvenance&) const = default;
};

// A scene read for a bake, with the hashes of exactly the bytes that were read:
// the scene file, and each external buffer as the reader loaded it. Images are
// never read by the scene reader (nothing looks at pixels), so each external
// image is read here once, by the same rules (docs/scenes.md, "Files a scene
// names"). `content` is set when `load.document` is.
struct SceneForBake {
  SceneLoadResult load;
  std::optional<SceneContent> content;
};
// Reads `path` as loadScene() does (same checks, same diagnostics).
[[nodiscard]] SceneForBake loadSceneForBake(const std::filesystem::path& path);

// The provenance of a bake of `document` (read as `content`) with `catalogue`
// and `options`: each code of bulgeReferences(document) found in the catalogue.
[[nodiscard]] BakeProvenance makeProvenance(const SceneDocument& document,
                                            const SceneContent& content, const Catalogue& catalogue,
                                            const BakeOptions& options);

// Writes `provenance` into the document's asset.extras.bulgekit, keeping every
// other key of asset.extras. An error when asset.extras is there but is not an
// object (it would be lost).
Status stampProvenance(SceneDocument& document, const BakeProvenance& provenance);

// The record of the bake at `output`, read without decoding its meshes (a .glb's
// JSON chunk, or a .gltf's JSON).
struct ProvenanceRead {
  std::optional<BakeProvenance> provenance;
  bool missing = false;  // no file at `output`
  // Why there is no record (unreadable file, no record, bad field): an error
  // whenever `provenance` is empty.
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};
[[nodiscard]] ProvenanceRead readProvenance(const std::filesystem::path& output);

// The record as JSON text / read back from JSON text (docs/rebake.md); the
// error names the field at fault.
[[nodiscard]] std::string provenanceJson(const BakeProvenance& provenance);
[[nodiscard]] ProvenanceRead parseProvenanceJson(std::string_view json);

// ---------------------------------------------------------------------------
// Stale bakes

// How the scenes of a project are baked.
struct RebakeSettings {
  // Where each scene's bake goes: {project} is the project's root, {name} the
  // scene's file name without its extension; a relative result is taken from
  // the project's root. Other text in braces is an error.
  std::string output_pattern{kDefaultOutputPattern};
  double tolerance = 0.001;  // as BakeOptions
  double fps = 0;
  bool quantize = false;
  // Bakes run at once by rebake(); 0: one per core. Each bake is one thread.
  unsigned jobs = 0;
};

// Why a bake is stale, one cause per entry.
enum class StaleCause {
  kMissingOutput,      // there is no file at the output
  kNoProvenance,       // the output has no record, or an unreadable one
  kToolVersion,        // baked by another version of bulgekit
  kOptions,            // tolerance, fps or quantize differ
  kSceneChanged,       // the scene file or one of its buffers or images differs
  kDefinitionChanged,  // a definition it used has other canonical text
  kDefinitionMissing,  // a definition it used is no longer in the catalogue
};
// "missing_output", "no_provenance", "tool_version", "options", "scene_changed",
// "definition_changed", "definition_missing".
[[nodiscard]] std::string_view staleCauseName(StaleCause cause);

struct StaleReason {
  StaleCause cause = StaleCause::kMissingOutput;
  std::string message;                              // for people: what differs
  std::optional<std::int32_t> code = std::nullopt;  // for the definition causes
  bool operator==(const StaleReason&) const = default;
};

// One scene of a project and its bake.
struct BakeTarget {
  std::filesystem::path project;     // the project's root
  std::filesystem::path scene;       // PROJECT/wire/SCENE
  std::filesystem::path output;      // where its bake goes (RebakeSettings::output_pattern)
  std::vector<StaleReason> reasons;  // empty: fresh
  [[nodiscard]] bool stale() const { return !reasons.empty(); }
};

// The output of `scene` in `project` under `pattern`; nullopt with `error` set
// for a pattern with an unknown {placeholder}.
[[nodiscard]] std::optional<std::filesystem::path> outputFor(const std::filesystem::path& project,
                                                             const std::filesystem::path& scene,
                                                             std::string_view pattern,
                                                             std::string* error = nullptr);

// Why the bake of `scene` at `output` is stale, if it is, under `catalogue` and
// `settings`. Reads the output's record and hashes the scene's files; loads no
// scene.
[[nodiscard]] std::vector<StaleReason> staleReasons(const std::filesystem::path& scene,
                                                    const std::filesystem::path& output,
                                                    const Catalogue& catalogue,
                                                    const RebakeSettings& settings);

struct StaleScan {
  std::vector<BakeTarget> targets;      // every scene, by project then scene
  std::vector<Diagnostic> diagnostics;  // catalogues or projects that could not be read
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
  [[nodiscard]] std::size_t staleCount() const;
};

// Every scene of each project (its wire/ folder, as sceneFilesIn() of
// bulgekit/references.h finds them), each with its output and why it is stale.
// Each project's catalogue is loaded as loadCatalogue(projectCatalogue(...))
// of bulgekit/project.h does. Two scenes whose bakes would go to one file are
// an error (both are left out).
[[nodiscard]] StaleScan findBakes(const std::vector<std::filesystem::path>& projects,
                                  const RebakeSettings& settings);

// ---------------------------------------------------------------------------
// Baking again

struct TargetBake {
  BakeTarget target;
  bool ok = false;
  bool skipped = false;  // it was fresh when its turn came (a task run twice)
  std::vector<Diagnostic> diagnostics;
  std::size_t morph_targets = 0;
  std::size_t keys = 0;
};

// Bakes `target` with `catalogue`: loads the scene (loadSceneForBake), bakes
// it, stamps the provenance and saves the output atomically (saveScene), the
// output's folder created when missing. A kill at any point leaves the output
// as it was or as the new bake.
[[nodiscard]] TargetBake bakeTarget(const BakeTarget& target, const Catalogue& catalogue,
                                    const RebakeSettings& settings);

struct RebakeResult {
  std::vector<TargetBake> bakes;        // in the order of `targets`
  std::vector<Diagnostic> diagnostics;  // catalogues that could not be loaded
  [[nodiscard]] bool ok() const;
};

// Bakes each stale target of `targets` again, settings.jobs at a time; fresh
// ones are left out of the result. `on_done` is called, from one thread at a
// time, after each bake with the number done so far and the total.
[[nodiscard]] RebakeResult rebake(const std::vector<BakeTarget>& targets,
                                  const RebakeSettings& settings,
                                  const std::function<void(std::size_t done, std::size_t total,
                                                           const TargetBake&)>& on_done = {});

// ---------------------------------------------------------------------------
// Plans for a farm (docs/farm.md)

// One line of a plan: everything a task needs, paths absolute.
struct PlanTask {
  BakeTarget target;  // reasons empty
  RebakeSettings settings;
};

// The stale targets as a plan: one JSON object per line, task N on line N.
[[nodiscard]] std::string writePlan(const std::vector<BakeTarget>& targets,
                                    const RebakeSettings& settings);

// Task `number` (1-based: line `number`) of a plan's text; the error names the
// file and line.
struct PlanTaskRead {
  std::optional<PlanTask> task;
  std::size_t task_count = 0;           // lines of the plan
  std::vector<Diagnostic> diagnostics;  // an error whenever `task` is empty
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};
[[nodiscard]] PlanTaskRead readPlanTask(std::string_view plan_text, std::string_view plan_name,
                                        std::size_t number);

// Runs one task: loads its project's catalogue, and bakes the target when it is
// still stale (skipped otherwise, so a task run twice costs one check).
[[nodiscard]] TargetBake runPlanTask(const PlanTask& task);

}  // namespace bulgekit
