#include <vdbhatch/Error.h>
#include <vdbhatch/Volume.h>

namespace vdbhatch {

const char* polarityName(Polarity p) { return p == Polarity::LevelSet ? "levelset" : "density"; }

Polarity parsePolarity(const std::string& name) {
    if (name == "levelset") return Polarity::LevelSet;
    if (name == "density") return Polarity::Density;
    throw usageError("unknown polarity '" + name + "' (use levelset or density)");
}

}  // namespace vdbhatch
