// The input format table (io/VolumeFile.h: volumeFormats, detectVolumeFormat): files are
// recognised by their magic whatever their name; a name that promises a format the bytes do
// not hold gets that format's message; raw files need a description (a usage error) and an
// unknown file is an input error.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/VolumeFile.h>

#include <set>
#include <string>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;
using test::TempDir;
using test::writeFile;

/// A small NRRD header (its data is never read: detection looks at the magic only).
const std::string kNrrd =
    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n12345678";

/// A real .vdb file written under @a path, whatever its name.
void writeSomeVdb(const std::string& path) {
    auto grid = openvdb::FloatGrid::create(0.f);
    grid->tree().setValue(openvdb::Coord(1, 2, 3), 5.f);
    grid->setName("density");
    writeVdb(path, grid);
}

const std::string& formatOf(const std::string& path, const LoadOptions& o = {}) {
    return detectVolumeFormat(path, o).name;
}

TEST(TestVolumeFormats, TheTableListsOpenVdbNrrdAndRawLast) {
    const std::vector<VolumeFormat>& formats = volumeFormats();
    ASSERT_EQ(formats.size(), 3u);
    EXPECT_EQ(formats[0].name, "OpenVDB");
    EXPECT_EQ(formats[1].name, "NRRD");
    EXPECT_EQ(formats[2].name, "raw");
    EXPECT_TRUE(formats.back().magic.empty());  // raw has none, and comes last
    std::set<std::string> names, extensions;
    for (const VolumeFormat& f : formats) {
        EXPECT_TRUE(names.insert(f.name).second) << f.name;
        EXPECT_NE(f.read, nullptr) << f.name;
        EXPECT_FALSE(f.noMagic.empty()) << f.name;
        EXPECT_FALSE(f.extensions.empty()) << f.name;
        if (&f != &formats.back()) {
            EXPECT_FALSE(f.magic.empty()) << f.name;
        }
        for (const std::string& e : f.extensions) {
            EXPECT_EQ(e.front(), '.') << e;
            EXPECT_TRUE(extensions.insert(e).second) << "extension in two formats: " << e;
        }
    }
    EXPECT_EQ(formats[0].magic, std::string("\x20\x42\x44\x56", 4));
    EXPECT_EQ(formats[1].magic, "NRRD");
    EXPECT_EQ(formats[1].extensions, (std::vector<std::string>{".nrrd", ".nhdr"}));
}

TEST(TestVolumeFormats, FilesAreRecognisedByTheirMagicWhateverTheName) {
    TempDir dir;
    for (const char* name : {"a.vdb", "a.nrrd", "a.raw", "a.dat", "noextension"}) {
        writeSomeVdb(dir.file(std::string("vdb-") + name));
        EXPECT_EQ(formatOf(dir.file(std::string("vdb-") + name)), "OpenVDB") << name;
        writeFile(dir.file(std::string("nrrd-") + name), kNrrd);
        EXPECT_EQ(formatOf(dir.file(std::string("nrrd-") + name)), "NRRD") << name;
    }
    // And the file loads as what its bytes are.
    const Volume v = loadVolume(dir.file("vdb-a.nrrd"));
    EXPECT_EQ(v.name, "density");
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(1, 2, 3)), 5.f);
}

TEST(TestVolumeFormats, ANameThatPromisesAFormatGetsItsMessage) {
    TempDir dir;
    writeFile(dir.file("bad.vdb"), "this is not a volume");
    std::string m = errorMessage([&] { formatOf(dir.file("bad.vdb")); }, ErrorKind::Input);
    EXPECT_TRUE(contains(m, dir.file("bad.vdb") + ": not an OpenVDB file (bad magic)"));
    // The extension matches ignoring case; an empty file has no magic either.
    writeFile(dir.file("EMPTY.VDB"), "");
    m = errorMessage([&] { formatOf(dir.file("EMPTY.VDB")); }, ErrorKind::Input);
    EXPECT_TRUE(contains(m, "not an OpenVDB file"));
    // Three bytes of the four-byte magic are not enough.
    writeFile(dir.file("short.vdb"), std::string("\x20\x42\x44", 3));
    m = errorMessage([&] { formatOf(dir.file("short.vdb")); }, ErrorKind::Input);
    EXPECT_TRUE(contains(m, "not an OpenVDB file"));
    for (const char* name : {"bad.nrrd", "bad.NHDR"}) {
        writeFile(dir.file(name), "nrrd0004\n");  // lower case: not the magic
        m = errorMessage([&] { formatOf(dir.file(name)); }, ErrorKind::Input);
        EXPECT_TRUE(contains(m, "not a NRRD file")) << name;
    }
}

TEST(TestVolumeFormats, RawNeedsADescription) {
    TempDir dir;
    writeFile(dir.file("v.raw"), std::string(8, '\0'));
    const std::string m = errorMessage([&] { formatOf(dir.file("v.raw")); }, ErrorKind::Usage);
    EXPECT_TRUE(contains(m, "--dims")) << m;
    EXPECT_TRUE(contains(m, "--type")) << m;
    // With one, any file is raw, whatever its name or bytes.
    LoadOptions o;
    o.raw = RawSpec{};
    o.raw->dims = {2, 2, 2};
    EXPECT_EQ(formatOf(dir.file("v.raw"), o), "raw");
    writeSomeVdb(dir.file("looks.vdb"));
    EXPECT_EQ(formatOf(dir.file("looks.vdb"), o), "raw");
    const Volume v = loadVolume(dir.file("v.raw"), o);
    EXPECT_EQ(v.polarity, Polarity::Density);
}

TEST(TestVolumeFormats, AnUnknownFileIsAnInputError) {
    TempDir dir;
    writeFile(dir.file("notes.txt"), "hello, world");
    std::string m = errorMessage([&] { formatOf(dir.file("notes.txt")); }, ErrorKind::Input);
    EXPECT_TRUE(contains(m, "unknown volume format"));
    EXPECT_TRUE(contains(m, dir.file("notes.txt")));
    writeFile(dir.file("empty"), "");
    m = errorMessage([&] { formatOf(dir.file("empty")); }, ErrorKind::Input);
    EXPECT_TRUE(contains(m, "unknown volume format"));
    // A missing file cannot be opened, whatever its name.
    for (const char* name : {"missing.vdb", "missing.raw", "missing"}) {
        m = errorMessage([&] { formatOf(dir.file(name)); }, ErrorKind::Input);
        EXPECT_TRUE(contains(m, "cannot open")) << name;
    }
    // A directory is not a volume either.
    errorMessage([&] { loadVolume(dir.path()); }, ErrorKind::Input);
}

}  // namespace
}  // namespace vdbhatch
