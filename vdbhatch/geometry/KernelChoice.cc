#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/util/ValueRange.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace vdbhatch {

namespace {

constexpr std::size_t kSampleVoxels = 20000;

double medianOf(std::vector<double>& v) {
    if (v.empty()) return 0.0;
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

/// The offset of active voxel @a k (from 0, in offset order) of a leaf's @a mask, which has
/// more than @a k.
openvdb::Index nthActiveOffset(const openvdb::FloatTree::LeafNodeType::NodeMaskType& mask,
                               openvdb::Index64 k) {
    for (openvdb::Index w = 0;; ++w) {
        std::uint64_t word = mask.getWord<std::uint64_t>(w);
        const auto on = static_cast<openvdb::Index64>(__builtin_popcountll(word));
        if (k >= on) {
            k -= on;
            continue;
        }
        for (; k > 0; --k) word &= word - 1;  // clears the lowest set bit
        return w * 64 + static_cast<openvdb::Index>(__builtin_ctzll(word));
    }
}

}  // namespace

DataTraits analyzeData(const Volume& volume) {
    const openvdb::FloatGrid& grid = *volume.grid;
    DataTraits t;
    const double voxel = LinearMap(grid.transform()).minVoxelSize();
    const openvdb::Index64 active = grid.tree().activeLeafVoxelCount();
    if (volume.polarity == Polarity::LevelSet) t.bandVoxels = std::abs(grid.background()) / voxel;
    if (active == 0) return t;
    const auto range = activeValueRange(grid.tree());
    const double span = double(range.max()) - double(range.min());
    // Every stride-th active leaf voxel, in tree order: deterministic and spread out.
    const openvdb::Index64 stride = std::max<openvdb::Index64>(1, active / kSampleVoxels);
    auto acc = grid.getConstAccessor();
    std::vector<double> residuals, steps;
    std::size_t seen = 0, integers = 0;
    openvdb::Index64 n = 0;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        // A leaf that holds no sample is counted, not walked: the walk costs more than the
        // rest of the analysis on a dense volume.
        const openvdb::Index64 on = leaf->onVoxelCount();
        const openvdb::Index64 next = (n + stride - 1) / stride * stride;
        if (next >= n + on) {
            n += on;
            continue;
        }
        // Straight to each sample's voxel by the mask's bit counts: walking every active
        // voxel of a sampled leaf to reach it was a twentieth of load plus hierarchy on foot
        // at 512^3, on one thread.
        for (openvdb::Index64 k = next; k < n + on; k += stride) {
            const openvdb::Index offset = nthActiveOffset(leaf->getValueMask(), k - n);
            const double f = leaf->getValue(offset);
            ++seen;
            if (f == std::round(f)) ++integers;
            const openvdb::Coord c = leaf->offsetToGlobalCoord(offset);
            double nb[6];
            for (int a = 0; a < 3; ++a) {
                openvdb::Coord lo = c, hi = c;
                lo[a] -= 1;
                hi[a] += 1;
                nb[2 * a] = acc.getValue(lo);
                nb[2 * a + 1] = acc.getValue(hi);
            }
            const double gx = nb[1] - nb[0], gy = nb[3] - nb[2], gz = nb[5] - nb[4];
            steps.push_back(0.5 * std::sqrt(gx * gx + gy * gy + gz * gz));
            if (0.5 * std::sqrt(gx * gx + gy * gy + gz * gz) > 0.02 * span) continue;
            const double mean = (nb[0] + nb[1] + nb[2] + nb[3] + nb[4] + nb[5]) / 6.0;
            residuals.push_back(std::abs(f - mean));
        }
        n += on;
    }
    // Integers say "8/16-bit origin" only where a float could hold a fraction: beyond 2^23
    // every float is an integer (a level set scaled by 1e30 is not quantized data).
    const double largest = std::max(std::abs(double(range.min())), std::abs(double(range.max())));
    t.quantized = seen > 0 && integers == seen && largest < 8388608.0;
    // A level set's band in voxels: its background over the value change per voxel (one
    // voxel's length for a distance field; the same for one whose values were scaled).
    if (volume.polarity == Polarity::LevelSet && !steps.empty()) {
        std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
        const double perVoxel = steps[steps.size() / 2];
        if (perVoxel > 0.0 && std::isfinite(perVoxel))
            t.bandVoxels = std::abs(grid.background()) / perVoxel;
    }
    t.step = t.quantized || !(span > 0.0) ? 1.0 : span / 255.0;
    // For white noise of deviation s the residual has deviation s * sqrt(7/6); 1.4826 turns a
    // median absolute value into a deviation.
    if (residuals.size() >= 100) t.noise = 1.4826 * medianOf(residuals) / std::sqrt(7.0 / 6.0);
    return t;
}

KernelSpec chooseKernel(const DataTraits& t, Polarity polarity) {
    // Quantization alone is noise of 1/sqrt(12) step.
    const double step = t.step;
    KernelSpec k;
    if (t.quantized || t.noise > 0.25 * step) {
        k.type = KernelType::Gaussian;
        k.sigma = t.noise <= 1.0 * step ? 1.0 : t.noise <= 4.0 * step ? 1.5 : 2.0;
        return k;
    }
    // bspline-qi reads 3 voxels to each side: a level set's band must hold that much
    // beyond the surface, or clamped values bias it (measured: docs/CURVATURE.md).
    k.type = (polarity == Polarity::LevelSet && t.bandVoxels < 4.0) ? KernelType::BSpline
                                                                    : KernelType::BSplineQI;
    return k;
}

KernelSpec defaultKernel(const Volume& volume) {
    return chooseKernel(analyzeData(volume), volume.polarity);
}

}  // namespace vdbhatch

namespace vdbhatch {

KernelSpec statisticsKernel(const Volume& volume) {
    KernelSpec k = defaultKernel(volume);
    if (k.type == KernelType::Gaussian) k.sigma = std::min(k.sigma, 1.0);
    return k;
}

}  // namespace vdbhatch
