// Bad input everywhere a file or option comes in, as docs/ROBUSTNESS.md lists it: one clear
// message, the documented exit code, and no output file (the rows not already covered by the
// reader and CLI suites).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vdbhatch/io/Nrrd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <thread>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::fileExists;
using test::listDir;
using test::readBytes;
using test::runCli;

class BadInput : public ::testing::Test {
protected:
    const std::string torus = test::torusScene().volume;
    const std::string strokes = test::torusScene().strokes;
};

TEST_F(BadInput, UnwritableOutputLocationsExitFour) {
    // /proc does not take new files even for root; a path under a regular file has no directory.
    for (const std::string& out :
         {std::string("/proc/vdbhatch-test.strokes"), torus + "/x.strokes"}) {
        const auto r = runCli("hatch " + torus + " --iso 0 -o " + out);
        EXPECT_EQ(r.exitCode, 4) << out << ": " << r.output;
        EXPECT_TRUE(contains(r.output, "vdb_hatch:")) << r.output;
        EXPECT_FALSE(fileExists(out));
    }
    const auto e = runCli("export " + strokes + " -o /proc/vdbhatch-test.obj");
    EXPECT_EQ(e.exitCode, 4) << e.output;
}

TEST_F(BadInput, HatchOnBadVolumesExitsThree) {
    test::TempDir out;
    test::writeFile(out.file("garbage.vdb"), "not a vdb at all, just text");
    test::writeFile(out.file("huge.nrrd"),
                    "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 "
                    "100000\nencoding: raw\n\nabcd");
    test::writeFile(out.file("short.raw"), std::string(100, '\1'));
    const std::string o = " --iso 0 -o " + out.file("x.strokes");
    for (const std::string& args : {out.file("garbage.vdb") + o, out.file("huge.nrrd") + o,
                                    out.file("short.raw") + " --dims 8 8 8" + o,
                                    torus + " --grid nosuchgrid" + o, out.file("absent.vdb") + o}) {
        const auto r = runCli("hatch " + args);
        EXPECT_EQ(r.exitCode, 3) << args << ": " << r.output;
        EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1)
            << "one message: " << r.output;
    }
    EXPECT_FALSE(fileExists(out.file("x.strokes")));
}

TEST_F(BadInput, VoxelSizesAndOriginsNoStageCanPlaceExitThree) {
    // Issue 18, row 9: these reached the pipeline and ended in exit 5.
    test::TempDir out;
    const std::string bytes(8, '\x07');
    auto nrrd = [&](const std::string& name, const std::string& space) {
        test::writeFile(out.file(name),
                        "NRRD0004\ntype: unsigned char\ndimension: 3\n"
                        "sizes: 2 2 2\nencoding: raw\n" +
                            space + "\n" + bytes);
        return out.file(name);
    };
    for (const std::string& volume :
         {nrrd("tiny.nrrd",
               "space dimension: 3\nspace directions: (1e-300,0,0) (0,1,0) "
               "(0,0,1)\n"),
          nrrd("huge.nrrd",
               "space dimension: 3\nspace directions: (1e308,0,0) (0,1,0) "
               "(0,0,1)\n"),
          nrrd("far.nrrd",
               "space dimension: 3\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
               "space origin: (1e300,0,0)\n"),
          // Each size inside 1e-9 to 1e9, but too small a voxel for OpenVDB's affine maps.
          nrrd("small.nrrd",
               "space dimension: 3\nspace directions: (1e-8,0,0) (0,1e-8,0) "
               "(0,0,1e-8)\n")}) {
        for (const std::string& cmd :
             {"hatch " + volume + " --iso 3 -o " + out.file("x.strokes"), "info " + volume}) {
            const auto r = runCli(cmd);
            EXPECT_EQ(r.exitCode, 3) << cmd << ": " << r.output;
        }
    }
    EXPECT_FALSE(fileExists(out.file("x.strokes")));
}

TEST_F(BadInput, AReportThatCannotBeWrittenLeavesNoOtherOutput) {
    // Issue 18, row 6: exit 4, but the strokes or the drawing were left behind.
    test::TempDir out;
    const std::string report = " --report /proc/vdbhatch-test.json";
    const auto h = runCli("hatch " + torus + " --iso 0 -o " + out.file("x.strokes") + report);
    EXPECT_EQ(h.exitCode, 4) << h.output;
    const auto d =
        runCli("draw " + strokes + " --volume " + torus + " -o " + out.file("x.svg") + report);
    EXPECT_EQ(d.exitCode, 4) << d.output;
    EXPECT_EQ(listDir(out.path()), std::vector<std::string>{});
    // With a report that can be written, both appear.
    const auto ok = runCli("hatch " + torus + " --iso 0 -o " + out.file("x.strokes") +
                           " --report " + out.file("x.json"));
    EXPECT_EQ(ok.exitCode, 0) << ok.output;
    EXPECT_EQ(listDir(out.path()), (std::vector<std::string>{"x.json", "x.strokes"}));
}

TEST_F(BadInput, AFifoOrADirectoryAsTheVolumeExitsThreeWithoutWaiting) {
    // Issue 18, row 10: reading a FIFO's magic number blocked forever.
    test::TempDir out;
    const std::string fifo = out.file("pipe.vdb"), nrrd = out.file("pipe.nrrd");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    ASSERT_EQ(::mkfifo(nrrd.c_str(), 0600), 0);
    // A detached NRRD header whose data file is a FIFO.
    test::writeFile(out.file("detached.nhdr"),
                    "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nendian: little\n"
                    "encoding: raw\n"
                    "data file: pipe.nrrd\n\n");
    for (const std::string& cmd :
         {"hatch " + fifo + " --iso 0 -o " + out.file("x.strokes"), "info " + nrrd, "info " + fifo,
          "stats " + fifo, "stats " + out.file("detached.nhdr"),
          "hatch " + out.path() + " --iso 0 -o " + out.file("x.strokes")}) {
        const auto r = runCli(cmd);
        EXPECT_EQ(r.exitCode, 3) << cmd << ": " << r.output;
        EXPECT_TRUE(contains(r.output, "not a regular file") ||
                    contains(r.output, "is a directory"))
            << r.output;
    }
    EXPECT_FALSE(fileExists(out.file("x.strokes")));
}

TEST_F(BadInput, MakeRefusesSizesThatAreNotPositive) {
    // Issue 18, row 13: these gave the default radius-20 sphere, exit 0.
    test::TempDir out;
    for (const char* size : {"--radius nan", "--radius -5", "--radius 0", "--major inf",
                             "--minor -1", "--axes 3 0 2", "--axes 3 nan 2"}) {
        const auto r = runCli(std::string("make sphere ") + size + " -o " + out.file("s.vdb"));
        EXPECT_EQ(r.exitCode, 2) << size << ": " << r.output;
        EXPECT_TRUE(contains(r.output, "must be a positive number")) << r.output;
    }
    // Too large for the grid's coordinates, and a voxel size that is no size.
    for (const char* size : {"--radius 1e12", "--spacing inf 1 1"}) {
        const auto r = runCli(std::string("make sphere ") + size + " -o " + out.file("s.vdb"));
        EXPECT_EQ(r.exitCode, 2) << size << ": " << r.output;
    }
    EXPECT_FALSE(fileExists(out.file("s.vdb")));
    EXPECT_EQ(runCli("make sphere --radius 5 -o " + out.file("s.vdb")).exitCode, 0);
}

TEST_F(BadInput, ExportOnTruncatedOrForeignFilesExitsThree) {
    test::TempDir out;
    const std::string bytes = readBytes(strokes);
    test::writeFile(out.file("cut.strokes"), bytes.substr(0, bytes.size() - 100));
    test::writeFile(out.file("empty.strokes"), "");
    for (const std::string& in :
         {out.file("cut.strokes"), out.file("empty.strokes"), torus, out.path()}) {
        const auto r = runCli("export " + in + " -o " + out.file("x.obj"));
        EXPECT_EQ(r.exitCode, 3) << in << ": " << r.output;
    }
    EXPECT_FALSE(fileExists(out.file("x.obj")));
}

// SIGINT, and the signals that left a 290 MB temporary file behind (issue 18, row 16).
TEST_F(BadInput, InterruptRemovesTheTemporaryFile) {
    // A volume big enough that writing its .vdb takes a while: import it, wait until the
    // temporary output appears, signal, and expect it gone and exit code 128 + the signal.
    test::TempDir out;
    DenseVolume d;
    d.dims = {256, 256, 160};
    d.values.resize(d.voxelCount());
    for (std::size_t i = 0; i < d.values.size(); ++i) d.values[i] = float((i * 2654435761u) % 1000);
    writeNrrd(out.file("big.nrrd"), d);
    for (const int sig : {SIGINT, SIGHUP, SIGUSR1}) {
        SCOPED_TRACE(sig);
        const pid_t pid = fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            const std::string target = out.file("big.vdb");
            execl(VDBHATCH_CLI, VDBHATCH_CLI, "import", out.file("big.nrrd").c_str(), "-o",
                  target.c_str(), static_cast<char*>(nullptr));
            _exit(127);
        }
        bool sawTemporary = false;
        const auto start = std::chrono::steady_clock::now();
        while (!sawTemporary &&
               std::chrono::steady_clock::now() - start < std::chrono::seconds(60)) {
            for (const std::string& n : listDir(out.path())) sawTemporary |= n[0] == '.';
            if (!sawTemporary) std::this_thread::sleep_for(std::chrono::microseconds(200));
            int status;
            if (waitpid(pid, &status, WNOHANG) == pid) {
                GTEST_SKIP() << "the import finished before its temporary file was seen";
            }
        }
        ASSERT_TRUE(sawTemporary);
        kill(pid, sig);
        int status = 0;
        ASSERT_EQ(waitpid(pid, &status, 0), pid);
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
            GTEST_SKIP() << "the import finished before the signal arrived";
        }
        EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 128 + sig) << status;
        for (const std::string& n : listDir(out.path())) {
            EXPECT_NE(n[0], '.') << "temporary file left behind: " << n;
            EXPECT_NE(n, "big.vdb");
        }
    }
}

// A full disk (a file size limit, with SIGXFSZ ignored as a shell's trap does, so writes
// fail with EFBIG): io::File::write did not check its stream, so `make` said "wrote" and
// left a cut .vdb (issue 18, row 4). Stroke files were already checked.
TEST_F(BadInput, AFullDiskWhileWritingIsAnOutputErrorAndLeavesNothing) {
    test::TempDir out;
    const auto limited = [&](const std::string& args) {
        return test::runCommand("bash -c \"trap '' XFSZ; ulimit -f 16; exec " +
                                std::string(VDBHATCH_CLI) + " " + args + "\"");
    };
    const auto make = limited("make sphere --radius 40 -o " + out.file("s.vdb"));
    EXPECT_EQ(make.exitCode, 4) << make.output;
    EXPECT_TRUE(test::contains(make.output, "disk may be full")) << make.output;
    const auto hatch = limited("hatch " + torus + " --iso 0 -o " + out.file("t.strokes"));
    EXPECT_EQ(hatch.exitCode, 4) << hatch.output;
    EXPECT_TRUE(listDir(out.path()).empty()) << "left: " << listDir(out.path()).size();
}

// Steps of a thousandth of a voxel, each allowed on its own, made 14 million points, 1.8 GB
// and 85 s on an 85K-voxel torus: tracing stops at its point budget and says which options
// to raise, with no output (issue 18, row 11).
TEST_F(BadInput, StepsTooFineForTheSurfaceStopAtThePointBudget) {
    test::TempDir in, out;
    // A small torus: few seeds, so the budget is its floor of 65536 points, not 32 per seed
    // of a large surface (the sanitized suite runs this).
    ASSERT_EQ(runCli("make torus --major 12 --minor 5 -o " + in.file("t.vdb")).exitCode, 0);
    for (const char* mode : {"tone", "curvature"}) {
        const auto r = runCli("hatch " + in.file("t.vdb") + " --iso 0 --hatching " + mode +
                              " --min-step 0.001 --max-step 0.001 --tolerance 0.0001 -o " +
                              out.file("t.strokes"));
        EXPECT_EQ(r.exitCode, 2) << mode << ": " << r.output;
        EXPECT_TRUE(contains(r.output, "steps are too fine")) << r.output;
        EXPECT_TRUE(listDir(out.path()).empty());
    }
}

// Exit 5 means a bug (issue 18, item 5): no input of the fuzz corpora, given to the commands
// that read its kind, may give it; refusals are 2, 3 or 4 and sound inputs 0.
TEST_F(BadInput, NoFuzzCorpusInputGivesExitFive) {
    namespace fs = std::filesystem;
    const fs::path corpus = fs::path(VDBHATCH_SOURCE_DIR) / "fuzz" / "corpus";
    test::TempDir out;
    const std::map<std::string, std::vector<std::string>> commands = {
        {"nrrd", {"info {}", "stats {}", "hatch {} --iso 1 --quiet -o " + out.file("a.strokes")}},
        {"raw", {"info {} --dims 2 2 2", "info {} --dims 2 1 1 --type float32"}},
        {"strokes",
         {"export {} -o " + out.file("a.obj"),
          "draw {} --volume " + torus + " -o " + out.file("a.svg")}},
        {"vdb", {"info {} --verify", "hatch {} --iso 0 --quiet -o " + out.file("b.strokes")}},
    };
    int runs = 0;
    for (const auto& [kind, lines] : commands) {
        for (const auto& e : fs::directory_iterator(corpus / kind)) {
            for (std::string line : lines) {
                line.replace(line.find("{}"), 2, "'" + e.path().string() + "'");
                const auto r = runCli(line);
                EXPECT_NE(r.exitCode, 5) << line << "\n" << r.output;
                EXPECT_LE(r.exitCode, 4) << line << "\n" << r.output;
                ++runs;
            }
        }
    }
    EXPECT_GE(runs, 20);
}

}  // namespace
}  // namespace vdbhatch
