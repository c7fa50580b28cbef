/// @file VolumeFile.h
/// @brief Volumes from and to files: loading any registered format (VolumeFormats.h) into a
/// float grid, listing a .vdb file's grids, writing .vdb, and dense <-> sparse conversion.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/io/DenseVolume.h>
#include <vdbhatch/io/Raw.h>

#include <optional>
#include <string>
#include <vector>

namespace vdbhatch {

struct LoadOptions {
    std::string gridName;                  ///< .vdb: grid to open; empty = first scalar grid
    std::optional<RawSpec> raw;            ///< set to read a headerless raw file
    std::optional<Polarity> polarity;      ///< overrides the polarity detected from the grid
    std::optional<openvdb::BBoxd> crop{};  ///< world box to crop to (cropVolume)
    /// Bytes the process may hold (--memory-limit; 0: no limit). A volume whose grid would pass
    /// it is refused as it is read (exit 3), before the memory runs out: a .vdb file once its
    /// tree's structure shows how many leaf values are to come, dense input before each slab.
    std::size_t memoryLimit = 0;
};

/// Crops @a volume to the world box @a box: every voxel whose centre lies outside becomes the
/// background and inactive (OpenVDB's clip), so that work and memory follow the box, and
/// Volume::crop records it. A scan's out-of-field corners or a table under it are gone.
/// Checks the box first (checkCrop).
void cropVolume(Volume& volume, const openvdb::BBoxd& box);

/// Throws a usage Error for a crop box that is not finite or is inverted (min above max).
void checkCrop(const openvdb::BBoxd& box);

/// Loads @a path (.vdb, .nrrd, .nhdr, or raw with LoadOptions::raw). Scalar grids of other
/// types are converted to float. NaN and Inf voxels are replaced by the grid's background
/// and counted in Volume::maskedVoxels. Throws Error with a message naming the file.
Volume loadVolume(const std::string& path, const LoadOptions& options = {});

/// A volume from a grid already in memory (a pyopenvdb grid, a grid an application made),
/// with loadVolume's checks and conventions: a placement every stage can use, NaN and Inf
/// masked (in a copy: @a grid is never changed), the polarity from the grid class. @a what
/// names the grid in messages.
Volume volumeFromGrid(const openvdb::FloatGrid::Ptr& grid, const std::string& what);

/// A volume from dense samples (a NumPy array), as a NRRD file's samples become one: the
/// smallest finite value is the background, NaN and Inf are masked, density polarity.
Volume volumeFromDense(DenseVolume dense, const std::string& what);

/// An input format: how a file is recognised and read. volumeFormats() is the one table of
/// them; adding a format is adding an entry there (docs/ARCHITECTURE.md).
struct VolumeFormat {
    std::string name;                     ///< "OpenVDB", "NRRD", "raw"
    std::vector<std::string> extensions;  ///< file-name endings, matched ignoring case
    std::string magic;                    ///< the file's first bytes; empty when it has none
    ErrorKind noMagicKind;                ///< how a file with the extension but not the magic
    std::string noMagic;                  ///< fails, and what it is told
    Volume (*read)(const std::string& path, const LoadOptions& options);
};

/// Every input format, most specific magic first; raw (no magic) is last.
const std::vector<VolumeFormat>& volumeFormats();

/// The format of @a path: raw when @a options describe one, else the format whose magic the
/// file starts with. Throws Error when no magic matches (naming the format the extension
/// promised, if any).
const VolumeFormat& detectVolumeFormat(const std::string& path, const LoadOptions& options);

/// What `vdb_hatch info` shows for each grid of a .vdb file.
struct GridInfo {
    std::string name;
    std::string gridClass;  ///< "level set", "fog volume", "staggered", "unknown"
    std::string valueType;  ///< OpenVDB's type name: float, double, vec3s, ...
    bool scalar = false;
    bool linear = true;  ///< false for a frustum transform
    openvdb::Vec3d voxelSize{1.0};
    bool counted = false;  ///< activeVoxels and indexBBox are known
    openvdb::Index64 activeVoxels = 0;
    openvdb::CoordBBox indexBBox;
};

/// Lists the grids of a .vdb file. The layout of the whole file is checked first
/// (VdbLayout.h); scalar grids are then read for their counts, and the others, whose trees
/// vdbhatch does not check, show what the file recorded of them, if anything.
std::vector<GridInfo> listGrids(const std::string& path);

/// What `vdb_hatch info --verify` found in one grid.
struct GridCheck {
    std::string name;
    bool checked = false;               ///< false for grids vdbhatch does not read
    std::string summary;                ///< what was decoded, or why it was not
    std::vector<std::string> problems;  ///< empty when the grid is sound
};

/// Checks a .vdb file as far as it can be without a checksum: the layout with every zip
/// block inflated (VdbCheck::Payload), then every scalar grid read whole, its values finite,
/// its active voxels those its masks hold and those the file recorded (docs/INPUT.md).
/// Throws an input Error for a damaged layout; value problems come back per grid.
std::vector<GridCheck> verifyVdb(const std::string& path);

/// Layers of blocks (8 z-slices each) that loading reads at a time: 4 MiB of a 512^2 8-bit
/// scan, 128 rows of blocks for the threads to share; 64 MiB of a 2048^2 16-bit one.
constexpr std::size_t kSlabLayers = 2;

/// Makes a sparse float grid from dense samples, as tools::copyFromDense would with tolerance
/// 0 but decoding each leaf-sized block straight from the file's bytes, in parallel: voxels
/// equal to @a background are inactive, constant blocks become tiles, and NaN or Inf samples
/// become the background (counted into @a maskedVoxels when given). The transform carries
/// spacing and origin. The same tree for any thread count.
///
/// The box is read in slabs of @a slabLayers layers of blocks (8 z-slices each), in order:
/// when the samples are mapped from their file, each slab's pages are given back once it is
/// converted, so the input never needs to be resident beside the grid. The same tree for any
/// slab size. With @a memoryLimit, refused (memoryLimitError, naming @a what) before a slab
/// when what the process holds, the most a slab so far added and the slab's mapped pages would
/// pass it.
openvdb::FloatGrid::Ptr gridFromSamples(const DenseSamples& dense, float background,
                                        std::size_t* maskedVoxels = nullptr,
                                        std::size_t slabLayers = kSlabLayers,
                                        std::size_t memoryLimit = 0,
                                        const std::string& what = "this volume");
/// The same from floats.
openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& dense, float background);

/// The smallest and largest finite samples (both 0 when there is none): the smallest is a
/// dense density volume's background, and the two are its grid's value range. Read in slabs
/// as gridFromSamples reads them, giving back mapped pages alike.
openvdb::math::MinMax<float> finiteSampleRange(const DenseSamples& dense,
                                               std::size_t slabLayers = kSlabLayers);

/// The inverse of gridFromDense: the grid's active bounding box as a dense volume, every voxel
/// read through an accessor (inactive ones and tiles included). Axis-aligned transforms only.
DenseVolume denseFromGrid(const openvdb::FloatGrid& grid);

/// Writes @a grid to a .vdb file atomically (temporary name, then rename). Refuses to
/// overwrite @a input.
void writeVdb(const std::string& path, const openvdb::FloatGrid::Ptr& grid,
              const std::string& input = {});

/// Initializes OpenVDB once; every entry point that reads or writes grids calls it.
void initialize();

}  // namespace vdbhatch
