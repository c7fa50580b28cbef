// Hidden-point queries (draw/Occlusion.h) on an analytic sphere: a point behind the sphere is
// hidden and one in front is not, grazing and clear rays, the bias that keeps a point's own
// surface from hiding it, an object behind the eye, regions wholly inside that hide without
// marching, both polarities, world-space transforms, and the region ranges the march skips by.
#include <gtest/gtest.h>
#include <openvdb/tools/Interpolation.h>
#include <vdbhatch/draw/Occlusion.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/Shapes.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace vdbhatch {
namespace {

using openvdb::Vec3d;

/// The default sphere (radius 20 about @a centre) as a level set at @a voxel, with its ranges.
struct SphereScene {
    openvdb::FloatGrid::Ptr grid;
    std::unique_ptr<RegionRanges> ranges;

    explicit SphereScene(const Vec3d& centre = Vec3d(0.0), double voxel = 1.0) {
        Shape s = Shape::parse("sphere");
        s.center = centre;
        ShapeGridOptions g;
        g.voxelSize = Vec3d(voxel);
        grid = makeLevelSet(s, g);
        ranges = std::make_unique<RegionRanges>(*grid);
    }

    Occluder occluder(const OcclusionOptions& o = {}) const {
        return Occluder(*grid, *ranges, 0.0, Polarity::LevelSet, o);
    }
};

const Vec3d kEye(0.0, -100.0, 0.0);

TEST(TestOcclusion, APointBehindTheSphereIsHiddenAndOneInFrontIsNot) {
    const SphereScene scene;
    Occluder occ = scene.occluder();
    EXPECT_TRUE(occ.hidden(Vec3d(0, 40, 0), kEye));
    EXPECT_TRUE(occ.hidden(Vec3d(3, 35, -4), kEye));
    EXPECT_FALSE(occ.hidden(Vec3d(0, -40, 0), kEye));
    EXPECT_FALSE(occ.hidden(Vec3d(5, -30, 5), kEye));
    // Beside the sphere: the segment to the eye passes 27 units from the centre.
    EXPECT_FALSE(occ.hidden(Vec3d(40, 40, 0), kEye));
    // A diagonal eye (no axis-parallel component) sees the same.
    const Vec3d eye(-70, -60, 50);
    EXPECT_TRUE(occ.hidden(-0.4 * eye, eye));
    EXPECT_FALSE(occ.hidden(0.4 * eye, eye));
}

TEST(TestOcclusion, PointsOnTheSurfaceAreHiddenOnlyOnTheFarSide) {
    const SphereScene scene;
    Occluder occ = scene.occluder();
    // Just outside the surface, as traced strokes sit.
    EXPECT_FALSE(occ.hidden(Vec3d(0, -20.03, 0), kEye));
    EXPECT_TRUE(occ.hidden(Vec3d(0, 20.03, 0), kEye));
    int near = 0, far = 0;
    for (int i = 0; i < 64; ++i) {
        const double a = 2.0 * M_PI * i / 64.0;
        // Points on the circle y = -10 face the eye; those on y = +10 face away.
        const double rho = std::sqrt(20.03 * 20.03 - 100.0);
        const Vec3d front(rho * std::cos(a), -10.0, rho * std::sin(a));
        const Vec3d back(rho * std::cos(a), 10.0, rho * std::sin(a));
        near += occ.hidden(front, kEye) ? 1 : 0;
        far += occ.hidden(back, kEye) ? 1 : 0;
    }
    EXPECT_EQ(near, 0);
    EXPECT_EQ(far, 64);
}

TEST(TestOcclusion, TheBiasSkipsTheStartOfTheSegment) {
    const SphereScene scene;
    // Half a voxel inside the near surface: the default one-voxel bias steps over it.
    const Vec3d justInside(0, -19.5, 0);
    EXPECT_FALSE(scene.occluder().hidden(justInside, kEye));
    OcclusionOptions none;
    none.bias = 0.0;
    EXPECT_TRUE(scene.occluder(none).hidden(justInside, kEye));
    // A bias longer than the sphere's diameter starts the march past it.
    OcclusionOptions long_;
    long_.bias = 45.0;
    EXPECT_TRUE(scene.occluder().hidden(Vec3d(0, 20.03, 0), kEye));
    EXPECT_FALSE(scene.occluder(long_).hidden(Vec3d(0, 20.03, 0), kEye));
    // An eye closer than the bias: nothing is searched.
    EXPECT_FALSE(scene.occluder().hidden(Vec3d(0, 0, 0), Vec3d(0, 0.5, 0)));
}

TEST(TestOcclusion, AnObjectBehindTheEyeHidesNothing) {
    const SphereScene scene;
    Occluder occ = scene.occluder();
    // The sphere lies on the line, but beyond the eye: the segment ends at the eye.
    EXPECT_FALSE(occ.hidden(Vec3d(0, -150, 0), kEye));
    EXPECT_FALSE(occ.hidden(Vec3d(0, -60, 0), Vec3d(0, -30, 0)));
    // The same points with the eye on the far side of the sphere are hidden.
    EXPECT_TRUE(occ.hidden(Vec3d(0, -60, 0), Vec3d(0, 30, 0)));
    // Points and eye both far outside the grid.
    EXPECT_FALSE(occ.hidden(Vec3d(500, 0, 0), Vec3d(500, -900, 0)));
}

TEST(TestOcclusion, ARegionWhollyInsideHidesWithoutMarching) {
    const SphereScene scene;
    // With a step longer than the whole segment, a straddling region gets one sample at its
    // entry and no more: only regions whose whole range is inside can still hide.
    OcclusionOptions coarse;
    coarse.step = 1e6;
    // Through the centre: regions there lie wholly inside the sphere.
    EXPECT_TRUE(scene.occluder(coarse).hidden(Vec3d(0, 40, 0), kEye));
    // A chord 19.5 from the centre crosses only regions the surface passes through: the fine
    // march finds the inside, the coarse one cannot.
    const Vec3d grazing(19.5, 40, 0), grazingEye(19.5, -100, 0);
    EXPECT_TRUE(scene.occluder().hidden(grazing, grazingEye));
    EXPECT_FALSE(scene.occluder(coarse).hidden(grazing, grazingEye));
    // A chord 20.5 from the centre passes beside the sphere.
    EXPECT_FALSE(scene.occluder().hidden(Vec3d(20.5, 40, 0), Vec3d(20.5, -100, 0)));
    // A point deep inside is hidden at once from any eye.
    for (const Vec3d& eye : {kEye, Vec3d(100, 0, 0), Vec3d(0, 0, 100), Vec3d(-60, 60, -60)}) {
        EXPECT_TRUE(scene.occluder(coarse).hidden(Vec3d(1, 2, 3), eye)) << eye;
    }
}

TEST(TestOcclusion, InsideFollowsThePolarity) {
    const SphereScene scene;
    const Occluder levelSet(*scene.grid, *scene.ranges, 0.0, Polarity::LevelSet);
    EXPECT_TRUE(levelSet.inside(-1.f));
    EXPECT_FALSE(levelSet.inside(1.f));
    EXPECT_FALSE(levelSet.inside(0.f));  // on the surface is not inside
    const Occluder density(*scene.grid, *scene.ranges, 127.5, Polarity::Density);
    EXPECT_TRUE(density.inside(200.f));
    EXPECT_FALSE(density.inside(10.f));
    EXPECT_FALSE(density.inside(127.5f));
}

TEST(TestOcclusion, ADensityVolumeHidesAsTheLevelSetDoes) {
    Shape s = Shape::parse("sphere");
    const openvdb::FloatGrid::Ptr grid = makeDensity8(s);
    const RegionRanges ranges(*grid);
    Occluder occ(*grid, ranges, 127.5, Polarity::Density);
    EXPECT_TRUE(occ.hidden(Vec3d(0, 40, 0), kEye));
    EXPECT_TRUE(occ.hidden(Vec3d(0, 20.5, 0), kEye));
    EXPECT_FALSE(occ.hidden(Vec3d(0, -40, 0), kEye));
    EXPECT_FALSE(occ.hidden(Vec3d(0, -20.5, 0), kEye));
    EXPECT_FALSE(occ.hidden(Vec3d(40, 40, 0), kEye));
}

TEST(TestOcclusion, TheNegatedLevelSetAsADensityGivesTheSameAnswers) {
    const SphereScene scene;
    // Every value negated (voxels, tiles and the background): object where value > 0.
    openvdb::FloatGrid::Ptr negated = scene.grid->deepCopy();
    for (auto it = negated->beginValueAll(); it; ++it) it.setValue(-*it);
    negated->tree().root().setBackground(-scene.grid->background(), false);
    const RegionRanges ranges(*negated);
    Occluder density(*negated, ranges, 0.0, Polarity::Density);
    Occluder levelSet = scene.occluder();
    EXPECT_TRUE(density.hidden(Vec3d(0, 40, 0), kEye));
    EXPECT_FALSE(density.hidden(Vec3d(0, -40, 0), kEye));
    // Read with the wrong polarity the object is the space around the sphere, which hides
    // a point in front of it.
    Occluder wrong(*negated, ranges, 0.0, Polarity::LevelSet);
    EXPECT_TRUE(wrong.hidden(Vec3d(0, -25, 0), kEye));
    EXPECT_FALSE(levelSet.hidden(Vec3d(0, -25, 0), kEye));
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-45.0, 45.0);
    int hiddenCount = 0;
    for (int i = 0; i < 300; ++i) {
        const Vec3d p(u(rng), u(rng), u(rng));
        const bool h = levelSet.hidden(p, kEye);
        EXPECT_EQ(density.hidden(p, kEye), h) << p;
        hiddenCount += h ? 1 : 0;
    }
    EXPECT_GT(hiddenCount, 0);
    EXPECT_LT(hiddenCount, 300);
}

TEST(TestOcclusion, PointsAndEyeAreInWorldSpace) {
    // Voxels of 0.8 and a sphere centred away from the origin.
    const Vec3d c(30, -10, 12);
    const SphereScene scene(c, 0.8);
    Occluder occ = scene.occluder();
    const Vec3d eye = c + kEye;
    EXPECT_TRUE(occ.hidden(c + Vec3d(0, 40, 0), eye));
    EXPECT_TRUE(occ.hidden(c + Vec3d(0, 20.05, 0), eye));
    EXPECT_FALSE(occ.hidden(c + Vec3d(0, -20.05, 0), eye));
    EXPECT_FALSE(occ.hidden(c + Vec3d(0, -40, 0), eye));
    EXPECT_FALSE(occ.hidden(c + Vec3d(45, 40, 0), eye));  // passes 30 from the centre
    // Where the sphere would be without the centre's offset there is nothing.
    EXPECT_FALSE(occ.hidden(Vec3d(0, 40, 0), kEye));
}

TEST(TestOcclusion, ACopiedOccluderGivesTheSameAnswers) {
    const SphereScene scene;
    Occluder a = scene.occluder();
    Occluder b(a);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-45.0, 45.0);
    int hiddenCount = 0;
    for (int i = 0; i < 200; ++i) {
        const Vec3d p(u(rng), u(rng), u(rng));
        const bool h = a.hidden(p, kEye);
        EXPECT_EQ(h, b.hidden(p, kEye)) << p;
        hiddenCount += h ? 1 : 0;
    }
    EXPECT_GT(hiddenCount, 0);
    EXPECT_LT(hiddenCount, 200);
}

TEST(TestOcclusion, HiddenAgreesWithTheAnalyticSphere) {
    const SphereScene scene;
    Occluder occ = scene.occluder();
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-45.0, 45.0);
    int checked = 0;
    for (int i = 0; i < 400; ++i) {
        const Vec3d p(u(rng), u(rng), u(rng));
        if (p.length() < 21.0) continue;  // inside or on the surface: the bias decides
        // Closest approach of the segment p -> eye to the centre.
        const Vec3d d = kEye - p;
        const double t = std::clamp(-p.dot(d) / d.lengthSqr(), 0.0, 1.0);
        const double miss = (p + t * d).length();
        if (std::abs(miss - 20.0) < 1.0) continue;  // grazing: within the band's accuracy
        EXPECT_EQ(occ.hidden(p, kEye), miss < 20.0) << p << " passes " << miss;
        ++checked;
    }
    EXPECT_GT(checked, 100);
}

TEST(TestOcclusion, RegionRangesHoldEveryTrilinearSample) {
    const SphereScene scene;
    const RegionRanges& ranges = *scene.ranges;
    EXPECT_GT(ranges.storedRegions(), 0u);
    // The march box holds the whole band: the sphere and a region around it.
    const openvdb::BBoxd& box = ranges.marchBox();
    EXPECT_FALSE(box.empty());
    for (int a = 0; a < 3; ++a) {
        EXPECT_LE(box.min()[a], -23.0);
        EXPECT_GE(box.max()[a], 23.0);
    }
    auto acc = scene.grid->getConstAccessor();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-60.0, 60.0);
    int straddling = 0;
    for (int i = 0; i < 3000; ++i) {
        const Vec3d x(u(rng), u(rng), u(rng));
        const openvdb::Coord r(int(std::floor(x[0] / 8.0)), int(std::floor(x[1] / 8.0)),
                               int(std::floor(x[2] / 8.0)));
        const openvdb::Vec2f range = ranges.range(r, acc);
        const float v = openvdb::tools::BoxSampler::sample(acc, x);
        EXPECT_LE(range[0], v) << x;
        EXPECT_GE(range[1], v) << x;
        straddling += range[0] < 0.f && range[1] > 0.f ? 1 : 0;
    }
    EXPECT_GT(straddling, 0);
    // A region at the centre is wholly inside; one far away is background.
    const openvdb::Vec2f centre = ranges.range(openvdb::Coord(0), acc);
    EXPECT_LT(centre[1], 0.f);
    const openvdb::Vec2f far = ranges.range(openvdb::Coord(40, 0, 0), acc);
    EXPECT_FLOAT_EQ(far[0], scene.grid->background());
    EXPECT_FLOAT_EQ(far[1], scene.grid->background());
}

TEST(TestOcclusion, AnEmptyGridHidesNothing) {
    const openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(3.f);
    const RegionRanges ranges(*grid);
    EXPECT_EQ(ranges.storedRegions(), 0u);
    EXPECT_TRUE(ranges.marchBox().empty());
    Occluder occ(*grid, ranges, 0.0, Polarity::LevelSet);
    EXPECT_FALSE(occ.hidden(Vec3d(0, 40, 0), kEye));
    Occluder density(*grid, ranges, 0.0, Polarity::Density);  // background 3 > iso: inside
    EXPECT_FALSE(density.hidden(Vec3d(0, 40, 0), kEye));
}

// Hidden-line removal on the band reconstruction (reconstructedSurface, with the march box of
// the grid it came from) answers every query as on the full reconstruction: a noisy CT-like
// ball at its iso-value, each kernel, segments at random through it, towards eyes all round.
TEST(TestOcclusion, TheBandReconstructionHidesWhatTheFullOneHides) {
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(0.0f);
    auto acc = grid->getAccessor();
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> noise(-6.f, 6.f);
    const openvdb::CoordBBox box(openvdb::Coord(-40), openvdb::Coord(40));
    for (auto it = box.begin(); it; ++it) {
        const double r = (*it).asVec3d().length();
        acc.setValue(*it, float(r < 25.0 ? 80.0 : 10.0) + noise(rng));
    }
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (const char* name : {"bspline", "bspline-qi", "gauss:1.5"}) {
        SCOPED_TRACE(name);
        const KernelSpec k = KernelSpec::parse(name);
        const double iso = 45.0;
        const openvdb::FloatGrid::Ptr full = reconstructedGrid(*grid, k);
        const SurfaceBand band = surfaceBand(*grid, k, iso);
        ASSERT_LT(band.kept, band.tiles.size());
        const openvdb::FloatGrid::Ptr surface = reconstructedSurface(*grid, k, band);
        const RegionRanges fullRanges(*full), bandRanges(*surface, grid.get());
        Occluder a(*full, fullRanges, iso, Polarity::Density);
        Occluder b(*surface, bandRanges, iso, Polarity::Density);
        int hidden = 0;
        for (int i = 0; i < 4000; ++i) {
            const Vec3d p(30.0 * u(rng), 30.0 * u(rng), 30.0 * u(rng));
            const Vec3d eye = 150.0 * Vec3d(u(rng), u(rng), u(rng)).unitSafe();
            const bool h = a.hidden(p, eye);
            ASSERT_EQ(b.hidden(p, eye), h) << p << " from " << eye;
            hidden += h ? 1 : 0;
        }
        EXPECT_GT(hidden, 400);
        EXPECT_LT(hidden, 3600);
    }
}

}  // namespace
}  // namespace vdbhatch
