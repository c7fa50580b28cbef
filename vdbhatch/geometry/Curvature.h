/// @file Curvature.h
/// @brief Principal curvatures and directions of the iso-surface through a point, from the
/// gradient and Hessian there (Kindlmann et al. 2003, geometry tensor), with flags for the
/// cases where they are undefined.
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Derivatives.h>

#include <cstdint>

namespace vdbhatch {

/// Bits of CurvatureSample::flags (also the `flags` column of `vdb_hatch probe`).
enum CurvatureFlag : std::uint32_t {
    kNoGradient = 1u << 0,  ///< |gradient| too small for a normal: nothing else is meaningful
    kUmbilic = 1u << 1,     ///< k1 close to k2: e1 and e2 are arbitrary in the tangent plane
    kFlat = 1u << 2,        ///< both curvatures near zero: e1 and e2 are arbitrary
    kNonFinite = 1u << 3,   ///< the derivatives were not finite (reported as zeros)
};

/// k1 is the principal curvature of largest absolute value, e1 its unit direction; k2, e2 the
/// other. Positive where the object is convex: a sphere of radius r gives +1/r in both
/// polarities. (e1, e2, normal) is right-handed; normal points out of the object.
struct CurvatureSample {
    double k1 = 0.0, k2 = 0.0;
    openvdb::Vec3d e1{1, 0, 0}, e2{0, 1, 0}, normal{0, 0, 1};
    std::uint32_t flags = 0;

    double meanCurvature() const { return 0.5 * (k1 + k2); }
    bool hasDirections() const {
        return (flags & (kNoGradient | kUmbilic | kFlat | kNonFinite)) == 0;
    }
};

/// The principal curvatures without their directions: what bulk per-voxel passes need.
struct CurvatureValues {
    double k1 = 0.0, k2 = 0.0;
    std::uint32_t flags = 0;
    double meanCurvature() const { return 0.5 * (k1 + k2); }
};

struct CurvatureOptions {
    /// Gradients with magnitude below this (value units per world unit) give kNoGradient.
    double minGradient = 0.0;
    /// Umbilic when |k1 - k2| <= umbilicTolerance * |k1| (relative, default 2%).
    double umbilicTolerance = 0.02;
    /// Flat when |k1| is below this (1 / world units).
    double flatCurvature = 0.0;

    /// Thresholds scaled to @a grid: minGradient = 1e-6 of the value range per voxel, flat
    /// below a curvature radius of 1000 voxels. Value scale does not change any result.
    static CurvatureOptions forGrid(const openvdb::FloatGrid& grid);
    /// The same for a volume, from valueRange(): no pass over a grid whose loader recorded it.
    static CurvatureOptions forVolume(const Volume& volume);
    /// The same from the value range [@a lo, @a hi] and the smallest voxel side @a voxel.
    static CurvatureOptions forRange(float lo, float hi, double voxel);
};

/// The geometry tensor restricted to the tangent plane, solved in closed form.
CurvatureSample principalCurvatures(const Derivatives& d, Polarity polarity,
                                    const CurvatureOptions& options);

/// How fast k1 changes along e1 per unit of arc length on the surface (dk1/ds), from the
/// third derivatives: side/|g| (f_e1e1e1 - 3 (e1.H e1)(g.H e1) / |g|^2), with side = +1 for
/// level sets and -1 for density, by first-order perturbation of the eigenvalue along the
/// surface curve through the point in direction e1 (the tangent plane turns with it). Ridge and
/// valley lines are its zeros. Odd in e1: the sign follows @a sample's choice of e1. Zero when
/// @a sample has no directions.
double curvatureChangeAlongE1(const Derivatives3& d, const CurvatureSample& sample,
                              Polarity polarity);

/// k1, k2 and flags only, from the trace and Frobenius norm of the geometry tensor (no
/// tangent basis, no eigenvectors): the same values and flags as principalCurvatures().
CurvatureValues principalCurvatureValues(const Derivatives& d, Polarity polarity,
                                         const CurvatureOptions& options);

}  // namespace vdbhatch
