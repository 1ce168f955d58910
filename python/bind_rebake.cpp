// Stale bakes and rebakes in Python (docs/python.md, "Rebakes"; docs/rebake.md).
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "bulgekit/rebake.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace bulgekit::python {
namespace {

RebakeSettings settingsOf(const std::string& output_pattern, double tolerance, double fps,
                          bool quantize, unsigned jobs) {
  if (!(tolerance > 0)) {
    raise(exceptions().scene_error,
          "tolerance must be greater than 0 (a fraction of each bulge's factor)");
  }
  if (!(fps >= 0)) raise(exceptions().scene_error, "fps must not be negative");
  RebakeSettings settings;
  settings.output_pattern = output_pattern;
  settings.tolerance = tolerance;
  settings.fps = fps;
  settings.quantize = quantize;
  settings.jobs = jobs;
  return settings;
}

// The scan, with every error raised as ProjectError (a folder that is not a project, a
// catalogue that cannot be read, a bad pattern, clashing outputs).
StaleScan scanOrRaise(const std::vector<fs::path>& projects, const RebakeSettings& settings) {
  StaleScan scan;
  {
    py::gil_scoped_release released;
    scan = findBakes(projects, settings);
  }
  if (!scan.ok()) {
    std::string message;
    for (const Diagnostic& d : scan.diagnostics) {
      if (d.severity == Severity::kError) message += (message.empty() ? "" : "\n") + d.message;
    }
    raise(exceptions().project_error, message);
  }
  return scan;
}

}  // namespace

void bindRebake(py::module_& m) {
  py::class_<StaleReason>(m, "StaleReason", "One reason why a bake is stale (docs/rebake.md).")
      .def_property_readonly(
          "cause", [](const StaleReason& r) { return std::string(staleCauseName(r.cause)); },
          "'missing_output', 'no_provenance', 'tool_version', 'options', 'scene_changed', "
          "'definition_changed' or 'definition_missing'.")
      .def_readonly("message", &StaleReason::message, "What differs, for people.")
      .def_readonly("code", &StaleReason::code, "The definition's code, for the definition causes.")
      .def("__repr__", [](const StaleReason& r) {
        return "<StaleReason " + std::string(staleCauseName(r.cause)) + ": " + r.message + ">";
      });

  py::class_<BakeTarget>(m, "BakeTarget", "One scene of a project, its bake and why it is stale.")
      .def_readonly("project", &BakeTarget::project, "The project's root.")
      .def_readonly("scene", &BakeTarget::scene)
      .def_readonly("output", &BakeTarget::output, "Where its bake goes.")
      .def_readonly("reasons", &BakeTarget::reasons, "Empty when the bake is fresh.")
      .def_property_readonly("stale", &BakeTarget::stale)
      .def("__repr__", [](const BakeTarget& t) {
        return "<BakeTarget " + t.scene.string() + (t.stale() ? " (stale)>" : " (fresh)>");
      });

  py::class_<TargetBake>(m, "TargetBake", "One bake done by rebake().")
      .def_readonly("target", &TargetBake::target)
      .def_readonly("ok", &TargetBake::ok)
      .def_readonly("diagnostics", &TargetBake::diagnostics, "The scene's and the bake's.")
      .def_readonly("morph_targets", &TargetBake::morph_targets)
      .def_readonly("keys", &TargetBake::keys, "Weight keyframes written.");

  py::class_<RebakeResult>(m, "RebakeResult", "What rebake() did.")
      .def_readonly("bakes", &RebakeResult::bakes, "One per stale bake, in scan order.")
      .def_property_readonly("ok", &RebakeResult::ok, "Every stale bake was baked.");

  m.def(
      "stale_bakes",
      [](const std::vector<fs::path>& projects, const std::string& output_pattern, double tolerance,
         double fps, bool quantize) {
        return scanOrRaise(projects, settingsOf(output_pattern, tolerance, fps, quantize, 0))
            .targets;
      },
      py::arg("projects"), py::kw_only(),
      py::arg("output_pattern") = std::string(kDefaultOutputPattern), py::arg("tolerance") = 0.001,
      py::arg("fps") = 0.0, py::arg("quantize") = false,
      "Every scene of each project's wire/ folder with its output and why its bake is stale\n"
      "(empty reasons: fresh), as `bulge rebake --dry-run` lists them. Raises ProjectError\n"
      "for a folder that is not a project, an unreadable catalogue or clashing outputs.");

  m.def(
      "rebake",
      [](const std::vector<fs::path>& projects, const std::string& output_pattern, double tolerance,
         double fps, bool quantize, unsigned jobs, const std::optional<py::function>& progress) {
        const RebakeSettings settings = settingsOf(output_pattern, tolerance, fps, quantize, jobs);
        const StaleScan scan = scanOrRaise(projects, settings);
        std::optional<py::error_already_set> raised;
        RebakeResult result;
        {
          py::gil_scoped_release released;
          result =
              bulgekit::rebake(scan.targets, settings,
                               [&](std::size_t done, std::size_t total, const TargetBake& bake) {
                                 if (!progress) return;
                                 py::gil_scoped_acquire acquired;
                                 if (raised) return;
                                 try {
                                   (*progress)(done, total, bake.target.scene);
                                 } catch (py::error_already_set& error) {
                                   raised.emplace(std::move(error));
                                 }
                               });
        }
        if (raised) throw std::move(*raised);
        if (!result.ok() && hasErrors(result.diagnostics)) {
          raise(exceptions().project_error, firstError(result.diagnostics)->message);
        }
        return result;
      },
      py::arg("projects"), py::kw_only(),
      py::arg("output_pattern") = std::string(kDefaultOutputPattern), py::arg("tolerance") = 0.001,
      py::arg("fps") = 0.0, py::arg("quantize") = false, py::arg("jobs") = 0u,
      py::arg("progress") = py::none(),
      "Bakes again every stale bake of the projects, `jobs` at a time (0: one per core), as\n"
      "`bulge rebake` does, with the GIL released. `progress(done, total, scene)` is called\n"
      "after each bake. A bake that fails does not raise: its TargetBake has ok False and its\n"
      "diagnostics; RebakeResult.ok says whether all were baked.");

  m.def(
      "bake_provenance",
      [](const fs::path& output) -> py::object {
        const ProvenanceRead read = readProvenance(output);
        if (!read.provenance) {
          if (read.missing) raise(exceptions().scene_error, firstError(read.diagnostics)->message);
          return py::none();
        }
        return py::module_::import("json").attr("loads")(provenanceJson(*read.provenance));
      },
      py::arg("output"),
      "The record in a bake's asset.extras.bulgekit as a dict (docs/rebake.md), or None when\n"
      "it has none or an unreadable one. Raises SceneError when there is no file.");
}

}  // namespace bulgekit::python
