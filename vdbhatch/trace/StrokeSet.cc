#include <vdbhatch/Error.h>
#include <vdbhatch/trace/StrokeSet.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Text.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace vdbhatch {

namespace {

/// The grid's affine index-to-world map with column vectors (OpenVDB's Mat4 is row-vector).
openvdb::math::Mat4d indexToWorldOf(const openvdb::FloatGrid& grid) {
    return grid.transform().baseMap()->getAffineMap()->getMat4().transpose();
}

}  // namespace

StrokeSource strokeSourceFor(const Volume& volume, double iso) {
    StrokeSource s;
    s.gridName = volume.name;
    s.iso = iso;
    s.polarity = volume.polarity;
    s.indexToWorld = indexToWorldOf(*volume.grid);
    s.indexBox = volume.grid->evalActiveVoxelBoundingBox();
    return s;
}

std::string gridMismatch(const StrokeSource& source, const openvdb::FloatGrid& grid,
                         bool compareBoxes) {
    const openvdb::math::Mat4d xf = indexToWorldOf(grid);
    double scale = 0.0, diff = 0.0;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
            scale = std::max(scale, std::abs(xf(r, c)));
            diff = std::max(diff, std::abs(xf(r, c) - source.indexToWorld(r, c)));
        }
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    std::ostringstream why;
    if (compareBoxes && !(source.indexBox == box)) {
        why << "active voxels " << source.indexBox << " against " << box;
    } else if (diff > 1e-6 * scale) {
        why << "index-to-world maps differ";
    }
    return why.str();
}

NormalCone coneOfNormals(const openvdb::Vec3f* normals, std::size_t count) {
    NormalCone cone;
    if (count == 0) return cone;
    openvdb::Vec3d sum(0.0);
    for (std::size_t i = 0; i < count; ++i) sum += openvdb::Vec3d(normals[i]);
    const double len = sum.length();
    if (!(len > 1e-6 * double(count))) {
        cone.axis = normals[0];
        cone.cosHalfAngle = -1.f;
        return cone;
    }
    cone.axis = openvdb::Vec3f(sum / len);
    double lowest = 1.0;
    for (std::size_t i = 0; i < count; ++i) {
        lowest = std::min(lowest, double(normals[i].dot(cone.axis)));
    }
    // Widen by 1e-5 so a float dot product on either side of this one still passes.
    cone.cosHalfAngle = static_cast<float>(std::max(-1.0, lowest - 1e-5));
    return cone;
}

std::size_t StrokeSet::crossCount() const {
    return static_cast<std::size_t>(std::count_if(
        strokes.begin(), strokes.end(), [](const Stroke& s) { return s.kind == LineKind::Cross; }));
}

openvdb::BBoxd StrokeSet::bounds() const {
    openvdb::BBoxd box;  // empty: min = +max, max = -max
    for (const openvdb::Vec3d& p : positions) box.expand(p);
    return box;
}

void checkTracedOn(const StrokeSet& set, const openvdb::FloatGrid& grid,
                   const std::string& strokesPath, const std::string& volumePath) {
    const std::string why = gridMismatch(set.source, grid, !set.strokes.empty());
    if (!why.empty()) {
        throw inputError(strokesPath + ": traced on another grid than " + volumePath + "'s (" +
                         why + "); use the volume the strokes came from");
    }
    // Files traced before the fingerprint was recorded have none: their box and map are all
    // there is to compare.
    const Json options = Json::parse(set.source.options, nullptr, /*allow_exceptions=*/false);
    if (options.is_object() && options.contains("volume_fingerprint") &&
        options.at("volume_fingerprint").is_string()) {
        const std::string traced = options.at("volume_fingerprint").get<std::string>();
        const std::string here = volumeFingerprint(grid);
        if (traced != here) {
            throw inputError(strokesPath + ": traced on a volume with other values than " +
                             volumePath + " (fingerprint " + printable(traced) + ", this volume " +
                             here + "), though its box and transform are the same; use the " +
                             "volume the strokes came from");
        }
    }
}

StrokeSet clipStrokes(const StrokeSet& set, const openvdb::BBoxd& box) {
    StrokeSet out;
    out.source = set.source;
    auto take = [&](const Stroke& s, std::uint32_t begin, std::uint32_t end) {
        if (end - begin < 2) return;
        Stroke piece = s;
        piece.first = static_cast<std::uint32_t>(out.positions.size());
        piece.count = end - begin;
        piece.closed = s.closed && begin == 0 && end == s.count;
        for (std::uint32_t i = begin; i < end; ++i) {
            out.positions.push_back(set.positions[s.first + i]);
            out.normals.push_back(set.normals[s.first + i]);
            out.texcoords.push_back(set.texcoords[s.first + i]);
        }
        piece.cone = coneOfNormals(out.normals.data() + piece.first, piece.count);
        out.strokes.push_back(piece);
    };
    for (const Stroke& s : set.strokes) {
        std::uint32_t run = 0;
        for (std::uint32_t i = 0; i < s.count; ++i) {
            if (!box.isInside(set.positions[s.first + i])) {
                take(s, run, i);
                run = i + 1;
            }
        }
        take(s, run, s.count);
    }
    return out;
}

}  // namespace vdbhatch
