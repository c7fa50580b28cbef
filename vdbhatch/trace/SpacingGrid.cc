#include <vdbhatch/trace/SpacingGrid.h>

#include <algorithm>
#include <cmath>

namespace vdbhatch {

using openvdb::Vec3d;

SpacingGrid::SpacingGrid(const Vec3d& lo, const Vec3d& hi, double cell, std::size_t maxCells)
    : mLo(lo), mCell(cell) {
    for (;;) {
        std::size_t cells = 1;
        for (int a = 0; a < 3; ++a) {
            mDims[a] = std::max(1, int(std::ceil((hi[a] - lo[a]) / mCell)) + 1);
            cells *= std::size_t(mDims[a]);
        }
        if (cells <= maxCells) {
            mHeads.assign(cells, -1);
            return;
        }
        mCell *= 2.0;
    }
}

void SpacingGrid::add(const Vec3d& p, const Vec3d& n) {
    std::size_t at = 0;
    for (int a = 0; a < 3; ++a) {
        const double x = (p[a] - mLo[a]) / mCell;
        if (!(x >= 0.0 && x < mDims[a])) return;
        at = at * std::size_t(mDims[a]) + std::size_t(x);
    }
    if (mHeads[at] < 0) mUsed.push_back(at);
    mSamples.push_back({openvdb::Vec3f(p), openvdb::Vec3f(n), mHeads[at]});
    mHeads[at] = static_cast<std::int32_t>(mSamples.size() - 1);
}

bool SpacingGrid::clear(const Vec3d& p, const Vec3d& n, double radius) const {
    if (mSamples.empty()) return true;
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = std::max(0, int(std::floor((p[a] - radius - mLo[a]) / mCell)));
        hi[a] = std::min(mDims[a] - 1, int(std::floor((p[a] + radius - mLo[a]) / mCell)));
        if (lo[a] > hi[a]) return true;
    }
    const openvdb::Vec3f q(p), m(n);
    const float r2 = float(radius * radius);
    for (int x = lo[0]; x <= hi[0]; ++x) {
        for (int y = lo[1]; y <= hi[1]; ++y) {
            const std::size_t row =
                (std::size_t(x) * std::size_t(mDims[1]) + std::size_t(y)) * std::size_t(mDims[2]);
            for (int z = lo[2]; z <= hi[2]; ++z) {
                for (std::int32_t s = mHeads[row + std::size_t(z)]; s >= 0;
                     s = mSamples[std::size_t(s)].next) {
                    const Sample& sample = mSamples[std::size_t(s)];
                    if ((sample.position - q).lengthSqr() < r2 && sample.normal.dot(m) > 0.f) {
                        return false;
                    }
                }
            }
        }
    }
    return true;
}

void SpacingGrid::reset() {
    for (std::size_t at : mUsed) mHeads[at] = -1;
    mUsed.clear();
    mSamples.clear();
}

}  // namespace vdbhatch
