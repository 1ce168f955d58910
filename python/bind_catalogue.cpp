// Catalogues in Python: the format's values, reading, writing and every edit of
// bulgekit/editing.h (docs/python.md, "Catalogues").
#include <pybind11/functional.h>
#include <pybind11/operators.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <optional>
#include <string>

#include "bindings.h"
#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/editing.h"
#include "bulgekit/file_io.h"
#include "bulgekit/format.h"

namespace py = pybind11;

namespace bulgekit::python {
namespace {

// An edit's report as Python sees it: the code it touched and its warnings,
// or EditError with the rule it broke.
EditReport checked(EditReport report) {
  if (!report.ok()) raise(exceptions().edit_error, firstError(report.diagnostics)->message);
  return report;
}

std::string diagnosticRepr(const Diagnostic& d) {
  return "<Diagnostic " + formatDiagnostic("", d).substr(1) + ">";
}

}  // namespace

void bindCatalogue(py::module_& m) {
  py::enum_<Severity>(m, "Severity", "How bad a diagnostic is.")
      .value("WARNING", Severity::kWarning)
      .value("ERROR", Severity::kError);

  py::class_<Diagnostic>(m, "Diagnostic",
                         "What a reader said about its input, and where (line and column from "
                         "1; 0 when it is not about a place in a text).")
      .def_readonly("severity", &Diagnostic::severity)
      .def_readonly("line", &Diagnostic::line)
      .def_readonly("column", &Diagnostic::column)
      .def_readonly("offset", &Diagnostic::offset, "Byte offset into the text that was read.")
      .def_readonly("message", &Diagnostic::message)
      .def_readonly("bulge", &Diagnostic::bulge, "The definition's name, when it was read.")
      .def_readonly("code", &Diagnostic::code, "The definition's code, when it was read.")
      .def(
          "format",
          [](const Diagnostic& d, const std::string& file) { return formatDiagnostic(file, d); },
          py::arg("file"), "`FILE:LINE:COL: error: MESSAGE`, as `bulge check` prints it.")
      .def("__repr__", &diagnosticRepr);

  py::class_<Keypoint>(m, "Keypoint",
                       "`p x y`: where a bulging cluster sits along the bone (p, 0 the joint, 1 "
                       "the child) and where it moves to (x along, y away from the bone).")
      .def(py::init([](double p, double x, double y) {
             return Keypoint{p, x, y};
           }),
           py::arg("p"), py::arg("x"), py::arg("y"))
      .def_readwrite("p", &Keypoint::p)
      .def_readwrite("x", &Keypoint::x)
      .def_readwrite("y", &Keypoint::y)
      .def(py::self == py::self)
      .def("__repr__", [](const Keypoint& k) {
        return "Keypoint(" + formatNumber(k.p) + ", " + formatNumber(k.x) + ", " +
               formatNumber(k.y) + ")";
      });

  py::class_<Section>(m, "Section", "The profile of a bulge at one angle around the bone.")
      .def(py::init([](int angle, std::vector<Keypoint> keypoints) {
             return Section{angle, std::move(keypoints)};
           }),
           py::arg("angle"), py::arg("keypoints"))
      .def_readwrite("angle", &Section::angle)
      .def_readwrite("keypoints", &Section::keypoints)
      .def(py::self == py::self);

  py::class_<Definition>(m, "Definition", "One bulge: a name, a unique code and its sections.")
      .def(py::init([](std::string name, std::int32_t code, std::vector<Section> sections) {
             return Definition{std::move(name), code, std::move(sections)};
           }),
           py::arg("name"), py::arg("code"), py::arg("sections"))
      .def_readwrite("name", &Definition::name)
      .def_readwrite("code", &Definition::code)
      .def_readwrite("sections", &Definition::sections)
      .def("text", &writeDefinition, "The definition in canonical form.")
      .def(py::self == py::self)
      .def("__repr__", [](const Definition& d) {
        return "<Definition \"" + d.name + "\" code " + std::to_string(d.code) + ">";
      });

  py::class_<SkippedText>(m, "SkippedText",
                          "A definition the reader skipped, kept verbatim where it stood.")
      .def_readonly("before", &SkippedText::before,
                    "Index in Catalogue.definitions that it stood before.")
      .def_readonly("text", &SkippedText::text)
      .def_readonly("reason", &SkippedText::reason, "The error that made the reader skip it.");

  py::class_<Catalogue>(m, "Catalogue", "The definitions of one bulge_types file, in file order.")
      .def(py::init<>())
      .def_readwrite("definitions", &Catalogue::definitions)
      .def_readonly("skipped", &Catalogue::skipped)
      .def(
          "find",
          [](const Catalogue& c, std::int32_t code) -> std::optional<Definition> {
            const Definition* d = findDefinition(c, code);
            return d ? std::optional(*d) : std::nullopt;
          },
          py::arg("code"), "The definition with `code` (a copy), or None.")
      .def("check", &checkCatalogue, "The first rule the catalogue breaks, or None.")
      .def("text", &writeCatalogue, "The catalogue as `write_catalogue` spells it.")
      .def("__len__", [](const Catalogue& c) { return c.definitions.size(); })
      .def(py::self == py::self);

  py::class_<ReadResult>(m, "ReadResult", "A catalogue read from text, and what the reader said.")
      .def_readonly("catalogue", &ReadResult::catalogue)
      .def_readonly("diagnostics", &ReadResult::diagnostics)
      .def_property_readonly("ok", &ReadResult::ok, "No definition was skipped.");

  py::class_<EditReport>(m, "EditReport", "What an edit did.")
      .def_readonly("code", &EditReport::code, "The definition edited (for an add: its code).")
      .def_property_readonly(
          "warnings", [](const EditReport& report) { return warningMessages(report.diagnostics); },
          "The edit was made, but e.g. the name is not unique.");

  m.def("read_catalogue", py::overload_cast<std::string_view>(&readCatalogue), py::arg("text"),
        "Reads bulge_types text. Never raises for faulty text: a broken definition is skipped "
        "(kept in Catalogue.skipped) with one error diagnostic, as `bulge check` reports it.");
  m.def(
      "read_catalogue_file",
      [](const std::filesystem::path& path) {
        FileRead file = readFile(path.string());
        if (!file.ok()) raise(exceptions().catalogue_error, firstError(file.diagnostics)->message);
        return readCatalogue(std::make_shared<const std::string>(std::move(file.contents)));
      },
      py::arg("path"), "Reads a bulge_types file; CatalogueError when it cannot be read.");
  m.def("write_catalogue", &writeCatalogue, py::arg("catalogue"),
        "The catalogue's text: skipped definitions verbatim where they stood, the rest in "
        "canonical form. A catalogue read from canonical text is written back byte for byte.");
  m.def(
      "save_catalogue_file",
      [](const std::filesystem::path& path, const Catalogue& catalogue) {
        if (const Status broken = checkCatalogue(catalogue); !broken.ok()) {
          raise(exceptions().catalogue_error, std::string(broken.message()));
        }
        const Status written =
            writeFileAtomically(path.string(), writeCatalogue(catalogue), path.string() + ".bak");
        if (!written.ok()) raise(exceptions().catalogue_error, std::string(written.message()));
      },
      py::arg("path"), py::arg("catalogue"),
      "Writes the catalogue to `path` atomically, keeping the previous file as PATH.bak. For a "
      "project's catalogue use Project.edit, which also locks it and refuses a stale save.");
  m.def("default_catalogue_text", &defaultCatalogueText,
        "The catalogue that ships with bulgekit (Generic, code 5, and the rest).");
  m.def("format_number", &formatNumber, py::arg("value"),
        "A number as the writer spells it (`%.6f` when that reads back exactly).");

  // Every edit of editing.h: in place, all or nothing, EditError on a broken rule.
  m.def(
      "add_definition",
      [](Catalogue& c, const std::string& name, std::optional<std::int64_t> code,
         std::optional<std::int32_t> like, const std::vector<std::int32_t>& reserved) {
        return checked(addDefinition(c, name, code, like, reserved));
      },
      py::arg("catalogue"), py::arg("name"), py::arg("code") = py::none(),
      py::arg("like") = py::none(), py::arg("reserved") = std::vector<std::int32_t>{},
      "Appends a definition: sections copied from `like`, else flat; code `code`, else the next "
      "free one (not in `reserved`).");
  m.def(
      "rename_definition",
      [](Catalogue& c, std::int32_t code, const std::string& name) {
        return checked(renameDefinition(c, code, name));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("name"));
  m.def(
      "recode_definition",
      [](Catalogue& c, std::int32_t code, std::int64_t new_code) {
        return checked(recodeDefinition(c, code, new_code));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("new_code"),
      "Gives a definition a new code. Scenes are not touched: see Project.recode.");
  m.def(
      "replace_definition",
      [](Catalogue& c, std::int32_t code, Definition definition) {
        return checked(replaceDefinition(c, code, std::move(definition)));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("definition"));
  m.def(
      "set_section",
      [](Catalogue& c, std::int32_t code, std::int64_t angle, std::vector<Keypoint> keypoints) {
        return checked(setSection(c, code, angle, std::move(keypoints)));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("angle"), py::arg("keypoints"));
  m.def(
      "remove_section",
      [](Catalogue& c, std::int32_t code, std::int64_t angle) {
        return checked(removeSection(c, code, angle));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("angle"));
  m.def(
      "set_keypoint",
      [](Catalogue& c, std::int32_t code, std::int64_t angle, std::size_t index, Keypoint k) {
        return checked(setKeypoint(c, code, angle, index, k));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("angle"), py::arg("index"),
      py::arg("keypoint"));
  m.def(
      "add_keypoint",
      [](Catalogue& c, std::int32_t code, std::int64_t angle, Keypoint k,
         std::optional<std::size_t> index) {
        return checked(addKeypoint(c, code, angle, k, index));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("angle"), py::arg("keypoint"),
      py::arg("index") = py::none());
  m.def(
      "remove_keypoint",
      [](Catalogue& c, std::int32_t code, std::int64_t angle, std::size_t index) {
        return checked(removeKeypoint(c, code, angle, index));
      },
      py::arg("catalogue"), py::arg("code"), py::arg("angle"), py::arg("index"));
  m.def(
      "remove_definition",
      [](Catalogue& c, std::int32_t code) { return checked(removeDefinition(c, code)); },
      py::arg("catalogue"), py::arg("code"));
  m.def(
      "parse_keypoints",
      [](const std::string& text) {
        KeypointParse parsed = parseKeypoints(text);
        if (!parsed.ok()) raise(exceptions().edit_error, firstError(parsed.diagnostics)->message);
        return parsed.keypoints;
      },
      py::arg("text"), "Keypoints written `p x y; p x y; ...`, as `bulge section` takes them.");
}

}  // namespace bulgekit::python
