// The scene generator samples only the blocks near the surface (issue 15, item 6): the grids
// it makes must hold exactly what sampling every voxel of the box would.
#include <gtest/gtest.h>
#include <vdbhatch/geometry/Shapes.h>

#include <cmath>

namespace vdbhatch {
namespace {

using openvdb::Coord;
using openvdb::Vec3d;

/// Every voxel of the shape's box, as the generator documents it: level sets keep |phi| under
/// the half-width (voxels), densities keep their nonzero 8-bit ramp.
void expectEveryVoxelAsSpecified(const Shape& shape, const ShapeGridOptions& o, bool density) {
    const openvdb::FloatGrid::Ptr grid = density ? makeDensity8(shape, o) : makeLevelSet(shape, o);
    const double minVoxel = std::min({o.voxelSize[0], o.voxelSize[1], o.voxelSize[2]});
    const double half = shape.halfExtent() + o.margin * minVoxel;
    const auto& xform = grid->transform();
    const Coord lo = Coord::floor(xform.worldToIndex(shape.center - Vec3d(half)));
    const Coord hi = Coord::ceil(xform.worldToIndex(shape.center + Vec3d(half)));
    auto acc = grid->getConstAccessor();
    std::size_t active = 0, mismatches = 0;
    for (auto it = openvdb::CoordBBox(lo, hi).beginZYX(); it; ++it) {
        const double phi = shape.at(xform.indexToWorld(*it)).value / minVoxel;
        bool on = false;
        float want = 0.f;
        if (density) {
            const double v = std::round(255.0 * 0.5 * std::erfc(phi / (o.blur * std::sqrt(2.0))));
            on = v > 0.0;
            want = on ? float(v) : 0.f;
        } else {
            on = std::abs(phi) < o.halfWidth;
            want = on ? float(phi * minVoxel) : 0.f;
        }
        active += on;
        const bool isOn = acc.isValueOn(*it);
        if (isOn != on || (on && acc.getValue(*it) != want)) ++mismatches;
    }
    EXPECT_EQ(mismatches, 0u) << shape.name() << (density ? " density8" : " levelset");
    EXPECT_EQ(grid->activeVoxelCount(), active) << shape.name();
    EXPECT_GT(active, 0u) << shape.name();
}

TEST(TestShapes, BandLimitedSamplingKeepsEveryVoxelOfEveryShape) {
    ShapeGridOptions o;
    o.voxelSize = Vec3d(1.0, 1.25, 0.8);  // anisotropic: the block bound uses every spacing
    for (const std::string& name : Shape::names()) {
        Shape s = Shape::parse(name);
        s.center = Vec3d(0.3, -1.7, 2.1);  // blocks do not line up with the shape
        expectEveryVoxelAsSpecified(s, o, false);
        expectEveryVoxelAsSpecified(s, o, true);
    }
}

TEST(TestShapes, LevelSetInteriorIsFloodFilledNegative) {
    const Shape s = Shape::parse("sphere");
    const openvdb::FloatGrid::Ptr grid = makeLevelSet(s);
    EXPECT_LT(grid->tree().getValue(Coord(0, 0, 0)), 0.f);
    EXPECT_GT(grid->tree().getValue(Coord(30, 0, 0)), 0.f);
}

}  // namespace
}  // namespace vdbhatch
