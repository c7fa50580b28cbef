#include <vdbhatch/geometry/BulkCurvature.h>

#include <array>

namespace vdbhatch {

void forEachLeafCurvature(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const CurvatureValues*)>& visit) {
    const CurvatureOptions options = CurvatureOptions::forVolume(volume);
    forEachLeafDerivatives(*volume.grid, kernel, [&](const FloatLeaf& leaf, const Derivatives* d) {
        std::array<CurvatureValues, FloatLeaf::SIZE> c;
        for (auto it = leaf.getValueMask().beginOn(); it; ++it) {
            c[it.pos()] = principalCurvatureValues(d[it.pos()], volume.polarity, options);
        }
        visit(leaf, c.data());
    });
}

}  // namespace vdbhatch
