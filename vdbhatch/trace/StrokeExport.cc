#include <vdbhatch/trace/StrokeExport.h>
#include <vdbhatch/util/LittleEndian.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ostream>
#include <string>
#include <vector>

namespace vdbhatch {

namespace {

/// The line kind of every point: its stroke's.
std::vector<LineKind> kindOfPoints(const StrokeSet& set) {
    std::vector<LineKind> kinds(set.positions.size(), LineKind::Hatch);
    for (const Stroke& s : set.strokes) std::fill_n(kinds.begin() + s.first, s.count, s.kind);
    return kinds;
}

template <class T>
void putLittle(std::ostream& out, T v) {
    unsigned char b[sizeof(T)];
    toLittleEndian(v, b);
    out.write(reinterpret_cast<const char*>(b), sizeof(T));
}

/// @a s with control characters replaced, for a comment line that must stay one line.
std::string commentSafe(const std::string& s) {
    std::string r = s;
    for (char& c : r) {
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
    }
    return r;
}

/// Base64 of @a bytes (RFC 4648, padded), as VTK's inline binary arrays hold them.
std::string base64(const std::string& bytes) {
    static const char kDigits[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
        std::uint32_t v = 0;
        for (std::size_t k = 0; k < 3; ++k)
            v = (v << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
        for (std::size_t k = 0; k < 4; ++k) out += k <= n ? kDigits[(v >> (18 - 6 * k)) & 63] : '=';
    }
    return out;
}

/// One VTK DataArray in inline binary: base64 of a UInt64 byte count and the little-endian
/// values.
class VtpArray {
public:
    template <class T>
    void add(T v) {
        unsigned char b[sizeof(T)];
        toLittleEndian(v, b);
        mBytes.append(reinterpret_cast<const char*>(b), sizeof(T));
    }
    void write(std::ostream& out, const char* type, const char* name, int components) const {
        std::string block;
        unsigned char size[8];
        toLittleEndian(static_cast<std::uint64_t>(mBytes.size()), size);
        block.append(reinterpret_cast<const char*>(size), 8);
        block += mBytes;
        out << "        <DataArray type=\"" << type << "\" Name=\"" << name
            << "\" NumberOfComponents=\"" << components << "\" format=\"binary\">\n          "
            << base64(block) << "\n        </DataArray>\n";
    }

private:
    std::string mBytes;
};

std::size_t segmentCount(const Stroke& s) {
    return s.count - 1 + (s.closed && s.count > 2 ? 1 : 0);
}

}  // namespace

void writeObj(std::ostream& out, const StrokeSet& set) {
    out << "# vdbhatch strokes: " << set.strokes.size() << " strokes (" << set.crossCount()
        << " cross-hatches), " << set.positions.size() << " points; grid '"
        << commentSafe(set.source.gridName) << "', iso " << set.source.iso << "\n";
    char buf[128];
    for (const openvdb::Vec3d& p : set.positions) {
        std::snprintf(buf, sizeof(buf), "v %.9g %.9g %.9g\n", p[0], p[1], p[2]);
        out << buf;
    }
    LineKind group = LineKind::Hatch;
    out << "g " << lineKindName(group) << "\n";
    for (const Stroke& s : set.strokes) {
        if (s.count < 2) continue;  // a line needs two vertices
        if (s.kind != group) {
            group = s.kind;
            out << "g " << lineKindName(group) << "\n";
        }
        out << 'l';
        for (std::uint32_t i = 0; i < s.count; ++i) out << ' ' << (s.first + i + 1);
        if (s.closed && s.count > 2) out << ' ' << (s.first + 1);
        out << '\n';
    }
}

void writePly(std::ostream& out, const StrokeSet& set) {
    std::size_t edges = 0;
    for (const Stroke& s : set.strokes) edges += segmentCount(s);
    const std::vector<LineKind> kindOf = kindOfPoints(set);
    out << "ply\nformat binary_little_endian 1.0\n"
        << "comment vdbhatch strokes: grid '" << commentSafe(set.source.gridName) << "', iso "
        << set.source.iso << ", " << set.strokes.size() << " strokes\n"
        << "element vertex " << set.positions.size() << "\n"
        << "property float x\nproperty float y\nproperty float z\n"
        << "property float nx\nproperty float ny\nproperty float nz\nproperty float s\n"
        << "property uchar kind\n"
        << "element edge " << edges << "\nproperty int vertex1\nproperty int vertex2\n"
        << "end_header\n";
    for (std::size_t i = 0; i < set.positions.size(); ++i) {
        for (int a = 0; a < 3; ++a) putLittle(out, static_cast<float>(set.positions[i][a]));
        for (int a = 0; a < 3; ++a) putLittle(out, set.normals[i][a]);
        putLittle(out, set.texcoords[i]);
        putLittle(out, static_cast<std::uint8_t>(kindOf[i]));
    }
    for (const Stroke& s : set.strokes) {
        for (std::uint32_t i = 0; i + 1 < s.count; ++i) {
            putLittle(out, static_cast<std::int32_t>(s.first + i));
            putLittle(out, static_cast<std::int32_t>(s.first + i + 1));
        }
        if (s.closed && s.count > 2) {
            putLittle(out, static_cast<std::int32_t>(s.first + s.count - 1));
            putLittle(out, static_cast<std::int32_t>(s.first));
        }
    }
}

void writeVtp(std::ostream& out, const StrokeSet& set) {
    const std::vector<LineKind> kindOf = kindOfPoints(set);
    VtpArray connectivity, offsets;
    std::int64_t end = 0, lines = 0;
    for (const Stroke& s : set.strokes) {
        if (s.count < 2) continue;  // as in the OBJ: a line needs two points
        for (std::uint32_t i = 0; i < s.count; ++i)
            connectivity.add(static_cast<std::int64_t>(s.first + i));
        end += s.count;
        if (s.closed && s.count > 2) {
            connectivity.add(static_cast<std::int64_t>(s.first));
            ++end;
        }
        offsets.add(end);
        ++lines;
    }
    VtpArray points, normals, texcoords, kinds;
    for (std::size_t i = 0; i < set.positions.size(); ++i) {
        for (int a = 0; a < 3; ++a) points.add(set.positions[i][a]);
        for (int a = 0; a < 3; ++a) normals.add(set.normals[i][a]);
        texcoords.add(set.texcoords[i]);
        kinds.add(static_cast<std::int32_t>(kindOf[i]));
    }
    out << "<?xml version=\"1.0\"?>\n"
        // No grid name here: a name may hold "--", which ends an XML comment.
        << "<!-- vdbhatch strokes: iso " << set.source.iso << ", " << set.strokes.size()
        << " strokes -->\n"
        << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
           "header_type=\"UInt64\">\n  <PolyData>\n"
        << "    <Piece NumberOfPoints=\"" << set.positions.size()
        << "\" NumberOfVerts=\"0\" NumberOfLines=\"" << lines
        << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        << "      <PointData Normals=\"Normals\" TCoords=\"texcoord\">\n";
    normals.write(out, "Float32", "Normals", 3);
    texcoords.write(out, "Float32", "texcoord", 1);
    kinds.write(out, "Int32", "kind", 1);
    out << "      </PointData>\n      <Points>\n";
    points.write(out, "Float64", "Points", 3);
    out << "      </Points>\n      <Lines>\n";
    connectivity.write(out, "Int64", "connectivity", 1);
    offsets.write(out, "Int64", "offsets", 1);
    out << "      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
}

}  // namespace vdbhatch
