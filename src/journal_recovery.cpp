// Recovery: finishing or undoing the edit a journal records, after a crash or when an edit
// fails, and sweeping the temporaries an interrupted edit left (docs/projects.md).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <random>
#include <set>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "bulgekit/references.h"
#include "posix_file.h"

#include "journal_impl.h"
#include "quoting.h"
#include "status.h"

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

enum class Where { kOld, kNew, kElsewhere };

Where whereIs(const LoadedState& now, const LoadedState& old_state, const LoadedState& new_state) {
  if (sameContent(now, new_state)) return Where::kNew;
  if (sameContent(now, old_state)) return Where::kOld;
  return Where::kElsewhere;
}

Applied rollBack(const Project& project, const Journal& journal, std::string why) {
  Applied out;
  out.why = std::move(why);
  out.rolled_back = true;
  for (const JournalScene& scene : journal.scenes) {
    const fs::path path = resolved(project, scene.path);
    const LoadedState now = stateNow(path);
    if (sameContent(now, scene.after)) {
      if (scene.create) {
        if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
          out.error = systemError(fmt::format("cannot remove {}", quoted(path)), errno, path);
          continue;
        }
        out.notes.push_back(fmt::format("removed {}, which the edit had created", scene.path));
        continue;
      }
      const fs::path old_file = resolved(project, scene.old_file);
      if (!sameContent(stateNow(old_file), scene.before)) {
        out.notes.push_back(fmt::format(
            "cannot restore {}: its old content ({}) is gone; it keeps the edit's codes",
            scene.path, scene.old_file));
        continue;
      }
      if (::rename(old_file.c_str(), path.c_str()) != 0) {
        out.error = systemError(
            fmt::format("cannot rename {} back over {}", quoted(old_file), quoted(path)), errno,
            path);
        continue;
      }
      out.notes.push_back(fmt::format("restored {}", scene.path));
    } else if (!(scene.create ? !now.exists : sameContent(now, scene.before))) {
      out.notes.push_back(fmt::format(
          "left {} as it is: it changed since the edit began (another program wrote it)",
          scene.path));
    }
  }
  for (const JournalScene& scene : journal.scenes) {
    (void)fsyncFolder(resolved(project, scene.path).parent_path());
  }
  const fs::path catalogue = realCatalogue(resolved(project, journal.catalogue));
  const LoadedState now = stateNow(catalogue);
  const Where where =
      whereIs(now, contentState(journal.old_catalogue), contentState(journal.new_catalogue));
  if (where == Where::kNew && journal.old_catalogue != journal.new_catalogue) {
    if (auto error = writeCatalogueBytes(catalogue, journal.old_catalogue, journal.new_catalogue)) {
      out.error = std::move(error);
    } else {
      out.notes.push_back(fmt::format("restored {} to its old content", journal.catalogue));
    }
  } else if (where == Where::kElsewhere) {
    out.notes.push_back(
        fmt::format("left {} as it is: it changed since the edit began (another program wrote it)",
                    journal.catalogue));
  }
  return out;
}

// The folders where a journalled edit may leave temporary files.
std::vector<fs::path> temporaryFolders(const Project& project) {
  std::vector<fs::path> folders = {project.wire(), project.miscData()};
  const fs::path real = realCatalogue(project.catalogue()).parent_path();
  if (real != project.miscData()) folders.push_back(real);
  return folders;
}

// A journalled edit's temporaries, and those of the atomic write of the
// journal itself (`.NAME.tmp.PID.HEX` beside it, left when the writer is
// killed mid-write: no later write of the journal need come to remove them).
bool isEditLeftover(std::string_view file_name) {
  return isJournalTemporary(file_name) || posix::isTemporaryName(file_name, kJournalFileName);
}

bool hasLeftovers(const Project& project) {
  std::error_code ec;
  for (const fs::path& folder : temporaryFolders(project)) {
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
      if (isEditLeftover(it->path().filename().string())) return true;
    }
  }
  return false;
}

std::vector<std::string> sweepLeftovers(const Project& project) {
  std::vector<std::string> notes;
  std::error_code ec;
  for (const fs::path& folder : temporaryFolders(project)) {
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
      const fs::path& entry = it->path();
      if (!isJournalTemporary(entry.filename().string())) continue;
      std::error_code type_ec;
      if (!it->is_regular_file(type_ec) && !it->is_symlink(type_ec)) continue;
      if (::unlink(entry.c_str()) == 0) {
        notes.push_back(fmt::format("removed {}, left over from an interrupted edit",
                                    storedPath(project, entry)));
      }
    }
  }
  // The journal's own temporaries only when no writer holds them (the lock
  // of removeLeftoverTemporaries()).
  for (const fs::path& removed :
       posix::removeLeftoverTemporaries(project.miscData(), kJournalFileName)) {
    notes.push_back(fmt::format("removed {}, left over from an interrupted edit",
                                storedPath(project, removed)));
  }
  return notes;
}

}  // namespace

std::optional<Diagnostic> lockProject(const Project& project, const CatalogueFile* also,
                                      ProjectLocks& locks) {
  const CatalogueFile own = projectCatalogue(project);
  if (Status locked = lockCatalogue(own, locks.project); !locked.ok()) {
    return *firstError(locked.diagnostics);
  }
  if (also != nullptr && catalogueLockPath(*also) != catalogueLockPath(own)) {
    if (Status locked = lockCatalogue(*also, locks.catalogue); !locked.ok()) {
      return *firstError(locked.diagnostics);
    }
  }
  return std::nullopt;
}

// Finishes the journal's edit where every file is still on its old or its new
// content and every new scene is ready; else undoes it.
Applied applyJournal(const Project& project, const Journal& journal, const JournalFaults& faults) {
  const fs::path catalogue = realCatalogue(resolved(project, journal.catalogue));
  const Where catalogue_at = whereIs(stateNow(catalogue), contentState(journal.old_catalogue),
                                     contentState(journal.new_catalogue));
  if (catalogue_at == Where::kElsewhere) {
    return rollBack(project, journal,
                    fmt::format("{} changed since the edit began", journal.catalogue));
  }
  std::vector<bool> pending;
  for (const JournalScene& scene : journal.scenes) {
    const fs::path path = resolved(project, scene.path);
    const LoadedState now = stateNow(path);
    LoadedState before = scene.before;
    if (scene.create) before = LoadedState{};
    const Where at = whereIs(now, before, scene.after);
    if (at == Where::kElsewhere) {
      return rollBack(project, journal, fmt::format("{} changed since the edit began", scene.path));
    }
    if (at == Where::kOld &&
        !sameContent(stateNow(resolved(project, scene.new_file)), scene.after)) {
      return rollBack(
          project, journal,
          fmt::format("the new content of {} ({}) is missing", scene.path, scene.new_file));
    }
    pending.push_back(at == Where::kOld);
  }

  Applied out;
  std::size_t in_place = 0;
  auto maybeExit = [&] {
    if (faults.exit_after && *faults.exit_after == in_place) ::_exit(kExitAsKilled);
  };
  maybeExit();
  if (catalogue_at == Where::kOld && journal.old_catalogue != journal.new_catalogue) {
    std::optional<Diagnostic> error;
    if (faults.catalogue_write_fail) {
      error = systemError(fmt::format("cannot write {}", quoted(catalogue)), ENOSPC, catalogue);
    } else {
      error = writeCatalogueBytes(catalogue, journal.new_catalogue, journal.old_catalogue);
    }
    if (error) return rollBack(project, journal, error->message);
    ++in_place;
    maybeExit();
  }
  std::set<fs::path> folders;
  for (std::size_t i = 0; i < journal.scenes.size(); ++i) {
    if (!pending[i]) continue;
    const JournalScene& scene = journal.scenes[i];
    const fs::path path = resolved(project, scene.path);
    const fs::path new_file = resolved(project, scene.new_file);
    int result = 0;
    if (scene.create) {
      // link() never replaces a file that appeared meanwhile; rename() would.
      result = ::link(new_file.c_str(), path.c_str());
      if (result == 0) ::unlink(new_file.c_str());
    } else {
      result = ::rename(new_file.c_str(), path.c_str());
    }
    if (result != 0) {
      const Diagnostic error = systemError(
          fmt::format("cannot put the new content of {} in place", quoted(path)), errno, path);
      return rollBack(project, journal, error.message);
    }
    folders.insert(path.parent_path());
    ++in_place;
    maybeExit();
  }
  for (const fs::path& folder : folders) (void)fsyncFolder(folder);
  out.finished = true;
  return out;
}

// Removes the journal (first, so that an interrupted clean-up leaves nothing
// that could be acted on) and then every temporary file it names.
void removeJournal(const Project& project, const Journal* journal) {
  ::unlink(journalPath(project).c_str());
  (void)fsyncFolder(project.miscData());
  if (journal == nullptr) return;
  for (const JournalScene& scene : journal->scenes) {
    ::unlink(resolved(project, scene.new_file).c_str());
    if (!scene.old_file.empty()) ::unlink(resolved(project, scene.old_file).c_str());
  }
}

std::string errlogNote(const std::string& message) {
  Diagnostic note;
  note.severity = Severity::kWarning;
  note.message = message;
  return formatDiagnostic(std::string(kJournalDisplay), note);
}

RecoveryReport recoverLocked(const Project& project, const CatalogueFile* edited) {
  RecoveryReport report;
  // At most one error: it ends the recovery, and goes to the errlog too.
  std::optional<Diagnostic> error;
  const fs::path path = journalPath(project);
  const Bytes bytes = readAll(path);
  if (bytes.error != 0) {
    report.found = true;
    report.diagnostics.push_back(
        systemError(fmt::format("cannot read the journal {}", quoted(path)), bytes.error, path));
    return report;
  }
  if (bytes.exists) {
    report.found = true;
    ParsedJournal parsed = parseJournal(bytes.bytes);
    if (!parsed.journal) {
      report.diagnostics.push_back(errorDiagnostic(
          fmt::format("the journal {} of an interrupted edit cannot be used: {}; nothing was "
                      "changed; move it aside once you have checked the catalogue and the scenes "
                      "by hand",
                      quoted(path), parsed.error),
          path.string()));
      return report;
    }
    const Journal& journal = *parsed.journal;
    report.description = journal.description;
    // The journal's catalogue may be another file than the one being edited.
    const CatalogueFile journal_catalogue = catalogueFileAt(resolved(project, journal.catalogue));
    CatalogueLock extra;
    const fs::path lock_path = catalogueLockPath(journal_catalogue);
    if (lock_path != catalogueLockPath(projectCatalogue(project)) &&
        (edited == nullptr || lock_path != catalogueLockPath(*edited))) {
      if (Status locked = lockCatalogue(journal_catalogue, extra); !locked.ok()) {
        report.diagnostics = std::move(locked.diagnostics);
        return report;
      }
    }
    Applied applied = applyJournal(project, journal, JournalFaults{});
    report.notes = applied.notes;
    if (applied.error) {
      error = *applied.error;
      error->message = fmt::format(
          "the interrupted edit \"{}\" could be neither finished nor undone: {}; the "
          "journal {} is kept and the next bulge command tries again",
          journal.description, applied.error->message, quoted(path));
    } else if (applied.finished) {
      report.finished = true;
      report.notes.insert(
          report.notes.begin(),
          fmt::format("finished the interrupted edit \"{}\": the catalogue and its {} scene{} now "
                      "have the new codes",
                      journal.description, journal.scenes.size(),
                      journal.scenes.size() == 1 ? "" : "s"));
    } else {
      report.rolled_back = true;
      report.notes.insert(
          report.notes.begin(),
          fmt::format("undid the interrupted edit \"{}\" ({}): the catalogue and the scenes are as "
                      "they were before it",
                      journal.description, applied.why));
    }
    if (!error) removeJournal(project, &journal);
  }
  if (!error) {
    std::vector<std::string> swept = sweepLeftovers(project);
    report.notes.insert(report.notes.end(), swept.begin(), swept.end());
  }
  std::vector<std::string> log;
  for (const std::string& note : report.notes) log.push_back(errlogNote(note));
  if (error) log.push_back(errlogNote(error->message));
  (void)appendErrlog(project.errlog(), log);
  if (error) report.diagnostics.push_back(std::move(*error));
  return report;
}

bool isJournalTemporary(std::string_view file_name) {
  // The second form is the temporary of a scene save into a journal temporary.
  return file_name.starts_with(kJournalTemporaryPrefix) ||
         (file_name.starts_with('.') && file_name.substr(1).starts_with(kJournalTemporaryPrefix));
}

RecoveryReport recoverProject(const Project& project) {
  std::error_code ec;
  if (!fs::exists(journalPath(project), ec) && !fs::is_symlink(journalPath(project), ec) &&
      !hasLeftovers(project)) {
    return {};
  }
  ProjectLocks locks;
  if (auto error = lockProject(project, nullptr, locks)) {
    RecoveryReport report;
    report.found = true;
    report.diagnostics.push_back(std::move(*error));
    return report;
  }
  return recoverLocked(project, nullptr);
}

}  // namespace bulgekit
