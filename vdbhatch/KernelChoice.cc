#include "KernelChoice.h"

#include <cmath>

namespace vdbhatch {

DataTraits analyzeData(const openvdb::FloatGrid& grid) {
    DataTraits t;
    std::size_t seen = 0, integers = 0;
    for (auto it = grid.cbeginValueOn(); it && seen < 4096; ++it) {
        if (!it.isVoxelValue()) continue;
        const float v = *it;
        ++seen;
        if (v == std::round(v)) ++integers;
    }
    t.quantized = seen > 0 && integers == seen;
    return t;
}

KernelSpec defaultKernel(const Volume& volume) {
    const DataTraits t = analyzeData(*volume.grid);
    if (t.quantized && volume.polarity == Polarity::Density) {
        KernelSpec k;
        k.type = KernelType::Gaussian;
        k.sigma = 1.0;
        return k;
    }
    return KernelSpec{KernelType::BSpline, 1.0};
}

}  // namespace vdbhatch
