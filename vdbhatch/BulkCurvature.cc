#include "BulkCurvature.h"

#include <array>

namespace vdbhatch {

void forEachLeafCurvature(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const CurvatureValues*)>& visit) {
    const CurvatureOptions options = CurvatureOptions::forGrid(*volume.grid);
    forEachLeafDerivatives(*volume.grid, kernel, [&](const FloatLeaf& leaf, const Derivatives* d) {
        std::array<CurvatureValues, FloatLeaf::SIZE> c;
        for (auto it = leaf.getValueMask().beginOn(); it; ++it) {
            c[it.pos()] = principalCurvatureValues(d[it.pos()], volume.polarity, options);
        }
        visit(leaf, c.data());
    });
}

VoxelCurvature curvatureAtVoxels(const Volume& volume, const KernelSpec& kernel) {
    const openvdb::FloatGrid& grid = *volume.grid;
    // Only the input's leaves carry curvature: touch them, without the input's tiles.
    auto topology = openvdb::FloatGrid::create(0.0f);
    for (auto it = grid.tree().cbeginLeaf(); it; ++it) topology->tree().touchLeaf(it->origin());
    topology->setTransform(grid.transform().copy());
    VoxelCurvature result{topology->deepCopy(), topology->deepCopy(), topology};
    forEachLeafCurvature(volume, kernel, [&](const FloatLeaf& leaf, const CurvatureValues* c) {
        FloatLeaf* k1 = result.k1->tree().probeLeaf(leaf.origin());
        FloatLeaf* k2 = result.k2->tree().probeLeaf(leaf.origin());
        FloatLeaf* flags = result.flags->tree().probeLeaf(leaf.origin());
        for (auto it = leaf.getValueMask().beginOn(); it; ++it) {
            const openvdb::Index i = it.pos();
            k1->setValueOn(i, static_cast<float>(c[i].k1));
            k2->setValueOn(i, static_cast<float>(c[i].k2));
            flags->setValueOn(i, static_cast<float>(c[i].flags));
        }
    });
    return result;
}

}  // namespace vdbhatch
