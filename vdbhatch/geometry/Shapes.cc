#include <openvdb/tools/SignedFloodFill.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/VolumeFile.h>

#include <cmath>
#include <optional>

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

/// How fast phi can change, world units of phi per world unit, within @a reach of the
/// centre: 1 for the exact distances; a bound for the ellipsoid's and saddle's scaled forms.
double lipschitz(const Shape& shape, double reach) {
    switch (shape.kind) {
        case ShapeKind::Ellipsoid:
            // |grad| = m |D p| / s <= m / min(a): D p / s is the unit-sphere normal, scaled.
            return std::cbrt(shape.axes[0] * shape.axes[1] * shape.axes[2]) /
                   std::min({shape.axes[0], shape.axes[1], shape.axes[2]});
        case ShapeKind::Saddle: {
            // |grad| = m |D p| <= m max|D_i| |p|.
            const double d = 1.0 / std::min({shape.axes[0], shape.axes[1], shape.axes[2]});
            return shape.axes[0] * d * d * reach;
        }
        default:
            return 1.0;
    }
}

/// Where one leaf-sized block of a scene lies against the part of phi a grid keeps.
enum class BlockSide { Outside, Band, Inside };

/// Samples phi over the index box around the shape and hands each voxel's value to @a
/// store, which decides what the grid keeps; only in the 8^3 blocks that phi's Lipschitz
/// bound cannot place wholly past @a outside (voxels of phi) or wholly under @a inside. A
/// block wholly under @a inside is filled with @a interior when one is given (density's
/// solid core), else left to the caller (a level set's flood fill). So the cost follows
/// the band, not the box. Slabs of blocks in parallel, merged in z order.
template <typename StoreT>
openvdb::FloatGrid::Ptr sampleShape(const Shape& shape, const ShapeGridOptions& o, float background,
                                    double outside, double inside, std::optional<float> interior,
                                    StoreT store) {
    initialize();
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(o.voxelSize);
    auto xform = openvdb::math::Transform::createLinearTransform(m);
    const double minVoxel = std::min({o.voxelSize[0], o.voxelSize[1], o.voxelSize[2]});
    const double half = shape.halfExtent() + o.margin * minVoxel;
    const openvdb::Coord ilo =
        openvdb::Coord::floor(xform->worldToIndex(shape.center - Vec3d(half)));
    const openvdb::Coord ihi =
        openvdb::Coord::ceil(xform->worldToIndex(shape.center + Vec3d(half)));
    const openvdb::CoordBBox box(ilo, ihi);
    // phi at a block's centre is within this many voxels of phi anywhere in the block.
    const double slack =
        lipschitz(shape, std::sqrt(3.0) * half) * 4.0 * o.voxelSize.length() / minVoxel + 1e-6;
    const auto sideOf = [&](const openvdb::Coord& origin) {
        const double phi =
            shape.at(xform->indexToWorld(origin.asVec3d() + Vec3d(3.5))).value / minVoxel;
        if (phi - slack >= outside) return BlockSide::Outside;
        if (phi + slack < inside) return BlockSide::Inside;
        return BlockSide::Band;
    };
    const int z0 = ilo[2] & ~7, slabs = ((ihi[2] & ~7) - z0) / 8 + 1;
    std::vector<openvdb::FloatGrid::Ptr> parts(static_cast<size_t>(slabs));
    tbb::parallel_for(0, slabs, [&](int s) {
        auto slab = openvdb::FloatGrid::create(background);
        auto acc = slab->getAccessor();
        for (int bx = ilo[0] & ~7; bx <= ihi[0]; bx += 8) {
            for (int by = ilo[1] & ~7; by <= ihi[1]; by += 8) {
                const openvdb::Coord origin(bx, by, z0 + 8 * s);
                const BlockSide side = sideOf(origin);
                if (side == BlockSide::Outside) continue;
                openvdb::CoordBBox part = openvdb::CoordBBox::createCube(origin, 8);
                part.intersect(box);
                if (side == BlockSide::Inside) {
                    if (interior) acc.touchLeaf(origin)->fill(part, *interior, true);
                    continue;
                }
                for (auto ijk = part.beginZYX(); ijk; ++ijk) {
                    const double phi = shape.at(xform->indexToWorld(*ijk)).value;
                    store(acc, *ijk, phi / minVoxel);
                }
            }
        }
        parts[static_cast<size_t>(s)] = slab;
    });
    auto grid = openvdb::FloatGrid::create(background);
    for (auto& slab : parts) grid->tree().merge(slab->tree());
    grid->setTransform(xform);
    return grid;
}

}  // namespace

openvdb::FloatGrid::Ptr makeLevelSet(const Shape& shape, const ShapeGridOptions& o) {
    const double minVoxel = std::min({o.voxelSize[0], o.voxelSize[1], o.voxelSize[2]});
    const float bg = static_cast<float>(o.halfWidth * minVoxel);
    const double w = o.halfWidth;
    auto grid = sampleShape(shape, o, bg, w, -w, std::nullopt,
                            [&](auto& acc, const openvdb::Coord& ijk, double phi) {
                                if (std::abs(phi) < w)
                                    acc.setValue(ijk, static_cast<float>(phi * minVoxel));
                            });
    openvdb::tools::signedFloodFill(grid->tree());
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName(shape.name());
    return grid;
}

openvdb::FloatGrid::Ptr makeDensity8(const Shape& shape, const ShapeGridOptions& o) {
    const auto density = [&](double phi) {
        return std::round(255.0 * 0.5 * std::erfc(phi / (o.blur * std::sqrt(2.0))));
    };
    // Past this many blurs from the surface the ramp rounds to 0 outside and 255 inside.
    double reach = 0.0;
    while (density(reach * o.blur) > 0.0 || density(-reach * o.blur) < 255.0) reach += 0.25;
    auto grid = sampleShape(shape, o, 0.0f, reach * o.blur, -reach * o.blur, 255.0f,
                            [&](auto& acc, const openvdb::Coord& ijk, double phi) {
                                const double v = density(phi);
                                if (v > 0.0) acc.setValue(ijk, static_cast<float>(v));
                            });
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setName(shape.name());
    return grid;
}

}  // namespace vdbhatch
