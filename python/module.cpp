// `import bulgekit`: the module, its exception hierarchy and its parts.
#include <pybind11/pybind11.h>

#include "bindings.h"

namespace py = pybind11;

namespace bulgekit::python {

namespace {
Exceptions* g_exceptions = nullptr;
}

const Exceptions& exceptions() {
  return *g_exceptions;
}

void raise(const py::object& type, const std::string& message) {
  PyErr_SetString(type.ptr(), message.c_str());
  throw py::error_already_set();
}

void raise(const py::object& type, const std::vector<Diagnostic>& diagnostics) {
  const Diagnostic* error = firstError(diagnostics);
  raise(type, error != nullptr ? error->message : std::string());
}

}  // namespace bulgekit::python

PYBIND11_MODULE(bulgekit, module) {
  using namespace bulgekit::python;
  module.doc() =
      "Muscle bulges for skeleton joints, after Alias's Character Builder: the bulge_types "
      "catalogue format, projects, glTF scenes and the deformer. See docs/python.md.";
  module.attr("__version__") = BULGEKIT_VERSION;

  // Created once and kept for the life of the interpreter, as pybind11's own
  // exception types are.
  static Exceptions made;
  auto make = [&module](const char* name, const py::object& base, const char* doc) {
    py::object type = py::reinterpret_steal<py::object>(PyErr_NewExceptionWithDoc(
        (std::string("bulgekit.") + name).c_str(), doc, base.ptr(), nullptr));
    module.attr(name) = type;
    return type;
  };
  made.bulge_error = make("BulgeError", py::reinterpret_borrow<py::object>(PyExc_Exception),
                          "Base of every error bulgekit raises.");
  made.catalogue_error = make("CatalogueError", made.bulge_error,
                              "A catalogue file could not be read or written, or is invalid.");
  made.edit_error = make("EditError", made.bulge_error,
                         "An edit broke a rule of the format; the catalogue is unchanged. The "
                         "message is the one the `bulge` command prints after 'refused: '.");
  made.confirmation_required =
      make("ConfirmationRequired", made.edit_error,
           "The edit changes definitions that scenes reference; pass yes=True to go ahead. "
           "`references` lists them.");
  made.project_error =
      make("ProjectError", made.bulge_error, "No project was found, or one could not be made.");
  made.scene_error =
      make("SceneError", made.bulge_error, "A scene could not be read, changed, bound or written.");
  made.deform_error = make("DeformError", made.bulge_error,
                           "Arrays of the wrong shape or type, or a mesh that could not be bound.");
  g_exceptions = &made;

  bindCatalogue(module);
  bindProject(module);
  bindScene(module);
  bindDeformer(module);
  bindRebake(module);
}
