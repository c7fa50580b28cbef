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
    // (Rosenfeld and Pfaltz 1966): each scan takes the neighbours it has already passed. Over
    // a grid padded by one far block on every side, so the scans need no bounds.
    constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max() / 2;
    const std::ptrdiff_t px = nx + 2, py = ny + 2, pz = nz + 2;
    std::vector<std::int32_t> dist(std::size_t(px * py * pz), kFar);
    const auto padded = [&](int x, int y, int z) {
        return ((z + 1) * py + (y + 1)) * px + (x + 1);
    };
    const auto at = [&](int x, int y, int z) {
        return (std::size_t(z) * std::size_t(ny) + std::size_t(y)) * std::size_t(nx) +
               std::size_t(x);
    };
    std::vector<std::uint8_t> codes(count);
    for (int z = 0; z < nz; ++z)
        for (int y = 0; y < ny; ++y)
            for (int x = 0; x < nx; ++x) {
                const std::size_t i = at(x, y, z);
                codes[i] = classify(ranges[2 * i], ranges[2 * i + 1], target);
                if (codes[i] != kFirstLeap) dist[std::size_t(padded(x, y, z))] = 0;
            }
    // The 13 neighbours a rising scan (z, then y, then x) has passed, as offsets.
    std::ptrdiff_t before[13];
    int k = 0;
    for (int dz = -1; dz <= 0; ++dz)
        for (int dy = -1; dy <= (dz < 0 ? 1 : 0); ++dy)
            for (int dx = -1; dx <= (dz < 0 || dy < 0 ? 1 : -1); ++dx)
                before[k++] = (dz * py + dy) * px + dx;
    assert(k == 13);
    const auto scan = [&](int sign) {
        for (int zi = 0; zi < nz; ++zi) {
            const int z = sign > 0 ? zi : nz - 1 - zi;
            for (int yi = 0; yi < ny; ++yi) {
                const int y = sign > 0 ? yi : ny - 1 - yi;
                for (int xi = 0; xi < nx; ++xi) {
                    const int x = sign > 0 ? xi : nx - 1 - xi;
                    std::int32_t* d = dist.data() + padded(x, y, z);
                    if (*d == 0) continue;
                    std::int32_t best = *d;
                    for (std::ptrdiff_t offset : before)
                        best = std::min(best, d[sign * offset] + 1);
                    *d = best;
                }
            }
        }
    };
    scan(+1);
    scan(-1);
    // An empty block at distance d has only empty blocks within d - 1 of it.
    constexpr std::int32_t kLargest = std::numeric_limits<std::uint8_t>::max();
    for (int z = 0; z < nz; ++z)
        for (int y = 0; y < ny; ++y)
            for (int x = 0; x < nx; ++x) {
                const std::size_t i = at(x, y, z);
                if (codes[i] != kFirstLeap) continue;
                const std::int32_t d = dist[std::size_t(padded(x, y, z))];
                codes[i] = std::uint8_t(std::min(kLargest, d - 1 + kFirstLeap));
            }
    return codes;
}

}  // namespace vdbhatch::view
