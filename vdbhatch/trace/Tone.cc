#include <vdbhatch/Error.h>
#include <vdbhatch/trace/Tone.h>

#include <algorithm>
#include <cmath>

namespace vdbhatch {

double targetTone(const openvdb::Vec3d& normal, const openvdb::Vec3d& light, double gamma) {
    const double darkness = 1.0 - std::clamp(normal.dot(light), 0.0, 1.0);
    return gamma == 1.0 ? darkness : std::pow(darkness, gamma);
}

double layerDensity(double tone, int layer, const ToneOptions& options) {
    if (layer >= options.layers) return 0.0;
    const double t = std::clamp(tone, 0.0, 1.0);
    const double density = options.layers == 1 ? t : std::clamp(2.0 * t - double(layer), 0.0, 1.0);
    return density < options.minDensity ? 0.0 : density;
}

openvdb::Vec3d lightOption(const std::vector<double>& given) {
    if (given.empty()) return kDefaultLight;
    const openvdb::Vec3d l(given.at(0), given.at(1), given.at(2));
    if (!std::isfinite(l.length()) || !(l.length() > 0.0))
        throw usageError("--light must be a non-zero, finite direction");
    return l;
}

}  // namespace vdbhatch
