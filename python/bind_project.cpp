// Projects in Python: finding and making them, their catalogue's safe edits
// with the confirmation rule as an argument, and the scenes that reference it
// (docs/python.md, "Projects").
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bindings.h"
#include "bulgekit/editing.h"
#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "bulgekit/project.h"
#include "bulgekit/references.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace bulgekit::python {
namespace {

std::string statusName(EditStatus status) {
  switch (status) {
    case EditStatus::kSaved:
      return "saved";
    case EditStatus::kUnchanged:
      return "unchanged";
    case EditStatus::kRefused:
      return "refused";
    case EditStatus::kInvalid:
      return "invalid";
    case EditStatus::kFailed:
      return "failed";
  }
  return "failed";
}

// The catalogue as it is on disk now, without side effects: what a
// confirmation is asked about (the CLI's rule, docs/editing.md).
Catalogue peek(const CatalogueFile& file) {
  std::error_code ec;
  if (!fs::exists(file.path, ec) && file.install_default) {
    return readCatalogue(defaultCatalogueText()).catalogue;
  }
  FileRead read = readFile(file.path.string());
  if (!read.ok()) raise(exceptions().catalogue_error, firstError(read.diagnostics)->message);
  return readCatalogue(std::make_shared<const std::string>(std::move(read.contents))).catalogue;
}

struct EditSummary {
  std::string status;
  std::vector<std::string> warnings;
  std::vector<Diagnostic> diagnostics;  // what the load inside the edit read
  std::size_t preserved_skipped = 0;
};

// Calls the Python edit `fn` on `catalogue`; a Python exception it raises is
// kept in `raised` (to be raised again once the lock is released) and refuses.
EditOutcome callEdit(const py::function& fn, Catalogue& catalogue,
                     std::optional<py::error_already_set>& raised) {
  try {
    fn(py::cast(&catalogue, py::return_value_policy::reference));
  } catch (py::error_already_set& error) {
    raised.emplace(std::move(error));
    return EditOutcome::refuse("the edit raised an exception");
  }
  return EditOutcome::save();
}

EditSummary editProject(const Project& project, const py::function& fn,
                        const std::vector<std::int32_t>& touched_codes, bool yes) {
  const CatalogueFile file = projectCatalogue(project);
  std::vector<SceneReference> references;
  if (!touched_codes.empty()) {
    const ReferenceScan scan = scanReferences(project.wire());
    for (const SceneReference& reference : scan.references) {
      if (std::find(touched_codes.begin(), touched_codes.end(), reference.code) !=
          touched_codes.end()) {
        references.push_back(reference);
      }
    }
  }
  if (!references.empty()) {
    // As `bulge` does: an edit that would be refused is refused before anyone
    // is asked, then the change to referenced definitions needs yes=True.
    Catalogue trial = peek(file);
    std::optional<py::error_already_set> raised;
    (void)callEdit(fn, trial, raised);
    if (raised) throw std::move(*raised);
    if (!yes) {
      std::string listed;
      for (const SceneReference& r : references) {
        listed += fmt::format("\n  {} joint {} (code {})",
                              fs::relative(r.scene, project.root).string(), r.joint, r.code);
      }
      py::object error = exceptions().confirmation_required(fmt::format(
          "the change reaches {} joint{} in the project's scenes; pass yes=True to go ahead:{}",
          references.size(), references.size() == 1 ? "" : "s", listed));
      error.attr("references") = py::cast(references);
      PyErr_SetObject(exceptions().confirmation_required.ptr(), error.ptr());
      throw py::error_already_set();
    }
  }
  std::optional<py::error_already_set> raised;
  EditResult result;
  {
    // The transaction holds the catalogue's lock; the Python callable runs
    // inside it with the GIL held, as it needs.
    result =
        editCatalogue(file, [&](Catalogue& catalogue) { return callEdit(fn, catalogue, raised); });
  }
  if (raised) throw std::move(*raised);
  if (!result.ok()) {
    const py::object& type = result.status == EditStatus::kFailed ? exceptions().catalogue_error
                                                                  : exceptions().edit_error;
    raise(type, result.diagnostics);
  }
  return {statusName(result.status), warningMessages(result.diagnostics),
          result.load.read.diagnostics, result.preserved_skipped};
}

ProjectQuery query(std::optional<fs::path> project_dir, std::optional<fs::path> start) {
  ProjectQuery q;
  q.project_dir = std::move(project_dir);
  q.start = std::move(start);
  return q;
}

}  // namespace

void bindProject(py::module_& m) {
  py::class_<SceneReference>(m, "SceneReference", "A joint of a scene that references a code.")
      .def_readonly("scene", &SceneReference::scene)
      .def_readonly("joint", &SceneReference::joint)
      .def_readonly("code", &SceneReference::code)
      .def("__repr__", [](const SceneReference& r) {
        return fmt::format("<SceneReference {} joint {} code {}>", r.scene.string(), r.joint,
                           r.code);
      });

  py::class_<EditSummary>(m, "EditSummary", "What Project.edit did.")
      .def_readonly("status", &EditSummary::status, "'saved' or 'unchanged'.")
      .def_readonly("warnings", &EditSummary::warnings)
      .def_readonly("diagnostics", &EditSummary::diagnostics,
                    "What reading the catalogue inside the edit said (skipped definitions, ...).")
      .def_readonly("preserved_skipped", &EditSummary::preserved_skipped,
                    "Skipped definitions written back verbatim.");

  py::class_<Project>(m, "Project",
                      "An Alias-style project folder: misc_data/bulge_types, misc_data/errlog "
                      "and wire/ (scenes).")
      .def(py::init(
               [](const fs::path& root) { return Project{fs::absolute(root).lexically_normal()}; }),
           py::arg("root"))
      .def_readonly("root", &Project::root)
      .def_property_readonly("misc_data", &Project::miscData)
      .def_property_readonly("wire", &Project::wire)
      .def_property_readonly("catalogue_path", &Project::catalogue)
      .def_property_readonly("errlog_path", &Project::errlog)
      .def(
          "load",
          [](const Project& p) {
            LoadResult load = loadCatalogue(projectCatalogue(p));
            if (!load.ok()) raise(exceptions().catalogue_error, load.diagnostics);
            return load.read;
          },
          "Loads the catalogue as every `bulge` command does: the default is installed when "
          "missing, and every diagnostic is appended to the errlog.")
      .def(
          "references",
          [](const Project& p, std::optional<std::int32_t> code) {
            const ReferenceScan scan = scanReferences(p.wire());
            return code ? referencesTo(scan, *code) : scan.references;
          },
          py::arg("code") = py::none(),
          "The joints of the scenes in wire/ that reference `code` (every code when None).")
      .def("edit", &editProject, py::arg("fn"),
           py::arg("touched_codes") = std::vector<std::int32_t>{}, py::arg("yes") = false,
           "Runs `fn(catalogue)` in one safe transaction (lock, stale check, atomic write, .bak). "
           "`fn` edits the catalogue in place, e.g. with bulgekit.rename_definition. When scenes "
           "reference any of `touched_codes`, the edit is refused with ConfirmationRequired "
           "unless yes=True, as `bulge` refuses without --yes. An exception `fn` raises leaves "
           "the file unchanged and is raised again.");

  m.def(
      "find_project",
      [](std::optional<fs::path> project_dir, std::optional<fs::path> start) {
        ProjectLookup lookup = findProject(query(std::move(project_dir), std::move(start)));
        if (!lookup.ok()) raise(exceptions().project_error, lookup.diagnostics);
        return *lookup.project;
      },
      py::arg("project_dir") = py::none(), py::arg("start") = py::none(),
      "Finds the project as `bulge` does: `project_dir`, else $BULGE_PROJECT, else the nearest "
      "folder at or above `start` (the current one by default) that holds misc_data/.");
  m.def(
      "init_project",
      [](const fs::path& dir) {
        InitResult init = initProject(dir);
        if (!init.ok()) raise(exceptions().project_error, init.diagnostics);
        return init.project;
      },
      py::arg("dir"), "Makes `dir` a project (as `bulge init`); what exists is left as it is.");
}

}  // namespace bulgekit::python
