#include <fcntl.h>
#include <openvdb/io/DelayedLoadMetadata.h>
#include <openvdb/io/io.h>
#include <openvdb/points/StreamCompression.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/VdbLayout.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/LargeArray.h>
#include <vdbhatch/util/LittleEndian.h>
#include <vdbhatch/util/Path.h>
#include <vdbhatch/util/Text.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <sstream>

namespace vdbhatch {

namespace {

// The file format as OpenVDB 10 writes and reads it (io/Archive.cc, io/Compression.h, the
// node classes' readTopology and readBuffers). Only what vdbhatch must bound is named here.
constexpr std::int64_t kMagic = 0x56444220;
constexpr std::uint32_t kOldestFormat = 222;  // per-grid compression, mask-compressed nodes
constexpr std::uint32_t kCompressZip = 0x1, kCompressActiveMask = 0x2, kCompressBlosc = 0x4;
constexpr std::size_t kUuidLength = 36;
constexpr std::size_t kMaxTypeName = 128;
constexpr char kUniqueNameSeparator = '\x1e';
constexpr const char* kHalfFloatSuffix = "_HalfFloat";

/// The seven ways readCompressedValues can store a node's values (io/Compression.h).
enum ValueCoding : std::uint8_t {
    NoMaskOrInactive = 0,
    NoMaskMinusBackground = 1,
    NoMaskOneInactive = 2,
    MaskNoInactive = 3,
    MaskOneInactive = 4,
    MaskTwoInactive = 5,
    AllValues = 6,
};

/// The file mapped read-only: the walk touches a few bytes per node and skips the payloads,
/// which a stream would do one seek (and one buffer refill) at a time.
class MappedFile {
public:
    explicit MappedFile(const std::string& path) {
        const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) {
            throw openFailure(path);
        }
        struct stat st {};
        if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
            ::close(fd);
            throw inputError(path + ": not a regular file");
        }
        mSize = static_cast<std::uint64_t>(st.st_size);
        if (mSize > 0) {
            mData = mapDescriptorReadOnly(fd, 0, mSize);
            if (!mData) {
                const int saved = errno;
                ::close(fd);
                throw inputError(path + ": cannot map file (" + std::strerror(saved) + ")");
            }
        }
        ::close(fd);
    }
    const unsigned char* data() const { return mData.get(); }
    std::uint64_t size() const { return mSize; }

private:
    LargeArray<const unsigned char> mData;
    std::uint64_t mSize = 0;
};

/// Reads the mapped bytes front to back; every read is bounded by an end (the file's, or a
/// section's) and a failure names the byte it happened at.
class Cursor {
public:
    Cursor(const std::string& path, const unsigned char* data, std::uint64_t size)
        : mPath(path), mData(data), mEnd(size) {}

    std::uint64_t pos() const { return mPos; }
    std::uint64_t left() const { return mEnd - mPos; }
    void seek(std::uint64_t to) { mPos = to; }
    const unsigned char* here() const { return mData + mPos; }

    /// The input error for this file: "damaged OpenVDB file: WHAT (byte N)".
    Error damaged(const std::string& what) const { return damagedAt(what, mPos); }
    Error damagedAt(const std::string& what, std::uint64_t at) const {
        return inputError(mPath + ": damaged OpenVDB file: " + what + " (byte " +
                          std::to_string(at) + ")");
    }
    void need(std::uint64_t n, const char* what) const {
        if (n > left()) {
            throw damaged(std::string(what) + " needs " + std::to_string(n) +
                          " bytes but the file has " + std::to_string(left()) + " left");
        }
    }
    template <class T>
    T get(const char* what) {
        need(sizeof(T), what);
        const T v = fromLittleEndian<T>(here());
        mPos += sizeof(T);
        return v;
    }
    const unsigned char* take(std::uint64_t n, const char* what) {
        need(n, what);
        const unsigned char* p = here();
        mPos += n;
        return p;
    }
    /// A length-prefixed string (uint32 length, then the bytes) of at most @a maxLength.
    std::string string(const char* what, std::uint64_t maxLength) {
        const std::uint64_t start = mPos;
        const std::uint32_t n = get<std::uint32_t>(what);
        if (n > maxLength || n > left()) {
            throw damagedAt(std::string(what) + " claims " + std::to_string(n) +
                                " bytes, more than " +
                                (n > left() ? "the " + std::to_string(left()) + " left in the file"
                                            : std::to_string(maxLength)),
                            start);
        }
        const unsigned char* p = take(n, what);
        return std::string(reinterpret_cast<const char*>(p), n);
    }

private:
    const std::string& mPath;
    const unsigned char* mData;
    std::uint64_t mEnd;
    std::uint64_t mPos = 0;
};

bool isLinearMap(const std::string& type) {
    static const std::array<const char*, 7> linear = {"AffineMap",
                                                      "UnitaryMap",
                                                      "ScaleMap",
                                                      "UniformScaleMap",
                                                      "TranslationMap",
                                                      "ScaleTranslateMap",
                                                      "UniformScaleTranslateMap"};
    return std::find(linear.begin(), linear.end(), type) != linear.end();
}

/// Bytes per value in the file of a scalar tree type, or 0 for a type vdbhatch does not read.
std::size_t scalarValueSize(const std::string& gridType) {
    if (gridType == "Tree_float_5_4_3" || gridType == "Tree_int32_5_4_3") return 4;
    if (gridType == "Tree_double_5_4_3" || gridType == "Tree_int64_5_4_3") return 8;
    if (gridType == "Tree_bool_5_4_3") return 1;
    return 0;
}

/// A blosc block's 16-byte header must describe exactly the block OpenVDB hands to blosc:
/// its compressed size is what the file says and its decompressed size is the node's.
void checkBloscHeader(Cursor& c, std::uint64_t compressed, std::uint64_t expected) {
    if (compressed < 16) throw c.damaged("blosc block shorter than its header");
    const unsigned char* h = c.here();
    const auto nbytes = fromLittleEndian<std::uint32_t>(h + 4);
    const auto blocksize = fromLittleEndian<std::uint32_t>(h + 8);
    const auto cbytes = fromLittleEndian<std::uint32_t>(h + 12);
    if (nbytes != expected || cbytes != compressed) {
        throw c.damaged("blosc block header does not match its node (" + std::to_string(nbytes) +
                        " of " + std::to_string(expected) + " bytes, " + std::to_string(cbytes) +
                        " of " + std::to_string(compressed) + " compressed)");
    }
    const bool copied = (h[2] & 0x2) != 0;  // BLOSC_MEMCPYED: the data follows the header
    if (nbytes > 0 && (blocksize == 0 || blocksize > nbytes)) {
        throw c.damaged("blosc block size out of range");
    }
    const std::uint64_t blocks = nbytes == 0 ? 0 : (nbytes + blocksize - 1) / blocksize;
    const std::uint64_t least = copied ? 16 + std::uint64_t(nbytes) : 16 + 4 * blocks;
    if (least > compressed) throw c.damaged("blosc block shorter than its contents");
}

/// The delayed-load record of a grid, decoded: OpenVDB reads a tree with delayed loading by
/// skipping each leaf's values, and it skips them by the record's coding and size, not the
/// file's. A record that disagrees with the leaves places every later leaf at a wrong byte,
/// whose values OpenVDB then decodes with a size it finds there (found by fuzz_vdb).
struct DelayedLoadRecord {
    std::vector<std::uint8_t> codings;  ///< one per leaf
    std::vector<std::uint64_t> sizes;   ///< one per leaf, or none recorded
};

/// The walk over one grid's tree: topology (node masks, values) up to the block position,
/// then every leaf's buffer up to the end position. It mirrors OpenVDB's reading exactly, so
/// that every count OpenVDB will act on has been bounded first.
class TreeWalk {
public:
    TreeWalk(Cursor& c, VdbGridLayout& grid, std::size_t valueSize, std::uint32_t compression,
             VdbCheck check)
        : mC(c),
          mGrid(grid),
          mValueSize(valueSize),
          // Half floats: float values are stored as half, double values as float.
          mStoredSize(grid.halfFloat && (grid.valueType == "float" || grid.valueType == "double")
                          ? valueSize / 2
                          : valueSize),
          mCompression(compression),
          mCheck(check),
          mBool(grid.valueType == "bool") {}

    void topology(std::uint64_t blockPos) {
        if (mC.get<std::int32_t>("tree buffer count") != 1) {
            throw mC.damaged("tree buffer count is not 1");
        }
        mC.take(mValueSize, "background");
        const auto tiles = mC.get<std::uint32_t>("root tile count");
        const auto children = mC.get<std::uint32_t>("root child count");
        const std::uint64_t room = blockPos > mC.pos() ? blockPos - mC.pos() : 0;
        const std::uint64_t least = std::uint64_t(tiles) * (12 + mValueSize + 1) +
                                    std::uint64_t(children) * (12 + 2 * maskBytes(5) + 1);
        if (least > room) {
            throw mC.damaged("root claims " + std::to_string(tiles) + " tiles and " +
                             std::to_string(children) + " children, more than the " +
                             std::to_string(room) + " bytes of its topology hold");
        }
        std::vector<openvdb::Coord> keys;
        keys.reserve(std::size_t(tiles) + children);
        for (std::uint32_t t = 0; t < tiles; ++t) {
            keys.push_back(rootKey("root tile"));
            mC.take(mValueSize, "root tile value");
            const auto active = mC.get<std::uint8_t>("root tile state");
            if (active > 1) throw mC.damaged("root tile state is not 0 or 1");
            if (active) mGrid.activeVoxels += std::uint64_t(1) << 36;  // 4096^3
        }
        std::vector<openvdb::Coord> childKeys;
        for (std::uint32_t n = 0; n < children; ++n) {
            const openvdb::Coord origin = rootKey("root child");
            // Buffers are read in the root table's (sorted) order, topology in file order:
            // they agree only when the file lists the children sorted, as OpenVDB writes them.
            if (!childKeys.empty() && !(childKeys.back() < origin)) {
                throw mC.damaged("root children out of order or repeated");
            }
            childKeys.push_back(origin);
            keys.push_back(origin);
            internal(5, origin);
        }
        std::sort(keys.begin(), keys.end());
        if (std::adjacent_find(keys.begin(), keys.end()) != keys.end()) {
            throw mC.damaged("two root entries at the same place");
        }
        if (mC.pos() != blockPos) {
            throw mC.damaged("topology ends " + std::to_string(mC.pos()) +
                             " but the descriptor puts the buffers at " + std::to_string(blockPos));
        }
    }

    void buffers(std::uint64_t endPos, const DelayedLoadRecord* record) {
        for (std::size_t i = 0; i < mLeaves.size(); ++i) {
            const Leaf& leaf = mLeaves[i];
            if (mBool) {
                mC.take(maskBytes(3), "leaf mask");
                openvdb::Coord origin;
                for (int a = 0; a < 3; ++a) origin[a] = mC.get<std::int32_t>("leaf origin");
                if (origin != leaf.origin) throw mC.damaged("leaf origin is not its place");
                mC.take(maskBytes(3), "leaf values");
            } else {
                mC.take(maskBytes(3), "leaf mask");
                const Stored stored = values(512, leaf.active, maskBytes(3), "leaf values");
                if (record) matchRecord(*record, i, stored);
            }
        }
        if (mC.pos() != endPos) {
            throw mC.damaged("grid ends " + std::to_string(mC.pos()) + " but its descriptor says " +
                             std::to_string(endPos));
        }
    }

private:
    struct Leaf {
        openvdb::Coord origin;
        std::uint32_t active;
    };

    static std::uint64_t maskBytes(int log2Dim) { return (std::uint64_t(1) << (3 * log2Dim)) / 8; }

    openvdb::Coord rootKey(const char* what) {
        openvdb::Coord c;
        for (int a = 0; a < 3; ++a) c[a] = mC.get<std::int32_t>(what);
        for (int a = 0; a < 3; ++a) {
            if (c[a] & 4095) throw mC.damaged(std::string(what) + " origin not on a 4096 grid");
        }
        return c;
    }

    static std::uint64_t countOn(const unsigned char* mask, std::uint64_t bytes) {
        std::uint64_t n = 0;
        for (std::uint64_t i = 0; i < bytes; ++i) n += __builtin_popcount(unsigned(mask[i]));
        return n;
    }

    /// An internal node of log2 dimension 5 or 4 at @a origin, and its children.
    void internal(int log2Dim, const openvdb::Coord& origin) {
        const std::uint64_t bytes = maskBytes(log2Dim);
        const unsigned char* childMask = mC.take(bytes, "node child mask");
        const unsigned char* valueMask = mC.take(bytes, "node value mask");
        for (std::uint64_t i = 0; i < bytes; ++i) {
            if (childMask[i] & valueMask[i]) throw mC.damaged("node marks a child as a tile");
        }
        const std::uint64_t count = std::uint64_t(1) << (3 * log2Dim);
        const std::uint64_t activeTiles = countOn(valueMask, bytes);
        const int childTotal = log2Dim == 5 ? 7 : 3;  // log2 of the child's width in voxels
        mGrid.activeVoxels += activeTiles << (3 * childTotal);
        ++mGrid.internalNodes;
        values(count, activeTiles, bytes, "node values");
        const int dim = 1 << log2Dim;
        for (std::uint64_t i = 0; i < count; ++i) {
            if (!(childMask[i >> 3] & (1u << (i & 7)))) continue;
            const int x = int(i >> (2 * log2Dim)), y = int((i >> log2Dim) & (dim - 1)),
                      z = int(i & (dim - 1));
            const openvdb::Coord child =
                origin + openvdb::Coord(x << childTotal, y << childTotal, z << childTotal);
            if (log2Dim == 5) {
                internal(4, child);
            } else {
                const unsigned char* leafMask = mC.take(maskBytes(3), "leaf mask");
                const auto active = static_cast<std::uint32_t>(countOn(leafMask, maskBytes(3)));
                mLeaves.push_back({child, active});
                mGrid.activeVoxels += active;
                ++mGrid.leaves;
            }
        }
    }

    /// What one block of values holds, as a delayed-load record describes it.
    struct Stored {
        std::uint8_t coding;
        std::uint64_t bytes;  ///< from the compressed size's field to the end; 0 if none
    };

    /// One block of values as readCompressedValues reads it: @a count values, of which
    /// @a active are on in the node's value mask; @a maskSize is the node's mask in bytes.
    Stored values(std::uint64_t count, std::uint64_t active, std::uint64_t maskSize,
                  const char* what) {
        const auto coding = mC.get<std::uint8_t>("value coding");
        if (coding > AllValues) throw mC.damaged(std::string(what) + " in an unknown coding");
        if (coding == NoMaskOneInactive || coding == MaskOneInactive || coding == MaskTwoInactive) {
            mC.take(mValueSize, "inactive value");
            if (coding == MaskTwoInactive) mC.take(mValueSize, "inactive value");
        }
        if (coding == MaskNoInactive || coding == MaskOneInactive || coding == MaskTwoInactive) {
            mC.take(maskSize, "selection mask");
        }
        const bool maskCompressed = (mCompression & kCompressActiveMask) != 0;
        const std::uint64_t stored = maskCompressed && coding != AllValues ? active : count;
        if (mStoredSize != mValueSize && stored == 0) {
            return {coding, 0};  // half values: nothing written
        }
        const std::uint64_t bytes = stored * mStoredSize;
        if (!(mCompression & (kCompressBlosc | kCompressZip))) {
            mC.take(bytes, what);
            return {coding, bytes};
        }
        const std::uint64_t start = mC.pos();
        const auto n = mC.get<std::int64_t>("compressed size");
        if (n <= 0) {
            // Stored as it is: OpenVDB reads -n bytes into a buffer of `bytes`.
            // Negated in unsigned arithmetic: -n overflows for the smallest int64.
            const std::uint64_t raw = std::uint64_t(0) - std::uint64_t(n);
            if (raw != bytes) {
                throw mC.damaged(std::string(what) + " of " + std::to_string(raw) +
                                 " bytes where the node holds " + std::to_string(bytes));
            }
            mC.take(bytes, what);
            return {coding, mC.pos() - start};
        }
        mC.need(std::uint64_t(n), what);
        if (mCompression & kCompressBlosc) {
            checkBloscHeader(mC, std::uint64_t(n), bytes);
        } else if (mCheck == VdbCheck::Payload) {
            inflate(std::uint64_t(n), bytes, what);
        }
        mC.take(std::uint64_t(n), what);
        return {coding, mC.pos() - start};
    }

    /// Checks leaf @a i's entry in the delayed-load record against what the leaf stores: the
    /// coding where OpenVDB takes it from the record (mask-compressed files), and the size
    /// where it seeks by it (compressed files).
    void matchRecord(const DelayedLoadRecord& record, std::size_t i, const Stored& stored) const {
        if ((mCompression & kCompressActiveMask) && record.codings[i] != stored.coding) {
            throw mC.damaged("delayed-load record gives leaf " + std::to_string(i) +
                             " another value coding than the leaf's own");
        }
        if (!(mCompression & (kCompressBlosc | kCompressZip)) || stored.bytes == 0) return;
        if (record.sizes.empty()) {
            throw mC.damaged("delayed-load record of a compressed grid without leaf sizes");
        }
        if (record.sizes[i] != stored.bytes) {
            throw mC.damaged("delayed-load record gives leaf " + std::to_string(i) + " " +
                             std::to_string(record.sizes[i]) + " bytes of values where it has " +
                             std::to_string(stored.bytes));
        }
    }

    /// Inflates a zip block to check its Adler-32 checksum, which OpenVDB does not look at
    /// when the size comes out right.
    void inflate(std::uint64_t compressed, std::uint64_t bytes, const char* what) {
        mScratch.resize(std::max<std::uint64_t>(bytes, 1));
        uLongf out = static_cast<uLongf>(bytes);
        const int rc =
            ::uncompress(mScratch.data(), &out, mC.here(), static_cast<uLong>(compressed));
        if (rc != Z_OK || out != bytes) {
            throw mC.damaged(std::string(what) + ": zip block does not inflate (" +
                             (zError(rc) ? zError(rc) : "?") + ")");
        }
    }

    Cursor& mC;
    VdbGridLayout& mGrid;
    std::size_t mValueSize;
    std::size_t mStoredSize;
    std::uint32_t mCompression;
    VdbCheck mCheck;
    bool mBool;
    std::vector<Leaf> mLeaves;
    std::vector<Bytef> mScratch;
};

/// What readMetadata remembers of a grid's metadata for the layout and for later checks.
struct MetadataFacts {
    std::string gridClass;
    std::optional<std::uint64_t> voxels;
    std::optional<openvdb::Vec3i> boxMin, boxMax;
    std::optional<std::uint64_t> delayedLoadAt;  ///< where the delayed-load record starts
    std::uint32_t delayedLoadBytes = 0;
};

/// A MetaMap: a count, then name, type name, byte count and value for each entry. Registered
/// fixed-size types must take exactly their size (OpenVDB reads sizeof(T) whatever the count
/// says); strings and unknown types take what the count says.
MetadataFacts readMetadata(Cursor& c, const char* what) {
    MetadataFacts facts;
    const auto count = c.get<std::int32_t>(what);
    if (count < 0 || std::uint64_t(count) * 12 > c.left()) {
        throw c.damaged(std::string(what) + " claims " + std::to_string(count) + " entries");
    }
    for (std::int32_t i = 0; i < count; ++i) {
        const std::string name = c.string("metadata name", c.left());
        const std::string type = c.string("metadata type", kMaxTypeName);
        const auto bytes = c.get<std::uint32_t>("metadata size");
        c.need(bytes, "metadata value");
        if (type == openvdb::io::DelayedLoadMetadata::staticTypeName()) {
            facts.delayedLoadAt = c.pos();
            facts.delayedLoadBytes = bytes;
        } else if (type != openvdb::StringMetadata::staticTypeName() &&
                   openvdb::Metadata::isRegisteredType(type)) {
            const auto expected = openvdb::Metadata::createMetadata(type)->size();
            if (bytes != expected) {
                throw c.damaged("metadata '" + printable(name) + "' of type " + type + " has " +
                                std::to_string(bytes) + " bytes, not " + std::to_string(expected));
            }
        }
        const unsigned char* v = c.take(bytes, "metadata value");
        if (name == "class" && type == "string") {
            facts.gridClass.assign(reinterpret_cast<const char*>(v), bytes);
        } else if (name == "file_voxel_count" && type == "int64") {
            facts.voxels = fromLittleEndian<std::uint64_t>(v);
        } else if ((name == "file_bbox_min" || name == "file_bbox_max") && type == "vec3i") {
            const openvdb::Vec3i p(fromLittleEndian<std::int32_t>(v),
                                   fromLittleEndian<std::int32_t>(v + 4),
                                   fromLittleEndian<std::int32_t>(v + 8));
            (name == "file_bbox_min" ? facts.boxMin : facts.boxMax) = p;
        }
    }
    return facts;
}

/// One array of the delayed-load record: raw, or as a blosc block whose header OpenVDB
/// trusts for allocating. OpenVDB pads arrays under 128 bytes to 128 before compressing them.
template <typename T>
std::vector<T> readRecordArray(Cursor& c, std::uint32_t n, std::uint64_t count) {
    const std::uint64_t bytes = count * sizeof(T);
    const unsigned char* raw = nullptr;
    std::vector<unsigned char> decoded;
    if (n == 0) {
        raw = c.take(bytes, "delayed-load values");
    } else {
        c.need(n, "delayed-load block");
        const std::uint64_t padded = std::max<std::uint64_t>(bytes, 128);
        checkBloscHeader(c, n, padded);
        // Decoded as OpenVDB decodes it (its buffer has blosc's 16 bytes of overhead beyond).
        decoded.resize(padded + 16);
        try {
            openvdb::compression::bloscDecompress(reinterpret_cast<char*>(decoded.data()), bytes,
                                                  decoded.size(),
                                                  reinterpret_cast<const char*>(c.here()));
        } catch (const std::exception& e) {
            throw c.damaged(std::string("delayed-load block does not decompress (") + e.what() +
                            ")");
        }
        c.take(n, "delayed-load block");
        raw = decoded.data();
    }
    std::vector<T> values(count);
    for (std::uint64_t i = 0; i < count; ++i) values[i] = fromLittleEndian<T>(raw + i * sizeof(T));
    return values;
}

/// The delayed-load record OpenVDB writes for each grid: a leaf count, then per-leaf value
/// codings and compressed sizes (the sizes may be left out).
DelayedLoadRecord readDelayedLoad(Cursor& c, std::uint64_t at, std::uint32_t bytes,
                                  std::uint64_t leaves) {
    const std::uint64_t back = c.pos();
    c.seek(at);
    const std::uint64_t end = at + bytes;
    const auto count = c.get<std::uint32_t>("delayed-load leaf count");
    if (count != leaves) throw c.damaged("delayed-load record for another number of leaves");
    DelayedLoadRecord record;
    record.codings =
        readRecordArray<std::uint8_t>(c, c.get<std::uint32_t>("delayed-load block size"), count);
    const auto n = c.get<std::uint32_t>("delayed-load block size");
    if (n != 0xffffffffu) record.sizes = readRecordArray<std::uint64_t>(c, n, count);  // else none
    if (c.pos() > end) throw c.damaged("delayed-load record longer than its metadata entry");
    c.seek(back);
    return record;
}

/// The transform: a map type name, then the map. The name is checked here; a linear map's
/// fixed-size body is then read by OpenVDB itself, from a copy of at most 4 KiB, so that it
/// cannot read past the grid.
void readTransform(Cursor& c, VdbGridLayout& grid, std::uint64_t limit,
                   const openvdb::VersionId& library, std::uint32_t version) {
    const std::uint64_t start = c.pos();
    const unsigned char* begin = c.here();
    if (start > limit) throw c.damaged("grid metadata runs into the tree");
    grid.mapType = c.string("transform type", kMaxTypeName);
    grid.linear = isLinearMap(grid.mapType);
    if (!grid.linear) {
        if (grid.mapType != "NonlinearFrustumMap") {
            throw c.damaged("unknown transform type '" + printable(grid.mapType) + "'");
        }
        return;
    }
    const std::uint64_t span = std::min<std::uint64_t>(limit - start, 4096);
    std::istringstream in(std::string(reinterpret_cast<const char*>(begin), span));
    openvdb::io::setVersion(in, library, version);
    auto transform = std::make_shared<openvdb::math::Transform>();
    transform->read(in);
    if (!in) throw c.damaged("transform cut short");
    grid.transform = transform;
    c.seek(start + static_cast<std::uint64_t>(in.tellg()));
}

}  // namespace

std::string readableGridName(const VdbGridLayout& grid) {
    const auto sep = grid.uniqueName.find(kUniqueNameSeparator);
    if (sep == std::string::npos) return grid.uniqueName;
    return grid.uniqueName.substr(0, sep) + "[" + grid.uniqueName.substr(sep + 1) + "]";
}

VdbLayout readVdbLayout(const std::string& path, VdbCheck check) {
    initialize();
    const MappedFile file(path);
    Cursor c(path, file.data(), file.size());
    VdbLayout layout;
    layout.fileSize = file.size();
    if (file.size() < 8 || c.get<std::int64_t>("magic") != kMagic) {
        throw inputError(path + ": not an OpenVDB file (no VDB magic number)");
    }
    layout.formatVersion = c.get<std::uint32_t>("format version");
    if (layout.formatVersion < kOldestFormat ||
        layout.formatVersion > openvdb::OPENVDB_FILE_VERSION) {
        throw inputError(path + ": OpenVDB file format " + std::to_string(layout.formatVersion) +
                         " is not supported (this build reads " + std::to_string(kOldestFormat) +
                         " to " + std::to_string(openvdb::OPENVDB_FILE_VERSION) +
                         ", written by OpenVDB 3 to 10)");
    }
    openvdb::VersionId library;
    library.first = c.get<std::uint32_t>("library major version");
    library.second = c.get<std::uint32_t>("library minor version");
    if (c.get<std::uint8_t>("grid offsets flag") != 1) {
        throw inputError(path + ": an OpenVDB stream without grid offsets (written by " +
                         "io::Stream); vdbhatch reads files written by io::File");
    }
    const unsigned char* uuid = c.take(kUuidLength, "file identifier");
    for (std::size_t i = 0; i < kUuidLength; ++i) {
        const bool dash = i == 8 || i == 13 || i == 18 || i == 23;
        if (dash ? uuid[i] != '-' : !std::isxdigit(uuid[i])) {
            throw c.damaged("file identifier is not a UUID");
        }
    }
    readMetadata(c, "file metadata");
    const auto gridCount = c.get<std::int32_t>("grid count");
    if (gridCount < 0 || std::uint64_t(gridCount) * 40 > c.left()) {
        throw c.damaged("grid count " + std::to_string(gridCount) + " out of range");
    }
    for (std::int32_t g = 0; g < gridCount; ++g) {
        VdbGridLayout grid;
        grid.uniqueName = c.string("grid name", c.left());
        grid.name = grid.uniqueName.substr(0, grid.uniqueName.find(kUniqueNameSeparator));
        grid.gridType = c.string("grid type", kMaxTypeName);
        const std::string suffix = kHalfFloatSuffix;
        if (grid.gridType.size() > suffix.size() &&
            grid.gridType.compare(grid.gridType.size() - suffix.size(), suffix.size(), suffix) ==
                0) {
            grid.halfFloat = true;
            grid.gridType.resize(grid.gridType.size() - suffix.size());
        }
        grid.instanceOf = c.string("instance parent", c.left());
        const auto gridPos = c.get<std::int64_t>("grid position");
        const auto blockPos = c.get<std::int64_t>("block position");
        const auto endPos = c.get<std::int64_t>("end position");
        if (gridPos != std::int64_t(c.pos()) || blockPos < gridPos || endPos < blockPos ||
            std::uint64_t(endPos) > file.size()) {
            throw c.damaged("grid '" + printable(grid.name) + "' has positions " +
                            std::to_string(gridPos) + ", " + std::to_string(blockPos) + ", " +
                            std::to_string(endPos) + " outside " + std::to_string(c.pos()) +
                            " to " + std::to_string(file.size()));
        }
        if (!openvdb::GridBase::isRegistered(grid.gridType)) {
            throw inputError(path + ": grid '" + printable(grid.name) + "' has type '" +
                             printable(grid.gridType) + "', which OpenVDB " +
                             OPENVDB_LIBRARY_VERSION_STRING + " does not know");
        }
        grid.valueType = openvdb::GridBase::createGrid(grid.gridType)->valueType();
        const std::size_t valueSize = scalarValueSize(grid.gridType);
        grid.scalar = valueSize > 0;

        const auto compression = c.get<std::uint32_t>("grid compression");
        if (compression & ~(kCompressZip | kCompressActiveMask | kCompressBlosc)) {
            throw c.damaged("unknown compression flags");
        }
        const MetadataFacts facts = readMetadata(c, "grid metadata");
        grid.gridClass = facts.gridClass;
        grid.recordedVoxels = facts.voxels;
        if (facts.boxMin && facts.boxMax) {
            grid.recordedBox =
                openvdb::CoordBBox(openvdb::Coord(*facts.boxMin), openvdb::Coord(*facts.boxMax));
        }
        readTransform(c, grid, std::uint64_t(blockPos), library, layout.formatVersion);
        if (grid.scalar && grid.linear && grid.instanceOf.empty()) {
            TreeWalk walk(c, grid, valueSize, compression, check);
            walk.topology(std::uint64_t(blockPos));
            std::optional<DelayedLoadRecord> record;
            if (facts.delayedLoadAt && facts.delayedLoadBytes > 0) {
                record =
                    readDelayedLoad(c, *facts.delayedLoadAt, facts.delayedLoadBytes, grid.leaves);
            }
            walk.buffers(std::uint64_t(endPos), record ? &*record : nullptr);
            grid.treeChecked = true;
        }
        c.seek(std::uint64_t(endPos));
        layout.grids.push_back(std::move(grid));
    }
    return layout;
}

}  // namespace vdbhatch
