#include <openvdb/tools/SignedFloodFill.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/VolumeFile.h>

#include <cmath>

namespace vdbhatch {

using openvdb::Vec3d;
using openvdb::math::Mat3d;

namespace {

Mat3d outer(const Vec3d& a, const Vec3d& b) {
    return Mat3d(a[0] * b[0], a[0] * b[1], a[0] * b[2], a[1] * b[0], a[1] * b[1], a[1] * b[2],
                 a[2] * b[0], a[2] * b[1], a[2] * b[2]);
}

Derivatives sphere(const Vec3d& p, double r) {
    Derivatives d;
    const double len = p.length();
    d.value = len - r;
    if (len == 0.0) return d;
    const Vec3d n = p / len;
    d.gradient = n;
    d.hessian = (Mat3d::identity() - outer(n, n)) * (1.0 / len);
    return d;
}

// Distance to the tube's core circle minus r: w = p - c(p), c the nearest circle point.
Derivatives torus(const Vec3d& p, double R, double r) {
    Derivatives d;
    const double q = std::hypot(p[0], p[1]);
    if (q == 0.0) {
        d.value = std::hypot(R, p[2]) - r;
        return d;
    }
    const Vec3d t(p[0] / q, p[1] / q, 0.0);
    const Vec3d w = p - R * t;
    const double rho = w.length();
    d.value = rho - r;
    if (rho == 0.0) return d;
    const Vec3d g = w / rho;
    d.gradient = g;
    const Mat3d Ixy(1, 0, 0, 0, 1, 0, 0, 0, 0);
    const Mat3d Jw = Mat3d::identity() - (Ixy - outer(t, t)) * (R / q);
    d.hessian = (Jw - outer(g, g)) * (1.0 / rho);
    return d;
}

// m (sqrt(q) - 1) with q = sum (x_i / a_i)^2: level sets are scaled copies of the ellipsoid.
Derivatives ellipsoid(const Vec3d& p, const Vec3d& axes) {
    Derivatives d;
    const double m = std::cbrt(axes[0] * axes[1] * axes[2]);
    const Vec3d Dp(p[0] / (axes[0] * axes[0]), p[1] / (axes[1] * axes[1]),
                   p[2] / (axes[2] * axes[2]));
    const double s = std::sqrt(p.dot(Dp));
    d.value = m * (s - 1.0);
    if (s == 0.0) return d;
    d.gradient = Dp * (m / s);
    const Mat3d D(1.0 / (axes[0] * axes[0]), 0.0, 0.0, 0.0, 1.0 / (axes[1] * axes[1]), 0.0, 0.0,
                  0.0, 1.0 / (axes[2] * axes[2]));
    d.hessian = (D - outer(Dp, Dp) * (1.0 / (s * s))) * (m / s);
    return d;
}

// Hyperboloid of one sheet x^2/a^2 + y^2/b^2 - z^2/c^2 = 1: a saddle everywhere.
Derivatives saddle(const Vec3d& p, const Vec3d& axes) {
    Derivatives d;
    const double m = axes[0];
    const Vec3d D(1.0 / (axes[0] * axes[0]), 1.0 / (axes[1] * axes[1]), -1.0 / (axes[2] * axes[2]));
    const double q = D[0] * p[0] * p[0] + D[1] * p[1] * p[1] + D[2] * p[2] * p[2];
    d.value = 0.5 * m * (q - 1.0);
    d.gradient = Vec3d(D[0] * p[0], D[1] * p[1], D[2] * p[2]) * m;
    d.hessian = Mat3d(D[0] * m, 0.0, 0.0, 0.0, D[1] * m, 0.0, 0.0, 0.0, D[2] * m);
    return d;
}

// The distance to the z axis minus r: a circle's distance, constant along z.
Derivatives cylinder(const Vec3d& p, double r) {
    Derivatives d = sphere(Vec3d(p[0], p[1], 0.0), r);
    d.hessian(2, 2) = 0.0;
    return d;
}

// The signed distance to a box of half-sides @a half whose edges and corners are rounded with
// radius r: flat faces, quarter cylinders along the 12 edges, sphere octants at the corners.
Derivatives roundedBox(const Vec3d& p, const Vec3d& half, double r) {
    Derivatives d;
    Vec3d q, sign, m;
    for (int a = 0; a < 3; ++a) {
        sign[a] = p[a] < 0 ? -1.0 : 1.0;
        q[a] = std::abs(p[a]) - (half[a] - r);
        m[a] = std::max(q[a], 0.0);
    }
    const double L = m.length();
    if (!(L > 0.0)) {  // inside the inner box: the distance to the nearest face
        const int a = q[0] >= q[1] ? (q[0] >= q[2] ? 0 : 2) : (q[1] >= q[2] ? 1 : 2);
        d.value = q[a] - r;
        d.gradient[a] = sign[a];
        return d;
    }
    d.value = L - r;
    for (int a = 0; a < 3; ++a) d.gradient[a] = sign[a] * m[a] / L;
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            if (m[a] > 0.0 && m[b] > 0.0)
                d.hessian(a, b) = ((a == b ? 1.0 : 0.0) - d.gradient[a] * d.gradient[b]) / L;
        }
    return d;
}

Derivatives sheet(const Vec3d& p, double halfThickness) {
    Derivatives d;
    d.value = std::abs(p[2]) - halfThickness;
    d.gradient = Vec3d(0.0, 0.0, p[2] < 0 ? -1.0 : 1.0);
    return d;
}

}  // namespace

Derivatives Shape::at(const Vec3d& world) const {
    const Vec3d p = world - center;
    switch (kind) {
        case ShapeKind::Sphere:
            return sphere(p, radius);
        case ShapeKind::Torus:
            return torus(p, major, minor);
        case ShapeKind::Ellipsoid:
            return ellipsoid(p, axes);
        case ShapeKind::Saddle:
            return saddle(p, axes);
        case ShapeKind::Cylinder:
            return cylinder(p, radius);
        case ShapeKind::Sheet:
            return sheet(p, thickness);
        case ShapeKind::RoundedBox:
            return roundedBox(p, axes, fillet);
        case ShapeKind::Plane: {
            Derivatives d;
            d.value = p[2];
            d.gradient = Vec3d(0, 0, 1);
            return d;
        }
    }
    return {};
}

double Shape::halfExtent() const {
    switch (kind) {
        case ShapeKind::Sphere:
        case ShapeKind::Cylinder:
            return radius;
        case ShapeKind::Torus:
            return major + minor;
        case ShapeKind::Ellipsoid:
        case ShapeKind::RoundedBox:
            return std::max({axes[0], axes[1], axes[2]});
        case ShapeKind::Saddle:
            return 1.6 * std::max(axes[0], axes[1]);
        case ShapeKind::Plane:
        case ShapeKind::Sheet:
            return 16.0;
    }
    return 16.0;
}

std::vector<std::string> Shape::names() {
    return {"sphere", "torus", "ellipsoid", "saddle", "plane", "cylinder", "sheet", "rounded-box"};
}

std::string Shape::name() const { return names()[static_cast<int>(kind)]; }

Shape Shape::parse(const std::string& name) {
    const auto all = names();
    for (size_t i = 0; i < all.size(); ++i) {
        if (all[i] == name) {
            Shape s;
            s.kind = static_cast<ShapeKind>(i);
            if (s.kind == ShapeKind::Saddle) s.axes = Vec3d(12.0, 12.0, 16.0);
            if (s.kind == ShapeKind::RoundedBox) s.axes = Vec3d(24.0, 18.0, 12.0);
            return s;
        }
    }
    std::string list;
    for (const auto& n : all) list += (list.empty() ? "" : ", ") + n;
    throw usageError("unknown shape '" + name + "' (use " + list + ")");
}

namespace {

/// Samples phi over the index box around the shape in parallel and hands each voxel's value
/// to @a store, which decides what the grid keeps. Per-slab grids are merged in z order.
template <typename StoreT>
openvdb::FloatGrid::Ptr sampleShape(const Shape& shape, const ShapeGridOptions& o, float background,
                                    StoreT store) {
    initialize();
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(o.voxelSize);
    auto xform = openvdb::math::Transform::createLinearTransform(m);
    const double minVoxel = std::min({o.voxelSize[0], o.voxelSize[1], o.voxelSize[2]});
    const Vec3d lo = shape.center - Vec3d(shape.halfExtent() + o.margin * minVoxel);
    const Vec3d hi = shape.center + Vec3d(shape.halfExtent() + o.margin * minVoxel);
    const openvdb::Coord ilo = openvdb::Coord::floor(xform->worldToIndex(lo));
    const openvdb::Coord ihi = openvdb::Coord::ceil(xform->worldToIndex(hi));
    const int nz = ihi[2] - ilo[2] + 1;
    std::vector<openvdb::FloatGrid::Ptr> slabs(static_cast<size_t>(nz));
    tbb::parallel_for(0, nz, [&](int kz) {
        auto slab = openvdb::FloatGrid::create(background);
        auto acc = slab->getAccessor();
        const int k = ilo[2] + kz;
        for (int j = ilo[1]; j <= ihi[1]; ++j) {
            for (int i = ilo[0]; i <= ihi[0]; ++i) {
                const openvdb::Coord ijk(i, j, k);
                const double phi = shape.at(xform->indexToWorld(ijk)).value;
                store(acc, ijk, phi / minVoxel);
            }
        }
        slabs[static_cast<size_t>(kz)] = slab;
    });
    auto grid = openvdb::FloatGrid::create(background);
    for (auto& slab : slabs) grid->tree().merge(slab->tree());
    grid->setTransform(xform);
    return grid;
}

}  // namespace

openvdb::FloatGrid::Ptr makeLevelSet(const Shape& shape, const ShapeGridOptions& o) {
    const double minVoxel = std::min({o.voxelSize[0], o.voxelSize[1], o.voxelSize[2]});
    const float bg = static_cast<float>(o.halfWidth * minVoxel);
    auto grid = sampleShape(shape, o, bg, [&](auto& acc, const openvdb::Coord& ijk, double phi) {
        if (std::abs(phi) < o.halfWidth) acc.setValue(ijk, static_cast<float>(phi * minVoxel));
    });
    openvdb::tools::signedFloodFill(grid->tree());
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName(shape.name());
    return grid;
}

openvdb::FloatGrid::Ptr makeDensity8(const Shape& shape, const ShapeGridOptions& o) {
    auto grid = sampleShape(shape, o, 0.0f, [&](auto& acc, const openvdb::Coord& ijk, double phi) {
        const double v = std::round(255.0 * 0.5 * std::erfc(phi / (o.blur * std::sqrt(2.0))));
        if (v > 0.0) acc.setValue(ijk, static_cast<float>(v));
    });
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setName(shape.name());
    return grid;
}

}  // namespace vdbhatch
