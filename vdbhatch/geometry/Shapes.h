/// @file Shapes.h
/// @brief Analytic test shapes with exact value, gradient and Hessian, and the float level
/// sets and 8-bit density volumes made from them, for tests, examples and benchmarks.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/geometry/Derivatives.h>

#include <string>
#include <vector>

namespace vdbhatch {

enum class ShapeKind { Sphere, Torus, Ellipsoid, Saddle, Plane, Cylinder, Sheet, RoundedBox };

/// An implicit function phi (negative inside the object) with its exact derivatives, in
/// world units, centred at @a center. Sizes are world lengths.
struct Shape {
    ShapeKind kind = ShapeKind::Sphere;
    openvdb::Vec3d center{0.0};
    double radius = 20.0;                   ///< sphere, cylinder; torus tube radius is minor
    double major = 30.0, minor = 12.0;      ///< torus (axis z)
    openvdb::Vec3d axes{30.0, 22.0, 15.0};  ///< ellipsoid semi-axes; saddle a, b, c; box half-sides
    double fillet = 3.0;                    ///< rounded box: radius of its edges and corners
    double thickness = 1.0;                 ///< sheet: half-thickness (plane z = 0 widened)

    /// phi and its derivatives at world point @a p (exact, double precision).
    Derivatives at(const openvdb::Vec3d& p) const;
    /// Half the side of a box around center that holds the shape's interesting part.
    double halfExtent() const;
    std::string name() const;
    /// "sphere", "torus", "ellipsoid", "saddle", "plane", "cylinder", "sheet", "rounded-box";
    /// default sizes.
    static Shape parse(const std::string& name);
    static std::vector<std::string> names();
};

/// How to sample a shape onto a grid.
struct ShapeGridOptions {
    openvdb::Vec3d voxelSize{1.0};
    double halfWidth = 3.0;  ///< level sets: narrow band half-width, in voxels
    double blur = 1.0;       ///< density: edge blur (standard deviation, voxels)
    double margin = 6.0;     ///< voxels added around halfExtent()
};

/// A float level set: phi sampled in a narrow band, interior flood-filled (GRID_LEVEL_SET).
openvdb::FloatGrid::Ptr makeLevelSet(const Shape& shape, const ShapeGridOptions& options = {});

/// An 8-bit density volume stored as float 0..255: round(255 * (1 - Phi(phi / blur))) with Phi
/// the normal CDF (phi measured in voxels of the smallest spacing), so the object is where
/// the value exceeds 127.5. Zero voxels are inactive background.
openvdb::FloatGrid::Ptr makeDensity8(const Shape& shape, const ShapeGridOptions& options = {});

}  // namespace vdbhatch
