// The pieces of the Python module (docs/python.md), one file per part of the
// library, registered by module.cpp. Errors cross into Python as the
// exceptions declared here; nothing else throws.
#pragma once

#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "bulgekit/diagnostic.h"

namespace bulgekit::python {

// The exception hierarchy (docs/python.md): BulgeError and one subclass per part.
struct Exceptions {
  pybind11::object bulge_error;
  pybind11::object catalogue_error;
  pybind11::object edit_error;
  pybind11::object confirmation_required;
  pybind11::object project_error;
  pybind11::object scene_error;
  pybind11::object deform_error;
};
const Exceptions& exceptions();

// Raises `type` (one of exceptions()) with `message`.
[[noreturn]] void raise(const pybind11::object& type, const std::string& message);
// Raises `type` with the message of the first error among `diagnostics` (docs/house-style.md,
// "Results"): a failed result of the library.
[[noreturn]] void raise(const pybind11::object& type, const std::vector<Diagnostic>& diagnostics);

void bindCatalogue(pybind11::module_& module);
void bindProject(pybind11::module_& module);
void bindScene(pybind11::module_& module);
void bindDeformer(pybind11::module_& module);
void bindRebake(pybind11::module_& module);

}  // namespace bulgekit::python
