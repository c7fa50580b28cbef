#include <sys/stat.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/LittleEndian.h>
#include <vdbhatch/util/Path.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

namespace vdbhatch {

using openvdb::Vec3d;
using openvdb::Vec3f;

namespace {

constexpr char kMagic[8] = {'V', 'D', 'B', 'H', 'S', 'T', 'R', 'K'};
constexpr std::size_t kFixedHeader = 264;  // up to and including the two string lengths
constexpr std::size_t kStrokeBytes = 16, kPointBytes = 8, kNormalBytes = 4, kTrailer = 4;
constexpr std::uint64_t kMaxCount = std::uint64_t(1) << 40;
/// The coarsest position quantum a file may hold, in voxels (the grid's smallest voxel edge):
/// 16 bits then span at most 65535 / 8 voxels of the quantization box per axis.
constexpr double kQuantumVoxels = 1.0 / 8.0;

std::int16_t snorm16(double v) {
    return static_cast<std::int16_t>(std::lround(std::clamp(v, -1.0, 1.0) * 32767.0));
}
double unsnorm16(std::int16_t v) { return std::max(-1.0, v / 32767.0); }

std::uint16_t unorm16(double v) {
    return static_cast<std::uint16_t>(std::lround(std::clamp(v, 0.0, 1.0) * 65535.0));
}

/// The kind table a file of this build writes: every kind's name in code order, each ending
/// in a newline, so that code i is the i-th name.
std::string kindTable() {
    std::string table;
    for (const LineKindInfo& k : lineKinds()) table += std::string(k.name) + "\n";
    return table;
}

/// The kinds of a file's codes, from its kind table (version 1 files have none: their codes
/// 0 and 1 are hatch and cross); a code without a traced kind of this build maps to nothing.
std::vector<std::optional<LineKind>> kindsOfCodes(std::uint32_t version, const std::string& table) {
    if (version == 1) return {LineKind::Hatch, LineKind::Cross};
    std::vector<std::optional<LineKind>> kinds;
    std::size_t start = 0;
    for (std::size_t end; (end = table.find('\n', start)) != std::string::npos; start = end + 1) {
        const std::optional<LineKind> kind = lineKindFromName(table.substr(start, end - start));
        kinds.push_back(kind && lineKindInfo(*kind).traced ? kind : std::nullopt);
    }
    return kinds;
}

/// Little-endian writer into a byte vector.
class Writer {
public:
    explicit Writer(std::vector<unsigned char>& out) : mOut(out) {}
    template <class T>
    void put(T v) {
        unsigned char b[sizeof(T)];
        toLittleEndian(v, b);
        mOut.insert(mOut.end(), b, b + sizeof(T));
    }
    void bytes(const std::string& s) {
        for (char c : s) mOut.push_back(static_cast<unsigned char>(c));
    }
    void padTo(std::size_t multiple) {
        while (mOut.size() % multiple) mOut.push_back(0);
    }

private:
    std::vector<unsigned char>& mOut;
};

/// Little-endian reader; callers check bounds before reading.
class Reader {
public:
    explicit Reader(const unsigned char* data) : mData(data) {}
    template <class T>
    T get(std::size_t at) const {
        return fromLittleEndian<T>(mData + at);
    }
    std::string string(std::size_t at, std::size_t n) const {
        return std::string(reinterpret_cast<const char*>(mData + at), n);
    }

private:
    const unsigned char* mData;
};

int snorm10(float v) {
    return static_cast<int>(std::lround(std::clamp(double(v), -1.0, 1.0) * 511.0));
}

/// Refuses a quantization box too wide for 16-bit positions at kQuantumVoxels (a torus and a
/// copy 3e8 voxels away got two distinct x values; issue 18, row 8), rather than collapse
/// points silently.
void checkQuantizable(const openvdb::BBoxd& box, const openvdb::math::Mat4d& indexToWorld) {
    double voxel = std::numeric_limits<double>::infinity();
    for (int c = 0; c < 3; ++c) {
        voxel = std::min(
            voxel, Vec3d(indexToWorld(0, c), indexToWorld(1, c), indexToWorld(2, c)).length());
    }
    if (!(voxel > 0.0)) return;  // no voxel to measure in (a hand-made set)
    const double limit = 65535.0 * kQuantumVoxels;
    for (int a = 0; a < 3; ++a) {
        const double span = (box.max()[a] - box.min()[a]) / voxel;
        if (!(span > limit)) continue;
        char buf[320];
        std::snprintf(buf, sizeof(buf),
                      "the strokes span %.0f voxels along %c, more than the %.0f a stroke file "
                      "holds (16-bit positions to 1/%.0f voxel, docs/FORMAT.md); hatch objects "
                      "this far apart from separate volumes",
                      span, "xyz"[a], std::floor(limit), 1.0 / kQuantumVoxels);
        throw inputError(buf);
    }
}

}  // namespace

std::uint32_t packNormal(const Vec3f& n) {
    std::uint32_t r = 0;
    for (int a = 0; a < 3; ++a)
        r |= (static_cast<std::uint32_t>(snorm10(n[a])) & 0x3ffu) << (10 * a);
    return r;
}

Vec3f unpackNormal(std::uint32_t packed) {
    Vec3f n;
    for (int a = 0; a < 3; ++a) {
        int v = static_cast<int>((packed >> (10 * a)) & 0x3ffu);
        if (v >= 512) v -= 1024;
        n[a] = std::max(-1.f, float(v) / 511.f);
    }
    const float l = n.length();
    return l > 0.f ? n / l : Vec3f(0, 0, 1);
}

Vec3d PackedStrokes::position(std::size_t i) const {
    const PackedPoint& p = points[i];
    const Vec3d u(p.x / 65535.0, p.y / 65535.0, p.z / 65535.0);
    const Vec3d extent = boxMax - boxMin;
    return boxMin + Vec3d(u[0] * extent[0], u[1] * extent[1], u[2] * extent[2]);
}

PackedStrokes packStrokes(const StrokeSet& set) {
    PackedStrokes p;
    if (!set.positions.empty()) {
        const openvdb::BBoxd box = set.bounds();
        checkQuantizable(box, set.source.indexToWorld);
        p.boxMin = box.min();
        p.boxMax = box.max();
    }
    const Vec3d extent = p.boxMax - p.boxMin;
    p.points.resize(set.positions.size());
    p.normals.resize(set.normals.size());
    for (std::size_t i = 0; i < set.positions.size(); ++i) {
        const Vec3d rel = set.positions[i] - p.boxMin;
        PackedPoint& q = p.points[i];
        q.x = unorm16(extent[0] > 0.0 ? rel[0] / extent[0] : 0.0);
        q.y = unorm16(extent[1] > 0.0 ? rel[1] / extent[1] : 0.0);
        q.z = unorm16(extent[2] > 0.0 ? rel[2] / extent[2] : 0.0);
        q.t = unorm16(0.5 * (double(set.texcoords[i]) + 1.0));
        p.normals[i] = packNormal(set.normals[i]);
    }
    std::vector<Vec3f> stored;
    for (const Stroke& s : set.strokes) {
        stored.clear();
        for (std::uint32_t i = 0; i < s.count; ++i)
            stored.push_back(unpackNormal(p.normals[s.first + i]));
        const NormalCone cone = coneOfNormals(stored.data(), stored.size());
        PackedStroke q{};
        q.first = s.first;
        q.count = static_cast<std::uint16_t>(s.count);
        q.kind = static_cast<std::uint8_t>(s.kind);
        q.flags = s.closed ? 1 : 0;
        for (int a = 0; a < 3; ++a) q.axis[a] = snorm16(cone.axis[a]);
        // Against the axis as it will be read back; one quantum lower for rounding.
        Vec3d axis(unsnorm16(q.axis[0]), unsnorm16(q.axis[1]), unsnorm16(q.axis[2]));
        axis.normalize();
        double lowest = 1.0;
        for (const Vec3f& n : stored) lowest = std::min(lowest, Vec3d(n).dot(axis));
        const double c = cone.cosHalfAngle <= -1.f ? -1.0 : lowest;
        q.cosHalfAngle =
            static_cast<std::int16_t>(std::max(-32767.0, std::floor(c * 32767.0) - 1.0));
        p.strokes.push_back(q);
    }
    return p;
}

StrokeSet unpackStrokes(const PackedStrokes& packed, const StrokeSource& source) {
    StrokeSet set;
    set.source = source;
    set.positions.resize(packed.points.size());
    set.normals.resize(packed.points.size());
    set.texcoords.resize(packed.points.size());
    for (std::size_t i = 0; i < packed.points.size(); ++i) {
        set.positions[i] = packed.position(i);
        set.normals[i] = unpackNormal(packed.normals[i]);
        set.texcoords[i] = static_cast<float>(2.0 * packed.points[i].t / 65535.0 - 1.0);
    }
    for (const PackedStroke& q : packed.strokes) {
        Stroke s;
        s.first = q.first;
        s.count = q.count;
        s.kind = static_cast<LineKind>(q.kind);
        s.closed = (q.flags & 1) != 0;
        Vec3d axis(unsnorm16(q.axis[0]), unsnorm16(q.axis[1]), unsnorm16(q.axis[2]));
        const double l = axis.length();
        s.cone.axis = l > 0.0 ? Vec3f(axis / l) : Vec3f(0, 0, 1);
        s.cone.cosHalfAngle = static_cast<float>(unsnorm16(q.cosHalfAngle));
        set.strokes.push_back(s);
    }
    return set;
}

std::vector<unsigned char> encodeStrokeFile(const StrokeSet& set) {
    for (const Stroke& s : set.strokes) {
        if (s.count > 0xffff)
            throw Error(ErrorKind::Internal, "a stroke has more than 65535 points");
    }
    if (set.positions.size() >= (std::size_t(1) << 32)) {
        throw Error(ErrorKind::Internal, "more than 2^32 - 1 points do not fit a stroke file");
    }
    const PackedStrokes p = packStrokes(set);
    const std::string kinds = kindTable();
    std::vector<unsigned char> out;
    out.reserve(kFixedHeader + set.source.gridName.size() + set.source.options.size() +
                kinds.size() + 8 + p.strokes.size() * kStrokeBytes +
                p.points.size() * (kPointBytes + kNormalBytes) + kTrailer);
    Writer w(out);
    w.bytes(std::string(kMagic, sizeof(kMagic)));
    w.put<std::uint32_t>(kStrokeFileVersion);
    const std::size_t headerBytes =
        (kFixedHeader + set.source.gridName.size() + set.source.options.size() + kinds.size() + 7) /
        8 * 8;
    w.put<std::uint32_t>(static_cast<std::uint32_t>(headerBytes));
    w.put<std::uint64_t>(p.strokes.size());
    w.put<std::uint64_t>(p.points.size());
    w.put<std::uint64_t>(set.crossCount());
    w.put<double>(set.source.iso);
    w.put<std::uint32_t>(set.source.polarity == Polarity::LevelSet ? 0 : 1);
    w.put<std::uint32_t>(static_cast<std::uint32_t>(kinds.size()));
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) w.put<double>(set.source.indexToWorld(r, c));
    for (int a = 0; a < 3; ++a) w.put<std::int32_t>(set.source.indexBox.min()[a]);
    for (int a = 0; a < 3; ++a) w.put<std::int32_t>(set.source.indexBox.max()[a]);
    for (int a = 0; a < 3; ++a) w.put<double>(p.boxMin[a]);
    for (int a = 0; a < 3; ++a) w.put<double>(p.boxMax[a]);
    w.put<std::uint32_t>(static_cast<std::uint32_t>(set.source.gridName.size()));
    w.put<std::uint32_t>(static_cast<std::uint32_t>(set.source.options.size()));
    w.bytes(set.source.gridName);
    w.bytes(set.source.options);
    w.bytes(kinds);
    w.padTo(8);
    for (const PackedStroke& s : p.strokes) {
        w.put(s.first);
        w.put(s.count);
        w.put(s.kind);
        w.put(s.flags);
        for (int a = 0; a < 3; ++a) w.put(s.axis[a]);
        w.put(s.cosHalfAngle);
    }
    for (const PackedPoint& q : p.points) {
        w.put(q.x);
        w.put(q.y);
        w.put(q.z);
        w.put(q.t);
    }
    for (std::uint32_t n : p.normals) w.put(n);
    const std::uint32_t crc = static_cast<std::uint32_t>(crc32_z(0L, out.data(), out.size()));
    w.put(crc);
    return out;
}

PackedStrokes decodePackedStrokeFile(const unsigned char* data, std::size_t size,
                                     const std::string& what, StrokeSource* sourceOut) {
    auto fail = [&](const std::string& why) -> Error { return inputError(what + ": " + why); };
    if (size < 8 || std::memcmp(data, kMagic, 8) != 0) {
        throw fail("not a vdbhatch stroke file (no VDBHSTRK magic)");
    }
    if (size < kFixedHeader + kTrailer) {
        throw fail("truncated stroke file: " + std::to_string(size) +
                   " bytes, the header alone needs " + std::to_string(kFixedHeader + kTrailer));
    }
    const Reader r(data);
    const std::uint32_t version = r.get<std::uint32_t>(8);
    if (version < 1 || version > kStrokeFileVersion) {
        throw fail("stroke file version " + std::to_string(version) +
                   "; this build reads versions 1 to " + std::to_string(kStrokeFileVersion));
    }
    const std::uint64_t headerBytes = r.get<std::uint32_t>(12);
    const std::uint64_t strokeCount = r.get<std::uint64_t>(16);
    const std::uint64_t pointCount = r.get<std::uint64_t>(24);
    const std::uint64_t crossCount = r.get<std::uint64_t>(32);
    const std::uint64_t nameBytes = r.get<std::uint32_t>(256);
    const std::uint64_t optionBytes = r.get<std::uint32_t>(260);
    // Version 1 kept the kind table's length field reserved (0).
    const std::uint64_t kindBytes = r.get<std::uint32_t>(52);
    if (headerBytes < kFixedHeader || headerBytes % 8 != 0 ||
        kFixedHeader + nameBytes + optionBytes + kindBytes > headerBytes ||
        (version == 1 && kindBytes != 0)) {
        throw fail("corrupt header (header size " + std::to_string(headerBytes) + ")");
    }
    if (strokeCount >= kMaxCount || pointCount >= kMaxCount) {
        throw fail("corrupt header (impossible counts)");
    }
    const std::uint64_t expected = headerBytes + strokeCount * kStrokeBytes +
                                   pointCount * (kPointBytes + kNormalBytes) + kTrailer;
    if (expected != size) {
        throw fail(
            (size < expected ? "truncated stroke file: " : "stroke file has trailing bytes: ") +
            std::to_string(size) + " bytes where the header implies " + std::to_string(expected));
    }
    const std::uint32_t stored = r.get<std::uint32_t>(size - kTrailer);
    const std::uint32_t crc = static_cast<std::uint32_t>(crc32_z(0L, data, size - kTrailer));
    if (stored != crc) throw fail("checksum mismatch: the stroke file is damaged");

    StrokeSource source;
    source.iso = r.get<double>(40);
    const std::uint32_t polarity = r.get<std::uint32_t>(48);
    if (polarity > 1) throw fail("corrupt header (polarity " + std::to_string(polarity) + ")");
    source.polarity = polarity == 0 ? Polarity::LevelSet : Polarity::Density;
    std::size_t at = 56;
    bool finite = std::isfinite(source.iso);
    for (int row = 0; row < 4; ++row)
        for (int c = 0; c < 4; ++c, at += 8) {
            source.indexToWorld(row, c) = r.get<double>(at);
            finite = finite && std::isfinite(source.indexToWorld(row, c));
        }
    openvdb::Coord lo, hi;
    for (int a = 0; a < 3; ++a, at += 4) lo[a] = r.get<std::int32_t>(at);
    for (int a = 0; a < 3; ++a, at += 4) hi[a] = r.get<std::int32_t>(at);
    source.indexBox = openvdb::CoordBBox(lo, hi);
    PackedStrokes p;
    for (int a = 0; a < 3; ++a, at += 8) p.boxMin[a] = r.get<double>(at);
    for (int a = 0; a < 3; ++a, at += 8) p.boxMax[a] = r.get<double>(at);
    for (int a = 0; a < 3; ++a)
        finite = finite && std::isfinite(p.boxMin[a]) && std::isfinite(p.boxMax[a]);
    if (!finite) throw fail("corrupt header (a non-finite number)");
    for (int a = 0; a < 3; ++a) {
        if (p.boxMin[a] > p.boxMax[a]) throw fail("corrupt header (quantization box inverted)");
        if (!std::isfinite(p.boxMax[a] - p.boxMin[a]))
            throw fail("corrupt header (quantization box too large)");
    }
    source.gridName = r.string(kFixedHeader, nameBytes);
    source.options = r.string(kFixedHeader + nameBytes, optionBytes);
    const std::vector<std::optional<LineKind>> kindOfCode =
        kindsOfCodes(version, r.string(kFixedHeader + nameBytes + optionBytes, kindBytes));

    at = headerBytes;
    p.strokes.resize(strokeCount);
    std::uint64_t next = 0, crosses = 0;
    for (std::uint64_t i = 0; i < strokeCount; ++i, at += kStrokeBytes) {
        PackedStroke& s = p.strokes[i];
        s.first = r.get<std::uint32_t>(at);
        s.count = r.get<std::uint16_t>(at + 4);
        s.kind = r.get<std::uint8_t>(at + 6);
        s.flags = r.get<std::uint8_t>(at + 7);
        for (int a = 0; a < 3; ++a) s.axis[a] = r.get<std::int16_t>(at + 8 + 2 * a);
        s.cosHalfAngle = r.get<std::int16_t>(at + 14);
        if (s.first != next || s.count == 0 || s.first + std::uint64_t(s.count) > pointCount) {
            throw fail("stroke " + std::to_string(i) + " has points out of range");
        }
        const std::optional<LineKind> kind =
            s.kind < kindOfCode.size() ? kindOfCode[s.kind] : std::nullopt;
        if (!kind || s.flags > 1)
            throw fail("stroke " + std::to_string(i) + " has an unknown kind or flag");
        s.kind = static_cast<std::uint8_t>(*kind);  // this build's code
        next += s.count;
        crosses += *kind == LineKind::Cross ? 1 : 0;
    }
    if (next != pointCount) throw fail("the strokes do not cover every point");
    if (crosses != crossCount) throw fail("the cross-hatch count does not match the strokes");
    p.points.resize(pointCount);
    for (std::uint64_t i = 0; i < pointCount; ++i, at += kPointBytes) {
        PackedPoint& q = p.points[i];
        q.x = r.get<std::uint16_t>(at);
        q.y = r.get<std::uint16_t>(at + 2);
        q.z = r.get<std::uint16_t>(at + 4);
        q.t = r.get<std::uint16_t>(at + 6);
    }
    p.normals.resize(pointCount);
    for (std::uint64_t i = 0; i < pointCount; ++i, at += kNormalBytes) {
        p.normals[i] = r.get<std::uint32_t>(at);
        if (p.normals[i] >> 30)
            throw fail("point " + std::to_string(i) + " has a malformed normal");
    }
    if (sourceOut) *sourceOut = source;
    return p;
}

StrokeSet decodeStrokeFile(const unsigned char* data, std::size_t size, const std::string& what) {
    StrokeSource source;
    const PackedStrokes p = decodePackedStrokeFile(data, size, what, &source);
    return unpackStrokes(p, source);
}

std::size_t writeStrokeFile(const std::string& path, const StrokeSet& set,
                            const std::string& input) {
    const std::vector<unsigned char> bytes = encodeStrokeFile(set);
    AtomicFile file(path, input);
    file.stream().write(reinterpret_cast<const char*>(bytes.data()),
                        static_cast<std::streamsize>(bytes.size()));
    file.commit();
    return bytes.size();
}

StrokeSet readStrokeFile(const std::string& path) {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) throw inputError("cannot open '" + path + "'");
    checkReadableFile(path);
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) throw inputError("cannot open '" + path + "'");
    const std::streamoff size = in.tellg();
    if (size < 0) throw inputError("cannot read '" + path + "'");
    in.seekg(0);
    std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
    if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
        throw inputError("cannot read '" + path + "'");
    }
    return decodeStrokeFile(bytes.data(), bytes.size(), "'" + path + "'");
}

}  // namespace vdbhatch
