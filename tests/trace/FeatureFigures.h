/// @file FeatureFigures.h
/// @brief How ridge and valley lines on the analytic test shapes are judged, shared by
/// TestFeatureLines (loose bounds) and bench_features (the figures in docs/RESULTS.md):
/// lengths, distances to an ellipsoid's symmetry planes, and a rounded box's edge coverage.
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/draw/SuggestiveContours.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/trace/StrokeSet.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace vdbhatch::figures {

/// @a grid with Gaussian noise of @a sigma levels added to every voxel of its box, rounded
/// and clamped to 0..255 again: an 8-bit scan's noise, deterministic (a hash per voxel).
inline void addNoise(openvdb::FloatGrid& grid, double sigma) {
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox().expandBy(2);
    auto acc = grid.getAccessor();
    for (auto it = box.begin(); it; ++it) {
        const openvdb::Coord c = *it;
        // In 64 bits: the products overflow int from coordinates of 30.
        std::uint64_t h = std::uint64_t(std::int64_t(c[0]) * 73856093) ^
                          std::uint64_t(std::int64_t(c[1]) * 19349663) ^
                          std::uint64_t(std::int64_t(c[2]) * 83492791);
        double sum = 0.0;  // Irwin-Hall: twelve uniforms, less six
        for (int k = 0; k < 12; ++k) {
            h = h * 6364136223846793005ULL + 1442695040888963407ULL;
            sum += double(h >> 11) / double(1ULL << 53);
        }
        const double v = std::clamp(std::round(acc.getValue(c) + sigma * (sum - 6.0)), 0.0, 255.0);
        if (v > 0.0)
            acc.setValue(c, float(v));
        else
            acc.setValueOff(c, 0.f);
    }
}

/// The test volume of @a shape: a float level set (narrow band of 5 voxels), or 8-bit
/// density with @a noise levels of Gaussian noise.
inline Volume sceneVolume(const Shape& shape, bool density, double noise = 0.0) {
    ShapeGridOptions g;
    g.halfWidth = 5.0;
    if (!density) return {makeLevelSet(shape, g), shape.name(), Polarity::LevelSet};
    Volume v{makeDensity8(shape, g), shape.name(), Polarity::Density};
    if (noise > 0.0) addNoise(*v.grid, noise);
    return v;
}

/// How well suggestive contours on @a shape (exact curvature known) seen from @a eye sit on
/// the zeros of the radial curvature: |kr| / |k1| at every curve point, sorted, and the
/// smallest n.v (the unit view direction against the outward normal) among them.
struct RadialFit {
    std::vector<double> ratios;  ///< sorted
    double minFacing = 1.0;
    double length = 0.0;
    double quantile(double q) const {
        return ratios.empty() ? 0.0 : ratios[std::size_t(q * double(ratios.size() - 1))];
    }
};

inline RadialFit radialFit(const std::vector<MeshCurve>& curves, const Shape& shape,
                           const openvdb::Vec3d& eye) {
    RadialFit fit;
    CurvatureOptions options;
    options.flatCurvature = 1e-6;
    for (const MeshCurve& c : curves) {
        fit.length += curveLength(c);
        for (const openvdb::Vec3d& p : c.points) {
            const CurvatureSample k = principalCurvatures(shape.at(p), Polarity::LevelSet, options);
            const openvdb::Vec3d view = (eye - p).unit();
            const double kr = radialCurvature(k.k1, k.k2, k.e1, k.e2, k.normal, view);
            fit.ratios.push_back(std::abs(kr) / std::abs(k.k1));
            fit.minFacing = std::min(fit.minFacing, k.normal.dot(view));
        }
    }
    std::sort(fit.ratios.begin(), fit.ratios.end());
    return fit;
}

/// Total length of the strokes of @a kind (both feature kinds when @a kind is Hatch).
inline double lineLength(const StrokeSet& set, LineKind kind = LineKind::Hatch) {
    double total = 0.0;
    for (const Stroke& s : set.strokes) {
        const bool feature = s.kind == LineKind::Ridge || s.kind == LineKind::Valley;
        if (kind == LineKind::Hatch ? !feature : s.kind != kind) continue;
        for (std::uint32_t i = 1; i < s.count; ++i)
            total += (set.positions[s.first + i] - set.positions[s.first + i - 1]).length();
        if (s.closed && s.count > 2)
            total += (set.positions[s.first] - set.positions[s.first + s.count - 1]).length();
    }
    return total;
}

/// Length of the feature lines' segments with both ends inside @a box: what lies away from
/// the edges of a volume's data, where a plane or a cylinder cut by the box has real creases.
inline double lineLengthInside(const StrokeSet& set, const openvdb::BBoxd& box) {
    double total = 0.0;
    for (const Stroke& s : set.strokes) {
        for (std::uint32_t i = 1; i < s.count; ++i) {
            const openvdb::Vec3d &a = set.positions[s.first + i - 1],
                                 &b = set.positions[s.first + i];
            if (box.isInside(a) && box.isInside(b)) total += (b - a).length();
        }
    }
    return total;
}

/// The box a shape's grid is sampled in (ShapeGridOptions' margin around halfExtent), less
/// 4 voxels on every side: away from the edges of the data.
inline openvdb::BBoxd interiorOf(const Shape& shape, const ShapeGridOptions& grid) {
    const double half = shape.halfExtent() + (grid.margin - 4.0) * grid.voxelSize[0];
    return openvdb::BBoxd(shape.center - openvdb::Vec3d(half), shape.center + openvdb::Vec3d(half));
}

/// The longest feature line.
inline double longestLine(const StrokeSet& set) {
    double longest = 0.0;
    for (const Stroke& s : set.strokes) {
        double l = 0.0;
        for (std::uint32_t i = 1; i < s.count; ++i)
            l += (set.positions[s.first + i] - set.positions[s.first + i - 1]).length();
        longest = std::max(longest, l);
    }
    return longest;
}

/// Mean distance of every feature point to the nearest of the planes x, y, z = centre.
inline double meanDistanceToSymmetryPlanes(const StrokeSet& set, const openvdb::Vec3d& centre) {
    double sum = 0.0;
    for (const openvdb::Vec3d& p : set.positions) {
        const openvdb::Vec3d q = p - centre;
        sum += std::min({std::abs(q[0]), std::abs(q[1]), std::abs(q[2])});
    }
    return set.positions.empty() ? 0.0 : sum / double(set.positions.size());
}

/// Perimeter of the ellipse with semi-axes a, b (Ramanujan's second approximation).
inline double ellipsePerimeter(double a, double b) {
    const double h = (a - b) * (a - b) / ((a + b) * (a + b));
    return M_PI * (a + b) * (1.0 + 3.0 * h / (10.0 + std::sqrt(4.0 - 3.0 * h)));
}

/// The three principal ellipses of an ellipsoid: where its ridges lie.
inline double principalEllipsesLength(const openvdb::Vec3d& axes) {
    return ellipsePerimeter(axes[0], axes[1]) + ellipsePerimeter(axes[1], axes[2]) +
           ellipsePerimeter(axes[0], axes[2]);
}

/// A rounded box's 12 edges: for each, the share of its straight part (between the corner
/// octants) that ridge points within @a reach of the fillet's mid-line cover, in 1-voxel
/// bins, and the mean distance of those points to the mid-line.
struct EdgeCoverage {
    std::array<double, 12> coverage{};
    double meanDistance = 0.0;
    std::size_t points = 0;  ///< ridge points near some edge
};

inline EdgeCoverage roundedBoxEdges(const StrokeSet& set, const Shape& box, double voxel,
                                    double reach) {
    EdgeCoverage out;
    const double r = box.fillet, mid = r * (1.0 - std::sqrt(0.5));  // mid-line inset from the edge
    std::array<std::vector<char>, 12> bins;
    int e = 0;
    std::array<int, 12> axisOf{};
    for (int axis = 0; axis < 3; ++axis) {
        const double half = box.axes[axis] - r;
        for (int k = 0; k < 4; ++k, ++e) {
            axisOf[std::size_t(e)] = axis;
            bins[std::size_t(e)].assign(std::size_t(std::max(1.0, std::floor(2.0 * half / voxel))),
                                        0);
        }
    }
    std::vector<char> ridge(set.positions.size(), 0);
    for (const Stroke& s : set.strokes)
        if (s.kind == LineKind::Ridge) std::fill_n(ridge.begin() + s.first, s.count, char(1));
    double sum = 0.0;
    for (std::size_t i = 0; i < set.positions.size(); ++i) {
        if (!ridge[i]) continue;
        const openvdb::Vec3d q = set.positions[i] - box.center;
        double best = reach;
        int bestEdge = -1;
        for (int edge = 0; edge < 12; ++edge) {
            const int axis = axisOf[std::size_t(edge)], a = (axis + 1) % 3, b = (axis + 2) % 3;
            const int k = edge % 4;
            const double sa = (k & 1) ? -1.0 : 1.0, sb = (k & 2) ? -1.0 : 1.0;
            const double half = box.axes[axis] - r;
            if (std::abs(q[axis]) > half) continue;
            const double da = q[a] - sa * (box.axes[a] - mid), db = q[b] - sb * (box.axes[b] - mid);
            const double d = std::hypot(da, db);
            if (d < best) {
                best = d;
                bestEdge = edge;
            }
        }
        if (bestEdge < 0) continue;
        const int axis = axisOf[std::size_t(bestEdge)];
        const double half = box.axes[axis] - r;
        auto& b = bins[std::size_t(bestEdge)];
        const auto bin = std::size_t(std::clamp((q[axis] + half) / (2.0 * half) * double(b.size()),
                                                0.0, double(b.size()) - 1.0));
        b[bin] = 1;
        sum += best;
        ++out.points;
    }
    for (int edge = 0; edge < 12; ++edge) {
        const auto& b = bins[std::size_t(edge)];
        out.coverage[std::size_t(edge)] =
            double(std::count(b.begin(), b.end(), char(1))) / double(b.size());
    }
    out.meanDistance = out.points ? sum / double(out.points) : 0.0;
    return out;
}

}  // namespace vdbhatch::figures
