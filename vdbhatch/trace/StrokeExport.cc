#include <vdbhatch/trace/StrokeExport.h>
#include <vdbhatch/util/LittleEndian.h>

#include <cstdio>
#include <cstring>
#include <ostream>
#include <string>

namespace vdbhatch {

namespace {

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
    out << "ply\nformat binary_little_endian 1.0\n"
        << "comment vdbhatch strokes: grid '" << commentSafe(set.source.gridName) << "', iso "
        << set.source.iso << ", " << set.strokes.size() << " strokes\n"
        << "element vertex " << set.positions.size() << "\n"
        << "property float x\nproperty float y\nproperty float z\n"
        << "property float nx\nproperty float ny\nproperty float nz\nproperty float s\n"
        << "element edge " << edges << "\nproperty int vertex1\nproperty int vertex2\n"
        << "end_header\n";
    for (std::size_t i = 0; i < set.positions.size(); ++i) {
        for (int a = 0; a < 3; ++a) putLittle(out, static_cast<float>(set.positions[i][a]));
        for (int a = 0; a < 3; ++a) putLittle(out, set.normals[i][a]);
        putLittle(out, set.texcoords[i]);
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

}  // namespace vdbhatch
