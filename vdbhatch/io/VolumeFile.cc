#include <openvdb/tools/Dense.h>
#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Path.h>
#include <vdbhatch/util/Text.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>

namespace vdbhatch {

void initialize() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

namespace {

std::string gridClassName(openvdb::GridClass c) {
    switch (c) {
        case openvdb::GRID_LEVEL_SET:
            return "level set";
        case openvdb::GRID_FOG_VOLUME:
            return "fog volume";
        case openvdb::GRID_STAGGERED:
            return "staggered";
        default:
            return "unknown";
    }
}

bool isScalar(const openvdb::GridBase& grid) {
    return grid.isType<openvdb::FloatGrid>() || grid.isType<openvdb::DoubleGrid>() ||
           grid.isType<openvdb::Int32Grid>() || grid.isType<openvdb::Int64Grid>() ||
           grid.isType<openvdb::BoolGrid>();
}

/// Converts any scalar grid into a float grid, value by value over the whole tree (active
/// and inactive values, tiles included), keeping transform, class and name.
template <typename GridT>
openvdb::FloatGrid::Ptr convertToFloat(const GridT& grid) {
    auto tree = std::make_shared<openvdb::FloatTree>(grid.tree());
    auto out = openvdb::FloatGrid::create(tree);
    out->setTransform(grid.transform().copy());
    out->setGridClass(grid.getGridClass());
    out->setName(grid.getName());
    return out;
}

openvdb::FloatGrid::Ptr asFloatGrid(const openvdb::GridBase::Ptr& base, const std::string& path) {
    if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) return g;
    if (auto g = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) return convertToFloat(*g);
    if (auto g = openvdb::gridPtrCast<openvdb::Int32Grid>(base)) return convertToFloat(*g);
    if (auto g = openvdb::gridPtrCast<openvdb::Int64Grid>(base)) return convertToFloat(*g);
    if (auto g = openvdb::gridPtrCast<openvdb::BoolGrid>(base)) return convertToFloat(*g);
    throw inputError(path + ": grid '" + printable(base->getName()) + "' holds " +
                     base->valueType() + " values, not scalars; vdbhatch needs a scalar grid");
}

/// Replaces NaN/Inf by the background, in place, and returns how many there were.
std::size_t maskNonFinite(openvdb::FloatGrid& grid) {
    std::size_t count = 0;
    const float bg = grid.background();
    for (auto it = grid.beginValueAll(); it; ++it) {
        if (!std::isfinite(*it)) {
            it.setValue(bg);
            count += it.isVoxelValue() ? 1 : it.getVoxelCount();
        }
    }
    return count;
}

std::string quotedNames(const openvdb::GridPtrVecPtr& grids) {
    std::string names;
    for (const auto& g : *grids) {
        if (!names.empty()) names += ", ";
        names += "'" + printable(g->getName()) + "' (" + g->valueType() + ")";
    }
    return names.empty() ? "none" : names;
}

openvdb::GridPtrVecPtr readAllGrids(const std::string& path) {
    initialize();
    try {
        openvdb::io::File file(path);
        file.open(false);
        auto grids = file.getGrids();
        file.close();
        return grids;
    } catch (const openvdb::Exception& e) {
        throw inputError(path + ": cannot read OpenVDB file (" + std::string(e.what()) + ")");
    } catch (const std::exception& e) {
        throw inputError(path + ": cannot read OpenVDB file (" + std::string(e.what()) + ")");
    }
}

Volume loadVdb(const std::string& path, const LoadOptions& options) {
    auto grids = readAllGrids(path);
    openvdb::GridBase::Ptr chosen;
    if (!options.gridName.empty()) {
        for (const auto& g : *grids) {
            if (g->getName() == options.gridName) {
                chosen = g;
                break;
            }
        }
        if (!chosen) {
            throw inputError(path + ": grid '" + printable(options.gridName) +
                             "' not found; grids in file: " + quotedNames(grids));
        }
    } else {
        for (const auto& g : *grids) {
            if (isScalar(*g)) {
                chosen = g;
                break;
            }
        }
        if (!chosen) {
            throw inputError(path +
                             ": no scalar grid in file; grids in file: " + quotedNames(grids));
        }
    }
    if (!chosen->transform().isLinear()) {
        throw inputError(path + ": grid '" + printable(chosen->getName()) +
                         "' has a non-linear (frustum) transform, which is not supported");
    }
    Volume volume;
    volume.grid = asFloatGrid(chosen, path);
    volume.name = printable(chosen->getName());
    volume.polarity = volume.grid->getGridClass() == openvdb::GRID_LEVEL_SET ? Polarity::LevelSet
                                                                             : Polarity::Density;
    volume.maskedVoxels = maskNonFinite(*volume.grid);
    return volume;
}

/// The background of a dense density volume: its smallest finite value (air in CT).
float denseBackground(const DenseVolume& dense) {
    float lo = std::numeric_limits<float>::infinity();
    for (float v : dense.values) {
        if (std::isfinite(v)) lo = std::min(lo, v);
    }
    return std::isfinite(lo) ? lo : 0.0f;
}

/// Refuses a volume no stage can place (issue 18, row 9): voxel sizes of 0, NaN or 1e-300 and
/// origins of 1e300 overflowed or divided by zero deep in the pipeline (exit 5), and a NaN
/// background broke the drawing. The bounds are far beyond any scan or simulation.
void checkPlacement(const openvdb::Vec3d& size, const openvdb::Vec3d& origin, double background,
                    const std::string& path) {
    constexpr double kSmallestVoxel = 1e-9, kLargestVoxel = 1e9, kFarthest = 1e12;
    for (int a = 0; a < 3; ++a) {
        if (!(std::abs(size[a]) >= kSmallestVoxel && std::abs(size[a]) <= kLargestVoxel)) {
            char value[32];
            std::snprintf(value, sizeof value, "%g", size[a]);
            throw inputError(path + ": voxel size " + value +
                             " is not a usable size (1e-9 to 1e9 world units)");
        }
        if (!(std::abs(origin[a]) <= kFarthest))
            throw inputError(path + ": origin beyond 1e12 world units (or not finite)");
    }
    if (!std::isfinite(background)) throw inputError(path + ": background value is not finite");
}

Volume volumeFromDense(DenseVolume dense, const std::string& path) {
    checkPlacement(openvdb::Vec3d(dense.spacing[0], dense.spacing[1], dense.spacing[2]),
                   openvdb::Vec3d(dense.origin[0], dense.origin[1], dense.origin[2]), 0.0, path);
    Volume volume;
    const float bg = denseBackground(dense);
    for (float& v : dense.values) {
        if (!std::isfinite(v)) {
            v = bg;
            ++volume.maskedVoxels;
        }
    }
    volume.grid = gridFromDense(dense, bg);
    volume.polarity = Polarity::Density;
    return volume;
}

Volume readNrrdVolume(const std::string& path, const LoadOptions&) {
    return volumeFromDense(readNrrd(path), path);
}
Volume readRawVolume(const std::string& path, const LoadOptions& options) {
    return volumeFromDense(readRaw(path, *options.raw), path);
}

}  // namespace

const std::vector<VolumeFormat>& volumeFormats() {
    // OpenVDB files open with the 32-bit little-endian magic 0x56444220 ("VDB ").
    static const std::vector<VolumeFormat> formats = {
        {"OpenVDB",
         {".vdb"},
         std::string("\x20\x42\x44\x56", 4),
         ErrorKind::Input,
         "not an OpenVDB file (bad magic)",
         loadVdb},
        {"NRRD",
         {".nrrd", ".nhdr"},
         "NRRD",
         ErrorKind::Input,
         "not a NRRD file (no NRRD000x magic)",
         readNrrdVolume},
        {"raw",
         {".raw"},
         "",
         ErrorKind::Usage,
         "raw volumes need --dims X Y Z and --type",
         readRawVolume},
    };
    return formats;
}

const VolumeFormat& detectVolumeFormat(const std::string& path, const LoadOptions& options) {
    const std::vector<VolumeFormat>& formats = volumeFormats();
    // Raw files have no header: only the user's description says what they are.
    if (options.raw) return formats.back();
    std::ifstream in(path, std::ios::binary);
    if (!in) throw inputError(path + ": cannot open file");
    char head[8] = {};
    in.read(head, sizeof(head));
    const std::string start(head, static_cast<std::size_t>(in.gcount()));
    for (const VolumeFormat& f : formats) {
        if (!f.magic.empty() && start.compare(0, f.magic.size(), f.magic) == 0) return f;
    }
    for (const VolumeFormat& f : formats) {
        for (const std::string& extension : f.extensions) {
            if (hasExtension(path, extension)) throw Error(f.noMagicKind, path + ": " + f.noMagic);
        }
    }
    throw inputError(path +
                     ": unknown volume format (expected .vdb, .nrrd, .nhdr, or raw with "
                     "--dims and --type)");
}

openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& dense, float background) {
    initialize();
    const openvdb::CoordBBox bbox(
        openvdb::Coord(0),
        openvdb::Coord(static_cast<int>(dense.dims[0]) - 1, static_cast<int>(dense.dims[1]) - 1,
                       static_cast<int>(dense.dims[2]) - 1));
    // LayoutXYZ: x varies fastest, as in NRRD and raw files.
    openvdb::tools::Dense<const float, openvdb::tools::LayoutXYZ> view(bbox, dense.values.data());
    auto grid = openvdb::FloatGrid::create(background);
    openvdb::tools::copyFromDense(view, grid->tree(), 0.0f);
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(openvdb::Vec3d(dense.spacing[0], dense.spacing[1], dense.spacing[2]));
    m.postTranslate(openvdb::Vec3d(dense.origin[0], dense.origin[1], dense.origin[2]));
    grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
    return grid;
}

DenseVolume denseFromGrid(const openvdb::FloatGrid& grid) {
    const auto bbox = grid.evalActiveVoxelBoundingBox();
    DenseVolume d;
    if (bbox.empty()) return d;
    const auto vs = grid.voxelSize();
    const auto o = grid.indexToWorld(bbox.min());
    for (int a = 0; a < 3; ++a) {
        d.dims[a] = static_cast<std::size_t>(bbox.dim()[a]);
        d.spacing[a] = vs[a];
        d.origin[a] = o[a];
    }
    d.values.resize(d.voxelCount());
    auto acc = grid.getConstAccessor();
    for (std::size_t k = 0; k < d.dims[2]; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i)
                d.at(i, j, k) = acc.getValue(bbox.min() + openvdb::Coord(int(i), int(j), int(k)));
    return d;
}

Volume loadVolume(const std::string& path, const LoadOptions& options) {
    initialize();
    checkReadableFile(path);
    Volume volume = detectVolumeFormat(path, options).read(path, options);
    checkPlacement(volume.grid->transform().voxelSize(),
                   volume.grid->transform().indexToWorld(openvdb::Vec3d(0.0)),
                   volume.grid->background(), path);
    if (options.polarity) volume.polarity = *options.polarity;
    return volume;
}

std::vector<GridInfo> listGrids(const std::string& path) {
    checkReadableFile(path);
    auto grids = readAllGrids(path);
    std::vector<GridInfo> out;
    for (const auto& g : *grids) {
        GridInfo info;
        info.name = printable(g->getName());
        info.gridClass = gridClassName(g->getGridClass());
        info.valueType = g->valueType();
        info.scalar = isScalar(*g);
        info.voxelSize = g->voxelSize();
        info.activeVoxels = g->activeVoxelCount();
        info.indexBBox = g->evalActiveVoxelBoundingBox();
        out.push_back(info);
    }
    return out;
}

void writeVdb(const std::string& path, const openvdb::FloatGrid::Ptr& grid,
              const std::string& input) {
    initialize();
    TemporaryPath temp(path, input);
    try {
        openvdb::io::File file(temp.temporary());
        openvdb::GridPtrVec grids{grid};
        file.write(grids);
        file.close();
    } catch (const std::exception& e) {
        throw outputError(path + ": cannot write OpenVDB file (" + std::string(e.what()) + ")");
    }
    temp.commit();
}

}  // namespace vdbhatch
