// Hostile files (docs/security.md, "Files the tool reads and writes"): only regular files are
// read, without blocking; every write goes through the one atomic writer of src/posix_file.h,
// whose temporary files cannot be redirected, are never more readable than the final file, and
// are cleaned up after a killed writer.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../src/posix_file.h"
#include "bulgekit/file_io.h"
#include "bulgekit/project.h"
#include "bulgekit/scene.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using bulgekit::testing::readText;
using bulgekit::testing::writeText;

fs::path scratch(const std::string& name) {
  return bulgekit::testing::makeScratchDir("file_io_" + name);
}

mode_t modeOf(const fs::path& path) {
  struct stat st {};
  EXPECT_EQ(::lstat(path.c_str(), &st), 0) << path;
  return st.st_mode & 07777;
}

std::vector<std::string> namesIn(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<fs::path> temporariesIn(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().find(".tmp") != std::string::npos) {
      out.push_back(entry.path());
    }
  }
  return out;
}

// Runs `body` in a child process with BULGEKIT_FAULT=`fault`; returns its exit status.
int inChildWithFault(const std::string& fault, const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("BULGEKIT_FAULT", fault.c_str(), 1);
    body();
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class FileIoTest : public ::testing::Test {
 protected:
  void SetUp() override { ::unsetenv("BULGEKIT_FAULT"); }
};

// --- reading ---------------------------------------------------------------

TEST_F(FileIoTest, AFifoIsRefusedAtOnceWithoutBlocking) {
  const fs::path dir = scratch("fifo");
  const fs::path fifo = dir / "bulge_types";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  // No writer ever opens the FIFO: a blocking open would never return (the test would hang).
  const bulgekit::posix::RegularFileRead read = bulgekit::posix::readRegularFile(fifo, 1000);
  EXPECT_FALSE(read.contents);
  EXPECT_EQ(read.error, "cannot read '" + fifo.string() + "': it is a FIFO, not a regular file");
  const bulgekit::FileRead via_file_io = bulgekit::readFile(fifo.string());
  EXPECT_FALSE(via_file_io.ok());
  EXPECT_EQ(via_file_io.contents, "");
  const std::string via_error = bulgekit::firstError(via_file_io.diagnostics)->message;
  EXPECT_NE(via_error.find("it is a FIFO, not a regular file"), std::string::npos) << via_error;
}

TEST_F(FileIoTest, DevicesSocketsAndFoldersAreRefusedAlsoThroughALink) {
  const fs::path dir = scratch("kinds");
  fs::create_symlink("/dev/zero", dir / "zero");
  fs::create_symlink("/dev/null", dir / "null");
  fs::create_directory(dir / "folder");
  const fs::path socket_path = dir / "socket";
  const int sock = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(sock, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  ASSERT_LT(socket_path.string().size(), sizeof address.sun_path);
  std::copy_n(socket_path.c_str(), socket_path.string().size() + 1, address.sun_path);
  ASSERT_EQ(::bind(sock, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);

  struct Case {
    fs::path path;
    std::string reason;
  };
  for (const Case& c : {Case{dir / "zero", "it is a character device, not a regular file"},
                        Case{dir / "null", "it is a character device, not a regular file"},
                        Case{dir / "folder", "it is a folder"},
                        Case{socket_path, "it is a socket, not a regular file"}}) {
    SCOPED_TRACE(c.path);
    const auto read = bulgekit::posix::readRegularFile(c.path, std::uint64_t{1} << 40);
    EXPECT_FALSE(read.contents);
    EXPECT_EQ(read.error, "cannot read '" + c.path.string() + "': " + c.reason);
  }
  ::close(sock);
}

TEST_F(FileIoTest, AFileLargerThanTheCapIsRefusedBeforeItIsRead) {
  const fs::path dir = scratch("cap");
  writeText(dir / "big", std::string(1001, 'x'));
  auto read = bulgekit::posix::readRegularFile(dir / "big", 1000);
  EXPECT_FALSE(read.contents);
  EXPECT_EQ(read.error,
            "cannot read '" + (dir / "big").string() + "': it is larger than 1000 bytes");
  read = bulgekit::posix::readRegularFile(dir / "big", 1001);
  ASSERT_TRUE(read.contents);
  EXPECT_EQ(read.contents->size(), 1001u);
  // A regular file reached through a link is read as before.
  fs::create_symlink(dir / "big", dir / "link");
  EXPECT_TRUE(bulgekit::posix::readRegularFile(dir / "link", 2000).contents);
  EXPECT_FALSE(bulgekit::posix::readRegularFile(dir / "link", 2000, bulgekit::posix::Links::kRefuse)
                   .contents);
}

// --- the atomic writer -----------------------------------------------------

// Today's writer used `.NAME.tmp.PID` and followed a link planted there: the victim was written.
TEST_F(FileIoTest, ALinkPlantedAtAPredictableTemporaryNameDoesNotRedirectTheWrite) {
  const fs::path dir = scratch("planted");
  const fs::path victim = dir / "victim";
  writeText(victim, "precious\n");
  writeText(dir / "out.bulge_types", "old\n");
  const std::string pid = std::to_string(::getpid());
  for (const std::string& name :
       {".out.bulge_types.tmp." + pid, ".out.bulge_types.tmp." + pid + ".1",
        ".out.bulge_types.tmp-" + pid + "-0", ".out.bulge_types.bak.tmp." + pid}) {
    fs::create_symlink(victim, dir / name);
  }
  const std::string error(bulgekit::writeFileAtomically((dir / "out.bulge_types").string(), "new\n",
                                                        (dir / "out.bulge_types.bak").string())
                              .message());
  EXPECT_EQ(error, "");
  EXPECT_EQ(readText(victim), "precious\n");
  EXPECT_EQ(readText(dir / "out.bulge_types"), "new\n");
  EXPECT_EQ(readText(dir / "out.bulge_types.bak"), "old\n");
  // The planted links are not ours to remove (they are not regular files): they stay.
  EXPECT_TRUE(fs::is_symlink(dir / (".out.bulge_types.tmp." + pid)));
}

TEST_F(FileIoTest, TheTemporaryHasAnUnpredictableNameAndTheFinalModeFromTheStart) {
  const fs::path dir = scratch("temporary_mode");
  const fs::path file = dir / "secret.bulge_types";
  writeText(file, "old\n");
  ASSERT_EQ(::chmod(file.c_str(), 0600), 0);
  std::vector<std::string> names;
  for (int i = 0; i < 2; ++i) {
    const int status = inChildWithFault(
        "exit_after_create", [&] { (void)bulgekit::writeFileAtomically(file.string(), "new\n"); });
    ASSERT_EQ(status, bulgekit::posix::kExitAfterCreate);
    const std::vector<fs::path> left = temporariesIn(dir);
    ASSERT_EQ(left.size(), 1u);
    // Looked at as the creating open() left it, before anything was written.
    EXPECT_EQ(modeOf(left[0]), 0600u) << left[0];
    EXPECT_EQ(fs::file_size(left[0]), 0u);
    names.push_back(left[0].filename());
    fs::remove(left[0]);
  }
  EXPECT_NE(names[0], names[1]);
  for (const std::string& name : names) {
    // .NAME.tmp.PID.RANDOM, RANDOM 16 hex digits
    EXPECT_TRUE(name.starts_with(".secret.bulge_types.tmp.")) << name;
    EXPECT_EQ(name.size() - name.rfind('.') - 1, 16u) << name;
    EXPECT_TRUE(bulgekit::posix::isTemporaryName(name, "secret.bulge_types")) << name;
  }
  EXPECT_EQ(readText(file), "old\n");
}

TEST_F(FileIoTest, TheSceneWriterNeverMakesAPrivateSceneReadable) {
  const fs::path dir = scratch("scene_mode");
  const fs::path scene = dir / "arm.glb";
  ASSERT_TRUE(bulgekit::saveScene(bulgekit::makeDemoArmScene(), scene).ok());
  ASSERT_EQ(::chmod(scene.c_str(), 0600), 0);
  const int status = inChildWithFault(
      "exit_after_create", [&] { (void)bulgekit::saveScene(bulgekit::makeDemoArmScene(), scene); });
  ASSERT_EQ(status, bulgekit::posix::kExitAfterCreate);
  const std::vector<fs::path> left = temporariesIn(dir);
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(modeOf(left[0]), 0600u);
  // And the save that completes keeps it private.
  ASSERT_TRUE(bulgekit::saveScene(bulgekit::makeDemoArmScene(), scene).ok());
  EXPECT_EQ(modeOf(scene), 0600u);
  EXPECT_TRUE(temporariesIn(dir).empty()) << "the killed writer's temporary is cleaned up";
}

TEST_F(FileIoTest, ReplacingKeepsModeAndOwnerAndANewFileFollowsTheUmask) {
  const fs::path dir = scratch("keep_mode");
  const fs::path file = dir / "private.bulge_types";
  writeText(file, "old\n");
  ASSERT_EQ(::chmod(file.c_str(), 0600), 0);
  const bool root = ::geteuid() == 0;
  if (root) {
    ASSERT_EQ(::chown(file.c_str(), 65534, 65534), 0);
  }
  // What `bulge fmt -i` does: the file and its .bak.
  ASSERT_EQ(bulgekit::writeFileAtomically(file.string(), "new\n", file.string() + ".bak").message(),
            "");
  EXPECT_EQ(readText(file), "new\n");
  EXPECT_EQ(modeOf(file), 0600u);
  EXPECT_EQ(modeOf(dir / "private.bulge_types.bak"), 0600u);
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_uid, root ? 65534u : ::geteuid());
  EXPECT_EQ(st.st_gid, root ? 65534u : ::getegid());

  const mode_t old_umask = ::umask(027);
  ASSERT_EQ(bulgekit::writeFileAtomically((dir / "fresh").string(), "x").message(), "");
  ::umask(old_umask);
  EXPECT_EQ(modeOf(dir / "fresh"), 0640u);

  // A copy kept by keepBackup() is as private as its original.
  ASSERT_EQ(bulgekit::keepBackup(file.string(), (dir / "copy.bak").string()).message(), "");
  EXPECT_EQ(modeOf(dir / "copy.bak"), 0600u);
  EXPECT_EQ(readText(dir / "copy.bak"), "new\n");
}

// As root, a null device node of our own, so that a regression replaces only it, never the
// system's /dev/null; otherwise /dev/null itself, which a non-root user cannot replace.
fs::path nullDevice(const fs::path& dir) {
  if (::geteuid() != 0) return "/dev/null";
  fs::create_directories(dir / "dev");
  const fs::path node = dir / "dev" / "null";
  EXPECT_EQ(::mknod(node.c_str(), S_IFCHR | 0666, ::makedev(1, 3)), 0);
  return node;
}

TEST_F(FileIoTest, ADeviceFifoOrFolderIsNeverReplaced) {
  const fs::path base = scratch("no_device");
  const fs::path device = nullDevice(base);
  const fs::path dir = base / "files";
  fs::create_directories(dir);
  fs::create_symlink(device, dir / "null_link");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0644), 0);
  fs::create_directory(dir / "folder");
  for (const std::string name : {"null_link", "fifo", "folder"}) {
    SCOPED_TRACE(name);
    const std::string error(bulgekit::writeFileAtomically((dir / name).string(), "x\n").message());
    EXPECT_NE(error.find("refusing to replace it"), std::string::npos) << error;
  }
  EXPECT_TRUE(fs::is_symlink(dir / "null_link"));
  EXPECT_TRUE(fs::is_character_file(device));
  EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
  EXPECT_TRUE(fs::is_directory(dir / "folder"));
  EXPECT_EQ(namesIn(dir), (std::vector<std::string>{"fifo", "folder", "null_link"}));
  for (const auto& entry : fs::directory_iterator(device.parent_path())) {
    EXPECT_FALSE(bulgekit::posix::isTemporaryName(entry.path().filename().string(), "null"))
        << entry.path();
  }
}

TEST_F(FileIoTest, AFileReachedThroughALinkIsReplacedWhereItLives) {
  const fs::path dir = scratch("through_link");
  fs::create_directories(dir / "shared");
  writeText(dir / "shared" / "types", "old\n");
  fs::create_symlink(dir / "shared" / "types", dir / "link");
  ASSERT_EQ(bulgekit::writeFileAtomically((dir / "link").string(), "new\n",
                                          (dir / "link").string() + ".bak")
                .message(),
            "");
  EXPECT_TRUE(fs::is_symlink(dir / "link"));
  EXPECT_EQ(readText(dir / "shared" / "types"), "new\n");
  EXPECT_EQ(readText(dir / "shared" / "types.bak"), "old\n");
  EXPECT_FALSE(fs::exists(dir / "link.bak"));
}

TEST_F(FileIoTest, ALinkOfAnotherUserInAStickyFolderIsNotFollowed) {
  if (::geteuid() != 0) {
    // Without root the link cannot be made another user's; the rule is then checked on the
    // user's own link, which is followed.
    const fs::path dir = scratch("sticky_own");
    writeText(dir / "target", "t");
    fs::create_symlink(dir / "target", dir / "link");
    EXPECT_EQ(bulgekit::posix::resolveWriteTarget(dir / "link").error, "");
    return;
  }
  const fs::path dir = scratch("sticky");
  ASSERT_EQ(::chmod(dir.c_str(), 01777), 0);
  writeText(dir.parent_path() / "sticky_victim", "precious");
  fs::create_symlink(dir.parent_path() / "sticky_victim", dir / "out.png");
  ASSERT_EQ(::lchown((dir / "out.png").c_str(), 65534, 65534), 0);
  const std::string error(
      bulgekit::writeFileAtomically((dir / "out.png").string(), "picture").message());
  EXPECT_NE(error.find("refusing to follow the symbolic link"), std::string::npos) << error;
  EXPECT_EQ(readText(dir.parent_path() / "sticky_victim"), "precious");
}

TEST_F(FileIoTest, TemporariesOfAKilledWriterAreCleanedByTheNextWriteAndLiveOnesKept) {
  const fs::path dir = scratch("leftovers");
  const fs::path file = dir / "out.txt";
  writeText(file, "old\n");
  const int status = inChildWithFault(
      "exit_after_temp", [&] { (void)bulgekit::writeFileAtomically(file.string(), "killed\n"); });
  ASSERT_EQ(status, bulgekit::posix::kExitAfterTemporary);
  const std::vector<fs::path> killed = temporariesIn(dir);
  ASSERT_EQ(killed.size(), 1u);
  EXPECT_EQ(readText(killed[0]), "killed\n");
  EXPECT_EQ(readText(file), "old\n");

  // A temporary whose writer still runs (it holds the flock) is left alone.
  const fs::path live = dir / ".out.txt.tmp.1.00000000000000aa";
  writeText(live, "in flight");
  const int live_fd = ::open(live.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(live_fd, 0);
  ASSERT_EQ(::flock(live_fd, LOCK_SH), 0);
  // Files that were never ours stay too.
  writeText(dir / ".out.txt.tmp.notes", "mine");
  writeText(dir / "out.txt.tmp", "mine");

  bulgekit::posix::AtomicWrite write;
  write.bytes = "next\n";
  const bulgekit::posix::WriteResult written = bulgekit::posix::writeFileAtomically(file, write);
  ASSERT_TRUE(written.ok()) << written.error;
  EXPECT_EQ(written.removed_temporaries, std::vector<fs::path>{killed[0]});
  EXPECT_EQ(readText(file), "next\n");
  EXPECT_EQ(namesIn(dir),
            (std::vector<std::string>{".out.txt.tmp.1.00000000000000aa", ".out.txt.tmp.notes",
                                      "out.txt", "out.txt.tmp"}));
  ::close(live_fd);
}

TEST_F(FileIoTest, TheFaultHookCoversEveryWriter) {
  const fs::path dir = scratch("faults");
  const fs::path file = dir / "plot.png";
  writeText(file, "old picture");
  ::setenv("BULGEKIT_FAULT", "write_fail_after:3", 1);
  const std::string error(bulgekit::writeFileAtomically(file.string(), "new picture").message());
  ::unsetenv("BULGEKIT_FAULT");
  EXPECT_NE(error.find("No space left on device"), std::string::npos) << error;
  EXPECT_EQ(readText(file), "old picture");
  EXPECT_TRUE(temporariesIn(dir).empty());
}

// --- the catalogue and the errlog -----------------------------------------

TEST_F(FileIoTest, AFifoCatalogueIsRefusedBeforeAnyLockIsTaken) {
  const fs::path root = scratch("fifo_catalogue");
  const bulgekit::Project project{root};
  fs::create_directories(project.miscData());
  ASSERT_EQ(::mkfifo(project.catalogue().c_str(), 0644), 0);
  const bulgekit::CatalogueFile file = bulgekit::projectCatalogue(project);

  const bulgekit::LoadResult loaded = bulgekit::loadCatalogue(file);
  ASSERT_FALSE(loaded.ok());
  const std::string& load_error = bulgekit::testing::firstErrorOf(loaded.diagnostics).message;
  EXPECT_NE(load_error.find("it is a FIFO, not a regular file"), std::string::npos) << load_error;
  const bulgekit::EditResult edited = bulgekit::editCatalogue(
      file, [](bulgekit::Catalogue&) { return bulgekit::EditOutcome::save(); });
  EXPECT_EQ(edited.status, bulgekit::EditStatus::kFailed);
  const std::string& edit_error = bulgekit::testing::firstErrorOf(edited.diagnostics).message;
  EXPECT_NE(edit_error.find("it is a FIFO, not a regular file"), std::string::npos) << edit_error;
  EXPECT_FALSE(fs::exists(project.miscData() / ".bulge_types.lock"));
  EXPECT_FALSE(fs::exists(project.miscData() / "bulge_types.bak"));
  EXPECT_TRUE(fs::is_fifo(project.catalogue()));
}

TEST_F(FileIoTest, AnErrlogLinkIsNeverWrittenThrough) {
  const fs::path root = scratch("errlog_link");
  const bulgekit::InitResult init = bulgekit::initProject(root);
  ASSERT_TRUE(init.ok());
  const fs::path elsewhere = root / "elsewhere.txt";
  writeText(elsewhere, "not an errlog\n");
  fs::remove(init.project.errlog());
  fs::create_symlink(elsewhere, init.project.errlog());

  bulgekit::Status error = bulgekit::clearErrlog(init.project.errlog());
  ASSERT_FALSE(error.ok());
  EXPECT_NE(error.message().find("it is a symbolic link"), std::string::npos) << error.message();
  error = bulgekit::appendErrlog(init.project.errlog(), {"a line"});
  ASSERT_FALSE(error.ok());
  EXPECT_NE(error.message().find("it is a symbolic link"), std::string::npos) << error.message();
  const bulgekit::ErrlogLines lines = bulgekit::readErrlog(init.project.errlog());
  EXPECT_FALSE(lines.ok());
  EXPECT_EQ(readText(elsewhere), "not an errlog\n");

  fs::remove(init.project.errlog());
  ASSERT_EQ(::mkfifo(init.project.errlog().c_str(), 0644), 0);
  error = bulgekit::clearErrlog(init.project.errlog());
  ASSERT_FALSE(error.ok());
  EXPECT_NE(error.message().find("FIFO"), std::string::npos) << error.message();
}

}  // namespace
