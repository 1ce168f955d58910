// The resolver of the files a scene names (src/scene_uri.h, docs/scenes.md "Files a scene
// names"): its pure rules on fixed roots, then the same rules on real folders, symbolic links,
// a FIFO and a device; and the scene file itself, which must be a regular file.
#include "../src/scene_uri.h"
#include "../src/quoting.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "bulgekit/scene.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;

const SceneRoots kRoots{"/p/wire", fs::path("/p")};
const SceneRoots kNoProject{"/p/wire", std::nullopt};

// The resolved path, or "refused: ERROR".
std::string lexical(std::string_view uri, const SceneRoots& roots = kRoots) {
  const UriResolution r = resolveUriLexically(uri, roots);
  return r.path ? r.path->string() : "refused: " + r.error;
}

TEST(UriRules, RelativePathsInsideTheFolderOrTheProjectAreAllowed) {
  EXPECT_EQ(lexical("arm.bin"), "/p/wire/arm.bin");
  EXPECT_EQ(lexical("sub/arm.bin"), "/p/wire/sub/arm.bin");
  EXPECT_EQ(lexical("../textures/skin.png"), "/p/wire/../textures/skin.png");
  EXPECT_EQ(lexical("a/../b.bin"), "/p/wire/a/../b.bin");
  // Percent-decoded as RFC 3986 says: %20 is a space, '+' stays '+'.
  EXPECT_EQ(lexical("tex%20ture.png"), "/p/wire/tex ture.png");
  EXPECT_EQ(lexical("a+b.png"), "/p/wire/a+b.png");
}

TEST(UriRules, TraversalOutsideIsRefusedPlainOrPercentEncoded) {
  for (const char* uri : {"../../../../etc/passwd", "..%2F..%2F..%2F..%2Fetc%2Fpasswd",
                          "%2e%2e/%2e%2e/secret", "../../secret", "sub/../../../secret"}) {
    EXPECT_EQ(lexical(uri).rfind("refused: is refused: it leads outside the scene's folder "
                                 "'/p/wire' and its project '/p'",
                                 0),
              0u)
        << uri << ": " << lexical(uri);
  }
  // Without a project only the folder counts.
  EXPECT_EQ(lexical("../textures/skin.png", kNoProject),
            "refused: is refused: it leads outside the scene's folder '/p/wire'");
  // Component by component, not by string prefix: /p/wire2 is not inside /p/wire.
  EXPECT_EQ(lexical("../wire2/x.bin", kNoProject),
            "refused: is refused: it leads outside the scene's folder '/p/wire'");
  EXPECT_FALSE(isWithin("/p/wire", "/p/wire2/x.bin"));
  EXPECT_TRUE(isWithin("/p/wire", "/p/wire/x.bin"));
  EXPECT_TRUE(isWithin("/p/wire/", "/p/wire/x.bin"));
}

TEST(UriRules, AbsolutePathsAndFileUrisSayWhy) {
  EXPECT_EQ(lexical("/etc/passwd"),
            "refused: is refused: it is an absolute path, and a scene may only name files by a "
            "path relative to its own folder");
  EXPECT_EQ(lexical("%2Fetc%2Fpasswd"), lexical("/etc/passwd"));
  EXPECT_EQ(lexical("//host/share/x"), lexical("/etc/passwd"));
  EXPECT_EQ(lexical("file:///etc/passwd"),
            "refused: is refused: a file: URI is an absolute path, and a scene may only name "
            "files by a path relative to its own folder");
  EXPECT_EQ(lexical("FILE:secret"), lexical("file:///etc/passwd"));
  EXPECT_EQ(lexical("http://example.com/x.bin"),
            "refused: is refused: it has the scheme 'http:', and only relative paths and data: "
            "URIs are read");
  // A ':' after a '/' is no scheme: a file called "a:b" in a folder.
  EXPECT_EQ(lexical("./a:b"), "/p/wire/./a:b");
}

TEST(UriRules, MalformedUrisAreRefused) {
  EXPECT_EQ(lexical(""), "refused: is empty");
  EXPECT_EQ(lexical("a%zz.bin"),
            "refused: is not a valid URI: a '%' must be followed by two hexadecimal digits");
  EXPECT_EQ(lexical("a%2"), lexical("a%zz.bin"));
  EXPECT_EQ(lexical("a%"), lexical("a%zz.bin"));
  EXPECT_EQ(lexical("a%00b"), "refused: is refused: it holds a NUL byte");
  EXPECT_EQ(lexical("."), "refused: is refused: it names a folder, not a file");
  EXPECT_EQ(lexical("sub/.."), "refused: is refused: it names a folder, not a file");
  EXPECT_EQ(lexical(std::string(5000, 'a')),
            "refused: is refused: it is longer than 4096 bytes once decoded");
  EXPECT_EQ(percentDecodeUri("%41%62+c"), "Ab+c");
  EXPECT_EQ(percentDecodeUri("%4"), std::nullopt);
}

TEST(QuoteValue, ShortValuesWholeLongOnesCutWithTheirSize) {
  EXPECT_EQ(quoteValue("arm.bin"), "'arm.bin'");
  EXPECT_EQ(quoteValue("a\nb\x01'"), "'a\\nb\\x01\\''");
  const std::string huge(70'000'000, 'A');
  const std::string quoted = quoteValue(huge);
  EXPECT_LE(quoted.size(), 100u) << quoted;
  EXPECT_EQ(quoted,
            "'AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA...' "
            "(70000000 bytes)");
  // Exactly 80 characters fit; 81 do not.
  const std::string eighty(80, 'x');
  EXPECT_EQ(quoteValue(eighty), std::string(1, '\'').append(eighty).append(1, '\''));
  EXPECT_NE(quoteValue(std::string(81, 'x')).find("...' (81 bytes)"), std::string::npos);
  // Never cut inside a UTF-8 sequence: 69 ASCII bytes, then two-byte characters.
  std::string utf8(69, 'x');
  for (int i = 0; i < 20; ++i) utf8 += "\xc3\xa9";
  EXPECT_EQ(
      quoteValue(utf8),
      "'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx...' (109 bytes)");
}

TEST(QuotePath, PathsAreWholeHoweverDeepEscapedLikeValues) {
  // CI clones into deeper folders than a developer's: a path that names the file at fault is
  // never cut (issue: the message once showed "/check/work/main/build-asan/...").
  const std::string deep = "/" + std::string(300, 'd') + "/wire/nothing.bin";
  EXPECT_EQ(quotePath(deep), "'" + deep + "'");
  EXPECT_EQ(quotePath("/a\nb/c'd"), "'/a\\nb/c\\'d'");
  // Only a path no file can have (longer than PATH_MAX) is cut, with its size.
  const std::string impossible = "/" + std::string(5000, 'p');
  EXPECT_NE(quotePath(impossible).find("...' (5001 bytes)"), std::string::npos);
}

// --- on real folders -----------------------------------------------------------------------

struct Tree {
  fs::path root;     // holds project/ and outside/
  fs::path project;  // a bulge project (misc_data/)
  fs::path wire;     // the scene's folder, project/wire
  fs::path outside;  // a folder beside the project
  SceneRoots roots;
};

Tree makeTree(const std::string& name) {
  Tree t;
  t.root = fs::canonical(bulgekit::testing::makeScratchDir("scene_uri_" + name));
  t.project = t.root / "project";
  t.wire = t.project / "wire";
  t.outside = t.root / "outside";
  fs::create_directories(t.project / "misc_data");
  fs::create_directories(t.wire);
  fs::create_directories(t.outside);
  bulgekit::testing::writeText(t.wire / "arm.bin", "inside bytes");
  bulgekit::testing::writeText(t.project / "shared.png", "project png");
  bulgekit::testing::writeText(t.outside / "secret", "SECRET-OUTSIDE");
  t.roots = sceneRootsFor(t.wire);
  return t;
}

std::string resolved(std::string_view uri, const SceneRoots& roots) {
  const UriResolution r = resolveSceneUri(uri, roots);
  return r.path ? r.path->string() : (r.missing ? "missing: " : "refused: ") + r.error;
}

TEST(UriFiles, RootsAreTheCanonicalFolderAndItsProject) {
  const Tree t = makeTree("roots");
  EXPECT_EQ(t.roots.folder, t.wire);
  ASSERT_TRUE(t.roots.project);
  EXPECT_EQ(*t.roots.project, t.project);
  // A folder reached through a symbolic link has the same roots.
  fs::create_directory_symlink(t.wire, t.root / "wire_link");
  const SceneRoots through_link = sceneRootsFor(t.root / "wire_link");
  EXPECT_EQ(through_link.folder, t.wire);
  // Outside any project: the folder alone.
  EXPECT_FALSE(sceneRootsFor(t.outside).project);
}

TEST(UriFiles, RegularFilesInsideResolveToTheirCanonicalPath) {
  const Tree t = makeTree("inside");
  EXPECT_EQ(resolved("arm.bin", t.roots), (t.wire / "arm.bin").string());
  EXPECT_EQ(resolved("../shared.png", t.roots), (t.project / "shared.png").string());
  EXPECT_EQ(resolveSceneUri("arm.bin", t.roots).size, 12u);
  // A link inside to a file inside is followed.
  fs::create_symlink("../shared.png", t.wire / "link.png");
  EXPECT_EQ(resolved("link.png", t.roots), (t.project / "shared.png").string());
  const ResourceRead read = readSceneResource("arm.bin", t.roots, 12);
  ASSERT_TRUE(read.bytes) << read.error;
  EXPECT_EQ(*read.bytes, "inside bytes");
  EXPECT_EQ(read.path, t.wire / "arm.bin");
}

TEST(UriFiles, LinksThatLeadOutsideAreRefused) {
  const Tree t = makeTree("links");
  fs::create_symlink(t.outside / "secret", t.wire / "secret.bin");
  EXPECT_EQ(resolved("secret.bin", t.roots),
            "refused: is refused: it resolves (through a symbolic link) to '" +
                (t.outside / "secret").string() + "', outside the scene's folder '" +
                t.wire.string() + "' and its project '" + t.project.string() + "'");
  // A link to a folder outside, then "..": the file system's "..", not the string's.
  fs::create_directory_symlink(t.outside, t.wire / "out");
  bulgekit::testing::writeText(t.wire / "secret", "a decoy inside");
  EXPECT_NE(resolved("out/../outside/secret", t.roots).find("outside the scene's folder"),
            std::string::npos);
  EXPECT_NE(resolved("out/secret", t.roots).find("outside the scene's folder"), std::string::npos);
  const ResourceRead read = readSceneResource("secret.bin", t.roots, 1000);
  EXPECT_FALSE(read.bytes);
}

TEST(UriFiles, DevicesFifosAndFoldersAreRefusedWithoutOpeningThem) {
  const Tree t = makeTree("kinds");
  fs::create_symlink("/dev/zero", t.wire / "zero.png");
  EXPECT_EQ(resolved("zero.png", t.roots),
            "refused: is refused: it resolves (through a symbolic link) to '/dev/zero', outside "
            "the scene's folder '" +
                t.wire.string() + "' and its project '" + t.project.string() + "'");
  // A FIFO inside: stat says what it is; opening it would block.
  ASSERT_EQ(::mkfifo((t.wire / "pipe.bin").c_str(), 0600), 0);
  EXPECT_EQ(resolved("pipe.bin", t.roots), "refused: is refused: it is a FIFO, not a regular file");
  EXPECT_FALSE(readSceneResource("pipe.bin", t.roots, 100).bytes);
  fs::create_directory(t.wire / "sub");
  EXPECT_EQ(resolved("sub", t.roots), "refused: is refused: it is a folder, not a regular file");
  EXPECT_EQ(resolved("nothing.bin", t.roots),
            "missing: names no file (there is no '" + (t.wire / "nothing.bin").string() + "')");
}

TEST(UriFiles, AFileLargerThanAllowedIsRefusedBeforeItIsRead) {
  const Tree t = makeTree("sizes");
  const ResourceRead read = readSceneResource("arm.bin", t.roots, 5);
  EXPECT_FALSE(read.bytes);
  EXPECT_EQ(read.error, "is refused: the file is 12 bytes, more than the 5 it may have");
}

TEST(SceneFile, AFifoSceneIsAnErrorAtOnce) {
  const Tree t = makeTree("fifo_scene");
  const fs::path fifo = t.wire / "scene.gltf";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Without a writer, opening it for reading would wait for ever.
  const SceneLoadResult loaded = loadScene(fifo);
  EXPECT_FALSE(loaded.document);
  ASSERT_EQ(loaded.diagnostics.size(), 1u);
  EXPECT_EQ(loaded.diagnostics[0].message,
            fifo.string() + ": cannot read: it is a FIFO, not a regular file");
  fs::create_symlink("/dev/zero", t.wire / "zero.gltf");
  const SceneLoadResult zero = loadScene(t.wire / "zero.gltf");
  EXPECT_FALSE(zero.document);
  ASSERT_EQ(zero.diagnostics.size(), 1u);
  EXPECT_EQ(zero.diagnostics[0].message,
            (t.wire / "zero.gltf").string() +
                ": cannot read: it is a character device, not a regular file");
}

}  // namespace
}  // namespace bulgekit
