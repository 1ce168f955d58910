// bulge import IN -o OUT.glb [--scale S] [--max-influences 4|8] | --list IN [--json]
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "bulgekit/import.h"
#include "command.h"

namespace bulge {
namespace {

struct ImportCommandOptions {
  std::string input;
  std::string output;
  std::optional<double> scale;
  int max_influences = 4;
  bool list = false;
  bool json = false;
};

std::string plural(std::size_t n, const char* word) {
  const std::string_view w(word);
  return fmt::format("{} {}{}", n, w, n == 1 ? "" : (w.ends_with("sh") ? "es" : "s"));
}

void printDiagnosticsOf(const std::vector<bulgekit::Diagnostic>& diagnostics) {
  for (const bulgekit::Diagnostic& d : diagnostics)
    std::cerr << "bulge: " << bulgekit::severityName(d.severity) << ": " << d.message << '\n';
}

void printInventory(const std::string& input, const bulgekit::ImportResult& result) {
  const bulgekit::ImportInventory& inventory = result.inventory;
  std::cout << fmt::format("{} ({}): units: {}, {} m per unit\n", input, inventory.format,
                           inventory.unit_source, inventory.unit_scale);
  std::cout << fmt::format("skeletons: {}\n", inventory.skeletons.size());
  for (const auto& skeleton : inventory.skeletons)
    std::cout << fmt::format("  {}: {} joints, {} with weights\n", skeleton.root, skeleton.joints,
                             skeleton.bones);
  std::cout << fmt::format("meshes: {}\n", inventory.meshes.size());
  for (const auto& mesh : inventory.meshes)
    std::cout << fmt::format(
        "  {}: {} vertices, {} triangles, {} bones{}\n", mesh.name, mesh.vertices, mesh.triangles,
        mesh.bones,
        mesh.blend_shapes ? fmt::format(", {} blend shapes", mesh.blend_shapes) : std::string());
  std::cout << fmt::format("animations: {}\n", inventory.animations.size());
  for (const auto& animation : inventory.animations)
    std::cout << fmt::format("  {}: {:.3f} s, {} channels\n", animation.name, animation.duration,
                             animation.channels);
  std::cout << fmt::format("materials: {}\n", inventory.materials);
  for (const std::string& left : inventory.not_imported)
    std::cout << "not imported: " << left << '\n';
}

void printInventoryJson(const bulgekit::ImportResult& result) {
  const bulgekit::ImportInventory& inventory = result.inventory;
  nlohmann::json out;
  out["format"] = inventory.format;
  out["unit_scale"] = inventory.unit_scale;
  out["unit_source"] = inventory.unit_source;
  out["skeletons"] = nlohmann::json::array();
  for (const auto& s : inventory.skeletons)
    out["skeletons"].push_back({{"root", s.root}, {"joints", s.joints}, {"bones", s.bones}});
  out["meshes"] = nlohmann::json::array();
  for (const auto& m : inventory.meshes)
    out["meshes"].push_back({{"name", m.name},
                             {"vertices", m.vertices},
                             {"triangles", m.triangles},
                             {"bones", m.bones},
                             {"blend_shapes", m.blend_shapes}});
  out["animations"] = nlohmann::json::array();
  for (const auto& a : inventory.animations)
    out["animations"].push_back(
        {{"name", a.name}, {"duration", a.duration}, {"channels", a.channels}});
  out["materials"] = inventory.materials;
  out["not_imported"] = inventory.not_imported;
  std::cout << out.dump(2) << '\n';
}

int runImport(const ImportCommandOptions& options) {
  if (!options.list && options.output.empty()) {
    printError("-o OUT.glb is required (or --list to only see what IN holds)");
    return kExitUsage;
  }
  if (options.list && !options.output.empty()) {
    printError("--list writes nothing; leave out -o");
    return kExitUsage;
  }
  std::string extension = std::filesystem::path(options.output).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (!options.list && extension != ".glb" && extension != ".gltf") {
    printError("-o " + options.output + ": the output must end in .glb or .gltf");
    return kExitUsage;
  }
  bulgekit::ImportOptions import_options;
  import_options.scale = options.scale;
  import_options.max_influences = options.max_influences;
  // --list builds the scene in memory too, so that it counts the joints the
  // import would write; it writes nothing.
  const std::filesystem::path output =
      options.list ? std::filesystem::path("list.glb") : std::filesystem::path(options.output);
  bulgekit::ImportResult result = bulgekit::importModel(options.input, output, import_options);
  printDiagnosticsOf(result.diagnostics);
  if (!result.document) {
    // A file that cannot be opened is an I/O error; one assimp cannot read is faulty input.
    for (const bulgekit::Diagnostic& d : result.diagnostics)
      if (d.severity == bulgekit::Severity::kError && d.message.rfind("cannot read ", 0) == 0)
        return kExitUsage;
    return kExitFaulty;
  }
  if (options.list) {
    if (options.json) {
      printInventoryJson(result);
    } else {
      printInventory(options.input, result);
    }
    return kExitOk;
  }
  if (bulgekit::Status error = bulgekit::saveImport(result, options.output); !error.ok()) {
    printError(error.message());
    return kExitUsage;
  }
  std::size_t vertices = 0;
  for (const auto& mesh : result.inventory.meshes) vertices += mesh.vertices;
  std::size_t joints = 0;
  for (const auto& skeleton : result.inventory.skeletons)
    joints += static_cast<std::size_t>(skeleton.joints);
  std::cout << fmt::format("wrote {}: {} ({} vertices), {} ({} joints), {}, {}; {} m per unit\n",
                           options.output, plural(result.inventory.meshes.size(), "mesh"), vertices,
                           plural(result.inventory.skeletons.size(), "skeleton"), joints,
                           plural(result.inventory.animations.size(), "animation"),
                           plural(result.textures.size(), "texture"), result.scale);
  for (const auto& texture : result.textures)
    std::cout << fmt::format(
        "  texture {}\n",
        (std::filesystem::path(options.output).parent_path() / texture.uri).string());
  for (const std::string& left : result.inventory.not_imported)
    std::cout << "  not imported: " << left << '\n';
  if (result.vertices_lost_weight > 0)
    std::cout << fmt::format("  {} vertices lost influences beyond {}\n",
                             result.vertices_lost_weight, options.max_influences);
  return kExitOk;
}

void setupImport(CLI::App& app) {
  auto options = std::make_shared<ImportCommandOptions>();
  CLI::App* command = app.add_subcommand(
      "import", "Import a character from FBX, COLLADA, X, B3D or any format assimp reads");
  command->footer(
      "Reads IN with assimp and writes a glTF 2.0 scene: meshes with skin weights,\n"
      "the joints with their bind pose, every animation, base colours and textures\n"
      "(copied beside OUT), in metres. Joint names are kept, so `bulge assign` works\n"
      "on them at once. What glTF or bulge cannot take (cameras, lights, blend\n"
      "shapes) is listed. docs/import.md has the rules.\n\n"
      "Example:\n  bulge import hero.fbx -o wire/hero.glb\n"
      "  bulge import --list hero.fbx\n"
      "  bulge import old.x -o wire/old.glb --scale 0.01 --max-influences 8");
  command->add_option("IN", options->input, "The model file (.fbx, .dae, .x, .b3d, ...)")
      ->required();
  command->add_option("-o,--output", options->output, "OUT.glb (or .gltf)");
  command->add_flag("--list", options->list,
                    "Print the skeletons, meshes and animations of IN; write nothing");
  command->add_flag("--json", options->json, "With --list: print it as JSON");
  command->add_option("--scale", options->scale,
                      "Metres per unit of IN (default: from the file, else 1)");
  command->add_option("--max-influences", options->max_influences,
                      "Joint influences kept per vertex: 4 (default) or 8");
  command->callback([options] { exitCode() = runImport(*options); });
}

BULGE_COMMAND(225, setupImport);

}  // namespace
}  // namespace bulge
