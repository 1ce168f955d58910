// Projects on disk: discovery, init, loading with the errlog, and saves that never lose data.
#include "bulgekit/project.h"

#include <fcntl.h>
#include <grp.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../src/posix_file.h"
#include "bulgekit/catalogue.h"
#include "bulgekit/format.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;
using posix::kFaultEnvironment;
using testing::firstErrorMentions;
using testing::firstErrorOf;
using testing::readText;
using testing::writeText;

// True for `2026-12-13T06:40:00Z`: UTC, ISO 8601, to the second.
bool isErrlogTime(std::string_view text) {
  constexpr std::string_view kShape = "dddd-dd-ddTdd:dd:ddZ";
  if (text.size() != kShape.size()) return false;
  for (std::size_t i = 0; i < kShape.size(); ++i) {
    const bool digit = text[i] >= '0' && text[i] <= '9';
    if (kShape[i] == 'd' ? !digit : text[i] != kShape[i]) return false;
  }
  return true;
}

// An errlog line is the time, one space, then the record.
bool isErrlogLine(const std::string& line, const std::string& record) {
  return line.size() > 21 && isErrlogTime(std::string_view(line).substr(0, 20)) &&
         line.substr(20) == " " + record;
}

Definition flatDefinition(std::string name, std::int32_t code) {
  return Definition{std::move(name), code, {Section{0, {Keypoint{0, 0, 0}, Keypoint{1, 1, 0}}}}};
}

Catalogue catalogueOf(std::vector<Definition> definitions) {
  Catalogue catalogue;
  catalogue.definitions = std::move(definitions);
  return catalogue;
}

// One good definition, one the reader skips (a single keypoint), one good.
constexpr char kWithSkipped[] =
    "bulge: \"Good\" code: 1\n"
    "angle: 0\n"
    "0 0 0\n"
    "1 1 0\n"
    "\n"
    "bulge: \"Broken\" code: 7\n"
    "angle: 0\n"
    "0.5 0.5 0.1\n"
    "\n"
    "bulge: \"Also good\" code: 2\n"
    "angle: 90\n"
    "0 0 0\n"
    "1 1 0.25\n";

std::vector<std::string> folderNames(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> temporariesIn(const fs::path& dir) {
  std::vector<std::string> out;
  for (const std::string& name : folderNames(dir)) {
    if (name.find(".tmp.") != std::string::npos) out.push_back(name);
  }
  return out;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t newline = text.find('\n', start);
    out.push_back(text.substr(start, newline - start));
    if (newline == std::string::npos) break;
    start = newline + 1;
  }
  return out;
}

// Runs `body` in a forked child and returns what it returned: empty for
// success, else a description of what went wrong. The child never returns
// into the test framework.
std::string inChild(const std::function<std::string()>& body, int* exit_status = nullptr) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid < 0) return "fork failed";
  if (pid == 0) {
    ::close(pipe_fds[0]);
    const std::string message = body();
    const char* data = message.data();
    std::size_t left = message.size();
    while (left > 0) {
      const ssize_t written = ::write(pipe_fds[1], data, left);
      if (written <= 0) break;
      data += written;
      left -= static_cast<std::size_t>(written);
    }
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  std::string message;
  char buffer[4096];
  ssize_t got;
  while ((got = ::read(pipe_fds[0], buffer, sizeof buffer)) > 0) message.append(buffer, got);
  ::close(pipe_fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (exit_status != nullptr) {
    *exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    message += " (child exited abnormally, status " + std::to_string(status) + ")";
  }
  return message;
}

class ProjectTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    scratch_ = testing::makeScratchDir(std::string("project_test/") + info->name());
    saveEnvironment(kProjectEnvironment, saved_project_);
    saveEnvironment(kFaultEnvironment, saved_fault_);
    saved_cwd_ = fs::current_path();
  }

  void TearDown() override {
    fs::current_path(saved_cwd_);
    restoreEnvironment(kProjectEnvironment, saved_project_);
    restoreEnvironment(kFaultEnvironment, saved_fault_);
  }

  static void saveEnvironment(std::string_view name, std::optional<std::string>& saved) {
    const char* value = std::getenv(std::string(name).c_str());
    if (value != nullptr) saved = value;
    ::unsetenv(std::string(name).c_str());
  }
  static void restoreEnvironment(std::string_view name, const std::optional<std::string>& saved) {
    if (saved) {
      ::setenv(std::string(name).c_str(), saved->c_str(), 1);
    } else {
      ::unsetenv(std::string(name).c_str());
    }
  }
  static void setFault(const std::string& spec) {
    ::setenv(std::string(kFaultEnvironment).c_str(), spec.c_str(), 1);
  }
  static void clearFault() { ::unsetenv(std::string(kFaultEnvironment).c_str()); }

  // A project folder with misc_data/ and wire/, and optionally a catalogue text.
  Project makeProject(const std::string& name, std::optional<std::string> catalogue = {}) {
    const fs::path root = scratch_ / name;
    fs::create_directories(root / "misc_data");
    fs::create_directories(root / "wire");
    if (catalogue) writeText(root / "misc_data" / "bulge_types", *catalogue);
    return Project{root};
  }

  // A project whose catalogue has been saved once, so that it has a backup:
  // the texts of both, which a failed save must leave as they are.
  struct SavedOnce {
    Project project;
    std::string old_text;
    std::string old_bak;
  };
  void saveOnce(SavedOnce& saved) {
    saved.project = makeProject("p", writeCatalogue(catalogueOf({flatDefinition("A", 1)})));
    const CatalogueFile file = projectCatalogue(saved.project);
    const LoadResult loaded = loadCatalogue(file);
    ASSERT_TRUE(loaded.ok());
    ASSERT_TRUE(saveCatalogue(file, catalogueOf({flatDefinition("B", 2)}), loaded.state).ok());
    saved.old_text = readText(saved.project.catalogue());
    saved.old_bak = readText(saved.project.miscData() / "bulge_types.bak");
  }

  fs::path scratch_;
  std::optional<std::string> saved_project_;
  std::optional<std::string> saved_fault_;
  fs::path saved_cwd_;
};

// --- discovery -------------------------------------------------------------

// Whether `found` holds the project at `root`, found by `source` when one is given.
::testing::AssertionResult isProjectAt(const ProjectLookup& found, const fs::path& root,
                                       std::optional<ProjectSource> source = std::nullopt) {
  if (!found.ok()) {
    return ::testing::AssertionFailure()
           << "no project: " << firstErrorOf(found.diagnostics).message;
  }
  if (found.project->root != root) {
    return ::testing::AssertionFailure() << "found " << found.project->root << ", not " << root;
  }
  if (source && found.source != *source) {
    return ::testing::AssertionFailure() << "found by rule " << static_cast<int>(found.source)
                                         << ", not by rule " << static_cast<int>(*source);
  }
  return ::testing::AssertionSuccess();
}

TEST_F(ProjectTest, ExplicitDirComesFirst) {
  const Project a = makeProject("a");
  const Project b = makeProject("b");
  const Project c = makeProject("c");
  fs::create_directories(c.root / "deep");
  ::setenv("BULGE_PROJECT", b.root.c_str(), 1);
  const ProjectLookup found =
      findProject({.project_dir = a.root, .scene = c.wire() / "arm.glb", .start = c.root / "deep"});
  ASSERT_TRUE(isProjectAt(found, a.root, ProjectSource::kExplicit));
}

TEST_F(ProjectTest, ExplicitDirThatIsNoProjectIsAnErrorWithoutFallback) {
  const Project b = makeProject("b");
  fs::create_directories(scratch_ / "plain");
  ::setenv("BULGE_PROJECT", b.root.c_str(), 1);
  const ProjectLookup found = findProject({.project_dir = scratch_ / "plain"});
  ASSERT_FALSE(found.ok());
  EXPECT_TRUE(firstErrorMentions(found.diagnostics,
                                 {(scratch_ / "plain").string(), "misc_data", "bulge init"}));
}

TEST_F(ProjectTest, EnvironmentComesBeforeTheWalkUp) {
  const Project a = makeProject("a");
  const Project b = makeProject("b");
  fs::create_directories(a.root / "sub");
  ::setenv("BULGE_PROJECT", b.root.c_str(), 1);
  const ProjectLookup found = findProject({.start = a.root / "sub"});
  ASSERT_TRUE(isProjectAt(found, b.root, ProjectSource::kEnvironment));

  ::setenv("BULGE_PROJECT", (scratch_ / "missing").c_str(), 1);
  const ProjectLookup bad = findProject({.start = a.root / "sub"});
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(
      firstErrorMentions(bad.diagnostics, {"BULGE_PROJECT", (scratch_ / "missing").string()}));

  // An empty variable counts as unset.
  ::setenv("BULGE_PROJECT", "", 1);
  const ProjectLookup walked = findProject({.start = a.root / "sub"});
  ASSERT_TRUE(walked.ok()) << firstErrorOf(walked.diagnostics).message;
  EXPECT_EQ(walked.project->root, a.root);
}

TEST_F(ProjectTest, WalkUpFindsTheNearestProject) {
  const Project outer = makeProject("outer");
  const Project inner = makeProject("outer/models/inner");
  fs::create_directories(inner.root / "x" / "y");
  fs::create_directories(outer.root / "models" / "other");

  ProjectLookup found = findProject({.start = inner.root / "x" / "y"});
  ASSERT_TRUE(isProjectAt(found, inner.root, ProjectSource::kWalkUp));

  found = findProject({.start = outer.root / "models" / "other"});
  ASSERT_TRUE(isProjectAt(found, outer.root));

  found = findProject({.start = outer.root});
  ASSERT_TRUE(isProjectAt(found, outer.root));

  // Without a start folder the walk begins at the current directory.
  fs::current_path(inner.root / "x");
  found = findProject();
  ASSERT_TRUE(isProjectAt(found, inner.root));

  // A relative start is taken from the current directory too.
  fs::current_path(outer.root);
  found = findProject({.start = fs::path("models/other/")});
  ASSERT_TRUE(isProjectAt(found, outer.root));
}

TEST_F(ProjectTest, NoProjectFoundSaysWhereItSearched) {
  char pattern[] = "/tmp/bulgekit_project_test.XXXXXX";
  ASSERT_NE(::mkdtemp(pattern), nullptr);
  const fs::path nowhere = fs::path(pattern) / "a" / "b";
  fs::create_directories(nowhere);
  const ProjectLookup found = findProject({.start = nowhere});
  fs::remove_all(pattern);
  ASSERT_FALSE(found.ok());
  EXPECT_TRUE(
      firstErrorMentions(found.diagnostics, {nowhere.string(), "BULGE_PROJECT", "bulge init"}));
}

TEST_F(ProjectTest, SceneUsesItsOwnProject) {
  const Project a = makeProject("a");
  const Project b = makeProject("b");
  const Project c = makeProject("c");
  fs::create_directories(a.wire() / "arms");
  ::setenv("BULGE_PROJECT", b.root.c_str(), 1);

  ProjectLookup found = findProject({.scene = a.wire() / "arm.glb", .start = c.root});
  ASSERT_TRUE(isProjectAt(found, a.root, ProjectSource::kScene));

  found = findProjectOfScene(a.wire() / "arms" / "left.gltf");
  ASSERT_TRUE(isProjectAt(found, a.root));

  // A scene outside every project falls back to the environment, then the walk up.
  fs::create_directories(scratch_ / "loose");
  found = findProject({.scene = scratch_ / "loose" / "x.glb", .start = c.root});
  ASSERT_TRUE(isProjectAt(found, b.root));
  ::unsetenv("BULGE_PROJECT");
  found = findProject({.scene = scratch_ / "loose" / "x.glb", .start = c.root});
  ASSERT_TRUE(isProjectAt(found, c.root, ProjectSource::kWalkUp));
}

TEST_F(ProjectTest, CatalogueOverrideWinsAndNeedsNoProject) {
  const Project a = makeProject("a");
  fs::create_directories(scratch_ / "elsewhere");
  const fs::path file = scratch_ / "elsewhere" / "my_types";

  CatalogueLookup lookup = resolveCatalogue(file, {.start = a.root});
  ASSERT_TRUE(lookup.ok()) << firstErrorOf(lookup.diagnostics).message;
  EXPECT_EQ(lookup.file->path, file);
  EXPECT_FALSE(lookup.file->errlog);
  EXPECT_FALSE(lookup.file->install_default);
  ASSERT_TRUE(lookup.project);
  EXPECT_EQ(lookup.project->root, a.root);

  lookup = resolveCatalogue(file, {.start = scratch_ / "elsewhere"});
  ASSERT_TRUE(lookup.ok()) << firstErrorOf(lookup.diagnostics).message;
  EXPECT_FALSE(lookup.project);

  lookup = resolveCatalogue(std::nullopt, {.start = a.root});
  ASSERT_TRUE(lookup.ok()) << firstErrorOf(lookup.diagnostics).message;
  EXPECT_EQ(*lookup.file, projectCatalogue(a));
  EXPECT_EQ(lookup.file->display_name, "misc_data/bulge_types");
  EXPECT_EQ(lookup.file->errlog, a.errlog());

  // Naming a project's catalogue by path is the same as naming the project.
  EXPECT_EQ(catalogueFileAt(a.catalogue()), projectCatalogue(a));

  char pattern[] = "/tmp/bulgekit_project_test.XXXXXX";
  ASSERT_NE(::mkdtemp(pattern), nullptr);
  lookup = resolveCatalogue(std::nullopt, {.start = pattern});
  fs::remove_all(pattern);
  EXPECT_FALSE(lookup.ok());
  EXPECT_NE(firstErrorOf(lookup.diagnostics).message.find(pattern), std::string::npos)
      << firstErrorOf(lookup.diagnostics).message;
}

// --- init and loading ------------------------------------------------------

TEST_F(ProjectTest, InitIsIdempotent) {
  const fs::path root = scratch_ / "new" / "project";
  InitResult first = initProject(root);
  ASSERT_TRUE(first.ok()) << firstErrorOf(first.diagnostics).message;
  EXPECT_EQ(first.project.root, root);
  EXPECT_TRUE(first.created_misc_data);
  EXPECT_TRUE(first.created_wire);
  EXPECT_TRUE(first.installed_default);
  EXPECT_TRUE(fs::is_directory(root / "wire"));
  EXPECT_EQ(readText(root / "misc_data" / "bulge_types"), defaultCatalogueText());
  const std::vector<std::string> log = lines(readText(root / "misc_data" / "errlog"));
  ASSERT_EQ(log.size(), 1u);
  EXPECT_TRUE(isErrlogLine(
      log[0],
      "misc_data/bulge_types: warning: the file was missing; installed the default catalogue"))
      << log[0];

  // Everything is left as it is the second time, the user's own files included.
  writeText(root / "misc_data" / "bulge_types", kWithSkipped);
  writeText(root / "misc_data" / "notes.txt", "mine");
  InitResult second = initProject(root);
  ASSERT_TRUE(second.ok()) << firstErrorOf(second.diagnostics).message;
  EXPECT_FALSE(second.created_misc_data);
  EXPECT_FALSE(second.created_wire);
  EXPECT_FALSE(second.installed_default);
  EXPECT_EQ(readText(root / "misc_data" / "bulge_types"), kWithSkipped);
  EXPECT_EQ(readText(root / "misc_data" / "notes.txt"), "mine");
  EXPECT_EQ(lines(readText(root / "misc_data" / "errlog")).size(), 1u);

  // A project whose catalogue is missing gets the default again.
  fs::remove(root / "misc_data" / "bulge_types");
  InitResult third = initProject(root);
  ASSERT_TRUE(third.ok()) << firstErrorOf(third.diagnostics).message;
  EXPECT_TRUE(third.installed_default);
  EXPECT_EQ(readText(root / "misc_data" / "bulge_types"), defaultCatalogueText());
}

TEST_F(ProjectTest, InitOverAFileIsAClearError) {
  writeText(scratch_ / "file", "x");
  InitResult result = initProject(scratch_ / "file");
  ASSERT_FALSE(result.ok());
  EXPECT_NE(firstErrorOf(result.diagnostics).message.find((scratch_ / "file").string()),
            std::string::npos)
      << firstErrorOf(result.diagnostics).message;
}

TEST_F(ProjectTest, LoadInstallsTheDefaultAndSaysSo) {
  const Project project = makeProject("p");
  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok()) << firstErrorOf(loaded.diagnostics).message;
  EXPECT_TRUE(loaded.installed_default);
  EXPECT_TRUE(loaded.read.ok());
  EXPECT_EQ(loaded.read.catalogue, readCatalogue(defaultCatalogueText()).catalogue);
  ASSERT_NE(findDefinition(loaded.read.catalogue, 5), nullptr);
  EXPECT_EQ(findDefinition(loaded.read.catalogue, 5)->name, "Generic");
  EXPECT_EQ(readText(project.catalogue()), defaultCatalogueText());
  EXPECT_EQ(loaded.state, [&] {
    LoadedState state = contentState(defaultCatalogueText());
    state.mtime_ns = loaded.state.mtime_ns;
    return state;
  }());
  const std::vector<std::string> log = lines(readText(project.errlog()));
  ASSERT_EQ(log.size(), 1u);
  EXPECT_NE(log[0].find("misc_data/bulge_types: warning:"), std::string::npos) << log[0];
  EXPECT_NE(log[0].find("installed the default catalogue"), std::string::npos) << log[0];

  // The second load finds it there and logs nothing.
  const LoadResult again = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(again.installed_default);
  EXPECT_EQ(lines(readText(project.errlog())).size(), 1u);
  // Nothing but our files appeared.
  EXPECT_EQ(folderNames(project.miscData()),
            (std::vector<std::string>{".bulge_types.lock", "bulge_types", "errlog"}));
}

TEST_F(ProjectTest, LoadAppendsEveryDiagnosticWithTimeAndFile) {
  const std::string text =
      std::string(kWithSkipped) + "\nbulge: \"Twin\" code: 1\nangle: 0\n0 0 0\n1 1 0\n";
  const Project project = makeProject("p", text);
  const ReadResult expected = readCatalogue(text);
  ASSERT_GE(expected.diagnostics.size(), 2u);  // the skipped one and the reassigned code

  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok()) << firstErrorOf(loaded.diagnostics).message;
  EXPECT_EQ(loaded.read.catalogue, expected.catalogue);
  EXPECT_EQ(loaded.read.diagnostics, expected.diagnostics);
  EXPECT_TRUE(loaded.diagnostics.empty());

  std::vector<std::string> log = lines(readText(project.errlog()));
  ASSERT_EQ(log.size(), expected.diagnostics.size());
  for (std::size_t i = 0; i < log.size(); ++i) {
    const std::string formatted =
        formatDiagnostic("misc_data/bulge_types", expected.diagnostics[i]);
    EXPECT_TRUE(isErrlogLine(log[i], formatted)) << log[i];
  }
  const Diagnostic& skipped = expected.diagnostics[0];
  ASSERT_GT(skipped.line, 0);
  EXPECT_NE(log[0].find(" misc_data/bulge_types:" + std::to_string(skipped.line) + ":" +
                        std::to_string(skipped.column) + ": error: "),
            std::string::npos)
      << log[0];

  // Every load appends; the errlog is a record, not a status.
  ASSERT_TRUE(loadCatalogue(projectCatalogue(project)).ok());
  log = lines(readText(project.errlog()));
  EXPECT_EQ(log.size(), 2 * expected.diagnostics.size());
}

TEST_F(ProjectTest, StandaloneCatalogueHasNoErrlogAndMustExist) {
  fs::create_directories(scratch_ / "loose");
  const fs::path file = scratch_ / "loose" / "types";
  LoadResult loaded = loadCatalogue(catalogueFileAt(file));
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(firstErrorOf(loaded.diagnostics).message.find(file.string()), std::string::npos);
  EXPECT_EQ(firstErrorOf(loaded.diagnostics).error_number, ENOENT);
  EXPECT_FALSE(fs::exists(file));

  writeText(file, kWithSkipped);
  loaded = loadCatalogue(catalogueFileAt(file));
  ASSERT_TRUE(loaded.ok());
  EXPECT_FALSE(loaded.read.ok());
  // Reading leaves no trace beside a file that is not a project's.
  EXPECT_EQ(folderNames(scratch_ / "loose"), (std::vector<std::string>{"types"}));
}

TEST_F(ProjectTest, LeftoverTemporaryFilesAreIgnoredAndRemovedOnLoad) {
  const std::string text = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", text);
  writeText(project.miscData() / ".bulge_types.tmp.12345.7", "bulge: \"half");
  writeText(project.miscData() / ".bulge_types.tmp.999", "garbage");
  writeText(project.miscData() / ".bulge_types.tmp.notours", "keep");
  writeText(project.miscData() / "bulge_types.tmp", "keep");
  writeText(project.miscData() / "notes.txt", "keep");

  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  EXPECT_TRUE(loaded.read.ok());
  EXPECT_EQ(loaded.read.catalogue, catalogueOf({flatDefinition("A", 1)}));
  std::set<fs::path> removed(loaded.removed_temporaries.begin(), loaded.removed_temporaries.end());
  EXPECT_EQ(removed, (std::set<fs::path>{project.miscData() / ".bulge_types.tmp.12345.7",
                                         project.miscData() / ".bulge_types.tmp.999"}));
  EXPECT_EQ(folderNames(project.miscData()),
            (std::vector<std::string>{".bulge_types.lock", ".bulge_types.tmp.notours",
                                      "bulge_types", "bulge_types.tmp", "errlog", "notes.txt"}));
  EXPECT_EQ(readText(project.catalogue()), text);
  const std::string log = readText(project.errlog());
  EXPECT_NE(log.find("removed .bulge_types.tmp.12345.7, left over from an interrupted save"),
            std::string::npos)
      << log;
}

TEST_F(ProjectTest, InterruptedSaveLeavesOnlyATemporaryThatTheNextLoadRemoves) {
  const std::string text = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", text);
  int status = 0;
  const std::string child = inChild(
      [&] {
        LoadResult loaded = loadCatalogue(projectCatalogue(project));
        if (!loaded.ok()) return std::string("load failed");
        loaded.read.catalogue.definitions.push_back(flatDefinition("B", 2));
        setFault("exit_after_temp");
        (void)saveCatalogue(projectCatalogue(project), loaded.read.catalogue, loaded.state);
        return std::string("the save returned instead of stopping");
      },
      &status);
  ASSERT_EQ(status, 75) << child;
  EXPECT_EQ(readText(project.catalogue()), text);
  EXPECT_FALSE(fs::exists(project.miscData() / "bulge_types.bak"));
  ASSERT_EQ(temporariesIn(project.miscData()).size(), 1u);

  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded.read.catalogue, catalogueOf({flatDefinition("A", 1)}));
  EXPECT_EQ(loaded.removed_temporaries.size(), 1u);
  EXPECT_TRUE(temporariesIn(project.miscData()).empty());
}

// --- saving ----------------------------------------------------------------

TEST_F(ProjectTest, SaveKeepsThePreviousVersionAsBak) {
  const Catalogue v1 = catalogueOf({flatDefinition("A", 1)});
  const Catalogue v2 = catalogueOf({flatDefinition("A", 1), flatDefinition("B", 2)});
  const Catalogue v3 = catalogueOf({flatDefinition("B", 2)});
  const Project project = makeProject("p", writeCatalogue(v1));
  const CatalogueFile file = projectCatalogue(project);

  const LoadResult loaded = loadCatalogue(file);
  ASSERT_TRUE(loaded.ok());
  SaveResult saved = saveCatalogue(file, v2, loaded.state);
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  EXPECT_TRUE(warningMessages(saved.diagnostics).empty());
  EXPECT_EQ(readText(project.catalogue()), writeCatalogue(v2));
  EXPECT_EQ(readText(project.miscData() / "bulge_types.bak"), writeCatalogue(v1));
  EXPECT_EQ(saved.state.size, writeCatalogue(v2).size());
  EXPECT_EQ(saved.state.hash, contentState(writeCatalogue(v2)).hash);

  // The state a save returns is good for the next save; the path form works alike.
  saved = saveCatalogue(project.catalogue(), v3, saved.state);
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  EXPECT_EQ(readText(project.catalogue()), writeCatalogue(v3));
  EXPECT_EQ(readText(project.miscData() / "bulge_types.bak"), writeCatalogue(v2));
  EXPECT_TRUE(temporariesIn(project.miscData()).empty());
  EXPECT_EQ(readCatalogue(readText(project.catalogue())).catalogue, v3);
}

// A folder that cannot be flushed after the rename: the file is saved, and
// the save says so in a warning naming the file and the folder.
TEST_F(ProjectTest, AFolderThatCannotBeFlushedIsAWarning) {
  const Project project = makeProject("p", writeCatalogue(catalogueOf({flatDefinition("A", 1)})));
  const CatalogueFile file = projectCatalogue(project);
  const LoadResult loaded = loadCatalogue(file);
  ASSERT_TRUE(loaded.ok());
  const Catalogue edited = catalogueOf({flatDefinition("B", 2)});
  setFault("folder_fsync_fail");
  const SaveResult saved = saveCatalogue(file, edited, loaded.state);
  clearFault();
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  const std::vector<std::string> warnings = warningMessages(saved.diagnostics);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("flushing the folder"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find(project.miscData().string()), std::string::npos) << warnings[0];
  EXPECT_EQ(saved.diagnostics[0].file, project.catalogue().string());
  EXPECT_EQ(readText(project.catalogue()), writeCatalogue(edited));

  // An edit passes the save's warning on.
  setFault("folder_fsync_fail");
  const EditResult result = editCatalogue(file, [](Catalogue& catalogue) {
    catalogue.definitions.push_back(flatDefinition("C", 3));
    return EditOutcome::save();
  });
  clearFault();
  ASSERT_EQ(result.status, EditStatus::kSaved) << firstErrorOf(result.diagnostics).message;
  ASSERT_EQ(warningMessages(result.diagnostics).size(), 1u);
  EXPECT_NE(warningMessages(result.diagnostics)[0].find("flushing the folder"), std::string::npos);
}

TEST_F(ProjectTest, SaveKeepsTheFileMode) {
  const Project project = makeProject("p", writeCatalogue(catalogueOf({flatDefinition("A", 1)})));
  ASSERT_EQ(::chmod(project.catalogue().c_str(), 0640), 0);
  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  const SaveResult saved =
      saveCatalogue(projectCatalogue(project), catalogueOf({flatDefinition("B", 2)}), loaded.state);
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  struct stat st {};
  ASSERT_EQ(::stat(project.catalogue().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
  ASSERT_EQ(::stat((project.miscData() / "bulge_types.bak").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
}

TEST_F(ProjectTest, SaveRefusesAFileThatChangedOnDisk) {
  const std::string original = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", original);
  const CatalogueFile file = projectCatalogue(project);
  const LoadResult loaded = loadCatalogue(file);
  ASSERT_TRUE(loaded.ok());

  // Someone else saves in between.
  const std::string theirs = original + "\nbulge: \"Theirs\" code: 9\nangle: 0\n0 0 0\n1 1 0\n";
  writeText(project.catalogue(), theirs);
  const SaveResult saved =
      saveCatalogue(file, catalogueOf({flatDefinition("Mine", 2)}), loaded.state);
  ASSERT_EQ(saved.status, SaveStatus::kStale);
  ASSERT_NE(firstError(saved.diagnostics), nullptr);
  EXPECT_EQ(firstErrorOf(saved.diagnostics).message,
            "misc_data/bulge_types changed on disk since it was read; reload and try again");
  EXPECT_EQ(readText(project.catalogue()), theirs);
  EXPECT_FALSE(fs::exists(project.miscData() / "bulge_types.bak"));
  EXPECT_TRUE(temporariesIn(project.miscData()).empty());

  // Deleted meanwhile is a change too.
  fs::remove(project.catalogue());
  EXPECT_EQ(saveCatalogue(file, catalogueOf({}), loaded.state).status, SaveStatus::kStale);
  EXPECT_FALSE(fs::exists(project.catalogue()));
}

TEST_F(ProjectTest, SaveAfterOnlyTheTimeChangedIsNotStale) {
  const std::string original = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", original);
  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  const struct timespec times[2] = {{0, UTIME_NOW}, {12345, 0}};
  ASSERT_EQ(::utimensat(AT_FDCWD, project.catalogue().c_str(), times, 0), 0);
  const SaveResult saved =
      saveCatalogue(projectCatalogue(project), catalogueOf({flatDefinition("B", 2)}), loaded.state);
  EXPECT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
}

TEST_F(ProjectTest, SaveRefusesAnInvalidCatalogue) {
  const std::string original = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", original);
  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  const SaveResult saved =
      saveCatalogue(projectCatalogue(project),
                    catalogueOf({flatDefinition("A", 1), flatDefinition("B", 1)}), loaded.state);
  ASSERT_EQ(saved.status, SaveStatus::kInvalid);
  EXPECT_NE(firstErrorOf(saved.diagnostics).message.find("code 1"), std::string::npos)
      << firstErrorOf(saved.diagnostics).message;
  EXPECT_EQ(readText(project.catalogue()), original);
  EXPECT_FALSE(fs::exists(project.miscData() / "bulge_types.bak"));
}

TEST_F(ProjectTest, SkippedDefinitionsAreWrittenBackVerbatim) {
  const Project project = makeProject("p", kWithSkipped);
  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  ASSERT_EQ(loaded.read.catalogue.skipped.size(), 1u);
  Catalogue edited = loaded.read.catalogue;
  edited.definitions[0].name = "Renamed";
  const SaveResult saved = saveCatalogue(projectCatalogue(project), edited, loaded.state);
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  EXPECT_EQ(saved.preserved_skipped, 1u);
  const std::string now = readText(project.catalogue());
  EXPECT_NE(now.find(loaded.read.catalogue.skipped[0].text), std::string::npos) << now;
  EXPECT_NE(now.find("bulge: \"Broken\" code: 7\nangle: 0\n0.5 0.5 0.1"), std::string::npos);
  const ReadResult reread = readCatalogue(now);
  ASSERT_EQ(reread.catalogue.definitions.size(), 2u);
  EXPECT_EQ(reread.catalogue.definitions[0].name, "Renamed");
  ASSERT_EQ(reread.catalogue.skipped.size(), 1u);
  EXPECT_EQ(reread.catalogue.skipped[0].text, loaded.read.catalogue.skipped[0].text);
  EXPECT_EQ(reread.catalogue.skipped[0].before, 1u);
}

TEST_F(ProjectTest, SaveThroughASymbolicLinkKeepsTheLink) {
  fs::create_directories(scratch_ / "shared");
  const fs::path shared = scratch_ / "shared" / "bulge_types";
  const std::string original = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  writeText(shared, original);
  const Project project = makeProject("p");
  fs::create_symlink(shared, project.catalogue());

  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  ASSERT_TRUE(loaded.ok());
  const Catalogue next = catalogueOf({flatDefinition("A", 1), flatDefinition("B", 2)});
  const SaveResult saved = saveCatalogue(projectCatalogue(project), next, loaded.state);
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  EXPECT_TRUE(fs::is_symlink(project.catalogue()));
  EXPECT_EQ(readText(shared), writeCatalogue(next));
  EXPECT_EQ(readText(scratch_ / "shared" / "bulge_types.bak"), original);
}

// A failure halfway through writing the temporary file, or through writing the
// .bak's, or at its flush: the old file and the old .bak are as they were.
TEST_F(ProjectTest, InjectedWriteFaultsLeaveTheOldFileAndItsBakIntact) {
  const Catalogue v1 = catalogueOf({flatDefinition("A", 1)});
  const Catalogue v2 = catalogueOf({flatDefinition("A", 1), flatDefinition("B", 2)});
  Catalogue v3 = v2;
  for (int i = 3; i < 60; ++i) v3.definitions.push_back(flatDefinition("More", i));
  const Project project = makeProject("p", writeCatalogue(v1));
  const CatalogueFile file = projectCatalogue(project);
  LoadResult loaded = loadCatalogue(file);
  ASSERT_TRUE(loaded.ok());
  const SaveResult first = saveCatalogue(file, v2, loaded.state);
  ASSERT_TRUE(first.ok());
  const std::string v1_text = writeCatalogue(v1);
  const std::string v2_text = writeCatalogue(v2);
  const std::string v3_text = writeCatalogue(v3);

  struct Case {
    std::string fault;
    int error_number;
    std::string errno_text;
  };
  const std::vector<Case> cases = {
      {"write_fail_after:" + std::to_string(v3_text.size() / 2), ENOSPC, "No space left on device"},
      {"write_fail_after:0", ENOSPC, "No space left on device"},
      // Past the new text, halfway through the copy that becomes the .bak.
      {"write_fail_after:" + std::to_string(v3_text.size() + v2_text.size() / 2), ENOSPC,
       "No space left on device"},
      {"fsync_fail", EIO, "Input/output error"},
      {"readonly", EROFS, "Read-only file system"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.fault);
    setFault(c.fault);
    const SaveResult saved = saveCatalogue(file, v3, first.state);
    clearFault();
    ASSERT_EQ(saved.status, SaveStatus::kFailed);
    ASSERT_NE(firstError(saved.diagnostics), nullptr);
    EXPECT_EQ(firstErrorOf(saved.diagnostics).error_number, c.error_number);
    EXPECT_TRUE(firstErrorMentions(saved.diagnostics,
                                   {project.miscData().string(), c.errno_text, "unchanged"}));
    EXPECT_EQ(readText(project.catalogue()), v2_text);
    EXPECT_EQ(readText(project.miscData() / "bulge_types.bak"), v1_text);
    EXPECT_TRUE(temporariesIn(project.miscData()).empty());
  }
  // Unhurt: the same save goes through once the fault is gone.
  const SaveResult saved = saveCatalogue(file, v3, first.state);
  ASSERT_TRUE(saved.ok()) << firstErrorOf(saved.diagnostics).message;
  EXPECT_EQ(readText(project.catalogue()), v3_text);
  EXPECT_EQ(readText(project.miscData() / "bulge_types.bak"), v2_text);
}

TEST_F(ProjectTest, InjectedFaultWhileInstallingTheDefaultLeavesNoFile) {
  const Project project = makeProject("p");
  setFault("write_fail_after:10");
  const LoadResult loaded = loadCatalogue(projectCatalogue(project));
  clearFault();
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(firstErrorOf(loaded.diagnostics).error_number, ENOSPC);
  EXPECT_NE(firstErrorOf(loaded.diagnostics).message.find("default catalogue"), std::string::npos);
  EXPECT_FALSE(fs::exists(project.catalogue()));
  EXPECT_TRUE(temporariesIn(project.miscData()).empty());
}

// Checks, in the calling process, that saving into `project` fails cleanly
// because its misc_data/ cannot be written. Returns what went wrong.
std::string expectReadOnlyFailure(const Project& project, const std::string& old_text,
                                  const std::string& old_bak, const std::string& errno_text) {
  std::string problems;
  const CatalogueFile file = projectCatalogue(project);
  const LoadResult loaded = loadCatalogue(file);
  if (!loaded.ok())
    return "a read-only project cannot be loaded: " + firstErrorOf(loaded.diagnostics).message;
  const Catalogue next = catalogueOf({flatDefinition("New", 42)});
  const SaveResult saved = saveCatalogue(file, next, loaded.state);
  if (saved.status != SaveStatus::kFailed) problems += "save did not fail; ";
  if (firstError(saved.diagnostics) == nullptr) return problems + "no error";
  if (firstErrorOf(saved.diagnostics).message.find(project.miscData().string()) ==
          std::string::npos ||
      firstErrorOf(saved.diagnostics).message.find(errno_text) == std::string::npos) {
    problems += "unclear message: " + firstErrorOf(saved.diagnostics).message + "; ";
  }
  const EditResult edited = editCatalogue(file, [&](Catalogue& catalogue) {
    catalogue = next;
    return EditOutcome::save();
  });
  if (edited.status != EditStatus::kFailed) problems += "edit did not fail; ";
  if (firstErrorOf(edited.diagnostics).message.find(errno_text) == std::string::npos) {
    problems += "unclear edit message: " + firstErrorOf(edited.diagnostics).message + "; ";
  }
  if (readText(project.catalogue()) != old_text) problems += "the catalogue changed; ";
  if (readText(project.miscData() / "bulge_types.bak") != old_bak) problems += "the .bak changed; ";
  return problems;
}

// A read-only misc_data/ for real, also as root: a read-only bind mount in a
// private mount namespace (EROFS), else the permission bits seen by an
// unprivileged user (EACCES).
TEST_F(ProjectTest, ReadOnlyFolderGivesAClearErrorAndKeepsTheFiles) {
  SavedOnce saved;
  ASSERT_NO_FATAL_FAILURE(saveOnce(saved));
  // Plain references: clang 14 refuses a lambda that captures a structured binding.
  const Project& project = saved.project;
  const std::string& old_text = saved.old_text;
  const std::string& old_bak = saved.old_bak;

  if (::geteuid() != 0) {
    ASSERT_EQ(::chmod(project.miscData().c_str(), 0555), 0);
    const std::string problems =
        expectReadOnlyFailure(project, old_text, old_bak, "Permission denied");
    ::chmod(project.miscData().c_str(), 0755);
    EXPECT_EQ(problems, "");
    return;
  }

  int status = 0;
  const std::string mounted = inChild(
      [&]() -> std::string {
        if (::unshare(CLONE_NEWNS) != 0) return "no mount namespace";
        if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
            ::mount(project.miscData().c_str(), project.miscData().c_str(), nullptr, MS_BIND,
                    nullptr) != 0 ||
            ::mount(nullptr, project.miscData().c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY,
                    nullptr) != 0) {
          return "no read-only bind mount";
        }
        const std::string problems =
            expectReadOnlyFailure(project, old_text, old_bak, "Read-only file system");
        return problems.empty() ? "ok" : problems;
      },
      &status);
  if (mounted != "no mount namespace" && mounted != "no read-only bind mount") {
    EXPECT_EQ(mounted, "ok");
  } else {
    // Without mount privileges, an unprivileged user and the permission bits.
    std::error_code ec;
    for (const auto& entry : fs::recursive_directory_iterator(project.root, ec)) {
      ASSERT_EQ(::chown(entry.path().c_str(), 65534, 65534), 0);
    }
    ASSERT_EQ(::chown(project.root.c_str(), 65534, 65534), 0);
    ASSERT_EQ(::chmod(project.miscData().c_str(), 0555), 0);
    const std::string unprivileged = inChild([&]() -> std::string {
      if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) {
        return "cannot drop privileges";
      }
      return expectReadOnlyFailure(project, old_text, old_bak, "Permission denied");
    });
    EXPECT_EQ(unprivileged, "");
  }
  EXPECT_EQ(readText(project.catalogue()), old_text);
  EXPECT_TRUE(temporariesIn(project.miscData()).empty());
}

// The permission bits of a read-only folder, as an unprivileged user sees them
// (the test drops to `nobody` when it runs as root, where chmod stops nothing).
TEST_F(ProjectTest, ReadOnlyPermissionsGiveAClearErrorAndKeepTheFiles) {
  SavedOnce saved;
  ASSERT_NO_FATAL_FAILURE(saveOnce(saved));
  // Plain references: clang 14 refuses a lambda that captures a structured binding.
  const Project& project = saved.project;
  const std::string& old_text = saved.old_text;
  const std::string& old_bak = saved.old_bak;

  const bool root = ::geteuid() == 0;
  if (root) {
    for (const auto& entry : fs::recursive_directory_iterator(project.root)) {
      ASSERT_EQ(::chown(entry.path().c_str(), 65534, 65534), 0);
    }
    ASSERT_EQ(::chown(project.root.c_str(), 65534, 65534), 0);
  }
  ASSERT_EQ(::chmod(project.miscData().c_str(), 0555), 0);
  const std::string problems = inChild([&]() -> std::string {
    if (root && (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0)) {
      return "cannot drop privileges";
    }
    return expectReadOnlyFailure(project, old_text, old_bak, "Permission denied");
  });
  ::chmod(project.miscData().c_str(), 0755);
  EXPECT_EQ(problems, "");
  EXPECT_EQ(readText(project.catalogue()), old_text);
  EXPECT_TRUE(temporariesIn(project.miscData()).empty());
}

// --- the edit transaction --------------------------------------------------

TEST_F(ProjectTest, EditSavesUnderOneLock) {
  const std::string original = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", original);
  const EditResult result = editCatalogue(projectCatalogue(project), [](Catalogue& catalogue) {
    catalogue.definitions.push_back(flatDefinition("B", *nextFreeCode(catalogue)));
    return EditOutcome::save();
  });
  ASSERT_EQ(result.status, EditStatus::kSaved) << firstErrorOf(result.diagnostics).message;
  const Catalogue expected = catalogueOf({flatDefinition("A", 1), flatDefinition("B", 2)});
  EXPECT_EQ(result.catalogue, expected);
  EXPECT_EQ(readText(project.catalogue()), writeCatalogue(expected));
  EXPECT_EQ(readText(project.miscData() / "bulge_types.bak"), original);
  EXPECT_EQ(result.state.hash, contentState(writeCatalogue(expected)).hash);
  EXPECT_EQ(result.preserved_skipped, 0u);
}

TEST_F(ProjectTest, RefusedInvalidOrEmptyEditsTouchNothing) {
  const Project project = makeProject("p", kWithSkipped);
  const CatalogueFile file = projectCatalogue(project);
  // The lock file and the errlog exist from here on.
  ASSERT_EQ(editCatalogue(file, [](Catalogue&) { return EditOutcome::keep(); }).status,
            EditStatus::kUnchanged);
  const std::string errlog = readText(project.errlog());
  struct stat before {};
  ASSERT_EQ(::stat(project.catalogue().c_str(), &before), 0);
  const std::vector<std::string> names = folderNames(project.miscData());

  EditResult result = editCatalogue(file, [](Catalogue& catalogue) {
    catalogue.definitions.clear();
    return EditOutcome::refuse("code 1 is in use by 2 scenes");
  });
  EXPECT_EQ(result.status, EditStatus::kRefused);
  EXPECT_EQ(firstErrorOf(result.diagnostics).message, "code 1 is in use by 2 scenes");

  result = editCatalogue(file, [](Catalogue& catalogue) {
    catalogue.definitions.push_back(flatDefinition("Clash", 1));
    return EditOutcome::save();
  });
  EXPECT_EQ(result.status, EditStatus::kInvalid);
  EXPECT_NE(firstErrorOf(result.diagnostics).message.find("code 1"), std::string::npos)
      << firstErrorOf(result.diagnostics).message;

  result = editCatalogue(file, [](Catalogue& catalogue) {
    catalogue.definitions[0].sections[0].keypoints[1].p = 1.5;
    return EditOutcome::save();
  });
  EXPECT_EQ(result.status, EditStatus::kInvalid);
  EXPECT_FALSE(firstErrorOf(result.diagnostics).message.empty());

  result = editCatalogue(file, [](Catalogue& catalogue) {
    catalogue.definitions[0].name = "Would be saved";
    return EditOutcome::keep();
  });
  EXPECT_EQ(result.status, EditStatus::kUnchanged);

  // Every edit loaded the catalogue, so the errlog grew; nothing else changed.
  EXPECT_GT(readText(project.errlog()).size(), errlog.size());
  struct stat after {};
  ASSERT_EQ(::stat(project.catalogue().c_str(), &after), 0);
  EXPECT_EQ(readText(project.catalogue()), kWithSkipped);
  EXPECT_EQ(after.st_ino, before.st_ino);
  EXPECT_EQ(after.st_mtim.tv_sec, before.st_mtim.tv_sec);
  EXPECT_EQ(after.st_mtim.tv_nsec, before.st_mtim.tv_nsec);
  EXPECT_EQ(folderNames(project.miscData()), names);
}

TEST_F(ProjectTest, EditReportsPreservedSkippedDefinitions) {
  const Project project = makeProject("p", kWithSkipped);
  const EditResult result = editCatalogue(projectCatalogue(project), [](Catalogue& catalogue) {
    catalogue.definitions.push_back(flatDefinition("New", *nextFreeCode(catalogue)));
    return EditOutcome::save();
  });
  ASSERT_EQ(result.status, EditStatus::kSaved) << firstErrorOf(result.diagnostics).message;
  EXPECT_EQ(result.preserved_skipped, 1u);
  EXPECT_FALSE(result.load.read.ok());
  EXPECT_NE(readText(project.catalogue()).find("bulge: \"Broken\" code: 7"), std::string::npos);
}

TEST_F(ProjectTest, EditThatChangesNoByteWritesNothing) {
  const std::string canonical = writeCatalogue(catalogueOf({flatDefinition("A", 1)}));
  const Project project = makeProject("p", canonical);
  const EditResult result =
      editCatalogue(projectCatalogue(project), [](Catalogue&) { return EditOutcome::save(); });
  EXPECT_EQ(result.status, EditStatus::kUnchanged);
  EXPECT_FALSE(fs::exists(project.miscData() / "bulge_types.bak"));
}

TEST_F(ProjectTest, EditOfAMissingProjectCatalogueStartsFromTheDefault) {
  const Project project = makeProject("p");
  const EditResult result = editCatalogue(projectCatalogue(project), [](Catalogue& catalogue) {
    catalogue.definitions.push_back(flatDefinition("New", *nextFreeCode(catalogue)));
    return EditOutcome::save();
  });
  ASSERT_EQ(result.status, EditStatus::kSaved) << firstErrorOf(result.diagnostics).message;
  EXPECT_TRUE(result.load.installed_default);
  EXPECT_EQ(readText(project.miscData() / "bulge_types.bak"), defaultCatalogueText());
  EXPECT_EQ(result.catalogue.definitions.size(),
            readCatalogue(defaultCatalogueText()).catalogue.definitions.size() + 1);
}

// Two processes, each adding 200 definitions at once: every one of the 400 arrives.
TEST_F(ProjectTest, ConcurrentEditsFromTwoProcessesLoseNothing) {
  const InitResult init = initProject(scratch_ / "p");
  ASSERT_TRUE(init.ok());
  const CatalogueFile file = projectCatalogue(init.project);
  constexpr int kWriters = 2;
  constexpr int kEditsEach = 200;

  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  std::vector<pid_t> children;
  std::vector<int> results;
  for (int writer = 0; writer < kWriters; ++writer) {
    int result_pipe[2];
    ASSERT_EQ(::pipe(result_pipe), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(ready[1]);
      ::close(result_pipe[0]);
      char go;
      (void)!::read(ready[0], &go, 1);  // start together
      std::string failures;
      for (int i = 0; i < kEditsEach; ++i) {
        const EditResult result = editCatalogue(file, [&](Catalogue& catalogue) {
          const std::optional<std::int32_t> code = nextFreeCode(catalogue);
          if (!code) return EditOutcome::refuse("no code left");
          catalogue.definitions.push_back(
              flatDefinition("writer " + std::to_string(writer) + " #" + std::to_string(i), *code));
          return EditOutcome::save();
        });
        if (result.status != EditStatus::kSaved)
          failures += firstErrorOf(result.diagnostics).message + "\n";
      }
      (void)!::write(result_pipe[1], failures.data(), failures.size());
      ::_exit(0);
    }
    ::close(result_pipe[1]);
    children.push_back(pid);
    results.push_back(result_pipe[0]);
  }
  ::close(ready[0]);
  ::close(ready[1]);  // EOF releases every writer at once
  for (std::size_t i = 0; i < children.size(); ++i) {
    std::string failures;
    char buffer[4096];
    ssize_t got;
    while ((got = ::read(results[i], buffer, sizeof buffer)) > 0) failures.append(buffer, got);
    ::close(results[i]);
    int status = 0;
    ASSERT_EQ(::waitpid(children[i], &status, 0), children[i]);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    EXPECT_EQ(failures, "");
  }

  const LoadResult loaded = loadCatalogue(file);
  ASSERT_TRUE(loaded.ok());
  EXPECT_TRUE(loaded.read.diagnostics.empty());
  EXPECT_EQ(checkCatalogue(loaded.read.catalogue).message(), "");
  const std::size_t defaults = readCatalogue(defaultCatalogueText()).catalogue.definitions.size();
  ASSERT_EQ(loaded.read.catalogue.definitions.size(), defaults + kWriters * kEditsEach);
  std::set<std::string> names;
  for (const Definition& definition : loaded.read.catalogue.definitions) {
    names.insert(definition.name);
  }
  for (int writer = 0; writer < kWriters; ++writer) {
    for (int i = 0; i < kEditsEach; ++i) {
      EXPECT_TRUE(names.count("writer " + std::to_string(writer) + " #" + std::to_string(i)));
    }
  }
  EXPECT_TRUE(temporariesIn(init.project.miscData()).empty());
}

// --- errlog ----------------------------------------------------------------

TEST_F(ProjectTest, ErrlogTailAndClear) {
  const Project project = makeProject("p");
  ErrlogLines none = readErrlog(project.errlog());
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none.lines.empty());

  ASSERT_EQ(appendErrlog(project.errlog(), {"one", "two", "three"}), Status{});
  ASSERT_EQ(appendErrlog(project.errlog(), {"four", "five"}), Status{});
  ErrlogLines all = readErrlog(project.errlog());
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all.lines.size(), 5u);
  EXPECT_TRUE(isErrlogLine(all.lines[0], "one")) << all.lines[0];
  EXPECT_TRUE(isErrlogLine(all.lines[4], "five")) << all.lines[4];

  ErrlogLines tail = readErrlog(project.errlog(), 2);
  ASSERT_EQ(tail.lines.size(), 2u);
  EXPECT_EQ(tail.lines[0], all.lines[3]);
  EXPECT_EQ(tail.lines[1], all.lines[4]);
  EXPECT_EQ(readErrlog(project.errlog(), 0).lines.size(), 0u);
  EXPECT_EQ(readErrlog(project.errlog(), 50).lines.size(), 5u);

  ASSERT_EQ(clearErrlog(project.errlog()), Status{});
  EXPECT_TRUE(fs::exists(project.errlog()));
  EXPECT_EQ(fs::file_size(project.errlog()), 0u);
  EXPECT_TRUE(readErrlog(project.errlog()).lines.empty());

  fs::remove(project.errlog());
  ASSERT_EQ(clearErrlog(project.errlog()), Status{});
  EXPECT_TRUE(fs::exists(project.errlog()));

  const Status error = appendErrlog(scratch_ / "no" / "errlog", {"x"});
  ASSERT_FALSE(error.ok());
  EXPECT_EQ(firstErrorOf(error.diagnostics).error_number, ENOENT);
  EXPECT_NE(error.message().find((scratch_ / "no" / "errlog").string()), std::string::npos);
}

TEST_F(ProjectTest, ErrlogTimestampIsUtcIso8601) {
  EXPECT_TRUE(isErrlogTime(errlogTimestamp())) << errlogTimestamp();
  EXPECT_FALSE(isErrlogTime("2026-12-13 06:40:00Z"));
}

}  // namespace
}  // namespace bulgekit
