// The edit transaction (bulgekit/journal.h): an edit of a project's catalogue and scenes,
// journalled so that it finishes or is undone whole (docs/projects.md, "Edits that change
// several files"). The record is in journal_record.cpp, recovery in journal_recovery.cpp.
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

ScenePlan planSceneRecode(const fs::path& wire_dir, std::int32_t from, std::int32_t to) {
  ScenePlan plan;
  for (const fs::path& file : sceneFilesIn(wire_dir)) {
    FileState read = fileState(file);
    if (!read.ok()) {
      plan.diagnostics.push_back(*firstError(read.diagnostics));
      continue;
    }
    const std::optional<LoadedState> before = read.state;
    SceneLoadResult loaded = loadScene(file);
    if (!loaded.document) {
      for (const Diagnostic& d : loaded.diagnostics) {
        if (d.severity == Severity::kError) plan.diagnostics.push_back(d);
      }
      continue;
    }
    SceneToWrite scene{file, false, *before, std::move(*loaded.document), {}};
    // Collected first: assignBulge re-reads the skins, which would invalidate the loop.
    std::vector<std::pair<std::string, BulgeAttributes>> joints;
    for (const SceneSkin& skin : sceneSkins(scene.document)) {
      for (const RigJoint& joint : skin.skeleton.joints) {
        if (joint.bulge && joint.bulge->code == from) joints.emplace_back(joint.name, *joint.bulge);
      }
    }
    if (joints.empty()) continue;
    bool failed = false;
    for (auto& [name, attributes] : joints) {
      attributes.code = to;
      if (Status failure = assignBulge(scene.document, name, attributes); !failure.ok()) {
        plan.diagnostics.insert(plan.diagnostics.end(), failure.diagnostics.begin(),
                                failure.diagnostics.end());
        failed = true;
        break;
      }
      scene.joints.push_back({name, from, to});
    }
    if (failed) continue;
    // A scene that changed while it was read would be saved from a mix.
    if (!sameContent(fileState(file).state.value_or(LoadedState{}), *before)) {
      Diagnostic d;
      d.message = fmt::format("{}: it changed while it was being read; run the command again",
                              file.string());
      plan.diagnostics.push_back(std::move(d));
      continue;
    }
    plan.scenes.push_back(std::move(scene));
  }
  return plan;
}

ProjectEditResult editProject(const CatalogueFile& file, const Project& project,
                              const ProjectEdit& edit) {
  ProjectEditResult result;
  auto failed = [&](std::string message, int error_number = 0) {
    result.status = EditStatus::kFailed;
    result.diagnostics.push_back(errorDiagnostic(std::move(message), {}, error_number));
    return result;
  };
  ProjectLocks locks;
  if (auto error = lockProject(project, &file, locks)) {
    return failed(
        fmt::format("cannot edit {}: {}; nothing was changed", quoted(file.path), error->message),
        error->error_number);
  }
  result.recovery = recoverLocked(project, &file);
  if (!result.recovery.ok()) return failed(firstErrorMessage(result.recovery.diagnostics));

  result.load = loadLockedCatalogue(file, locks.of(file, project));
  if (!result.load.ok()) {
    const Diagnostic& error = *firstError(result.load.diagnostics);
    return failed(error.message, error.error_number);
  }
  result.catalogue = result.load.read.catalogue;
  if (!insideProject(storedPath(project, file.path))) {
    return failed(fmt::format(
        "{} lies outside the project {}, whose scenes this edit changes; an edit of several files "
        "works on the project's own catalogue only (use --project alone); nothing was changed",
        quoted(file.path), quoted(project.root)));
  }
  const fs::path real = catalogueTarget(file);
  const Bytes old_bytes = readAll(real);
  if (old_bytes.error != 0 || !old_bytes.exists) {
    const int error = old_bytes.error != 0 ? old_bytes.error : ENOENT;
    return failed(systemError(fmt::format("cannot read {}", quoted(real)), error).message, error);
  }
  if (!sameContent(contentState(old_bytes.bytes), result.load.state)) {
    return failed(fmt::format("{} changed on disk while it was being read; run the command again",
                              file.display_name));
  }

  Catalogue edited = result.load.read.catalogue;
  const EditOutcome outcome = edit.edit(edited);
  if (outcome.action == EditOutcome::Action::kRefuse) {
    result.status = EditStatus::kRefused;
    result.diagnostics.push_back(errorDiagnostic(outcome.message, file.path.string()));
    return result;
  }
  const bool keep = outcome.action == EditOutcome::Action::kKeep;
  if (keep) edited = result.load.read.catalogue;
  if (const Status why = keep ? Status{} : checkCatalogue(edited); !why.ok()) {
    result.status = EditStatus::kInvalid;
    result.diagnostics.push_back(errorDiagnostic(std::string(why.message()), file.path.string()));
    return result;
  }
  // Only the definitions the edit changed are rewritten (docs/format.md, "Edits keep bytes").
  const std::string new_bytes = keep ? old_bytes.bytes : writeEditedCatalogue(edited);
  ScenePlan plan = edit.plan_scenes ? edit.plan_scenes(edited) : ScenePlan{};
  result.scene_diagnostics = plan.diagnostics;
  if (hasErrors(plan.diagnostics)) {
    result.status = EditStatus::kRefused;
    result.diagnostics.push_back(errorDiagnostic("some scenes cannot be changed (see above)"));
    return result;
  }
  if (new_bytes == old_bytes.bytes && plan.scenes.empty()) {
    result.status = EditStatus::kUnchanged;
    result.catalogue = std::move(edited);
    return result;
  }

  // Everything new goes to temporary files first: a full disk or a kill here
  // leaves every target as it was (and the temporaries to the next sweep).
  const JournalFaults faults = journalFaults();
  Journal journal;
  journal.description = edit.description;
  journal.catalogue = storedPath(project, file.path);
  journal.old_catalogue = old_bytes.bytes;
  journal.new_catalogue = new_bytes;
  std::vector<fs::path> made;
  auto abandon = [&](std::string message, int error_number) {
    for (const fs::path& path : made) ::unlink(path.c_str());
    return failed(std::move(message), error_number);
  };
  std::set<fs::path> folders;
  for (std::size_t i = 0; i < plan.scenes.size(); ++i) {
    const SceneToWrite& scene = plan.scenes[i];
    const fs::path dir = scene.path.parent_path();
    // A merge may bring the first scenes of a project that has no wire/ yet.
    if (std::error_code ec; !fs::is_directory(dir, ec)) {
      fs::create_directories(dir, ec);
      if (ec) {
        return abandon(fmt::format("cannot create the folder {}: {}; nothing was changed",
                                   quoted(dir), ec.message()),
                       ec.value());
      }
    }
    const std::string token = randomToken();
    const std::string name = scene.path.filename().string();
    const fs::path new_file =
        dir / fmt::format("{}{}.new.{}", kJournalTemporaryPrefix, token, name);
    if (faults.scene_write_fail && *faults.scene_write_fail == i + 1) {
      return abandon(fmt::format("cannot write {}: {}; nothing was changed", quoted(scene.path),
                                 errnoText(ENOSPC)),
                     ENOSPC);
    }
    made.push_back(new_file);
    if (Status error = saveScene(scene.document, new_file); !error.ok()) {
      return abandon(fmt::format("cannot write {}: {}; nothing was changed", quoted(scene.path),
                                 error.message()),
                     0);
    }
    const FileState written = fileState(new_file);
    if (!written.ok()) {
      return abandon(firstErrorMessage(written.diagnostics) + "; nothing was changed", 0);
    }
    const std::optional<LoadedState> after = written.state;
    JournalScene entry;
    entry.path = storedPath(project, scene.path);
    entry.create = scene.create;
    entry.after = *after;
    entry.new_file = storedPath(project, new_file);
    entry.joints = scene.joints;
    if (scene.create) {
      std::error_code ec;
      if (fs::exists(scene.path, ec) || fs::is_symlink(scene.path, ec)) {
        return abandon(fmt::format("{} appeared while the edit was being prepared; it is never "
                                   "overwritten; nothing was changed",
                                   quoted(scene.path)),
                       EEXIST);
      }
    } else {
      // A hard link keeps the old content at no cost in space; where links
      // are not allowed, a copy does.
      const fs::path old_file =
          dir / fmt::format("{}{}.old.{}", kJournalTemporaryPrefix, token, name);
      if (::link(scene.path.c_str(), old_file.c_str()) != 0) {
        const Bytes bytes = readAll(scene.path);
        if (!bytes.exists) {
          return abandon(systemError(fmt::format("cannot read {}", quoted(scene.path)),
                                     bytes.error != 0 ? bytes.error : ENOENT)
                                 .message +
                             "; nothing was changed",
                         bytes.error);
        }
        if (auto error = writeNewFile(old_file, bytes.bytes, modeOf(scene.path, 0644))) {
          return abandon(error->message + "; nothing was changed", error->error_number);
        }
      }
      made.push_back(old_file);
      if (!sameContent(stateNow(old_file), scene.before)) {
        return abandon(fmt::format("{} changed on disk since it was read; nothing was changed; "
                                   "run the command again",
                                   scene.path.string()),
                       0);
      }
      entry.before = scene.before;
      entry.old_file = storedPath(project, old_file);
    }
    journal.scenes.push_back(std::move(entry));
    folders.insert(dir);
  }
  for (const fs::path& folder : folders) (void)fsyncFolder(folder);

  posix::AtomicWrite journal_write;
  const std::string journal_text = journalText(journal);
  journal_write.bytes = journal_text;
  if (auto error = writeError(posix::writeFileAtomically(journalPath(project), journal_write),
                              journalPath(project))) {
    return abandon(fmt::format("cannot write the journal: {}; nothing was changed", error->message),
                   error->error_number);
  }
  if (auto error = fsyncFolder(project.miscData())) {
    removeJournal(project, &journal);
    for (const fs::path& path : made) ::unlink(path.c_str());
    return failed(
        systemError(fmt::format("cannot flush {}", quoted(project.miscData())), *error).message +
            "; nothing was changed",
        *error);
  }

  Applied applied = applyJournal(project, journal, faults);
  result.notes = applied.notes;
  if (applied.error) {
    std::vector<std::string> log;
    for (const std::string& note : applied.notes) log.push_back(errlogNote(note));
    const std::string message = fmt::format(
        "the edit \"{}\" failed ({}) and could not be undone: {}; the journal {} is kept and the "
        "next bulge command tries again",
        edit.description, applied.why, applied.error->message, quoted(journalPath(project)));
    log.push_back(errlogNote(message));
    (void)appendErrlog(project.errlog(), log);
    return failed(message, applied.error->error_number);
  }
  removeJournal(project, &journal);
  if (applied.rolled_back) {
    std::vector<std::string> log;
    result.rolled_back = true;
    const std::string message = fmt::format(
        "{}; undone: the catalogue and every scene are as they were before the edit", applied.why);
    result.diagnostics.push_back(errorDiagnostic(message));
    for (const std::string& note : applied.notes) log.push_back(errlogNote(note));
    log.push_back(errlogNote(fmt::format("the edit \"{}\" failed: {}", edit.description, message)));
    (void)appendErrlog(project.errlog(), log);
    result.status = EditStatus::kFailed;
    return result;
  }
  result.status = EditStatus::kSaved;
  result.catalogue = std::move(edited);
  result.catalogue_written = new_bytes != old_bytes.bytes;
  result.preserved_skipped = result.catalogue.skipped.size();
  result.written = std::move(plan.scenes);
  return result;
}

SceneSaveResult saveSceneChecked(const SceneDocument& document, const fs::path& path,
                                 const LoadedState& expected, bool keep_backup) {
  SceneSaveResult result;
  ProjectLocks locks;
  const ProjectLookup lookup = findProjectOfScene(path);
  if (lookup.ok()) {
    if (auto error = lockProject(*lookup.project, nullptr, locks)) {
      error->message =
          fmt::format("cannot save {}: {}; the scene is unchanged", quoted(path), error->message);
      result.diagnostics.push_back(std::move(*error));
      return result;
    }
    result.recovery = recoverLocked(*lookup.project, nullptr);
    if (!result.recovery.ok()) {
      Diagnostic error = *firstError(result.recovery.diagnostics);
      error.message = fmt::format("cannot save {}: {}", quoted(path), error.message);
      result.diagnostics.push_back(std::move(error));
      return result;
    }
  }
  FileState current = fileState(path);
  if (!current.ok()) {
    result.diagnostics = std::move(current.diagnostics);
    return result;
  }
  const std::optional<LoadedState> now = current.state;
  if (!sameContent(*now, expected)) {
    result.status = SceneSaveStatus::kStale;
    result.diagnostics.push_back(errorDiagnostic(
        fmt::format("{} changed on disk since it was read (another command or program saved it "
                    "meanwhile); nothing was written; run the command again",
                    path.string()),
        path.string()));
    return result;
  }
  if (keep_backup && now->exists) {
    // SCENE.bak gets the scene's own mode (docs/projects.md, "One atomic writer").
    if (Status kept = keepBackup(path.string(), path.string() + ".bak"); !kept.ok()) {
      result.diagnostics.push_back(errorDiagnostic(std::string(kept.message()), path.string()));
      return result;
    }
  }
  if (Status failure = saveScene(document, path); !failure.ok()) {
    result.diagnostics = std::move(failure.diagnostics);
    return result;
  }
  result.status = SceneSaveStatus::kSaved;
  return result;
}

}  // namespace bulgekit
