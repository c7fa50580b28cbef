// Loading volumes for the pipeline: every shared NRRD and .vdb file, grid selection by name,
// polarity, masking of NaN/Inf, dense-to-sparse conversion, and writing .vdb files safely.
#include <gtest/gtest.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/io/Raw.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/ValueRange.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;
using test::listDir;
using test::readBytes;

namespace fs = std::filesystem;

/// Files with @a ext in @a dir of the shared data, sorted; empty when the data is absent.
std::vector<std::string> sharedFiles(const std::string& dir, const std::string& ext) {
    std::vector<std::string> out;
    const std::string root = test::sharedDataDir();
    if (root.empty() || !fs::is_directory(root + "/" + dir)) return out;
    for (const auto& e : fs::directory_iterator(root + "/" + dir)) {
        if (e.path().extension() == ext) out.push_back(e.path().string());
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::string sharedVdb(const std::string& name) {
    const std::string root = test::sharedDataDir();
    return root.empty() ? std::string() : root + "/vdb/" + name;
}

/// Writes grids of any types with OpenVDB itself, as other tools would.
void writeGrids(const std::string& path, const openvdb::GridPtrVec& grids) {
    openvdb::io::File file(path);
    file.write(grids);
    file.close();
}

#define SKIP_WITHOUT_SHARED_DATA() \
    if (test::sharedDataDir().empty()) GTEST_SKIP() << "no shared data folder"

/// 13 x 7 x 5 voxels, a third of them at @a background, the rest distinct.
DenseVolume oddDense(float background) {
    DenseVolume d;
    d.dims = {13, 7, 5};
    d.spacing = {0.5, 2.0, 1.25};
    d.origin = {1.0, -2.0, 3.5};
    d.values.resize(d.voxelCount());
    for (std::size_t k = 0; k < 5; ++k)
        for (std::size_t j = 0; j < 7; ++j)
            for (std::size_t i = 0; i < 13; ++i) {
                const bool bg = (i + 2 * j + 3 * k) % 3 == 0;
                d.at(i, j, k) =
                    bg ? background : float(i) * 100.f + float(j) * 10.f + float(k) - 250.f;
            }
    return d;
}

class TestVolume : public ::testing::Test {
protected:
    void SetUp() override { initialize(); }
    test::TempDir mDir;
};

TEST_F(TestVolume, EverySharedNrrdLoadsAsDensity) {
    const auto files = sharedFiles("volumes", ".nrrd");
    if (files.empty()) GTEST_SKIP() << "no shared volumes";
    // From shared/data/README.md.
    const std::map<std::string, std::pair<openvdb::Coord, openvdb::Vec3d>> expected = {
        {"blunt_fin.nrrd", {openvdb::Coord(256, 128, 64), openvdb::Vec3d(1, 0.75, 1)}},
        {"tooth.nrrd", {openvdb::Coord(103, 94, 161), openvdb::Vec3d(1, 1, 1)}},
        {"silicium.nrrd", {openvdb::Coord(98, 34, 34), openvdb::Vec3d(1, 1, 1)}},
        {"shockwave.nrrd", {openvdb::Coord(64, 64, 512), openvdb::Vec3d(1, 1, 1)}},
        {"bucky.nrrd", {openvdb::Coord(32, 32, 32), openvdb::Vec3d(1, 1, 1)}},
    };
    for (const std::string& path : files) {
        SCOPED_TRACE(path);
        const Volume v = loadVolume(path);
        ASSERT_TRUE(v.grid);
        EXPECT_GT(v.grid->activeVoxelCount(), 0u);
        EXPECT_EQ(v.polarity, Polarity::Density);
        EXPECT_EQ(v.maskedVoxels, 0u);
        EXPECT_TRUE(v.grid->transform().isLinear());
        // The value range the loader recorded is the one a pass over the grid finds.
        ASSERT_TRUE(v.knownRange);
        EXPECT_EQ(v.knownRange->min(), gridValueRange(*v.grid).min());
        EXPECT_EQ(v.knownRange->max(), gridValueRange(*v.grid).max());
        const auto bbox = v.grid->evalActiveVoxelBoundingBox();
        EXPECT_GE(bbox.min().x(), 0);
        EXPECT_GE(bbox.min().y(), 0);
        EXPECT_GE(bbox.min().z(), 0);
        const auto it = expected.find(fs::path(path).filename().string());
        if (it == expected.end()) continue;
        const openvdb::Coord dims = it->second.first;
        const openvdb::Vec3d spacing = it->second.second;
        EXPECT_LT(bbox.max().x(), dims.x());
        EXPECT_LT(bbox.max().y(), dims.y());
        EXPECT_LT(bbox.max().z(), dims.z());
        const openvdb::Vec3d vs = v.grid->voxelSize();
        for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(vs[a], spacing[a]) << a;
        // Voxel (i, j, k) sits at (i*sx, j*sy, k*sz): no half-voxel shift.
        const openvdb::Vec3d w = v.grid->indexToWorld(openvdb::Coord(4, 8, 2));
        EXPECT_DOUBLE_EQ(w.x(), 4 * spacing[0]);
        EXPECT_DOUBLE_EQ(w.y(), 8 * spacing[1]);
        EXPECT_DOUBLE_EQ(w.z(), 2 * spacing[2]);
    }
}

TEST_F(TestVolume, SharedNrrdValuesMatchTheDenseFile) {
    SKIP_WITHOUT_SHARED_DATA();
    const std::string path = test::sharedDataDir() + "/volumes/bucky.nrrd";
    if (!test::fileExists(path)) GTEST_SKIP() << "no bucky.nrrd";
    const DenseVolume dense = readNrrd(path);
    const Volume v = loadVolume(path);
    auto acc = v.grid->getConstAccessor();
    for (std::size_t k = 0; k < dense.dims[2]; ++k)
        for (std::size_t j = 0; j < dense.dims[1]; ++j)
            for (std::size_t i = 0; i < dense.dims[0]; ++i) {
                const openvdb::Coord c{int(i), int(j), int(k)};
                ASSERT_EQ(acc.getValue(c), dense.at(i, j, k)) << c;
            }
}

TEST_F(TestVolume, EverySharedVdbLoadsExceptTheVelocityField) {
    const auto files = sharedFiles("vdb", ".vdb");
    if (files.empty()) GTEST_SKIP() << "no shared .vdb files";
    for (const std::string& path : files) {
        SCOPED_TRACE(path);
        if (fs::path(path).filename() == "zeno_vel_bound.vdb") {
            const std::string msg = errorMessage([&] { loadVolume(path); }, ErrorKind::Input);
            EXPECT_TRUE(contains(msg, path));
            EXPECT_TRUE(contains(msg, "vec3s"));
            EXPECT_TRUE(contains(msg, "'vel'"));
            continue;
        }
        const Volume v = loadVolume(path);
        ASSERT_TRUE(v.grid);
        EXPECT_GT(v.grid->activeVoxelCount(), 0u);
        EXPECT_EQ(v.name, v.grid->getName());
        const bool levelSet = v.grid->getGridClass() == openvdb::GRID_LEVEL_SET;
        EXPECT_EQ(v.polarity, levelSet ? Polarity::LevelSet : Polarity::Density);
    }
}

TEST_F(TestVolume, VelocityFieldByNameIsRefusedNamingItsType) {
    SKIP_WITHOUT_SHARED_DATA();
    LoadOptions o;
    o.gridName = "vel";
    const std::string path = sharedVdb("zeno_vel_bound.vdb");
    const std::string msg = errorMessage([&] { loadVolume(path, o); }, ErrorKind::Input);
    EXPECT_TRUE(contains(msg, path));
    EXPECT_TRUE(contains(msg, "vec3s"));
}

TEST_F(TestVolume, UnnamedZenoGridsLoadByDefault) {
    SKIP_WITHOUT_SHARED_DATA();
    for (const std::string name : {"zeno_sphere.vdb", "zeno_res.vdb"}) {
        SCOPED_TRACE(name);
        const Volume v = loadVolume(sharedVdb(name));
        ASSERT_TRUE(v.grid);
        EXPECT_EQ(v.name, "");
        EXPECT_EQ(v.polarity, Polarity::LevelSet);
        EXPECT_GT(v.grid->activeVoxelCount(), 0u);
    }
}

TEST_F(TestVolume, PolarityFollowsTheGridClass) {
    SKIP_WITHOUT_SHARED_DATA();
    const std::map<std::string, Polarity> expected = {
        {"openvdb_cube.vdb", Polarity::LevelSet}, {"openvdb_icosahedron.vdb", Polarity::LevelSet},
        {"zeno_sphere.vdb", Polarity::LevelSet},  {"elyg_fogTommy.vdb", Polarity::Density},
        {"elyg_pyro.vdb", Polarity::Density},
    };
    for (const auto& [name, polarity] : expected) {
        EXPECT_EQ(loadVolume(sharedVdb(name)).polarity, polarity) << name;
    }
    LoadOptions o;
    o.polarity = Polarity::Density;
    EXPECT_EQ(loadVolume(sharedVdb("zeno_sphere.vdb"), o).polarity, Polarity::Density);
}

TEST_F(TestVolume, GridByName) {
    SKIP_WITHOUT_SHARED_DATA();
    LoadOptions o;
    o.gridName = "ls_icosahedron";
    const Volume v = loadVolume(sharedVdb("openvdb_icosahedron.vdb"), o);
    EXPECT_EQ(v.name, "ls_icosahedron");

    o.gridName = "density";
    const std::string path = sharedVdb("openvdb_icosahedron.vdb");
    const std::string msg = errorMessage([&] { loadVolume(path, o); }, ErrorKind::Input);
    EXPECT_TRUE(contains(msg, path));
    EXPECT_TRUE(contains(msg, "'density' not found"));
    EXPECT_TRUE(contains(msg, "'ls_icosahedron'"));
}

TEST_F(TestVolume, MissingGridNameListsEveryGridInTheFile) {
    auto a = openvdb::FloatGrid::create(0.0f);
    a->setName("alpha");
    a->tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
    auto b = openvdb::DoubleGrid::create(0.0);
    b->setName("beta");
    b->tree().setValue(openvdb::Coord(0), 2.0);
    auto c = openvdb::Vec3SGrid::create();
    c->setName("gamma");
    const std::string path = mDir.file("three.vdb");
    writeGrids(path, {a, b, c});

    LoadOptions o;
    o.gridName = "delta";
    const std::string msg = errorMessage([&] { loadVolume(path, o); }, ErrorKind::Input);
    EXPECT_TRUE(contains(msg, path));
    for (const char* name : {"'delta'", "'alpha'", "'beta'", "'gamma'"}) {
        EXPECT_TRUE(contains(msg, name));
    }
    o.gridName = "beta";
    const Volume v = loadVolume(path, o);
    EXPECT_EQ(v.name, "beta");
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(0)), 2.0f);
}

TEST_F(TestVolume, NonFiniteVoxelsAreMaskedAndCounted) {
    auto grid = openvdb::FloatGrid::create(-1.0f);
    grid->setName("nan");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    grid->tree().setValue(openvdb::Coord(0, 0, 0), nan);
    grid->tree().setValue(openvdb::Coord(1, 0, 0), inf);
    grid->tree().setValue(openvdb::Coord(2, 0, 0), -inf);
    grid->tree().setValue(openvdb::Coord(3, 0, 0), 5.0f);
    // A NaN tile of a whole leaf: 8^3 voxels.
    grid->tree().addTile(1, openvdb::Coord(64, 64, 64), nan, true);
    const std::string path = mDir.file("nan.vdb");
    writeVdb(path, grid);

    const Volume v = loadVolume(path);
    EXPECT_EQ(v.maskedVoxels, 3u + 512u);
    auto acc = v.grid->getConstAccessor();
    for (const openvdb::Coord& c : {openvdb::Coord(0, 0, 0), openvdb::Coord(1, 0, 0),
                                    openvdb::Coord(2, 0, 0), openvdb::Coord(67, 70, 65)}) {
        EXPECT_EQ(acc.getValue(c), -1.0f) << c;
    }
    EXPECT_EQ(acc.getValue(openvdb::Coord(3, 0, 0)), 5.0f);
    for (auto it = v.grid->cbeginValueAll(); it; ++it) ASSERT_TRUE(std::isfinite(*it));
}

TEST_F(TestVolume, NonFiniteNrrdVoxelsBecomeTheSmallestValue) {
    DenseVolume d;
    d.dims = {3, 2, 1};
    d.values = {4.0f, std::numeric_limits<float>::quiet_NaN(),
                2.0f, std::numeric_limits<float>::infinity(),
                7.0f, 3.0f};
    const std::string path = mDir.file("nan.nrrd");
    writeNrrd(path, d);
    Volume v = loadVolume(path);
    EXPECT_EQ(v.maskedVoxels, 2u);
    EXPECT_EQ(v.grid->background(), 2.0f);
    EXPECT_EQ(valueRange(v).min(), 2.0f);
    EXPECT_EQ(valueRange(v).max(), 7.0f);
    auto acc = v.grid->getConstAccessor();
    EXPECT_EQ(acc.getValue(openvdb::Coord(1, 0, 0)), 2.0f);
    EXPECT_EQ(acc.getValue(openvdb::Coord(0, 1, 0)), 2.0f);
    EXPECT_EQ(acc.getValue(openvdb::Coord(1, 1, 0)), 7.0f);
    // Cropping away the largest value forgets the recorded range.
    cropVolume(v, openvdb::BBoxd(openvdb::Vec3d(-0.5), openvdb::Vec3d(1.5, 0.5, 0.5)));
    EXPECT_FALSE(v.knownRange);
    EXPECT_EQ(valueRange(v).max(), 4.0f);
}

/// What gridFromSamples must equal: OpenVDB's own copyFromDense with tolerance 0 on the
/// floats, after NaN and Inf became the background (the loader before it decoded blocks itself).
openvdb::FloatGrid::Ptr copyFromDenseAsBefore(DenseVolume d, float background) {
    for (float& v : d.values) {
        if (!std::isfinite(v)) v = background;
    }
    const openvdb::CoordBBox box(
        openvdb::Coord(0),
        openvdb::Coord(int(d.dims[0]) - 1, int(d.dims[1]) - 1, int(d.dims[2]) - 1));
    openvdb::tools::Dense<const float, openvdb::tools::LayoutXYZ> view(box, d.values.data());
    auto grid = openvdb::FloatGrid::create(background);
    openvdb::tools::copyFromDense(view, grid->tree(), 0.0f);
    return grid;
}

void expectSameTree(const openvdb::FloatGrid& a, const openvdb::FloatGrid& b,
                    const std::string& what) {
    EXPECT_EQ(a.tree().leafCount(), b.tree().leafCount()) << what;
    EXPECT_EQ(a.tree().activeTileCount(), b.tree().activeTileCount()) << what;
    EXPECT_EQ(a.activeVoxelCount(), b.activeVoxelCount()) << what;
    EXPECT_EQ(volumeFingerprint(a), volumeFingerprint(b)) << what;  // values, masks, tiles
}

TEST_F(TestVolume, GridFromSamplesBuildsTheTreeCopyFromDenseBuilds) {
    // 37 x 21 x 19: partial blocks on every far face; a constant active slab (tiles, merged
    // by pruning where a whole node is constant), background runs, NaN and Inf, and -0.0.
    DenseVolume d;
    d.dims = {37, 21, 19};
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 10.0f);
    for (std::size_t k = 0; k < d.dims[2]; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i) {
                float v = i < 8 ? 0.0f : i < 24 ? 3.0f : u(rng) < 4.0f ? 0.0f : u(rng);
                if (i == 30 && j == 3) v = std::numeric_limits<float>::quiet_NaN();
                if (i == 31 && k == 2) v = -std::numeric_limits<float>::infinity();
                if (i == 33 && j == 9) v = -0.0f;
                d.values.push_back(v);
            }
    std::size_t masked = 0;
    const auto ours = gridFromSamples(DenseSamples::viewOf(d), 0.0f, &masked);
    expectSameTree(*ours, *copyFromDenseAsBefore(d, 0.0f), "mixed");
    EXPECT_EQ(masked, d.dims[2] + d.dims[1]);
    EXPECT_GT(ours->tree().activeTileCount(), 0u);
    const auto range = finiteSampleRange(DenseSamples::viewOf(d));
    EXPECT_EQ(range.min(), -0.0f);
    float largest = 0.0f;
    for (float v : d.values) largest = std::isfinite(v) ? std::max(largest, v) : largest;
    EXPECT_EQ(range.max(), largest);  // NaN and Inf are not samples of the range
    // The range the loader records is the grid's (active values and background).
    Volume loaded;
    loaded.grid = gridFromSamples(DenseSamples::viewOf(d), range.min());
    const auto grid = gridValueRange(*loaded.grid);
    EXPECT_EQ(grid.min(), range.min());
    EXPECT_EQ(grid.max(), range.max());

    // Every sample type and byte order decodes as decodeSamples does.
    for (SampleType type :
         {SampleType::UInt8, SampleType::Int16, SampleType::UInt32, SampleType::Float64}) {
        for (Endian endian : {Endian::Little, Endian::Big}) {
            DenseVolume v;
            v.dims = {11, 9, 17};
            std::string bytes;
            for (std::size_t n = 0; n < v.voxelCount(); ++n) {
                const int x = int(rng() % 7) == 0 ? 0 : int(rng() % 200);
                v.values.push_back(float(x));
                switch (type) {
                    case SampleType::UInt8:
                        bytes += test::encode(std::vector<std::uint8_t>{std::uint8_t(x)}, endian);
                        break;
                    case SampleType::Int16:
                        bytes += test::encode(std::vector<std::int16_t>{std::int16_t(-x)}, endian);
                        v.values.back() = float(-x);
                        break;
                    case SampleType::UInt32:
                        bytes += test::encode(std::vector<std::uint32_t>{std::uint32_t(x)}, endian);
                        break;
                    default:
                        bytes += test::encode(std::vector<double>{x + 0.25}, endian);
                        v.values.back() = float(x + 0.25);
                }
            }
            DenseSamples s;
            s.dims = v.dims;
            s.type = type;
            s.endian = endian;
            s.data = reinterpret_cast<const unsigned char*>(bytes.data());
            const auto samples = finiteSampleRange(s);
            const float bg = samples.min();
            EXPECT_EQ(bg, *std::min_element(v.values.begin(), v.values.end()));
            EXPECT_EQ(samples.max(), *std::max_element(v.values.begin(), v.values.end()));
            expectSameTree(*gridFromSamples(s, bg), *copyFromDenseAsBefore(v, bg),
                           sampleTypeName(type));
        }
    }
}

/// 21 x 11 x 43 small integers (5.4 layers of blocks): a third at the background 0, and two
/// layers of one value, which become tiles.
DenseVolume layeredDense() {
    DenseVolume d;
    d.dims = {21, 11, 43};
    d.spacing = {0.5, 1.0, 2.0};
    d.values.resize(d.voxelCount());
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> level(-4, 9);
    for (float& v : d.values) v = float(std::max(0, level(rng)));
    for (std::size_t k = 16; k < 32; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i) d.at(i, j, k) = 4.0f;
    return d;
}

// Loading reads the box in slabs and gives back a mapped file's pages after each: the grid and
// the range are the same for any slab size, and the same from the file as from memory.
TEST_F(TestVolume, MappedFilesAndEverySlabSizeGiveTheSameGrid) {
    const DenseVolume d = layeredDense();
    const auto reference = copyFromDenseAsBefore(d, 0.0f);
    EXPECT_GT(reference->tree().activeTileCount(), 0u);
    const DenseSamples memory = DenseSamples::viewOf(d);
    for (std::size_t slab : {1, 2, 3, 6, 100}) {
        const std::string what = "slab " + std::to_string(slab);
        expectSameTree(*gridFromSamples(memory, 0.0f, nullptr, slab), *reference, what);
        const auto range = finiteSampleRange(memory, slab);
        EXPECT_EQ(range.min(), 0.0f) << what;
        EXPECT_EQ(range.max(), 9.0f) << what;
    }

    // A raw NRRD's samples are mapped, not read; pages given back by one pass are mapped
    // again by the next.
    const std::string nrrd = mDir.file("layers.nrrd");
    writeNrrd(nrrd, d, /*asUInt8=*/true);
    const DenseSamples mapped = readNrrdSamples(nrrd);
    EXPECT_TRUE(mapped.owner.get_deleter().fileMapping);
    for (std::size_t slab : {1, 2, 100}) {
        const std::string what = "mapped NRRD, slab " + std::to_string(slab);
        expectSameTree(*gridFromSamples(mapped, 0.0f, nullptr, slab), *reference, what);
        EXPECT_EQ(finiteSampleRange(mapped, slab).max(), 9.0f) << what;
    }
    expectSameTree(*loadVolume(nrrd).grid, *reference, "loadVolume");

    // A raw file alike, and a detached NRRD header whose data is the last bytes of its file.
    const std::string raw = mDir.file("layers.raw");
    std::string bytes;
    for (float v : d.values) bytes.push_back(char(v));
    test::writeFile(raw, "junk" + bytes);
    test::writeFile(mDir.file("layers.nhdr"),
                    "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 21 11 43\n"
                    "spacings: 0.5 1 2\nencoding: raw\nbyte skip: -1\ndata file: layers.raw\n\n");
    const DenseSamples detached = readNrrdSamples(mDir.file("layers.nhdr"));
    EXPECT_TRUE(detached.owner.get_deleter().fileMapping);
    expectSameTree(*gridFromSamples(detached, 0.0f), *reference, "detached, byte skip -1");
    test::writeFile(raw, bytes);
    RawSpec spec;
    spec.dims = d.dims;
    spec.spacing = d.spacing;
    const DenseSamples rawSamples = readRawSamples(raw, spec);
    EXPECT_TRUE(rawSamples.owner.get_deleter().fileMapping);
    expectSameTree(*gridFromSamples(rawSamples, 0.0f), *reference, "raw");
}

// A volume whose grid would pass --memory-limit is refused while it is read, as an input error
// (exit 3), before the machine runs out: dense input before a slab, a .vdb file before its
// leaves' values. Under a limit it keeps, the grid is the same as without one.
TEST_F(TestVolume, AGridPastTheMemoryLimitIsRefusedAsItIsRead) {
    const DenseVolume d = layeredDense();  // 43 slices: slabs of 16 start at 0, 16 and 32
    const std::string nrrd = mDir.file("layers.nrrd");
    writeNrrd(nrrd, d, /*asUInt8=*/true);
    LoadOptions roomy;
    roomy.memoryLimit = heldBytes() + (std::size_t(1) << 40);
    expectSameTree(*loadVolume(nrrd, roomy).grid, *copyFromDenseAsBefore(d, 0.0f), "roomy");

    LoadOptions tight;
    tight.memoryLimit = std::size_t(1) << 20;  // less than the process holds already
    const std::string dense = errorMessage([&] { loadVolume(nrrd, tight); }, ErrorKind::Input);
    EXPECT_TRUE(contains(dense, "--memory-limit 1M is too small for " + nrrd));
    EXPECT_TRUE(contains(dense, "reading slices 16 to 42 of its grid"));

    auto sphere =
        openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.0f, openvdb::Vec3f(0), 1.0f);
    const std::string vdb = mDir.file("sphere.vdb");
    writeGrids(vdb, {sphere});
    expectSameTree(*loadVolume(vdb, roomy).grid, *sphere, "roomy .vdb");
    const std::string file = errorMessage([&] { loadVolume(vdb, tight); }, ErrorKind::Input);
    EXPECT_TRUE(contains(file, "reading the values of its " +
                                   std::to_string(sphere->tree().leafCount()) + " leaves"))
        << file;
}

TEST_F(TestVolume, SharedScansLoadAsCopyFromDenseLoadsThem) {
    if (test::sharedDataDir().empty()) GTEST_SKIP() << "no shared data folder";
    for (const char* name : {"fuel", "neghip", "nucleon", "bucky", "marschner_lobb"}) {
        const std::string path = test::sharedDataDir() + "/volumes/" + name + ".nrrd";
        const DenseVolume d = readNrrd(path);
        const Volume v = loadVolume(path);
        float bg = std::numeric_limits<float>::infinity();
        for (float x : d.values) bg = std::isfinite(x) ? std::min(bg, x) : bg;
        expectSameTree(*v.grid, *copyFromDenseAsBefore(d, bg), name);
    }
}

TEST_F(TestVolume, GridFromDenseKeepsEveryValueOfAnOddSizedVolume) {
    const float bg = 0.0f;
    const DenseVolume d = oddDense(bg);
    const auto grid = gridFromDense(d, bg);
    ASSERT_TRUE(grid);
    EXPECT_EQ(grid->background(), bg);
    auto acc = grid->getConstAccessor();
    std::size_t active = 0;
    for (std::size_t k = 0; k < d.dims[2]; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i) {
                const openvdb::Coord c{int(i), int(j), int(k)};
                EXPECT_EQ(acc.getValue(c), d.at(i, j, k)) << c;
                EXPECT_EQ(acc.isValueOn(c), d.at(i, j, k) != bg) << c;
                active += d.at(i, j, k) != bg;
            }
    EXPECT_EQ(grid->activeVoxelCount(), active);
    // Nothing outside the box.
    for (const openvdb::Coord& c : {openvdb::Coord(13, 0, 0), openvdb::Coord(0, 7, 0),
                                    openvdb::Coord(0, 0, 5), openvdb::Coord(-1, 0, 0)}) {
        EXPECT_EQ(acc.getValue(c), bg) << c;
        EXPECT_FALSE(acc.isValueOn(c)) << c;
    }
    EXPECT_EQ(grid->evalActiveVoxelBoundingBox(),
              openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(12, 6, 4)));
    // World = origin + index * spacing.
    const openvdb::Vec3d w = grid->indexToWorld(openvdb::Coord(12, 6, 4));
    EXPECT_DOUBLE_EQ(w.x(), 1.0 + 12 * 0.5);
    EXPECT_DOUBLE_EQ(w.y(), -2.0 + 6 * 2.0);
    EXPECT_DOUBLE_EQ(w.z(), 3.5 + 4 * 1.25);
}

TEST_F(TestVolume, GridFromDenseKeepsConstantRegionsAndNonZeroBackground) {
    DenseVolume d;
    d.dims = {20, 17, 9};
    d.values.assign(d.voxelCount(), 7.5f);  // whole leaves of one non-background value
    d.at(19, 16, 8) = -3.0f;
    d.at(0, 0, 0) = 10.0f;  // background
    const auto grid = gridFromDense(d, 10.0f);
    auto acc = grid->getConstAccessor();
    for (std::size_t k = 0; k < d.dims[2]; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i) {
                const openvdb::Coord c{int(i), int(j), int(k)};
                ASSERT_EQ(acc.getValue(c), d.at(i, j, k)) << c;
                ASSERT_EQ(acc.isValueOn(c), d.at(i, j, k) != 10.0f) << c;
            }
    EXPECT_EQ(grid->activeVoxelCount(), d.voxelCount() - 1);
    EXPECT_EQ(acc.getValue(openvdb::Coord(20, 0, 0)), 10.0f);
}

TEST_F(TestVolume, WriteVdbThenLoadRoundTrips) {
    const DenseVolume d = oddDense(0.0f);
    auto grid = gridFromDense(d, 0.0f);
    grid->setName("density");
    const std::string path = mDir.file("rt.vdb");
    writeVdb(path, grid);
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"rt.vdb"});

    const Volume v = loadVolume(path);
    EXPECT_EQ(v.name, "density");
    EXPECT_EQ(v.polarity, Polarity::Density);
    EXPECT_EQ(v.grid->activeVoxelCount(), grid->activeVoxelCount());
    EXPECT_EQ(v.grid->transform(), grid->transform());
    auto acc = v.grid->getConstAccessor();
    for (std::size_t k = 0; k < d.dims[2]; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i) {
                const openvdb::Coord c{int(i), int(j), int(k)};
                ASSERT_EQ(acc.getValue(c), d.at(i, j, k)) << c;
            }
    // A level-set class survives the trip and gives the level-set polarity.
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    writeVdb(path, grid);  // overwriting an output that is not the input is fine
    EXPECT_EQ(loadVolume(path).polarity, Polarity::LevelSet);
}

TEST_F(TestVolume, WriteVdbRefusesToOverwriteItsInput) {
    auto grid = gridFromDense(oddDense(0.0f), 0.0f);
    const std::string path = mDir.file("in.vdb");
    writeVdb(path, grid);
    const std::string before = readBytes(path);
    ASSERT_FALSE(before.empty());

    auto other = openvdb::FloatGrid::create(1.0f);
    for (const std::string& spelling : {path, mDir.path() + "/./in.vdb"}) {
        const std::string msg =
            errorMessage([&] { writeVdb(spelling, other, path); }, ErrorKind::Usage);
        EXPECT_TRUE(contains(msg, "input"));
    }
    EXPECT_EQ(readBytes(path), before);
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"in.vdb"});
}

TEST_F(TestVolume, WriteVdbIntoMissingDirectoryIsAnOutputErrorAndLeavesNothing) {
    auto grid = gridFromDense(oddDense(0.0f), 0.0f);
    const std::string path = mDir.file("missing/out.vdb");
    const std::string msg = errorMessage([&] { writeVdb(path, grid); }, ErrorKind::Output);
    EXPECT_TRUE(contains(msg, path));
    EXPECT_FALSE(test::fileExists(path));
    EXPECT_TRUE(listDir(mDir.path()).empty());

    fs::create_directory(mDir.file("adir"));
    errorMessage([&] { writeVdb(mDir.file("adir"), grid); }, ErrorKind::Output);
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"adir"});
}

TEST_F(TestVolume, OtherScalarTypesAreConvertedToFloat) {
    auto grid = openvdb::Int32Grid::create(0);
    grid->setName("labels");
    grid->tree().setValue(openvdb::Coord(1, 2, 3), 42);
    grid->tree().setValue(openvdb::Coord(-5, 0, 9), -7);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
    const std::string path = mDir.file("int.vdb");
    writeGrids(path, {grid});

    const Volume v = loadVolume(path);
    EXPECT_EQ(v.name, "labels");
    EXPECT_EQ(v.grid->activeVoxelCount(), 2u);
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(1, 2, 3)), 42.0f);
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(-5, 0, 9)), -7.0f);
    EXPECT_DOUBLE_EQ(v.grid->voxelSize()[0], 0.25);
}

// A double-precision level set keeps its interior as inactive tiles and voxels holding
// -background; converted to float, the interior must stay negative, or the object turns
// inside out (the value at the centre of a sphere reads +background, outside).
TEST_F(TestVolume, DoubleLevelSetKeepsItsInsideNegative) {
    auto sphere = openvdb::tools::createLevelSetSphere<openvdb::DoubleGrid>(
        10.0, openvdb::Vec3d(0.0), 0.5, 3.0);
    sphere->setName("sphere");
    const std::string path = mDir.file("double.vdb");
    writeGrids(path, {sphere});
    ASSERT_LT(sphere->tree().getValue(openvdb::Coord(0)), 0.0);

    const Volume v = loadVolume(path);
    EXPECT_EQ(v.polarity, Polarity::LevelSet);
    auto acc = v.grid->getConstAccessor();
    EXPECT_LT(acc.getValue(openvdb::Coord(0)), 0.0f) << "centre of the sphere";
    EXPECT_LT(acc.getValue(openvdb::Coord(15, 0, 0)), 0.0f) << "inside, off the band";
    EXPECT_GT(acc.getValue(openvdb::Coord(30, 0, 0)), 0.0f) << "outside";
}

TEST_F(TestVolume, UnreadableFilesAreInputErrorsNamingThem) {
    const std::string missing = mDir.file("absent.vdb");
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(missing); }, ErrorKind::Input), missing));

    const std::string garbage = mDir.file("garbage.vdb");
    test::writeFile(garbage, "this is not a vdb file at all");
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(garbage); }, ErrorKind::Input), garbage));

    const std::string unknown = mDir.file("thing.xyz");
    test::writeFile(unknown, "1234567");
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(unknown); }, ErrorKind::Input), unknown));

    const std::string raw = mDir.file("volume.raw");
    test::writeFile(raw, "12345678");
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(raw); }, ErrorKind::Usage), "--dims"));

    // A real .vdb cut short.
    auto grid = gridFromDense(oddDense(0.0f), 0.0f);
    const std::string whole = mDir.file("whole.vdb");
    writeVdb(whole, grid);
    const std::string bytes = readBytes(whole);
    const std::string cut = mDir.file("cut.vdb");
    test::writeFile(cut, bytes.substr(0, bytes.size() / 2));
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(cut); }, ErrorKind::Input), cut));
}

TEST_F(TestVolume, FrustumTransformsAreRefused) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("frustum");
    grid->tree().setValue(openvdb::Coord(1, 1, 1), 1.0f);
    grid->setTransform(openvdb::math::Transform::createFrustumTransform(
        openvdb::BBoxd(openvdb::Vec3d(0), openvdb::Vec3d(10)), 0.5, 2.0, 1.0));
    ASSERT_FALSE(grid->transform().isLinear());
    const std::string path = mDir.file("frustum.vdb");
    writeGrids(path, {grid});
    const std::string msg = errorMessage([&] { loadVolume(path); }, ErrorKind::Input);
    EXPECT_TRUE(contains(msg, path));
    EXPECT_TRUE(contains(msg, "frustum"));
}

TEST_F(TestVolume, RawThroughLoadOptions) {
    const std::string path = mDir.file("v.bin");
    test::writeFile(path, std::string("\x00\x10\x20\x30\x40\x50\x60\x70", 8));
    LoadOptions o;
    RawSpec raw;
    raw.dims = {2, 2, 2};
    raw.spacing = {1.0, 2.0, 3.0};
    o.raw = raw;
    const Volume v = loadVolume(path, o);
    EXPECT_EQ(v.polarity, Polarity::Density);
    EXPECT_EQ(v.grid->background(), 0.0f);
    EXPECT_EQ(v.grid->activeVoxelCount(), 7u);
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(1, 1, 1)), float(0x70));
    EXPECT_DOUBLE_EQ(v.grid->voxelSize()[2], 3.0);
}

TEST_F(TestVolume, AGridNameThatIsNotValidUtf8IsShownAsValidText) {
    // Issue 18, row 15: the name reached SVG titles and JSON reports raw.
    test::TempDir dir;
    auto grid =
        openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.0f, openvdb::Vec3f(0), 1.0f);
    const std::string raw = "bad\xFF\x1B[31mname";
    grid->setName(raw);
    writeGrids(dir.file("bad.vdb"), {grid});
    const Volume v = loadVolume(dir.file("bad.vdb"), LoadOptions{raw, std::nullopt, std::nullopt});
    EXPECT_EQ(v.name, "bad\xEF\xBF\xBD\xEF\xBF\xBD[31mname");
    ASSERT_EQ(listGrids(dir.file("bad.vdb")).size(), 1u);
    EXPECT_EQ(listGrids(dir.file("bad.vdb"))[0].name, v.name);
    const std::string missing = errorMessage(
        [&] {
            loadVolume(dir.file("bad.vdb"), LoadOptions{"other", std::nullopt, std::nullopt});
        },
        ErrorKind::Input);
    EXPECT_EQ(missing.find('\x1B'), std::string::npos) << missing;
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

// volumeFromGrid (the library's and Python's way in) masks NaN and Inf, in a leaf or in a
// tile, in a copy: the caller's grid keeps its values, and a grid without any is not copied.
TEST(TestVolumeFromGrid, NonFiniteValuesAreMaskedInACopy) {
    initialize();
    auto clean = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.0f, openvdb::Vec3f(0),
                                                                          1.0f, 3.0f);
    const Volume same = volumeFromGrid(clean, "clean");
    EXPECT_EQ(same.grid, clean);
    EXPECT_EQ(same.maskedVoxels, 0u);

    auto inLeaf = clean->deepCopy();
    inLeaf->tree().setValue(openvdb::Coord(10, 0, 0), std::numeric_limits<float>::quiet_NaN());
    const Volume leafMasked = volumeFromGrid(inLeaf, "leaf");
    EXPECT_NE(leafMasked.grid, inLeaf);
    EXPECT_EQ(leafMasked.maskedVoxels, 1u);
    EXPECT_TRUE(std::isnan(inLeaf->tree().getValue(openvdb::Coord(10, 0, 0))));
    EXPECT_EQ(leafMasked.grid->tree().getValue(openvdb::Coord(10, 0, 0)), inLeaf->background());

    auto inTile = clean->deepCopy();
    inTile->tree().addTile(1, openvdb::Coord(800, 0, 0), std::numeric_limits<float>::infinity(),
                           false);
    const Volume tileMasked = volumeFromGrid(inTile, "tile");
    EXPECT_NE(tileMasked.grid, inTile);
    EXPECT_EQ(tileMasked.maskedVoxels, 512u);
}

}  // namespace
}  // namespace vdbhatch
