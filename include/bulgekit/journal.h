// bulgekit/journal.h: edits that change several files of a project, made crash-safe.
//
// A joint stores only a code, so `bulge recode` and `bulge merge --scenes`
// change the catalogue and many scenes together. Each such edit writes its
// intent to a journal, `misc_data/.bulge_journal`, before any file changes:
// the old and the new catalogue bytes, and every scene it writes with the
// content hash it has before and must have after. Then it applies the
// changes and removes the journal. A command that opens the project later
// (recoverProject) finds a journal left by a killed edit and finishes it, or,
// where it cannot, rolls it back, so that the catalogue and every scene agree.
// Scene saves take the same lock and refuse a scene that changed on disk since
// it was read, so concurrent edits never lose each other's updates. The rules
// and the on-disk format are written for riggers in docs/projects.md
// ("Edits that change several files").
//
// Nothing here throws; every result carries its errors as diagnostics
// (docs/house-style.md, "Results").
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/project.h"
#include "bulgekit/scene.h"

namespace bulgekit {

// The journal, in the project's misc_data/ folder.
inline constexpr std::string_view kJournalFileName = ".bulge_journal";
// The version written in every journal; a journal of another version is never acted on.
inline constexpr int kJournalVersion = 1;
// Every file a journalled edit writes besides its targets starts with this.
inline constexpr std::string_view kJournalTemporaryPrefix = ".bulge-journal.";

// True for a file name that a journalled edit made (a scene or catalogue
// temporary, or the temporary of writing one); such files are never scenes.
[[nodiscard]] bool isJournalTemporary(std::string_view file_name);

// One joint whose code an edit changes.
struct JointCodeChange {
  std::string joint;
  std::int32_t from = 0;
  std::int32_t to = 0;
  bool operator==(const JointCodeChange&) const = default;
};

// One scene an edit writes, with its joints already changed in `document`.
struct SceneToWrite {
  std::filesystem::path path;  // the scene written, in the project's wire/ folder
  bool create = false;         // a new file (refused if one appears); else `path` is rewritten
  LoadedState before;          // what `path` held when it was read (create: not existing)
  SceneDocument document;
  std::vector<JointCodeChange> joints;
};

struct ScenePlan {
  std::vector<SceneToWrite> scenes;
  std::vector<Diagnostic> diagnostics;  // an error refuses the whole edit; warnings pass
};

// The content state of a file as it is now (LoadedState::exists false when it
// does not exist); no state, and an error naming the file, when it cannot be read.
struct FileState {
  std::optional<LoadedState> state;
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};
[[nodiscard]] FileState fileState(const std::filesystem::path& path);

// Every scene directly in `wire_dir` (*.gltf, *.glb; journal temporaries
// aside) whose joints reference `from`, each such joint recoded to `to`, its
// other attributes kept. A scene that cannot be read is an error.
[[nodiscard]] ScenePlan planSceneRecode(const std::filesystem::path& wire_dir, std::int32_t from,
                                        std::int32_t to);

// What a journal finished or undid.
struct RecoveryReport {
  bool found = false;        // a journal was there
  bool finished = false;     // the interrupted edit was carried out to its end
  bool rolled_back = false;  // it could not be, and was undone
  std::string description;   // the edit, as the journal names it ("recode 5 -> 105")
  // One line per scene or file finished, restored, or left as it was (and
  // why), and per leftover temporary file removed; for stderr and the errlog.
  std::vector<std::string> notes;
  // An error when neither finishing nor undoing worked (e.g. the disk is still
  // full): the journal is kept, so that the next command tries again.
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// What a command calls when it opens `project`, before it reads anything:
// when a journal is there, takes the project's lock, finishes the interrupted
// edit (every scene not yet changed is changed, the catalogue ends on the new
// bytes) or, when that cannot be done (a file changed by someone else since,
// a temporary file missing, a write failing), rolls it back to the old
// catalogue and scenes; then removes the journal. Leftover journal
// temporaries are removed too. Every note is appended to the errlog. Cheap
// when there is nothing to do (no lock is taken).
[[nodiscard]] RecoveryReport recoverProject(const Project& project);

// One edit of the catalogue and the scenes that go with it.
struct ProjectEdit {
  std::string description;  // "recode 5 -> 105": in messages and in the journal
  // The catalogue edit, as editCatalogue() takes it; runs under the lock.
  // kKeep leaves the catalogue's bytes as they are, but the scenes are still
  // planned and written (a merge whose definitions are all here already).
  std::function<EditOutcome(Catalogue&)> edit;
  // The scenes to write, planned under the lock from the edited catalogue.
  std::function<ScenePlan(const Catalogue& edited)> plan_scenes;
};

struct ProjectEditResult {
  EditStatus status = EditStatus::kFailed;
  // An error for kRefused, kInvalid and kFailed (with the errno of a system
  // error in its error_number). The plan's own are in `scene_diagnostics`.
  std::vector<Diagnostic> diagnostics;
  RecoveryReport recovery;  // of an earlier interrupted edit, done first under the same lock
  LoadResult load;          // what the edit read
  Catalogue catalogue;      // as saved; as loaded when nothing was saved
  bool catalogue_written = false;
  std::size_t preserved_skipped = 0;  // skipped definitions written back verbatim
  // The scenes written, in plan order, each only once its save succeeded.
  std::vector<SceneToWrite> written;
  std::vector<Diagnostic> scene_diagnostics;  // the plan's warnings (and its errors, when refused)
  // kFailed only: the files that had already changed were put back, so the
  // catalogue and every scene are as they were before the edit.
  bool rolled_back = false;
  std::vector<std::string> notes;  // what the roll back did, one line each
  [[nodiscard]] bool ok() const {
    return status == EditStatus::kSaved || status == EditStatus::kUnchanged;
  }
};

// Runs an edit of `file` and of `project`'s scenes as one crash-safe
// transaction, under the project's lock (lockCatalogue of the project's
// catalogue, and of `file` when it is another): recovers an interrupted edit
// first, loads the catalogue (cleaning, installing, logging), applies
// `edit.edit`, checks the result (checkCatalogue), plans the scenes, writes
// every new scene to a temporary file and keeps a link to each old one, writes
// the journal (atomically, flushed), then replaces the catalogue and the
// scenes and removes the journal. A refused or invalid edit, a refused plan,
// or a failure before the journal is written changes nothing; a failure after
// it rolls back what had changed. An edit that changes no byte writes nothing.
[[nodiscard]] ProjectEditResult editProject(const CatalogueFile& file, const Project& project,
                                            const ProjectEdit& edit);

enum class SceneSaveStatus {
  kSaved,   // the scene holds the document; the old file is SCENE.bak when asked for
  kStale,   // refused: the file changed on disk since `expected` was taken
  kFailed,  // a system error; the scene is as it was
};

struct SceneSaveResult {
  SceneSaveStatus status = SceneSaveStatus::kFailed;
  std::vector<Diagnostic> diagnostics;  // an error for kStale and kFailed, naming the scene
  RecoveryReport recovery;              // of an interrupted edit of the scene's project, done first
  [[nodiscard]] bool ok() const { return status == SceneSaveStatus::kSaved; }
};

// Saves `document` to `path` (saveScene) under the lock of the project the
// scene lies in (none when it lies in no project), after recoverProject()'s
// work under that lock, refusing when the file's
// content is no longer `expected` (fileState() taken before it was read).
// With `keep_backup`, the previous file is kept as PATH.bak first.
[[nodiscard]] SceneSaveResult saveSceneChecked(const SceneDocument& document,
                                               const std::filesystem::path& path,
                                               const LoadedState& expected, bool keep_backup);

}  // namespace bulgekit
