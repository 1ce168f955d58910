// bulgekit/rebake.h: SHA-256 against the FIPS 180-4 examples, the canonical-text hash of a
// definition, the provenance record's round trip and its refusals, output patterns, plans,
// and a record stamped into a real scene file and read back (docs/rebake.md, docs/farm.md).
#include "bulgekit/rebake.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "bulgekit/format.h"
#include "bulgekit/project.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;

// The read's error, empty when there is none.
template <typename Read>
std::string errorOf(const Read& read) {
  const Diagnostic* error = firstError(read.diagnostics);
  return error ? error->message : std::string();
}

TEST(Sha256, MatchesTheStandardsExamples) {
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  // Lengths around the padding boundary (55, 56, 64 bytes) give distinct digests.
  EXPECT_NE(sha256Hex(std::string(55, 'x')), sha256Hex(std::string(56, 'x')));
  EXPECT_EQ(sha256Hex(std::string(64, 'a')),
            "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb");
}

const char* const kBiceps =
    "bulge: \"Biceps\" code: 2\nangle: 0\n0.000000 0.000000 0.000000\n"
    "0.500000 0.500000 0.200000\n1.000000 1.000000 0.000000\n";

TEST(DefinitionHash, IgnoresSpellingButNotValues) {
  const ReadResult canonical = readCatalogue(kBiceps);
  ASSERT_TRUE(canonical.ok());
  const std::string hash = definitionHash(canonical.catalogue.definitions.at(0));
  EXPECT_EQ(hash, sha256Hex(kBiceps)) << "the hash is of the canonical text";
  const ReadResult spaced =
      readCatalogue("bulge:  \"Biceps\"   code: 2\n\nangle: 0\n0 0 0\n0.5   0.5 0.2   \n1 1 0\n\n");
  ASSERT_TRUE(spaced.ok());
  EXPECT_EQ(definitionHash(spaced.catalogue.definitions.at(0)), hash);
  const ReadResult changed =
      readCatalogue("bulge: \"Biceps\" code: 2\nangle: 0\n0 0 0\n0.5 0.5 0.25\n1 1 0\n");
  ASSERT_TRUE(changed.ok());
  EXPECT_NE(definitionHash(changed.catalogue.definitions.at(0)), hash);
  const ReadResult renamed =
      readCatalogue("bulge: \"Biceps long\" code: 2\nangle: 0\n0 0 0\n0.5 0.5 0.2\n1 1 0\n");
  ASSERT_TRUE(renamed.ok());
  EXPECT_NE(definitionHash(renamed.catalogue.definitions.at(0)), hash);
}

BakeProvenance sampleRecord() {
  BakeProvenance p;
  p.scene = "arm.gltf";
  p.content.sha256 = sha256Hex("scene");
  p.content.resources = {{"arm.bin", sha256Hex("bin")}};
  p.definitions = {{2, "Biceps", sha256Hex("two")}, {5, "Generic", sha256Hex("five")}};
  p.tolerance = 0.0005;
  p.fps = 0;
  p.quantize = true;
  return p;
}

TEST(ProvenanceJson, RoundTrips) {
  const BakeProvenance p = sampleRecord();
  const ProvenanceRead read = parseProvenanceJson(provenanceJson(p));
  ASSERT_TRUE(read.provenance) << errorOf(read);
  EXPECT_EQ(*read.provenance, p);
}

TEST(ProvenanceJson, RefusesBrokenRecordsNamingTheField) {
  const auto error = [](const std::string& json) { return errorOf(parseProvenanceJson(json)); };
  EXPECT_EQ(error("not json"), "the record is not valid JSON");
  EXPECT_EQ(error("[]"), "asset.extras.bulgekit is not an object");
  std::string text = provenanceJson(sampleRecord());
  const auto with = [&text](const std::string& from, const std::string& to) {
    std::string changed = text;
    const std::size_t at = changed.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return changed.replace(at, from.size(), to);
  };
  EXPECT_EQ(error(with("\"version\": 1", "\"version\": 2")),
            "version 2 is not 1, the one this bulgekit reads");
  EXPECT_EQ(error(with("\"scene_sha256\": \"", "\"scene_sha256\": \"x")),
            "scene_sha256 is missing or not a SHA-256 in hexadecimal");
  EXPECT_EQ(error(with("\"quantize\": true", "\"quantize\": 1")),
            "options.quantize is missing or not true/false");
  EXPECT_EQ(error(with("\"code\": 2", "\"code\": \"2\"")),
            "definitions holds an entry without a whole-number code and a text sha256");
}

TEST(OutputFor, FillsThePatternFromTheProject) {
  const fs::path project = "/studio/hero";
  const fs::path scene = "/studio/hero/wire/arm.gltf";
  EXPECT_EQ(outputFor(project, scene, kDefaultOutputPattern), "/studio/hero/out/arm_bulged.glb");
  EXPECT_EQ(outputFor(project, scene, "baked/{name}.gltf"), "/studio/hero/baked/arm.gltf");
  EXPECT_EQ(outputFor(project, scene, "/farm/{name}/../x_{name}.glb"), "/farm/x_arm.glb");
  std::string error;
  EXPECT_FALSE(outputFor(project, scene, "{project}/{scene}.glb", &error));
  EXPECT_NE(error.find("'{scene}', which is not {project} or {name}"), std::string::npos) << error;
  EXPECT_FALSE(outputFor(project, scene, "{project}/{name", &error));
  EXPECT_NE(error.find("'{name'"), std::string::npos) << error;
}

TEST(Plan, WritesOneLinePerStaleTargetAndReadsItBack) {
  RebakeSettings settings;
  settings.fps = 30;
  settings.quantize = true;
  BakeTarget stale{
      "/p", "/p/wire/a.gltf", "/p/out/a_bulged.glb", {{StaleCause::kMissingOutput, "no bake"}}};
  BakeTarget fresh{"/p", "/p/wire/b.gltf", "/p/out/b_bulged.glb", {}};
  BakeTarget second = stale;
  second.scene = "/p/wire/c.gltf";
  const std::string plan = writePlan({stale, fresh, second}, settings);
  EXPECT_EQ(std::count(plan.begin(), plan.end(), '\n'), 2);
  const PlanTaskRead two = readPlanTask(plan, "plan", 2);
  ASSERT_TRUE(two.task) << errorOf(two);
  EXPECT_EQ(two.task_count, 2u);
  EXPECT_EQ(two.task->target.scene, "/p/wire/c.gltf");
  EXPECT_EQ(two.task->target.output, "/p/out/a_bulged.glb");
  EXPECT_EQ(two.task->settings.fps, 30);
  EXPECT_TRUE(two.task->settings.quantize);
  EXPECT_EQ(errorOf(readPlanTask(plan, "plan", 3)),
            "plan: there is no task 3: the plan has 2 (tasks are numbered from 1)");
  EXPECT_EQ(errorOf(readPlanTask(plan, "plan", 0)),
            "plan: there is no task 0: the plan has 2 (tasks are numbered from 1)");
  EXPECT_EQ(errorOf(readPlanTask("{\"project\": \"rel\"}\n", "p", 1)),
            "p:1: error: \"project\" is missing or not an absolute path");
  EXPECT_EQ(errorOf(readPlanTask("nope\n", "p", 1)),
            "p:1: error: not a JSON object (a plan is written by bulge rebake --plan)");
}

// A real project: the demo arm baked, its record read back from the file, and each kind of
// change seen by staleReasons().
TEST(StaleReasons, FollowTheRecordOfARealBake) {
  const fs::path root = fs::temp_directory_path() / ("rebake_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const InitResult init = initProject(root);
  ASSERT_TRUE(init.ok());
  SceneDocument arm = makeDemoArmScene();
  BulgeAttributes biceps;
  biceps.code = 2;
  ASSERT_TRUE(assignBulge(arm, "shoulder", biceps).ok());
  ASSERT_TRUE(saveScene(arm, root / "wire" / "arm.gltf").ok());
  const LoadResult load = loadCatalogue(projectCatalogue(init.project));
  ASSERT_TRUE(load.ok());
  const Catalogue& catalogue = load.read.catalogue;
  RebakeSettings settings;
  StaleScan scan = findBakes({root}, settings);
  ASSERT_TRUE(scan.ok());
  ASSERT_EQ(scan.targets.size(), 1u);
  const BakeTarget target = scan.targets[0];
  EXPECT_EQ(target.output, init.project.root / "out" / "arm_bulged.glb");
  ASSERT_EQ(target.reasons.size(), 1u);
  EXPECT_EQ(target.reasons[0].cause, StaleCause::kMissingOutput);

  const RebakeResult result = rebake(scan.targets, settings);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result.bakes.size(), 1u);
  EXPECT_TRUE(staleReasons(target.scene, target.output, catalogue, settings).empty());

  const ProvenanceRead read = readProvenance(target.output);
  ASSERT_TRUE(read.provenance) << errorOf(read);
  std::ifstream in(target.scene, std::ios::binary);
  const std::string scene_bytes((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(read.provenance->content.sha256, sha256Hex(scene_bytes));
  ASSERT_EQ(read.provenance->definitions.size(), 1u);
  EXPECT_EQ(read.provenance->definitions[0].code, 2);
  EXPECT_EQ(read.provenance->tool_version, kToolVersion);

  RebakeSettings other = settings;
  other.tolerance = 0.01;
  std::vector<StaleReason> reasons = staleReasons(target.scene, target.output, catalogue, other);
  ASSERT_EQ(reasons.size(), 1u);
  EXPECT_EQ(reasons[0].cause, StaleCause::kOptions);
  EXPECT_EQ(reasons[0].message, "baked with --tolerance 0.001, asked for --tolerance 0.01");

  Catalogue without = catalogue;
  std::erase_if(without.definitions, [](const Definition& d) { return d.code == 2; });
  reasons = staleReasons(target.scene, target.output, without, settings);
  ASSERT_EQ(reasons.size(), 1u);
  EXPECT_EQ(reasons[0].cause, StaleCause::kDefinitionMissing);
  EXPECT_EQ(reasons[0].code, 2);

  Catalogue edited = catalogue;
  for (Definition& d : edited.definitions) {
    if (d.code == 2) d.sections.at(0).keypoints.at(1).y += 0.01;
  }
  reasons = staleReasons(target.scene, target.output, edited, settings);
  ASSERT_EQ(reasons.size(), 1u);
  EXPECT_EQ(reasons[0].cause, StaleCause::kDefinitionChanged);

  {
    std::ofstream append(target.scene, std::ios::app);
    append << ' ';
  }
  reasons = staleReasons(target.scene, target.output, catalogue, settings);
  ASSERT_EQ(reasons.size(), 1u);
  EXPECT_EQ(reasons[0].cause, StaleCause::kSceneChanged);
  fs::remove_all(root);
}

}  // namespace
}  // namespace bulgekit
