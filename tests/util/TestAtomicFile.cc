// Atomic outputs (util/AtomicFile.h): the file appears under its name only on commit, nothing
// is left behind without one, an existing file is replaced whole, the input is never
// overwritten (however it is spelled), and the same-file and output-path checks the commands
// run before any work.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/util/AtomicFile.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;
using test::fileExists;
using test::listDir;
using test::readBytes;
using test::TempDir;
using test::writeFile;

using Names = std::vector<std::string>;

TEST(TestAtomicFile, TheFileAppearsOnlyOnCommit) {
    TempDir dir;
    const std::string path = dir.file("out.txt");
    {
        AtomicFile f(path);
        EXPECT_EQ(f.path(), path);
        f.stream() << "hello";
        // Before the commit only the temporary exists, beside the target and hidden.
        EXPECT_FALSE(fileExists(path));
        EXPECT_TRUE(fileExists(f.temporaryPath()));
        EXPECT_NE(f.temporaryPath(), path);
        EXPECT_EQ(f.temporaryPath().rfind(dir.path() + "/.", 0), 0u) << f.temporaryPath();
        ASSERT_EQ(listDir(dir.path()).size(), 1u);
        f.commit();
        EXPECT_TRUE(fileExists(path));
        EXPECT_FALSE(fileExists(f.temporaryPath()));
    }
    EXPECT_EQ(readBytes(path), "hello");
    EXPECT_EQ(listDir(dir.path()), Names{"out.txt"});
}

TEST(TestAtomicFile, WithoutACommitNothingIsLeft) {
    TempDir dir;
    std::string temp;
    {
        AtomicFile f(dir.file("out.txt"));
        f.stream() << "partial";
        temp = f.temporaryPath();
        EXPECT_TRUE(fileExists(temp));
    }
    EXPECT_FALSE(fileExists(temp));
    EXPECT_TRUE(listDir(dir.path()).empty());
    // The same when the writer throws half-way.
    EXPECT_THROW(
        {
            AtomicFile f(dir.file("out.txt"));
            f.stream() << "partial";
            throw std::runtime_error("failed");
        },
        std::runtime_error);
    EXPECT_TRUE(listDir(dir.path()).empty());
}

TEST(TestAtomicFile, AnExistingFileIsReplacedWholeOnCommit) {
    TempDir dir;
    const std::string path = dir.file("out.txt");
    writeFile(path, "old contents, longer than the new");
    {
        AtomicFile f(path);
        f.stream() << "new";
        f.stream().flush();
        EXPECT_EQ(readBytes(path), "old contents, longer than the new");
        f.commit();
    }
    EXPECT_EQ(readBytes(path), "new");
    {
        AtomicFile f(path);
        f.stream() << "abandoned";
    }
    EXPECT_EQ(readBytes(path), "new");  // an abandoned write leaves the old file
    EXPECT_EQ(listDir(dir.path()), Names{"out.txt"});
}

TEST(TestAtomicFile, AFileInTheCurrentDirectoryNeedsNoDirectory) {
    TempDir dir;
    char previous[4096];
    ASSERT_NE(::getcwd(previous, sizeof(previous)), nullptr);
    ASSERT_EQ(::chdir(dir.path().c_str()), 0);
    {
        AtomicFile f("plain.txt");
        EXPECT_EQ(f.temporaryPath().rfind(".plain.txt", 0), 0u) << f.temporaryPath();
        f.stream() << "x";
        f.commit();
    }
    ASSERT_EQ(::chdir(previous), 0);
    EXPECT_EQ(readBytes(dir.file("plain.txt")), "x");
}

TEST(TestAtomicFile, RefusesToOverwriteTheInput) {
    TempDir dir;
    const std::string input = dir.file("in.vdb");
    writeFile(input, "input bytes");
    ASSERT_EQ(::symlink(input.c_str(), dir.file("link.vdb").c_str()), 0);
    ASSERT_EQ(::link(input.c_str(), dir.file("hard.vdb").c_str()), 0);
    // The same name, another spelling of it, a symbolic link and a hard link to it.
    for (const std::string& out :
         {input, dir.path() + "/./in.vdb", dir.file("link.vdb"), dir.file("hard.vdb")}) {
        const std::string message =
            errorMessage([&] { AtomicFile f(out, input); }, ErrorKind::Usage);
        EXPECT_TRUE(contains(message, "overwrite the input")) << out;
        EXPECT_TRUE(contains(message, out));
        errorMessage([&] { TemporaryPath t(out, input); }, ErrorKind::Usage);
        errorMessage([&] { checkOutputPath(out, input); }, ErrorKind::Usage);
    }
    EXPECT_EQ(readBytes(input), "input bytes");
    EXPECT_EQ(listDir(dir.path()), (Names{"hard.vdb", "in.vdb", "link.vdb"}));
    // Another name, or an input that does not exist, is fine.
    {
        AtomicFile f(dir.file("out.vdb"), input);
        AtomicFile g(dir.file("out2.vdb"), dir.file("missing.vdb"));
    }
    EXPECT_NO_THROW(checkOutputPath(dir.file("out.vdb"), input));
}

TEST(TestAtomicFile, SameFileComparesDeviceAndInode) {
    TempDir dir;
    const std::string a = dir.file("a"), b = dir.file("b");
    writeFile(a, "same bytes");
    writeFile(b, "same bytes");
    EXPECT_TRUE(sameFile(a, a));
    const std::string leaf = dir.path().substr(dir.path().rfind('/') + 1);
    EXPECT_TRUE(sameFile(a, dir.path() + "/../" + leaf + "/a"));
    EXPECT_FALSE(sameFile(a, b));  // equal contents are not the same file
    ASSERT_EQ(::symlink(a.c_str(), dir.file("s").c_str()), 0);
    ASSERT_EQ(::link(a.c_str(), dir.file("h").c_str()), 0);
    EXPECT_TRUE(sameFile(a, dir.file("s")));
    EXPECT_TRUE(sameFile(dir.file("h"), a));
    EXPECT_FALSE(sameFile(b, dir.file("s")));
    // Missing files are never the same, not even as one name.
    EXPECT_FALSE(sameFile(dir.file("missing"), dir.file("missing")));
    EXPECT_FALSE(sameFile(a, dir.file("missing")));
    EXPECT_FALSE(sameFile("", ""));
}

TEST(TestAtomicFile, CheckDistinctOutputsRefusesOneFileForTwoOutputs) {
    TempDir dir;
    const std::string a = dir.file("a.svg"), b = dir.file("b.svg");
    // The same name is refused even before the file exists.
    const std::string message =
        errorMessage([&] { checkDistinctOutputs(a, a, "-o and --report"); }, ErrorKind::Usage);
    EXPECT_TRUE(contains(message, "-o and --report name the same file '" + a + "'"));
    EXPECT_NO_THROW(checkDistinctOutputs(a, b, "-o and --report"));
    // Two spellings of one existing file.
    writeFile(a, "x");
    errorMessage([&] { checkDistinctOutputs(a, dir.path() + "//a.svg", "outputs"); },
                 ErrorKind::Usage);
    writeFile(b, "x");
    EXPECT_NO_THROW(checkDistinctOutputs(a, b, "outputs"));
}

TEST(TestAtomicFile, CheckOutputPathRefusesADirectoryAndAMissingParent) {
    TempDir dir;
    EXPECT_TRUE(contains(errorMessage([&] { checkOutputPath(dir.path()); }, ErrorKind::Output),
                         "is a directory"));
    EXPECT_TRUE(contains(
        errorMessage([&] { checkOutputPath(dir.file("no/such/out.svg")); }, ErrorKind::Output),
        "does not exist"));
    // A parent that is a file, not a directory.
    writeFile(dir.file("file"), "x");
    errorMessage([&] { checkOutputPath(dir.file("file/out.svg")); }, ErrorKind::Output);
    errorMessage([&] { checkOutputPath(""); }, ErrorKind::Output);
    // A good path passes and creates nothing.
    EXPECT_NO_THROW(checkOutputPath(dir.file("out.svg")));
    EXPECT_EQ(listDir(dir.path()), Names{"file"});
    // AtomicFile refuses the same paths with the same errors.
    errorMessage([&] { AtomicFile f(dir.path()); }, ErrorKind::Output);
    errorMessage([&] { AtomicFile f(dir.file("no/such/out.svg")); }, ErrorKind::Output);
    EXPECT_EQ(listDir(dir.path()), Names{"file"});
}

TEST(TestAtomicFile, TemporaryPathIsRenamedOnCommitAndRemovedOtherwise) {
    TempDir dir;
    const std::string path = dir.file("grid.vdb");
    {
        TemporaryPath t(path);
        // Created at once, so the directory is known to be writable before any work.
        EXPECT_TRUE(fileExists(t.temporary()));
        EXPECT_FALSE(fileExists(path));
        writeFile(t.temporary(), "grid bytes");
        t.commit();
        EXPECT_FALSE(fileExists(t.temporary()));
    }
    EXPECT_EQ(readBytes(path), "grid bytes");
    {
        TemporaryPath t(path);
        writeFile(t.temporary(), "abandoned");
    }
    EXPECT_EQ(readBytes(path), "grid bytes");
    EXPECT_EQ(listDir(dir.path()), Names{"grid.vdb"});
}

TEST(TestAtomicFile, ADeviceOrFifoIsRefusedAndKept) {
    // Issue 18, row 2: the rename would replace them with a regular file.
    TempDir dir;
    const std::string fifo = dir.file("pipe");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    for (const std::string& path : {fifo, std::string("/dev/null")}) {
        EXPECT_TRUE(contains(errorMessage([&] { checkOutputPath(path); }, ErrorKind::Output),
                             "not a regular file"))
            << path;
        errorMessage([&] { AtomicFile f(path); }, ErrorKind::Output);
        errorMessage([&] { TemporaryPath t(path); }, ErrorKind::Output);
    }
    struct stat st {};
    ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode));
    ASSERT_EQ(::stat("/dev/null", &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));
    EXPECT_EQ(listDir(dir.path()), Names{"pipe"});
}

TEST(TestAtomicFile, ALinkPlantedAtTheTemporaryNameIsNotFollowed) {
    // Issue 18, row 3: the temporary name was .NAME.tmpPID, known in advance. A link planted
    // there, or at any name, must never have its target written.
    TempDir dir;
    const std::string path = dir.file("out.txt"), victim = dir.file("victim");
    writeFile(victim, "keep");
    const std::string planted = dir.file(".out.txt.tmp" + std::to_string(::getpid()));
    ASSERT_EQ(::symlink(victim.c_str(), planted.c_str()), 0);
    {
        AtomicFile f(path);
        EXPECT_NE(f.temporaryPath(), planted);
        f.stream() << "new";
        f.commit();
    }
    {
        TemporaryPath t(path);
        EXPECT_NE(t.temporary(), planted);
    }
    EXPECT_EQ(readBytes(victim), "keep");
    EXPECT_EQ(readBytes(path), "new");
    // Two files open at once get different temporaries.
    AtomicFile a(path), b(path);
    EXPECT_NE(a.temporaryPath(), b.temporaryPath());
}

}  // namespace
}  // namespace vdbhatch
