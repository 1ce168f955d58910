// bulgekit/project.h: projects on disk, and the safe loading and saving of their catalogue.
//
// A project is an Alias-style folder: `misc_data/bulge_types` (the catalogue),
// `misc_data/errlog` (the record of what loading found) and `wire/` (scenes).
// This layer sits above the format (bulgekit/format.h) and below the scene layer,
// the server and the CLI: it finds a project, reads and writes its files, and
// guarantees that a save never loses data. Every rule here is described for
// riggers in docs/projects.md.
//
// Nothing here throws: every result carries its errors as diagnostics
// (docs/house-style.md, "Results"), each naming in `file` the file at fault
// where there is one. File names in messages are the paths as the operating
// system sees them, and every system error carries the errno text in its
// message and the errno in `error_number`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/format.h"

namespace bulgekit {

inline constexpr std::string_view kMiscDataFolder = "misc_data";
inline constexpr std::string_view kWireFolder = "wire";
inline constexpr std::string_view kCatalogueFileName = "bulge_types";
inline constexpr std::string_view kErrlogFileName = "errlog";
// The environment variable that names the project when --project is not given.
inline constexpr std::string_view kProjectEnvironment = "BULGE_PROJECT";

// A project folder. `root` is absolute and lexically normal.
struct Project {
  std::filesystem::path root;

  [[nodiscard]] std::filesystem::path miscData() const { return root / kMiscDataFolder; }
  [[nodiscard]] std::filesystem::path wire() const { return root / kWireFolder; }
  [[nodiscard]] std::filesystem::path catalogue() const { return miscData() / kCatalogueFileName; }
  [[nodiscard]] std::filesystem::path errlog() const { return miscData() / kErrlogFileName; }
  bool operator==(const Project&) const = default;
};

// How a project was found, in the order the rules try them.
enum class ProjectSource {
  kExplicit,     // --project DIR
  kScene,        // the project that holds the scene the command works on
  kEnvironment,  // BULGE_PROJECT
  kWalkUp,       // the nearest folder at or above the start folder that holds misc_data/
};

// What a command knows when it looks for its project.
struct ProjectQuery {
  // --project DIR.
  std::optional<std::filesystem::path> project_dir = std::nullopt;
  // A scene the command reads or writes; it uses its own project's catalogue.
  std::optional<std::filesystem::path> scene = std::nullopt;
  // Where the walk up starts; the current directory when unset.
  std::optional<std::filesystem::path> start = std::nullopt;
};

struct ProjectLookup {
  std::optional<Project> project;
  ProjectSource source = ProjectSource::kWalkUp;  // meaningful only when a project was found
  // When none was found, the error: what was tried and where it searched.
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const { return project.has_value(); }
};

// Finds the project the way git finds its repository. The first rule that
// applies decides, and a rule that applies but fails is an error (no fallback
// to a later rule):
//   1. `project_dir` (--project DIR): DIR must hold misc_data/;
//   2. `scene`: the nearest folder at or above the scene's folder holding
//      misc_data/ (so a scene in PROJECT/wire/ uses PROJECT's catalogue); when
//      there is none, the search goes on with rule 3;
//   3. the environment variable BULGE_PROJECT, when set and not empty: it must
//      name a folder holding misc_data/;
//   4. the nearest folder at or above `start` (default: the cwd) holding misc_data/.
// The error names every folder it looked in and suggests `bulge init`.
[[nodiscard]] ProjectLookup findProject(const ProjectQuery& query = {});

// Rule 2 alone: the project of a scene file (the nearest folder at or above
// the scene's folder that holds misc_data/). The scene need not exist yet.
[[nodiscard]] ProjectLookup findProjectOfScene(const std::filesystem::path& scene);

// One catalogue file and what goes with it.
struct CatalogueFile {
  std::filesystem::path path;                   // the bulge_types file
  std::optional<std::filesystem::path> errlog;  // where loading appends its diagnostics
  // Installed from defaultCatalogueText() on load when the file is missing;
  // a missing file is an error otherwise.
  bool install_default = false;
  // How the file is named in errlog lines and in the stale-save message:
  // `misc_data/bulge_types` for a project's catalogue, else the path as given.
  std::string display_name;
  bool operator==(const CatalogueFile&) const = default;
};

// A project's catalogue: misc_data/bulge_types, with its errlog, installing
// the default catalogue when missing.
[[nodiscard]] CatalogueFile projectCatalogue(const Project& project);

// A catalogue named by path (--catalogue FILE). A file `bulge_types` in a folder
// named misc_data/ is treated as that project's catalogue (errlog beside it, the
// default installed when missing); otherwise there is no errlog and a missing
// file is an error on load.
[[nodiscard]] CatalogueFile catalogueFileAt(const std::filesystem::path& path);

struct CatalogueLookup {
  std::optional<CatalogueFile> file;
  std::optional<Project> project;       // the project found by the query, when there is one
  std::vector<Diagnostic> diagnostics;  // when no catalogue could be named, the error
  [[nodiscard]] bool ok() const { return file.has_value(); }
};

// The catalogue a command works on: `catalogue_override` (--catalogue FILE)
// when given, else the catalogue of the project findProject(query) finds. With
// an override, the project is still looked up (for wire/) but its absence is
// not an error.
[[nodiscard]] CatalogueLookup resolveCatalogue(
    const std::optional<std::filesystem::path>& catalogue_override, const ProjectQuery& query);

struct InitResult {
  std::vector<Diagnostic> diagnostics;
  Project project;
  bool created_misc_data = false;
  bool created_wire = false;
  bool installed_default = false;  // misc_data/bulge_types was missing and is now the default
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Makes `dir` a project: creates dir (and its parents), dir/misc_data and
// dir/wire, and installs the default catalogue when misc_data/bulge_types is
// missing (saying so in the errlog). Idempotent: what exists is left as it is.
[[nodiscard]] InitResult initProject(const std::filesystem::path& dir);

// What a load saw of the file on disk, so that a later save can tell whether
// someone else changed it meanwhile. The decision is made on `exists`, `size`
// and `hash` (the content); `mtime_ns` is informative (a cheap poll for change).
struct LoadedState {
  bool exists = false;
  std::uint64_t size = 0;
  std::int64_t mtime_ns = 0;  // st_mtim in nanoseconds since the epoch
  std::uint64_t hash = 0;     // 64-bit FNV-1a of the bytes
  bool operator==(const LoadedState&) const = default;
};

// The LoadedState that `bytes` would have on disk (mtime 0); exposed for tests.
[[nodiscard]] LoadedState contentState(std::string_view bytes);

struct LoadResult {
  // What happened to the file itself, kept apart from `read.diagnostics` (what the
  // reader found in its text, with lines and columns in it): an error when the
  // file could not be read (or installed), all else then empty; a warning when
  // the errlog could not be appended to (the load itself succeeded).
  std::vector<Diagnostic> diagnostics;
  ReadResult read;                 // the catalogue and the reader's diagnostics
  LoadedState state;               // for saveCatalogue()
  bool installed_default = false;  // the file was missing and the default was installed
  // Leftover temporary files of interrupted saves that this load removed (their paths).
  std::vector<std::filesystem::path> removed_temporaries;
  // Whether the file could be read; an invalid catalogue is in read.ok().
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Loads a catalogue file: removes leftover temporary files of interrupted
// saves, installs the default catalogue when the file is missing and
// `file.install_default` (an errlog line says so), reads the bytes with
// readCatalogue(), and appends every diagnostic to `file.errlog` as
// `TIME FILE:LINE:COL: severity: message`, TIME being UTC ISO 8601
// (2026-12-13T06:40:00Z). Cleaning and installing happen under the file's lock,
// which is taken only when there is something to clean or install (a plain
// read needs none: saves replace the file by a rename). A read-only folder can
// still be loaded; nothing is cleaned or installed there. A catalogue that is
// not a regular file after following links (a FIFO, a device, a folder), or is
// larger than 1 GiB, is an error at once; loadCatalogue, saveCatalogue,
// editCatalogue and initProject refuse it before taking the lock or creating
// anything beside it (docs/projects.md).
[[nodiscard]] LoadResult loadCatalogue(const CatalogueFile& file);

enum class SaveStatus {
  kSaved,    // the file now holds the catalogue; the old content is bulge_types.bak
  kStale,    // refused: the file changed on disk since `expected` was taken
  kInvalid,  // refused: the catalogue breaks a rule of checkCatalogue()
  kFailed,   // a system error; the old file and its .bak are as they were
};

struct SaveResult {
  SaveStatus status = SaveStatus::kFailed;
  // An error for every status but kSaved; a warning when the save happened
  // but, e.g., the folder flush failed.
  std::vector<Diagnostic> diagnostics;
  LoadedState state;                  // the file's state after a save, for the next save
  std::size_t preserved_skipped = 0;  // skipped definitions written back verbatim
  [[nodiscard]] bool ok() const { return status == SaveStatus::kSaved; }
};

// Saves `catalogue` to `file.path` as writeEditedCatalogue() spells it (only
// what changed since it was read is rewritten; docs/format.md), never losing data:
// under the file's advisory lock (flock on `.NAME.lock` beside it), refuses
// when the file on disk no longer matches `expected` or when the catalogue is
// invalid; else writes a temporary file beside the target and fsyncs it, keeps
// the previous content as `NAME.bak` (itself written through a temporary file
// and a rename), renames the temporary file over the target and fsyncs the
// folder. On any failure the target and its .bak are untouched and no
// temporary file is left. When `path` is a symbolic link the file it points to
// is saved (and locked, and backed up beside it), so a shared catalogue stays shared.
// The stale-save message names the file by `file.display_name`.
[[nodiscard]] SaveResult saveCatalogue(const CatalogueFile& file, const Catalogue& catalogue,
                                       const LoadedState& expected);
// The same, for the catalogue at `path` (as catalogueFileAt(path) names it).
[[nodiscard]] SaveResult saveCatalogue(const std::filesystem::path& path,
                                       const Catalogue& catalogue, const LoadedState& expected);

// What an edit wants done with the catalogue it was handed.
struct EditOutcome {
  enum class Action { kSave, kKeep, kRefuse };
  Action action = Action::kSave;
  // Why, for kRefuse. A string, not a diagnostic: it is the edit's own reason,
  // written by the caller's callback, and EditResult turns it into its error.
  std::string message;

  [[nodiscard]] static EditOutcome save() { return {Action::kSave, {}}; }
  [[nodiscard]] static EditOutcome keep() { return {Action::kKeep, {}}; }
  [[nodiscard]] static EditOutcome refuse(std::string why) {
    return {Action::kRefuse, std::move(why)};
  }
};

enum class EditStatus {
  kSaved,      // the edit was saved
  kUnchanged,  // the edit kept the catalogue, or saving would write the same bytes
  kRefused,    // the edit refused; nothing was written
  kInvalid,    // the edited catalogue broke a rule; nothing was written
  kFailed,     // a system error (loading or saving); the old file and its .bak are intact
};

struct EditResult {
  EditStatus status = EditStatus::kFailed;
  // An error for kRefused (the edit's reason), kInvalid (the rule broken) and
  // kFailed (with the errno of a system error in its error_number); warnings
  // from the save (e.g. the folder flush failed) whatever the status.
  std::vector<Diagnostic> diagnostics;
  LoadResult load;      // what the transaction read (diagnostics, installed default, ...)
  Catalogue catalogue;  // as saved; as loaded when nothing was saved
  LoadedState state;    // of the file when the transaction ended
  std::size_t preserved_skipped = 0;  // skipped definitions written back verbatim
  [[nodiscard]] bool ok() const {
    return status == EditStatus::kSaved || status == EditStatus::kUnchanged;
  }
};

// One editing transaction, so two processes editing at once never lose an
// edit: takes the file's lock, loads the catalogue (as loadCatalogue() does,
// errlog included), calls `edit` on it, checks the result with
// checkCatalogue(), and saves it, all under that one lock. An edit that
// refuses, an invalid result, or a failure leaves every file as it was.
// `edit` runs with the lock held: it must not load or save the same catalogue.
[[nodiscard]] EditResult editCatalogue(const CatalogueFile& file,
                                       const std::function<EditOutcome(Catalogue&)>& edit);

// The lock every save of a catalogue takes (flock on `.NAME.lock` beside the
// file the catalogue really is, a symbolic link followed). Edits that change
// several files (bulgekit/journal.h) and scene saves hold it for their whole
// length, so it is the project's lock too (docs/projects.md). Released when the
// last copy is destroyed. Never take it twice in one process: a second flock
// on another descriptor of the same file waits for the first for ever.
struct CatalogueLock {
  std::shared_ptr<void> held;  // opaque; empty when not held
  [[nodiscard]] bool ok() const { return held != nullptr; }
};

// The lock file of `file`: `.NAME.lock` beside the file it really is.
[[nodiscard]] std::filesystem::path catalogueLockPath(const CatalogueFile& file);

// Where the catalogue's bytes really live: `file.path`, a symbolic link followed.
[[nodiscard]] std::filesystem::path catalogueTarget(const CatalogueFile& file);

// Takes `file`'s lock, waiting for it. Fails only when no lock file can be opened.
[[nodiscard]] Status lockCatalogue(const CatalogueFile& file, CatalogueLock& lock);

// loadCatalogue() for a caller that holds `file`'s lock (lockCatalogue): the
// leftover temporary files are always cleaned, and the lock is not taken again.
[[nodiscard]] LoadResult loadLockedCatalogue(const CatalogueFile& file, const CatalogueLock& lock);

// The current time as the errlog writes it: UTC ISO 8601, `2026-12-13T06:40:00Z`.
[[nodiscard]] std::string errlogTimestamp();

// Appends `lines` (without newlines) to an errlog, each prefixed with
// errlogTimestamp() and a space, in one write so concurrent appends do not
// interleave. Creates the file when missing.
[[nodiscard]] Status appendErrlog(const std::filesystem::path& errlog,
                                  const std::vector<std::string>& lines);

struct ErrlogLines {
  std::vector<Diagnostic> diagnostics;
  std::vector<std::string> lines;  // without their newlines, oldest first
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// The errlog's lines, or its last `tail` lines when given. A missing errlog
// has no lines (not an error).
[[nodiscard]] ErrlogLines readErrlog(const std::filesystem::path& errlog,
                                     std::optional<std::size_t> tail = std::nullopt);

// The errlog functions refuse a symbolic link or a file that is not regular at
// the errlog's path (docs/projects.md, "The errlog"): the link's target is never
// read or written.
// Empties the errlog, keeping (or creating) an empty file.
[[nodiscard]] Status clearErrlog(const std::filesystem::path& errlog);

}  // namespace bulgekit
