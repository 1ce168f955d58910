// The catalogue of `bulge serve` (server_catalogue.h): the cached read and
// the save policy every edit of the page goes through.
#include "server_catalogue.h"

#include <sys/stat.h>

#include <algorithm>

#include <fmt/format.h>

#include "bulgekit/format.h"
#include "status.h"

namespace bulgekit::server {

namespace fs = std::filesystem;

namespace {

std::string describeReferences(const std::vector<SceneReference>& references) {
  std::vector<std::string> scenes;
  for (const SceneReference& r : references) {
    const std::string name = r.scene.filename().string();
    if (std::find(scenes.begin(), scenes.end(), name) == scenes.end()) scenes.push_back(name);
  }
  return fmt::format("{} joint{} in {} scene{} ({})", references.size(),
                     references.size() == 1 ? "" : "s", scenes.size(),
                     scenes.size() == 1 ? "" : "s", fmt::join(scenes, ", "));
}

}  // namespace

const CatalogueStore::Snapshot& CatalogueStore::current() {
  struct ::stat st {};
  const bool exists = ::stat(file.path.c_str(), &st) == 0;
  if (snapshot && snapshot->state.exists == exists &&
      (!exists ||
       (snapshot->state.size == static_cast<std::uint64_t>(st.st_size) &&
        snapshot->state.mtime_ns ==
            static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec))) {
    return *snapshot;
  }
  LoadResult load = loadCatalogue(file);
  if (!load.ok()) throw HttpError{500, firstErrorMessage(load.diagnostics)};
  snapshot = Snapshot{load.state, std::move(load.read.catalogue), std::move(load.read.diagnostics)};
  return *snapshot;
}

std::string CatalogueStore::relative(const fs::path& path) const {
  std::error_code ec;
  fs::path rel = fs::relative(path, project.root, ec);
  return ec || rel.empty() ? path.generic_string() : rel.generic_string();
}

json CatalogueStore::referencesJson(const std::vector<SceneReference>& references) const {
  json out = json::array();
  for (const SceneReference& r : references) {
    out.push_back({{"scene", relative(r.scene)}, {"joint", r.joint}, {"code", r.code}});
  }
  return out;
}

HttpError CatalogueStore::staleError(const LoadedState& now) const {
  return HttpError{409,
                   fmt::format("{} changed since this page loaded it (another tab, or an edit "
                               "on disk); reload and apply your edit again",
                               file.display_name),
                   {{"stale", true}, {"version", versionToken(now)}}};
}

// The catalogue edit both transactions below run: the page names the
// version it edited (`expected`), and a file that changed since is refused
// with 409 before `apply` runs; `apply` may throw HttpError to refuse (404,
// 428), which is kept in `refusal` and thrown once the lock is released.
std::function<EditOutcome(Catalogue&)> CatalogueStore::checkedEdit(
    const LoadedState& expected, const std::function<EditReport(Catalogue&)>& apply,
    Applied& applied, std::optional<HttpError>& refusal) const {
  return [this, &expected, &apply, &applied, &refusal](Catalogue& catalogue) {
    const LoadedState now = catalogue.source ? contentState(*catalogue.source) : LoadedState{};
    if (!sameContent(now, expected)) {
      refusal = staleError(now);
      return EditOutcome::refuse(refusal->message);
    }
    try {
      applied.report = apply(catalogue);
    } catch (HttpError& error) {
      refusal = std::move(error);
      return EditOutcome::refuse(refusal->message);
    }
    if (!applied.report.ok())
      return EditOutcome::refuse(firstError(applied.report.diagnostics)->message);
    return EditOutcome::save();
  };
}

// The reply's side of a finished transaction: a refused edit answers 422
// with its rule, a failure 500; else the new state becomes the snapshot.
void CatalogueStore::finishEdit(EditStatus status, const std::string& message,
                                const Catalogue& catalogue, const LoadedState& state,
                                Applied& applied) {
  switch (status) {
    case EditStatus::kSaved:
    case EditStatus::kUnchanged:
      break;
    case EditStatus::kRefused:
    case EditStatus::kInvalid:
      throw HttpError{422, message, {{"rule", message}}};
    case EditStatus::kFailed:
      throw HttpError{500, message};
  }
  applied.unchanged = status == EditStatus::kUnchanged;
  applied.state = state;
  applied.catalogue = catalogue;
  // What a fresh read of the saved bytes gives, without logging it again.
  ReadResult reread = readCatalogue(status == EditStatus::kSaved || !catalogue.source
                                        ? writeEditedCatalogue(catalogue)
                                        : *catalogue.source);
  snapshot = Snapshot{state, std::move(reread.catalogue), std::move(reread.diagnostics)};
}

// One edit, as the CLI makes it (docs/editing.md): `apply` is an edit of
// bulgekit/editing.h, run inside editCatalogue() (lock, atomic save, .bak),
// after the version check of checkedEdit().
CatalogueStore::Applied CatalogueStore::applyEdit(
    const LoadedState& expected, const std::function<EditReport(Catalogue&)>& apply) {
  std::lock_guard lock(mutex);
  Applied applied;
  std::optional<HttpError> refusal;
  const EditResult result = editCatalogue(file, checkedEdit(expected, apply, applied, refusal));
  if (refusal) throw std::move(*refusal);
  finishEdit(result.status, firstErrorMessage(result.diagnostics), result.catalogue, result.state,
             applied);
  return applied;
}

// The same for an edit that rewrites scenes too (a recode): the catalogue
// and the scenes `plan` names change in one journalled transaction, as
// `bulge recode` makes it (docs/projects.md, "Edits that change several
// files"). `written` gets the scenes whose save succeeded.
CatalogueStore::Applied CatalogueStore::applyProjectEdit(
    const LoadedState& expected, std::string description,
    const std::function<EditReport(Catalogue&)>& apply,
    std::function<ScenePlan(const Catalogue&)> plan, std::vector<SceneToWrite>& written) {
  std::lock_guard lock(mutex);
  Applied applied;
  std::optional<HttpError> refusal;
  ProjectEdit edit;
  edit.description = std::move(description);
  edit.edit = checkedEdit(expected, apply, applied, refusal);
  edit.plan_scenes = std::move(plan);
  ProjectEditResult result = editProject(file, project, edit);
  if (refusal) throw std::move(*refusal);
  const LoadedState state = result.catalogue_written
                                ? contentState(writeEditedCatalogue(result.catalogue))
                                : result.load.state;
  finishEdit(result.status, firstErrorMessage(result.diagnostics), result.catalogue, state,
             applied);
  written = std::move(result.written);
  return applied;
}

std::size_t indexOf(const Catalogue& catalogue, std::int32_t code) {
  for (std::size_t i = 0; i < catalogue.definitions.size(); ++i) {
    if (catalogue.definitions[i].code == code) return i;
  }
  throw HttpError{404, fmt::format("no bulge with code {} in the catalogue", code)};
}

void CatalogueStore::requireConfirm(const std::vector<SceneReference>& references, bool confirmed,
                                    const std::string& what) const {
  if (references.empty() || confirmed) return;
  throw HttpError{428,
                  fmt::format("{} changes {}: send \"confirm\": true to go ahead", what,
                              describeReferences(references)),
                  {{"confirm_required", true}, {"references", referencesJson(references)}}};
}

json warningsJson(const EditReport& report) {
  json out = json::array();
  for (const std::string& warning : warningMessages(report.diagnostics)) out.push_back(warning);
  return out;
}

// Codes that scenes still reference are not handed out (as `bulge add` does).
std::vector<std::int32_t> CatalogueStore::referencedCodes() const {
  std::vector<std::int32_t> codes;
  for (const SceneReference& r : scanReferences(project.wire()).references) {
    codes.push_back(r.code);
  }
  return codes;
}

std::vector<SceneReference> CatalogueStore::referencesTo(std::int32_t code) const {
  return bulgekit::referencesTo(scanReferences(project.wire()), code);
}

}  // namespace bulgekit::server
