// Edits that change several files: the journal, finishing and undoing an
// interrupted edit, hostile journals, and stale scene saves (bulgekit/journal.h).
// The journals here are written by hand from docs/projects.md, so that the
// documented format is what the code reads.
#include "bulgekit/journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bulgekit/editing.h"
#include "bulgekit/format.h"
#include "bulgekit/project.h"
#include "bulgekit/scene.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;
using testing::firstErrorOf;
using testing::readText;
using testing::writeText;

// A minimal skinned glTF: one triangle, joints shoulder -> elbow -> wrist,
// shoulder and elbow bulged with CODE.
std::string sceneText(int code) {
  return fmt::format(
      R"({{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,1]}}],
"nodes":[{{"name":"arm","mesh":0,"skin":0}},
{{"name":"shoulder","children":[2],"extras":{{"bulge_code":{0}}}}},
{{"name":"elbow","translation":[0.3,0,0],"children":[3],"extras":{{"bulge_code":{0}}}}},
{{"name":"wrist","translation":[0.26,0,0]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"JOINTS_0":1,"WEIGHTS_0":2}}}}]}}],
"skins":[{{"joints":[1,2,3],"inverseBindMatrices":3}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5121,"count":3,"type":"VEC4"}},
{{"bufferView":2,"componentType":5126,"count":3,"type":"VEC4"}},
{{"bufferView":3,"componentType":5126,"count":3,"type":"MAT4"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":12}},
{{"buffer":0,"byteOffset":48,"byteLength":48}},{{"buffer":0,"byteOffset":96,"byteLength":192}}],
"buffers":[{{"byteLength":288,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAEAAAECAAABAAAAAAAAPwAAAD8AAAAAAAAAAAAAAD8AAAA/AAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAJqZmb4AAAAAAAAAAAAAgD8AAIA/AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAAAApXA+/AAAAAAAAAAAAAIA/"}}]}}
)",
      code);
}

// The codes the scene's joints reference, in node order.
std::vector<std::int32_t> codesIn(const fs::path& scene) {
  SceneLoadResult loaded = loadScene(scene);
  EXPECT_TRUE(loaded.document.has_value()) << scene;
  std::vector<std::int32_t> codes;
  if (!loaded.document) return codes;
  for (const BulgeReference& reference : bulgeReferences(*loaded.document)) {
    codes.push_back(reference.code);
  }
  return codes;
}

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += i + 1 < bytes.size() ? kAlphabet[v >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

nlohmann::json stateOf(const std::string& bytes) {
  const LoadedState state = contentState(bytes);
  return {{"size", state.size}, {"fnv1a", fmt::format("{:016x}", state.hash)}};
}

nlohmann::json bytesOf(const std::string& bytes) {
  nlohmann::json out = stateOf(bytes);
  out["base64"] = base64(bytes);
  return out;
}

bool anyJournalFile(const fs::path& dir) {
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name == ".bulge_journal" || name.find("bulge-journal") != std::string::npos) return true;
  }
  return false;
}

class JournalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    root_ = testing::makeScratchDir("journal_" + name);
    ASSERT_TRUE(initProject(root_).ok());
    project_ = Project{root_};
    old_catalogue_ = readText(project_.catalogue());
    Catalogue recoded = readCatalogue(old_catalogue_).catalogue;
    ASSERT_TRUE(recodeDefinition(recoded, 5, 105).ok());
    new_catalogue_ = writeCatalogue(recoded);
    for (const char* name : {"a.gltf", "b.gltf"}) writeText(project_.wire() / name, sceneText(5));
    old_scene_ = sceneText(5);
  }

  // A journal as docs/projects.md describes it, of a recode 5 -> 105 of
  // wire/a.gltf and wire/b.gltf stopped after step 5: each scene has its new
  // content beside it (saved by saveScene, as the edit does) and a link to its
  // old content; nothing else has changed.
  nlohmann::json writeInterruptedJournal() {
    nlohmann::json scenes = nlohmann::json::array();
    for (const char* name : {"a.gltf", "b.gltf"}) {
      const fs::path scene = project_.wire() / name;
      SceneLoadResult loaded = loadScene(scene);
      EXPECT_TRUE(loaded.document);
      for (const char* joint : {"shoulder", "elbow"}) {
        BulgeAttributes attributes;
        attributes.code = 105;
        EXPECT_TRUE(assignBulge(*loaded.document, joint, attributes).ok());
      }
      const std::string new_name = fmt::format(".bulge-journal.0123456789abcdef.new.{}", name);
      const std::string old_name = fmt::format(".bulge-journal.0123456789abcdef.old.{}", name);
      EXPECT_TRUE(saveScene(*loaded.document, project_.wire() / new_name).ok());
      EXPECT_EQ(::link(scene.c_str(), (project_.wire() / old_name).c_str()), 0);
      new_scene_ = readText(project_.wire() / new_name);
      scenes.push_back({{"path", fmt::format("wire/{}", name)},
                        {"create", false},
                        {"before", stateOf(old_scene_)},
                        {"after", stateOf(new_scene_)},
                        {"new_file", fmt::format("wire/{}", new_name)},
                        {"old_file", fmt::format("wire/{}", old_name)},
                        {"joints",
                         {{{"joint", "shoulder"}, {"from", 5}, {"to", 105}},
                          {{"joint", "elbow"}, {"from", 5}, {"to", 105}}}}});
    }
    nlohmann::json journal = {{"bulge_journal", 1},
                              {"edit", "recode 5 -> 105"},
                              {"pid", 1},
                              {"started", "2026-12-17T05:00:00Z"},
                              {"catalogue",
                               {{"path", "misc_data/bulge_types"},
                                {"old", bytesOf(old_catalogue_)},
                                {"new", bytesOf(new_catalogue_)}}},
                              {"scenes", scenes}};
    writeText(journalPath(), journal.dump(1));
    return journal;
  }

  fs::path journalPath() const { return project_.miscData() / ".bulge_journal"; }

  fs::path root_;
  Project project_;
  std::string old_catalogue_;
  std::string new_catalogue_;
  std::string old_scene_;
  std::string new_scene_;
};

TEST_F(JournalTest, EditProjectRecodesTheCatalogueAndEveryScene) {
  const ProjectEditResult result =
      editProject(projectCatalogue(project_), project_,
                  {"recode 5 -> 105",
                   [](Catalogue& catalogue) {
                     return recodeDefinition(catalogue, 5, 105).ok() ? EditOutcome::save()
                                                                     : EditOutcome::refuse("no");
                   },
                   [&](const Catalogue&) { return planSceneRecode(project_.wire(), 5, 105); }});
  ASSERT_EQ(result.status, EditStatus::kSaved) << firstErrorOf(result.diagnostics).message;
  EXPECT_EQ(readText(project_.catalogue()), new_catalogue_);
  EXPECT_EQ(readText(project_.miscData() / "bulge_types.bak"), old_catalogue_);
  ASSERT_EQ(result.written.size(), 2u);
  EXPECT_EQ(codesIn(project_.wire() / "a.gltf"), (std::vector<std::int32_t>{105, 105}));
  EXPECT_EQ(codesIn(project_.wire() / "b.gltf"), (std::vector<std::int32_t>{105, 105}));
  EXPECT_FALSE(anyJournalFile(project_.wire()));
  EXPECT_FALSE(anyJournalFile(project_.miscData()));
}

TEST_F(JournalTest, AnInterruptedEditIsFinished) {
  writeInterruptedJournal();
  const RecoveryReport report = recoverProject(project_);
  ASSERT_TRUE(report.ok()) << firstErrorOf(report.diagnostics).message;
  EXPECT_TRUE(report.found);
  EXPECT_TRUE(report.finished);
  EXPECT_FALSE(report.rolled_back);
  EXPECT_EQ(readText(project_.catalogue()), new_catalogue_);
  EXPECT_EQ(readText(project_.wire() / "a.gltf"), new_scene_);
  EXPECT_EQ(codesIn(project_.wire() / "b.gltf"), (std::vector<std::int32_t>{105, 105}));
  EXPECT_FALSE(anyJournalFile(project_.wire()));
  EXPECT_FALSE(anyJournalFile(project_.miscData()));
  EXPECT_NE(readText(project_.errlog())
                .find("misc_data/.bulge_journal: warning: finished the "
                      "interrupted edit \"recode 5 -> 105\""),
            std::string::npos);
  // Nothing is left to do: a second recovery finds nothing.
  EXPECT_FALSE(recoverProject(project_).found);
}

TEST_F(JournalTest, AnEditStoppedHalfwayIsFinished) {
  const nlohmann::json journal = writeInterruptedJournal();
  // The catalogue and a.gltf were replaced before the kill; b.gltf was not.
  writeText(project_.catalogue(), new_catalogue_);
  fs::rename(project_.wire() / journal["scenes"][0]["new_file"].get<std::string>().substr(5),
             project_.wire() / "a.gltf");
  const RecoveryReport report = recoverProject(project_);
  ASSERT_TRUE(report.ok()) << firstErrorOf(report.diagnostics).message;
  EXPECT_TRUE(report.finished);
  EXPECT_EQ(readText(project_.catalogue()), new_catalogue_);
  EXPECT_EQ(codesIn(project_.wire() / "a.gltf"), (std::vector<std::int32_t>{105, 105}));
  EXPECT_EQ(codesIn(project_.wire() / "b.gltf"), (std::vector<std::int32_t>{105, 105}));
  EXPECT_FALSE(anyJournalFile(project_.wire()));
}

TEST_F(JournalTest, AnEditWhoseSceneChangedElsewhereIsUndone) {
  const nlohmann::json journal = writeInterruptedJournal();
  writeText(project_.catalogue(), new_catalogue_);
  fs::rename(project_.wire() / journal["scenes"][0]["new_file"].get<std::string>().substr(5),
             project_.wire() / "a.gltf");
  // Another program wrote b.gltf meanwhile (a rename, as editors save).
  const std::string foreign = sceneText(7);
  writeText(project_.wire() / "b.tmp", foreign);
  fs::rename(project_.wire() / "b.tmp", project_.wire() / "b.gltf");
  const RecoveryReport report = recoverProject(project_);
  ASSERT_TRUE(report.ok()) << firstErrorOf(report.diagnostics).message;
  EXPECT_TRUE(report.rolled_back);
  EXPECT_FALSE(report.finished);
  EXPECT_EQ(readText(project_.catalogue()), old_catalogue_);
  EXPECT_EQ(readText(project_.wire() / "a.gltf"), old_scene_) << "restored byte for byte";
  EXPECT_EQ(readText(project_.wire() / "b.gltf"), foreign) << "another program's file is left";
  bool named = false;
  for (const std::string& note : report.notes) {
    if (note.find("left wire/b.gltf as it is") != std::string::npos) named = true;
  }
  EXPECT_TRUE(named);
  EXPECT_FALSE(anyJournalFile(project_.wire()));
  EXPECT_FALSE(anyJournalFile(project_.miscData()));
}

TEST_F(JournalTest, AJournalNamingAFileOutsideTheProjectIsNeverActedOn) {
  const nlohmann::json original = writeInterruptedJournal();
  nlohmann::json journal = original;
  const fs::path outside = root_.parent_path() / (root_.filename().string() + "_victim.gltf");
  fs::remove(outside);
  journal["scenes"][0]["path"] = "../" + outside.filename().string();
  writeText(journalPath(), journal.dump(1));
  const RecoveryReport report = recoverProject(project_);
  ASSERT_FALSE(report.ok());
  EXPECT_NE(firstErrorOf(report.diagnostics).message.find("is not a path inside the project"),
            std::string::npos)
      << firstErrorOf(report.diagnostics).message;
  EXPECT_FALSE(fs::exists(outside));
  EXPECT_TRUE(fs::exists(journalPath())) << "kept for the user to look at";
  EXPECT_EQ(readText(project_.catalogue()), old_catalogue_);

  journal = original;
  journal["scenes"][1]["new_file"] = "misc_data/bulge_types";
  writeText(journalPath(), journal.dump(1));
  EXPECT_FALSE(recoverProject(project_).ok());
  EXPECT_EQ(readText(project_.catalogue()), old_catalogue_);

  journal = original;
  journal["bulge_journal"] = 2;
  writeText(journalPath(), journal.dump(1));
  const RecoveryReport versioned = recoverProject(project_);
  ASSERT_FALSE(versioned.ok());
  EXPECT_NE(firstErrorOf(versioned.diagnostics).message.find("version 2"), std::string::npos);
  EXPECT_EQ(readText(project_.wire() / "a.gltf"), old_scene_);
}

TEST_F(JournalTest, LeftoverTemporariesAreRemoved) {
  writeText(project_.wire() / ".bulge-journal.00ff00ff00ff00ff.new.a.gltf", "half");
  writeText(project_.wire() / "..bulge-journal.00ff.new.a.gltf.tmp-1-0", "half");
  writeText(project_.wire() / ".a.gltf.notes", "the user's");
  const RecoveryReport report = recoverProject(project_);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report.notes.size(), 2u);
  EXPECT_FALSE(anyJournalFile(project_.wire()));
  EXPECT_TRUE(fs::exists(project_.wire() / ".a.gltf.notes"));
  EXPECT_EQ(codesIn(project_.wire() / "a.gltf"), (std::vector<std::int32_t>{5, 5}));
}

// An edit killed while writing the journal itself leaves the atomic writer's
// temporary of misc_data/.bulge_journal, and nothing else: that alone sends
// the next command to recovery, which removes it; one still locked by its
// writer (a write running) is left alone.
TEST_F(JournalTest, TheJournalsOwnAbandonedTemporaryIsRemoved) {
  const fs::path abandoned = project_.miscData() / "..bulge_journal.tmp.4242.0123456789abcdef";
  const fs::path running = project_.miscData() / "..bulge_journal.tmp.4343.fedcba9876543210";
  writeText(abandoned, "{\"bulge_journal\": 1, \"half");
  writeText(running, "{\"bulge_journal\": 1, \"half");
  const int held = ::open(running.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX | LOCK_NB), 0);
  const RecoveryReport report = recoverProject(project_);
  ::close(held);
  ASSERT_TRUE(report.ok());
  EXPECT_FALSE(fs::exists(abandoned));
  EXPECT_TRUE(fs::exists(running));
  ASSERT_EQ(report.notes.size(), 1u);
  EXPECT_NE(report.notes[0].find("..bulge_journal.tmp.4242"), std::string::npos) << report.notes[0];
  EXPECT_EQ(codesIn(project_.wire() / "a.gltf"), (std::vector<std::int32_t>{5, 5}));
}

TEST_F(JournalTest, AStaleSceneSaveIsRefused) {
  const fs::path scene = project_.wire() / "a.gltf";
  const std::optional<LoadedState> expected = fileState(scene).state;
  ASSERT_TRUE(expected);
  SceneLoadResult loaded = loadScene(scene);
  ASSERT_TRUE(loaded.document);
  BulgeAttributes attributes;
  attributes.code = 2;
  ASSERT_TRUE(assignBulge(*loaded.document, "elbow", attributes).ok());
  // Someone saves the scene between our read and our save.
  writeText(scene, sceneText(6));
  const SceneSaveResult stale = saveSceneChecked(*loaded.document, scene, *expected, true);
  EXPECT_EQ(stale.status, SceneSaveStatus::kStale);
  EXPECT_NE(firstErrorOf(stale.diagnostics).message.find("changed on disk since it was read"),
            std::string::npos);
  EXPECT_EQ(readText(scene), sceneText(6));
  EXPECT_FALSE(fs::exists(scene.string() + ".bak"));
  // Against what is on disk now, the save goes through and keeps a .bak.
  const SceneSaveResult fresh =
      saveSceneChecked(*loaded.document, scene, *fileState(scene).state, true);
  ASSERT_TRUE(fresh.ok()) << firstErrorOf(fresh.diagnostics).message;
  EXPECT_EQ(codesIn(scene), (std::vector<std::int32_t>{5, 2}));
  EXPECT_EQ(readText(scene.string() + ".bak"), sceneText(6));
}

}  // namespace
}  // namespace bulgekit
