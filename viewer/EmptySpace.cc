#include "EmptySpace.h"

#include <algorithm>
#include <cassert>
#include <limits>

namespace vdbhatch::view {

namespace {

/// A block's class from its range, as volume.frag read it from the range texture: unorm16
/// to float by / 65535, compared in single precision.
BlockCode classify(std::uint16_t lo16, std::uint16_t hi16, const RayTarget& target) {
    const float lo = float(lo16) / 65535.f, hi = float(hi16) / 65535.f;
    if (target.dvr) {
        const bool meets = hi >= target.iso - target.window && lo <= target.iso + target.window;
        return meets ? kMarchBlock : kFirstLeap;
    }
    const auto inside = [&](float v) { return target.outside * (v - target.iso) < 0.f; };
    if (inside(lo) && inside(hi)) return kSolidBlock;
    if (lo <= target.iso && target.iso <= hi) return kMarchBlock;
    return kFirstLeap;
}

}  // namespace

std::vector<std::uint8_t> blockCodes(const std::vector<std::uint16_t>& ranges,
                                     const openvdb::Coord& blocks, const RayTarget& target) {
    const int nx = blocks.x(), ny = blocks.y(), nz = blocks.z();
    const std::size_t count = std::size_t(nx) * ny * nz;
    assert(ranges.size() == 2 * count);
    // Chebyshev distance from every empty block to the nearest one that is not, by the two
    // raster scans of the 26-neighbourhood with unit steps, which are exact for this metric
    // (Rosenfeld and Pfaltz 1966): each scan takes the neighbours it has already passed.
    constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max() / 2;
    std::vector<std::int32_t> dist(count);
    std::vector<std::uint8_t> codes(count);
    for (std::size_t i = 0; i < count; ++i) {
        codes[i] = classify(ranges[2 * i], ranges[2 * i + 1], target);
        dist[i] = codes[i] == kFirstLeap ? kFar : 0;
    }
    const auto at = [&](int x, int y, int z) {
        return (std::size_t(z) * ny + y) * std::size_t(nx) + std::size_t(x);
    };
    const auto scan = [&](int sign) {
        // sign +1: z, y, x rising, taking the 13 neighbours before in that order; -1: falling.
        for (int zi = 0; zi < nz; ++zi) {
            const int z = sign > 0 ? zi : nz - 1 - zi;
            for (int yi = 0; yi < ny; ++yi) {
                const int y = sign > 0 ? yi : ny - 1 - yi;
                for (int xi = 0; xi < nx; ++xi) {
                    const int x = sign > 0 ? xi : nx - 1 - xi;
                    std::int32_t& d = dist[at(x, y, z)];
                    if (d == 0) continue;
                    for (int dz = -1; dz <= 0; ++dz)
                        for (int dy = -1; dy <= (dz < 0 ? 1 : 0); ++dy)
                            for (int dx = -1; dx <= (dz < 0 || dy < 0 ? 1 : -1); ++dx) {
                                const int qx = x + sign * dx, qy = y + sign * dy,
                                          qz = z + sign * dz;
                                if (qx < 0 || qy < 0 || qz < 0 || qx >= nx || qy >= ny ||
                                    qz >= nz) {
                                    continue;
                                }
                                d = std::min(d, dist[at(qx, qy, qz)] + 1);
                            }
                }
            }
        }
    };
    scan(+1);
    scan(-1);
    // An empty block at distance d has only empty blocks within d - 1 of it.
    constexpr std::int32_t kLargest = std::numeric_limits<std::uint8_t>::max();
    for (std::size_t i = 0; i < count; ++i) {
        if (codes[i] == kFirstLeap) {
            codes[i] = std::uint8_t(std::min(kLargest, dist[i] - 1 + kFirstLeap));
        }
    }
    return codes;
}

}  // namespace vdbhatch::view
