// The mesh-size estimate a memory budget is checked against: close to the mesh it stands for.
#include <gtest/gtest.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/geometry/SurfaceMesh.h>

#include <cmath>
#include <string>

using namespace vdbhatch;

TEST(TestSurfaceMesh, TheTriangleEstimateIsCloseToTheMesh) {
    Shape torus = Shape::parse("torus");
    torus.major = 14.0;
    torus.minor = 6.0;
    struct Case {
        std::string name;
        openvdb::FloatGrid::Ptr grid;
        double iso;
    };
    for (const Case& c :
         {Case{"level set", makeLevelSet(torus), 0.0}, Case{"fog", makeDensity8(torus), 127.5},
          Case{"fog, low iso", makeDensity8(torus), 20.0}}) {
        const double meshed = double(meshIsoSurface(*c.grid, c.iso).triangles.size());
        const double estimated = double(estimateMeshTriangles(*c.grid, c.iso));
        ASSERT_GT(meshed, 1000.0) << c.name;
        EXPECT_LT(std::abs(estimated - meshed), 0.05 * meshed)
            << c.name << ": estimated " << estimated << ", meshed " << meshed;
    }
    // No surface, no triangles: an iso-value above every value.
    EXPECT_EQ(estimateMeshTriangles(*makeDensity8(torus), 1000.0), 0u);
}
