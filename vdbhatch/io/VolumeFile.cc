#include <openvdb/tools/Dense.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/io/Raw.h>
#include <vdbhatch/io/VdbLayout.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/LittleEndian.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Path.h>
#include <vdbhatch/util/Text.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace vdbhatch {

void initialize() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

namespace {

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

/// Refuses double values that float cannot hold: vdbhatch computes in float, and such values
/// would turn into Inf and be masked as if the file held no value there.
void checkFloatRange(const openvdb::DoubleGrid& grid, const std::string& path) {
    constexpr double limit = std::numeric_limits<float>::max();
    for (auto it = grid.cbeginValueAll(); it; ++it) {
        if (std::isfinite(*it) && std::abs(*it) > limit) {
            char value[32];
            std::snprintf(value, sizeof value, "%g", *it);
            throw inputError(path + ": grid '" + printable(grid.getName()) + "' holds the value " +
                             value + ", beyond the float range (3.4e38) vdbhatch " +
                             "computes in; rescale the values");
        }
    }
}

openvdb::FloatGrid::Ptr asFloatGrid(const openvdb::GridBase::Ptr& base, const std::string& path) {
    if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) return g;
    if (auto g = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) {
        checkFloatRange(*g, path);
        return convertToFloat(*g);
    }
    if (auto g = openvdb::gridPtrCast<openvdb::Int32Grid>(base)) return convertToFloat(*g);
    if (auto g = openvdb::gridPtrCast<openvdb::Int64Grid>(base)) return convertToFloat(*g);
    if (auto g = openvdb::gridPtrCast<openvdb::BoolGrid>(base)) return convertToFloat(*g);
    throw inputError(path + ": grid '" + printable(base->getName()) + "' holds " +
                     base->valueType() + " values, not scalars; vdbhatch needs a scalar grid");
}

/// Whether any value of @a grid, in a leaf or a tile, is NaN or Inf: the leaves in parallel, as
/// maskNonFinite reads them.
bool holdsNonFinite(const openvdb::FloatGrid& grid) {
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    const bool inLeaves = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, leaves.leafCount()), false,
        [&](const tbb::blocked_range<std::size_t>& range, bool found) {
            for (std::size_t l = range.begin(); l != range.end() && !found; ++l) {
                const float* values = leaves.leaf(l).buffer().data();
                found = !std::all_of(values, values + openvdb::FloatTree::LeafNodeType::SIZE,
                                     [](float v) { return std::isfinite(v); });
            }
            return found;
        },
        [](bool a, bool b) { return a || b; });
    if (inLeaves) return true;
    auto tiles = grid.tree().cbeginValueAll();
    tiles.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        if (!std::isfinite(*tiles)) return true;
    }
    return false;
}

/// Replaces NaN/Inf by the background, in place. Refuses a grid whose active values are all
/// NaN or Inf: masked, it would show the border between the background and its inactive
/// inside values as a surface that is not in the data.
std::size_t maskNonFinite(openvdb::FloatGrid& grid, const std::string& path) {
    struct Count {
        std::size_t all = 0, active = 0;
    };
    const float bg = grid.background();
    // Leaf by leaf in parallel, their buffers read straight (a value iterator over every voxel,
    // on one thread, was 2% of `stats` on the 18M torus), then the tiles; the counts are
    // integers, so the result does not depend on the threads.
    openvdb::tree::LeafManager<openvdb::FloatTree> leaves(grid.tree());
    Count c = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, leaves.leafCount()), Count{},
        [&](const tbb::blocked_range<std::size_t>& range, Count sum) {
            for (std::size_t l = range.begin(); l != range.end(); ++l) {
                openvdb::FloatTree::LeafNodeType& leaf = leaves.leaf(l);
                float* values = leaf.buffer().data();
                for (openvdb::Index i = 0; i < openvdb::FloatTree::LeafNodeType::SIZE; ++i) {
                    if (std::isfinite(values[i])) continue;
                    values[i] = bg;
                    ++sum.all;
                    sum.active += leaf.isValueOn(i);
                }
            }
            return sum;
        },
        [](Count a, const Count& b) {
            a.all += b.all;
            a.active += b.active;
            return a;
        });
    auto tiles = grid.tree().beginValueAll();
    tiles.setMaxDepth(openvdb::FloatTree::ValueAllIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        if (std::isfinite(*tiles)) continue;
        tiles.setValue(bg);
        c.all += tiles.getVoxelCount();
        if (tiles.isValueOn()) c.active += tiles.getVoxelCount();
    }
    const std::size_t all = grid.activeVoxelCount();
    if (all > 0 && c.active == all) {
        throw inputError(path + ": all " + std::to_string(all) +
                         " active voxels are NaN or Inf: the grid holds no value to draw");
    }
    return c.all;
}

std::string quotedNames(const VdbLayout& layout) {
    std::string names;
    for (const VdbGridLayout& g : layout.grids) {
        if (!names.empty()) names += ", ";
        names += "'" + printable(g.name) + "' (" + g.valueType + ")";
    }
    return names.empty() ? "none" : names;
}

/// Reads the values of every leaf of @a grid that delayed loading left in the file, leaf by
/// leaf in parallel: OpenVDB's own read decodes them on one thread (most of loading a large
/// level set). A leaf that cannot be read (a damaged payload) gets a fresh buffer, so the grid
/// can be destroyed, and the error of the first such leaf in tree order is thrown once every
/// leaf was tried (the same message for any thread count). With @a memoryLimit, refused
/// first where the leaves' values would pass it.
template <typename GridT>
void loadDelayedLeaves(openvdb::GridBase& base, std::size_t memoryLimit, const std::string& path) {
    auto* grid = dynamic_cast<GridT*>(&base);
    if (!grid) return;
    using Leaf = typename GridT::TreeType::LeafNodeType;
    using Buffer = typename Leaf::Buffer;
    openvdb::tree::LeafManager<typename GridT::TreeType> leaves(grid->tree());
    checkRoomFor(memoryLimit, path,
                 "reading the values of its " + std::to_string(leaves.leafCount()) + " leaves",
                 leaves.leafCount() * Leaf::SIZE * sizeof(typename Leaf::ValueType));
    std::mutex guard;
    std::size_t firstBad = leaves.leafCount();
    std::string firstError;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            Buffer& buffer = leaves.leaf(i).buffer();
            try {
                buffer.data();  // loads it
            } catch (const std::exception& e) {
                // OpenVDB leaves a buffer whose load threw marked as still in the file while
                // it holds values, and its destructor would free the values as the file's
                // record: the leaf takes a fresh buffer, and the broken one is never destroyed.
                auto broken = std::make_shared<Buffer>();
                buffer.swap(*broken);
                keepUntilExit(broken);
                const std::lock_guard<std::mutex> lock(guard);
                if (i < firstBad) {
                    firstBad = i;
                    firstError = e.what();
                }
            }
        }
    });
    if (firstBad < leaves.leafCount()) throw std::runtime_error(firstError);
}

/// Reads one grid of a file whose layout was checked (VdbLayout.h), and only that one: the
/// other grids' trees, which vdbhatch neither checks nor needs, stay unread. The tree comes
/// with delayed loading, straight from a mapping of the file (never a private copy of it),
/// and its leaves' values are then read in parallel (within @a memoryLimit, 0 for none).
openvdb::GridBase::Ptr readCheckedGrid(const std::string& path, const VdbGridLayout& grid,
                                       std::size_t memoryLimit = 0) {
    try {
        openvdb::io::File file(path);
        file.setCopyMaxBytes(0);
        file.open(true);
        auto g = file.readGrid(readableGridName(grid));
        file.close();
        loadDelayedLeaves<openvdb::FloatGrid>(*g, memoryLimit, path);
        loadDelayedLeaves<openvdb::DoubleGrid>(*g, memoryLimit, path);
        loadDelayedLeaves<openvdb::Int32Grid>(*g, memoryLimit, path);
        loadDelayedLeaves<openvdb::Int64Grid>(*g, memoryLimit, path);
        g->removeMeta(openvdb::GridBase::META_FILE_DELAYED_LOAD);
        return g;
    } catch (const Error&) {
        throw;  // the memory limit's refusal, as it is
    } catch (const std::exception& e) {
        throw inputError(path + ": cannot read OpenVDB file (" + std::string(e.what()) + ")");
    }
}

const VdbGridLayout& chooseGrid(const std::string& path, const VdbLayout& layout,
                                const std::string& name) {
    for (const VdbGridLayout& g : layout.grids) {
        if (name.empty() ? g.scalar : g.name == name) return g;
    }
    if (!name.empty()) {
        throw inputError(path + ": grid '" + printable(name) +
                         "' not found; grids in file: " + quotedNames(layout));
    }
    throw inputError(path + ": no scalar grid in file; grids in file: " + quotedNames(layout));
}

Volume loadVdb(const std::string& path, const LoadOptions& options) {
    const VdbLayout layout = readVdbLayout(path);
    const VdbGridLayout& layoutOfChosen = chooseGrid(path, layout, options.gridName);
    if (!layoutOfChosen.scalar) {
        throw inputError(path + ": grid '" + printable(layoutOfChosen.name) + "' holds " +
                         layoutOfChosen.valueType +
                         " values, not scalars; vdbhatch needs a scalar grid");
    }
    if (!layoutOfChosen.linear) {
        throw inputError(path + ": grid '" + printable(layoutOfChosen.name) +
                         "' has a non-linear (frustum) transform, which is not supported");
    }
    const openvdb::GridBase::Ptr chosen =
        readCheckedGrid(path, layoutOfChosen, options.memoryLimit);
    Volume volume;
    volume.grid = asFloatGrid(chosen, path);
    volume.name = printable(chosen->getName());
    volume.polarity = volume.grid->getGridClass() == openvdb::GRID_LEVEL_SET ? Polarity::LevelSet
                                                                             : Polarity::Density;
    volume.maskedVoxels = maskNonFinite(*volume.grid, path);
    return volume;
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
    // OpenVDB's affine maps refuse a matrix whose determinant is under 3e-15 ("nearly
    // singular"), which any transform the pipeline derives would meet as an internal error.
    const double volume = std::abs(size[0] * size[1] * size[2]);
    if (!(volume >= 1e-14)) {
        char value[64];
        std::snprintf(value, sizeof value, "%g x %g x %g", size[0], size[1], size[2]);
        throw inputError(path + ": voxels of " + value +
                         " world units are too small for OpenVDB's transforms (their volume "
                         "must be at least 1e-14); rescale the units, e.g. to millimetres");
    }
    if (!std::isfinite(background)) throw inputError(path + ": background value is not finite");
}

/// A dense density volume as the pipeline takes it: the background is its smallest finite
/// value (air in CT), NaN and Inf become that background, and a grid is built from it.
Volume denseVolume(const DenseSamples& dense, const std::string& path,
                   std::size_t memoryLimit = 0) {
    checkPlacement(openvdb::Vec3d(dense.spacing[0], dense.spacing[1], dense.spacing[2]),
                   openvdb::Vec3d(dense.origin[0], dense.origin[1], dense.origin[2]), 0.0, path);
    Volume volume;
    const auto range = finiteSampleRange(dense);
    volume.grid =
        gridFromSamples(dense, range.min(), &volume.maskedVoxels, kSlabLayers, memoryLimit, path);
    // Inactive voxels hold the background, the smallest sample: the grid's range is the
    // samples' (NaN and Inf became the background).
    volume.knownRange = range;
    volume.polarity = Polarity::Density;
    return volume;
}

Volume readNrrdVolume(const std::string& path, const LoadOptions& options) {
    return denseVolume(readNrrdSamples(path), path, options.memoryLimit);
}
Volume readRawVolume(const std::string& path, const LoadOptions& options) {
    return denseVolume(readRawSamples(path, *options.raw), path, options.memoryLimit);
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
    if (!in) throw openFailure(path);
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

namespace {

using FloatLeaf = openvdb::FloatTree::LeafNodeType;

/// What one leaf-sized block of the box becomes: a leaf, an active tile, or nothing (all
/// background), as tools::copyFromDense decides with tolerance 0.
struct DenseBlock {
    std::unique_ptr<FloatLeaf> leaf;
    float tileValue = 0.0f;
    bool activeTile = false;
};

/// Calls @a f(z0, z1) for the box's slabs of @a slabLayers layers of blocks, z0 to z1 - 1 in
/// slices, in order; after each, gives back the mapped pages of the slices done. Before every
/// slab but the first, @a ahead(z0) is called with its first slice (it may refuse to go on).
template <typename F, typename Ahead>
void forEachSlab(const DenseSamples& dense, std::size_t slabLayers, F&& f, Ahead&& ahead) {
    const std::size_t slices = std::max<std::size_t>(slabLayers, 1) * FloatLeaf::DIM;
    const std::size_t sliceBytes = dense.dims[0] * dense.dims[1] * sampleSize(dense.type);
    for (std::size_t z0 = 0; z0 < dense.dims[2]; z0 += slices) {
        if (z0 > 0) ahead(z0);
        const std::size_t z1 = std::min(dense.dims[2], z0 + slices);
        f(z0, z1);
        dropMappedPages(dense.owner, dense.data + z1 * sliceBytes);
    }
}
template <typename F>
void forEachSlab(const DenseSamples& dense, std::size_t slabLayers, F&& f) {
    forEachSlab(dense, slabLayers, std::forward<F>(f), [](std::size_t) {});
}

/// Decodes the blocks of one row (fixed block y and z, every block x) of @a dense, and
/// returns how many non-finite samples became the background.
template <typename T>
std::size_t convertBlockRow(const DenseSamples& dense, float background, std::size_t by,
                            std::size_t bz, DenseBlock* row) {
    constexpr std::size_t kDim = FloatLeaf::DIM;
    const bool swap = swapsBytes(dense.endian);
    const std::size_t nx = dense.dims[0], ny = dense.dims[1], nz = dense.dims[2];
    const std::size_t blocksX = (nx + kDim - 1) / kDim;
    std::size_t masked = 0;
    float values[FloatLeaf::SIZE];
    FloatLeaf::NodeMaskType mask;
    for (std::size_t bx = 0; bx < blocksX; ++bx) {
        const std::size_t x0 = bx * kDim, x1 = std::min(nx, x0 + kDim);
        const std::size_t y0 = by * kDim, y1 = std::min(ny, y0 + kDim);
        const std::size_t z0 = bz * kDim, z1 = std::min(nz, z0 + kDim);
        // Only a block cut by the box's far faces has voxels no sample writes.
        if (x1 - x0 < kDim || y1 - y0 < kDim || z1 - z0 < kDim) {
            std::fill(values, values + FloatLeaf::SIZE, background);
        }
        // Leaf offsets: x slowest, then y, then z (LeafNode::coordToOffset). The samples are
        // transposed into place first; the pass over the leaf's order that follows stores a
        // sample equal to the background (-0 for 0 included) as the background and sets the
        // mask's bits, without a branch (noisy scans would mispredict one per voxel) and in
        // a loop the compiler vectorizes.
        for (std::size_t z = z0; z < z1; ++z) {
            for (std::size_t y = y0; y < y1; ++y) {
                const unsigned char* src = dense.data + ((z * ny + y) * nx + x0) * sizeof(T);
                const std::size_t at = ((y & (kDim - 1)) << FloatLeaf::LOG2DIM) | (z & (kDim - 1));
                float run[kDim];  // decoded in a loop that vectorizes, then scattered
                for (std::size_t i = 0; i < x1 - x0; ++i)
                    run[i] = static_cast<float>(loadSample<T>(src + i * sizeof(T), swap));
                for (std::size_t i = 0; i < x1 - x0; ++i) {
                    float v = run[i];
                    if constexpr (std::is_floating_point_v<T>) {
                        if (!std::isfinite(v)) {
                            v = background;
                            ++masked;
                        }
                    }
                    values[(i << (2 * FloatLeaf::LOG2DIM)) | at] = v;
                }
            }
        }
        std::uint8_t on[FloatLeaf::SIZE];
        for (std::size_t i = 0; i < FloatLeaf::SIZE; ++i) {
            on[i] = values[i] != background;
            values[i] = on[i] ? values[i] : background;
        }
        std::uint64_t words[kDim];
        for (std::size_t w = 0; w < kDim; ++w) {
            std::uint64_t bits = 0;
            for (std::size_t b = 0; b < 64; b += 8) {
                // Eight 0-or-1 bytes to eight bits: byte i of the product's top byte is the
                // sum of the one product term that lands there, byte i's bit (no carries).
                std::uint64_t bytes = 0;  // one 8-byte load on a little-endian host
                for (unsigned i = 0; i < 8; ++i)
                    bytes |= std::uint64_t(on[w * 64 + b + i]) << (8 * i);
                bits |= ((bytes * 0x0102040810204080ull) >> 56) << b;
            }
            words[w] = bits;
        }
        for (openvdb::Index w = 0; w < kDim; ++w) mask.getWord<std::uint64_t>(w) = words[w];
        DenseBlock& block = row[bx];
        bool state = false;
        const bool constant =
            mask.isConstant(state) && std::all_of(values + 1, values + FloatLeaf::SIZE,
                                                  [&](float v) { return v == values[0]; });
        if (constant) {
            block.activeTile = state;
            block.tileValue = values[0];
            continue;
        }
        const openvdb::Coord origin{int(x0), int(y0), int(z0)};
        block.leaf = std::make_unique<FloatLeaf>(origin, background, false);
        std::copy(values, values + FloatLeaf::SIZE, block.leaf->buffer().data());
        block.leaf->setValueMask(mask);
    }
    return masked;
}

}  // namespace

openvdb::math::MinMax<float> finiteSampleRange(const DenseSamples& dense, std::size_t slabLayers) {
    using Range = openvdb::math::MinMax<float>;
    Range range;  // empty: lo = +max, hi = lowest
    withSampleType(dense.type, [&](auto sample) {
        using T = decltype(sample);
        const bool swap = swapsBytes(dense.endian);
        const std::size_t slice = dense.dims[0] * dense.dims[1];
        forEachSlab(dense, slabLayers, [&](std::size_t z0, std::size_t z1) {
            range = tbb::parallel_reduce(
                tbb::blocked_range<std::size_t>(z0, z1), range,
                [&](const tbb::blocked_range<std::size_t>& r, Range m) {
                    const unsigned char* p = dense.data + r.begin() * slice * sizeof(T);
                    const std::size_t n = r.size() * slice;
                    if (n == 0) return m;
                    // Integers are compared in their own type, where the loop vectorizes
                    // (8-bit engine: 11 ms of CPU as floats, under 1 as bytes), and are all
                    // finite; floating-point samples as the floats the grid will hold.
                    using Value = std::conditional_t<std::is_floating_point_v<T>, float, T>;
                    Value lo = std::numeric_limits<Value>::max();
                    Value hi = std::numeric_limits<Value>::lowest();
                    for (std::size_t i = 0; i < n; ++i, p += sizeof(T)) {
                        const auto v = static_cast<Value>(loadSample<T>(p, swap));
                        if constexpr (std::is_floating_point_v<T>) {
                            if (!std::isfinite(v)) continue;
                        }
                        lo = std::min(lo, v);
                        hi = std::max(hi, v);
                    }
                    return Range(std::min(m.min(), static_cast<float>(lo)),
                                 std::max(m.max(), static_cast<float>(hi)));
                },
                [](const Range& a, const Range& b) {
                    return Range(std::min(a.min(), b.min()), std::max(a.max(), b.max()));
                });
        });
    });
    return range.min() <= range.max() ? range : Range(0.0f, 0.0f);
}

openvdb::FloatGrid::Ptr gridFromSamples(const DenseSamples& dense, float background,
                                        std::size_t* maskedVoxels, std::size_t slabLayers,
                                        std::size_t memoryLimit, const std::string& what) {
    initialize();
    constexpr std::size_t kDim = FloatLeaf::DIM;
    std::array<std::size_t, 3> blocks{};
    for (int a = 0; a < 3; ++a) blocks[a] = (dense.dims[a] + kDim - 1) / kDim;
    // Rows of blocks are converted in parallel into their own slots, then added in order:
    // the tree is the same for any thread count.
    std::vector<DenseBlock> converted(blocks[0] * blocks[1] * blocks[2]);
    std::vector<std::size_t> masked(blocks[1] * blocks[2], 0);
    // The leaves a slab adds differ along a scan (air, then the body), so the next slab is
    // taken to add as much as the largest so far; a mapped file's pages of the slab are
    // resident too while it is converted (16 slices of 2048^2 bytes: 64 MiB).
    const std::size_t mappedSlab = dense.owner.get_deleter().fileMapping
                                       ? std::max<std::size_t>(slabLayers, 1) * kDim *
                                             dense.dims[0] * dense.dims[1] * sampleSize(dense.type)
                                       : 0;
    std::size_t held = memoryLimit > 0 ? heldBytes() : 0, mostAdded = 0;
    const auto ahead = [&](std::size_t z0) {
        if (memoryLimit == 0) return;
        const std::size_t now = heldBytes();
        mostAdded = std::max(mostAdded, now > held ? now - held : 0);
        held = now;
        checkRoomFor(memoryLimit, what,
                     "reading slices " + std::to_string(z0) + " to " +
                         std::to_string(dense.dims[2] - 1) + " of its grid",
                     mostAdded + mappedSlab);
    };
    withSampleType(dense.type, [&](auto sample) {
        using T = decltype(sample);
        forEachSlab(
            dense, slabLayers,
            [&](std::size_t z0, std::size_t z1) {
                // The slab's rows of blocks: z0 and z1 are multiples of 8, or z1 the box's end.
                const std::size_t first = z0 / kDim * blocks[1];
                const std::size_t last = (z1 + kDim - 1) / kDim * blocks[1];
                tbb::parallel_for(first, last, [&](std::size_t r) {
                    const std::size_t by = r % blocks[1], bz = r / blocks[1];
                    masked[r] = convertBlockRow<T>(dense, background, by, bz,
                                                   converted.data() + r * blocks[0]);
                });
            },
            ahead);
    });
    auto grid = openvdb::FloatGrid::create(background);
    openvdb::tree::ValueAccessor<openvdb::FloatTree> acc(grid->tree());
    for (std::size_t r = 0; r < blocks[1] * blocks[2]; ++r) {
        for (std::size_t bx = 0; bx < blocks[0]; ++bx) {
            DenseBlock& block = converted[r * blocks[0] + bx];
            if (block.leaf) {
                acc.addLeaf(block.leaf.release());
            } else if (block.activeTile) {
                const openvdb::Coord origin{int(bx * kDim), int((r % blocks[1]) * kDim),
                                            int((r / blocks[1]) * kDim)};
                acc.addTile(1, origin, block.tileValue, true);  // a leaf-sized tile
            }
        }
    }
    openvdb::tools::pruneTiles(grid->tree(), 0.0f);
    if (maskedVoxels) *maskedVoxels = std::accumulate(masked.begin(), masked.end(), std::size_t(0));
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(openvdb::Vec3d(dense.spacing[0], dense.spacing[1], dense.spacing[2]));
    m.postTranslate(openvdb::Vec3d(dense.origin[0], dense.origin[1], dense.origin[2]));
    grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
    return grid;
}

openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& dense, float background) {
    return gridFromSamples(DenseSamples::viewOf(dense), background);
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
    if (options.crop) cropVolume(volume, *options.crop);
    return volume;
}

void checkCrop(const openvdb::BBoxd& box) {
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(box.min()[a]) || !std::isfinite(box.max()[a]))
            throw usageError("--crop must be six finite numbers X0 Y0 Z0 X1 Y1 Z1");
        if (!(box.min()[a] <= box.max()[a]))
            throw usageError("--crop: X0 Y0 Z0 must not exceed X1 Y1 Z1");
    }
}

void cropVolume(Volume& volume, const openvdb::BBoxd& box) {
    checkCrop(box);
    // A box beyond any placement the loader accepts would overflow the index conversion.
    constexpr double kFarthest = 1e12;
    openvdb::BBoxd b = box;
    for (int a = 0; a < 3; ++a) {
        b.min()[a] = std::max(b.min()[a], -kFarthest);
        b.max()[a] = std::min(b.max()[a], kFarthest);
    }
    volume.grid->clipGrid(b);
    volume.knownRange.reset();  // the voxels cut away may have held the extremes
    volume.crop = box;
}

Volume volumeFromGrid(const openvdb::FloatGrid::Ptr& grid, const std::string& what) {
    initialize();
    if (!grid) throw usageError(what + ": no grid");
    const openvdb::math::Transform& t = grid->transform();
    if (!t.isLinear()) {
        throw inputError(what + ": a non-linear (frustum) transform, which is not supported");
    }
    checkPlacement(t.voxelSize(), t.indexToWorld(openvdb::Vec3d(0.0)), grid->background(), what);
    Volume volume;
    volume.grid = grid;
    if (holdsNonFinite(*grid)) {
        volume.grid = grid->deepCopy();  // the caller's grid stays as it is
        volume.maskedVoxels = maskNonFinite(*volume.grid, what);
    }
    volume.name = printable(grid->getName());
    volume.polarity =
        grid->getGridClass() == openvdb::GRID_LEVEL_SET ? Polarity::LevelSet : Polarity::Density;
    return volume;
}

Volume volumeFromDense(DenseVolume dense, const std::string& what) {
    initialize();
    checkDims(dense.dims, what);
    if (dense.values.size() != dense.voxelCount()) {
        throw usageError(what + ": " + std::to_string(dense.values.size()) + " values for " +
                         std::to_string(dense.voxelCount()) + " voxels");
    }
    return denseVolume(DenseSamples::viewOf(dense), what);
}

std::vector<GridInfo> listGrids(const std::string& path) {
    checkReadableFile(path);
    const VdbLayout layout = readVdbLayout(path);
    std::vector<GridInfo> out;
    for (const VdbGridLayout& g : layout.grids) {
        GridInfo info;
        info.name = printable(g.name);
        info.gridClass = g.gridClass.empty() ? "unknown" : printable(g.gridClass);
        info.valueType = g.valueType;
        info.scalar = g.scalar;
        info.linear = g.linear;
        if (g.transform) info.voxelSize = g.transform->voxelSize();
        if (g.scalar && g.linear) {
            // Checked, so read: the counts are the tree's own.
            const auto grid = readCheckedGrid(path, g);
            info.activeVoxels = grid->activeVoxelCount();
            info.indexBBox = grid->evalActiveVoxelBoundingBox();
            info.counted = true;
        } else if (g.recordedVoxels) {
            // Not read (vdbhatch does not check these trees): what the file recorded.
            info.activeVoxels = *g.recordedVoxels;
            if (g.recordedBox) info.indexBBox = *g.recordedBox;
            info.counted = true;
        }
        out.push_back(info);
    }
    return out;
}

namespace {

/// The problems verifyVdb finds in one read grid.
template <typename GridT>
std::vector<std::string> valueProblems(const GridT& grid, const VdbGridLayout& layout) {
    std::vector<std::string> problems;
    if constexpr (std::is_floating_point_v<typename GridT::ValueType>) {
        std::uint64_t bad = 0;
        for (auto it = grid.cbeginValueAll(); it; ++it) {
            if (!std::isfinite(*it)) bad += it.isVoxelValue() ? 1 : it.getVoxelCount();
        }
        if (bad > 0) problems.push_back(std::to_string(bad) + " values are NaN or Inf");
        if (!std::isfinite(grid.background())) problems.push_back("the background is not finite");
    }
    const std::uint64_t active = grid.activeVoxelCount();
    if (active != layout.activeVoxels) {
        problems.push_back("the tree read has " + std::to_string(active) +
                           " active voxels where its masks hold " +
                           std::to_string(layout.activeVoxels));
    }
    if (layout.recordedVoxels && *layout.recordedVoxels != active) {
        problems.push_back(std::to_string(active) + " active voxels where the file recorded " +
                           std::to_string(*layout.recordedVoxels));
    }
    if (layout.recordedBox && active > 0 &&
        grid.evalActiveVoxelBoundingBox() != *layout.recordedBox) {
        problems.push_back("the active box differs from the one the file recorded");
    }
    return problems;
}

}  // namespace

std::vector<GridCheck> verifyVdb(const std::string& path) {
    checkReadableFile(path);
    const VdbLayout layout = readVdbLayout(path, VdbCheck::Payload);
    std::vector<GridCheck> checks;
    for (const VdbGridLayout& g : layout.grids) {
        GridCheck check;
        check.name = printable(g.name);
        if (!g.treeChecked) {
            check.checked = false;
            check.summary = g.scalar ? "shares another grid's tree or has a frustum transform"
                                     : g.valueType + " values: vdbhatch does not read this grid";
            checks.push_back(check);
            continue;
        }
        const auto base = readCheckedGrid(path, g);
        check.checked = true;
        check.summary = std::to_string(g.leaves) + " leaves and " +
                        std::to_string(g.internalNodes) + " internal nodes decoded";
        if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
            check.problems = valueProblems(*f, g);
        } else if (auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) {
            check.problems = valueProblems(*d, g);
        } else if (auto i = openvdb::gridPtrCast<openvdb::Int32Grid>(base)) {
            check.problems = valueProblems(*i, g);
        } else if (auto l = openvdb::gridPtrCast<openvdb::Int64Grid>(base)) {
            check.problems = valueProblems(*l, g);
        } else if (auto b = openvdb::gridPtrCast<openvdb::BoolGrid>(base)) {
            check.problems = valueProblems(*b, g);
        }
        checks.push_back(check);
    }
    return checks;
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
    // io::File::write does not look at its stream after writing, so a full disk gave a cut
    // file and exit 0. Reading the layout back finds any short write: it needs every byte up
    // to the last grid's end.
    try {
        readVdbLayout(temp.temporary());
    } catch (const Error& e) {
        throw outputError(path + ": cannot write OpenVDB file (it came out damaged, the disk " +
                          "may be full: " + std::string(e.what()) + ")");
    }
    temp.commit();
}

}  // namespace vdbhatch
