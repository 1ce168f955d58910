// The catalogue of `bulge serve` (docs/serve.md): the file as last read,
// reused while it is unchanged on disk, and the save policy of every edit the
// page makes (the version check, the transaction of docs/editing.md, the
// confirmation a referenced definition needs). Internal to the server layer.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/editing.h"
#include "bulgekit/journal.h"
#include "bulgekit/project.h"
#include "bulgekit/references.h"
#include "server_http.h"

namespace bulgekit::server {

struct CatalogueStore {
  Project project;
  CatalogueFile file;

  // Held by every read of the snapshot and every edit.
  std::mutex mutex;
  struct Snapshot {
    LoadedState state;
    Catalogue catalogue;
    std::vector<Diagnostic> diagnostics;
  };
  std::optional<Snapshot> snapshot;

  // What an edit did, for the reply.
  struct Applied {
    EditReport report;
    LoadedState state;  // of the file afterwards
    Catalogue catalogue;
    bool unchanged = false;
  };

  // Under `mutex`: the catalogue as last read, read again when the file's
  // size or mtime changed, so that listing does not append the same
  // diagnostics to the errlog again. 500 when it cannot be read.
  const Snapshot& current();

  // `path` relative to the project root (as the page shows scenes).
  [[nodiscard]] std::string relative(const std::filesystem::path& path) const;
  // [{scene, joint, code}] with scenes relative to the root.
  [[nodiscard]] json referencesJson(const std::vector<SceneReference>& references) const;
  // The joints of wire/'s scenes that reference `code`.
  [[nodiscard]] std::vector<SceneReference> referencesTo(std::int32_t code) const;
  // Codes that scenes still reference are not handed out (as `bulge add` does).
  [[nodiscard]] std::vector<std::int32_t> referencedCodes() const;

  // One edit, as the CLI makes it (docs/editing.md): `apply` is an edit of
  // bulgekit/editing.h, run inside editCatalogue() (lock, atomic save, .bak)
  // once the file is checked to be the version `expected` (409 otherwise).
  // `apply` may throw HttpError to refuse; a refused edit is 422, a failed save 500.
  Applied applyEdit(const LoadedState& expected,
                    const std::function<EditReport(Catalogue&)>& apply);

  // The same for an edit that rewrites scenes too (a recode): the catalogue
  // and the scenes `plan` names change in one journalled transaction, as
  // `bulge recode` makes it (docs/projects.md, "Edits that change several
  // files"). `written` gets the scenes whose save succeeded.
  Applied applyProjectEdit(const LoadedState& expected, std::string description,
                           const std::function<EditReport(Catalogue&)>& apply,
                           std::function<ScenePlan(const Catalogue&)> plan,
                           std::vector<SceneToWrite>& written);

  // 428 with the references when scenes reference the definition and the
  // request did not send "confirm": true; `what` names the change.
  void requireConfirm(const std::vector<SceneReference>& references, bool confirmed,
                      const std::string& what) const;

 private:
  [[nodiscard]] HttpError staleError(const LoadedState& now) const;
  [[nodiscard]] std::function<EditOutcome(Catalogue&)> checkedEdit(
      const LoadedState& expected, const std::function<EditReport(Catalogue&)>& apply,
      Applied& applied, std::optional<HttpError>& refusal) const;
  void finishEdit(EditStatus status, const std::string& message, const Catalogue& catalogue,
                  const LoadedState& state, Applied& applied);
};

// The index of `code` in `catalogue`; 404 when it has none (also called only
// for that check).
std::size_t indexOf(const Catalogue& catalogue, std::int32_t code);
// The warnings of an edit, as a JSON array.
[[nodiscard]] json warningsJson(const EditReport& report);

}  // namespace bulgekit::server
