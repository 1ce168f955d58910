// Private to the journal (src/journal*.cpp): the parts of a journalled edit, one file each.
//
//   journal.cpp           the edit transaction: editProject, planSceneRecode, saveSceneChecked
//   journal_record.cpp    the journal's record on disk, written and read back
//   journal_recovery.cpp  finishing or undoing a journal; locks; leftover temporaries
//   journal_files.cpp     the file layer: reads, atomic writes, content states, fault items
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "bulgekit/journal.h"
#include "bulgekit/project.h"
#include "posix_file.h"

namespace bulgekit {

using Json = nlohmann::json;

inline constexpr std::string_view kJournalDisplay = "misc_data/.bulge_journal";

// --- the file layer (journal_files.cpp) --------------------------------------------

[[nodiscard]] std::string errnoText(int error);
// An error about `file` (when given): `what` and the text of errno `error`, with that errno.
[[nodiscard]] Diagnostic systemError(std::string what, int error,
                                     const std::filesystem::path& file = {});

// The fault-injection items of this layer (docs/projects.md), read at every edit.
struct JournalFaults {
  std::optional<std::size_t> scene_write_fail;  // the Nth scene temporary (1-based) fails
  bool catalogue_write_fail = false;            // replacing the catalogue fails
  // The process exits (status 75, as if killed) once this many files of the
  // apply step are in place (0: right after the journal is written).
  std::optional<std::size_t> exit_after;
};

inline constexpr int kExitAsKilled = 75;

[[nodiscard]] JournalFaults journalFaults();

// Unpredictable, so that nobody can plant a file or a link at the name first.
[[nodiscard]] std::string randomToken();

struct Bytes {
  bool exists = false;
  std::string bytes;
  int error = 0;             // errno when the file exists but cannot be read
  bool not_regular = false;  // it is a folder, a FIFO, a device or a socket
};

// The whole of a regular file (not existing is not an error).
[[nodiscard]] Bytes readAll(const std::filesystem::path& path);
// Same existence, size and hash.
[[nodiscard]] bool sameContent(const LoadedState& a, const LoadedState& b);
// errno when the folder could not be synced.
[[nodiscard]] std::optional<int> fsyncFolder(const std::filesystem::path& dir);
// The permission bits of `path`, or `otherwise` when it cannot be looked at.
[[nodiscard]] mode_t modeOf(const std::filesystem::path& path, mode_t otherwise);
[[nodiscard]] std::optional<Diagnostic> writeError(const posix::WriteResult& written,
                                                   const std::filesystem::path& file);
// Writes a new file that nobody else can have made, with `mode`, through the one atomic writer
// (docs/projects.md, "One atomic writer"): its temporary is linked into place, which fails when
// the name exists.
[[nodiscard]] std::optional<Diagnostic> writeNewFile(const std::filesystem::path& path,
                                                     std::string_view bytes, mode_t mode);
// The catalogue file, as a save writes it: the previous content becomes NAME.bak first.
[[nodiscard]] std::optional<Diagnostic> writeCatalogueBytes(const std::filesystem::path& real,
                                                            std::string_view bytes,
                                                            std::string_view previous);
// The file a catalogue path names, its symbolic link followed.
[[nodiscard]] std::filesystem::path realCatalogue(const std::filesystem::path& path);
// The content state of `path`; an unreadable file gets a state that matches nothing.
[[nodiscard]] LoadedState stateNow(const std::filesystem::path& path);

// --- the record (journal_record.cpp) -----------------------------------------------

struct JournalScene {
  std::string path;  // relative to the project root, or absolute when outside it
  bool create = false;
  LoadedState before;  // !exists for create
  LoadedState after;
  std::string new_file;  // the new content, waiting to be renamed over `path`
  std::string old_file;  // a hard link to (or copy of) the old content; empty for create
  std::vector<JointCodeChange> joints;
};

struct Journal {
  std::string description;
  std::string catalogue;  // the catalogue's path, as the scenes' are
  std::string old_catalogue;
  std::string new_catalogue;
  std::vector<JournalScene> scenes;
};

// `path` relative to the project root when it is inside, else absolute; and back.
[[nodiscard]] std::string storedPath(const Project& project, const std::filesystem::path& path);
[[nodiscard]] std::filesystem::path resolved(const Project& project, const std::string& stored);
// Relative, and never climbing out with "..".
[[nodiscard]] bool insideProject(const std::string& stored);

[[nodiscard]] std::string journalText(const Journal& journal);

// The journal's content, or why it cannot be acted on.
struct ParsedJournal {
  std::optional<Journal> journal;
  std::string error;
};

[[nodiscard]] ParsedJournal parseJournal(const std::string& text);
[[nodiscard]] std::filesystem::path journalPath(const Project& project);

// --- recovery (journal_recovery.cpp) -----------------------------------------------

struct ProjectLocks {
  CatalogueLock project;    // the project's catalogue lock: the project lock
  CatalogueLock catalogue;  // the edited catalogue's, when it is another file
  const CatalogueLock& of(const CatalogueFile& file, const Project& owner) const {
    return catalogueLockPath(file) == catalogueLockPath(projectCatalogue(owner)) ? project
                                                                                 : catalogue;
  }
};

// Takes the project's lock, and `also`'s when it is another catalogue.
[[nodiscard]] std::optional<Diagnostic> lockProject(const Project& project,
                                                    const CatalogueFile* also, ProjectLocks& locks);

struct Applied {
  bool finished = false;
  bool rolled_back = false;
  std::vector<std::string> notes;
  std::optional<Diagnostic> error;  // neither worked; the journal must stay
  std::string why;                  // why it was rolled back
};

// Finishes the journal's edit where every file is still on its old or its new content and every
// new scene is ready; else undoes it.
[[nodiscard]] Applied applyJournal(const Project& project, const Journal& journal,
                                   const JournalFaults& faults);
// Removes the journal, then every temporary file it names (`journal` may be null).
void removeJournal(const Project& project, const Journal* journal);
// A warning line for the project's errlog, about the journal.
[[nodiscard]] std::string errlogNote(const std::string& message);
// recoverProject with the project's lock held.
[[nodiscard]] RecoveryReport recoverLocked(const Project& project, const CatalogueFile* edited);

}  // namespace bulgekit
