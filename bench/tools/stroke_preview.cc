// stroke_preview: a development look at strokes before the viewer exists. Ray-casts the
// iso-surface of the volume on the CPU (first hit, trilinear values) for a depth and normal
// per pixel, shades it white or grey, and draws the visible parts of every stroke over it
// (hatches black, cross-hatches dark blue). Camera: orbit around the volume's centre, world z
// up, azimuth around z (0: eye on the -y side), elevation towards +z, perspective 30 degrees.
//
// usage: stroke_preview VOLUME STROKES OUT.png [--size N] [--azimuth DEG] [--elevation DEG]
//        [--zoom F] [--grey]
#include <openvdb/tools/Interpolation.h>
#include <tbb/parallel_for.h>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <vdbhatch/StrokeFile.h>
#include <vdbhatch/Volume.h>

using namespace vdbhatch;
using openvdb::Vec3d;

int main(int argc, char** argv) {
    if (argc < 4) {
        std::cerr << "usage: stroke_preview VOLUME STROKES OUT.png [--size N] [--azimuth DEG] "
                     "[--elevation DEG] [--zoom F] [--grey]\n";
        return 2;
    }
    int size = 800;
    double azimuth = 30, elevation = 25, zoom = 1.0;
    bool grey = false;
    for (int i = 4; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--size") size = std::atoi(argv[++i]);
        else if (a == "--azimuth") azimuth = std::atof(argv[++i]);
        else if (a == "--elevation") elevation = std::atof(argv[++i]);
        else if (a == "--zoom") zoom = std::atof(argv[++i]);
        else if (a == "--grey") grey = true;
    }
    openvdb::initialize();
    const Volume volume = loadVolume(argv[1], LoadOptions());
    const StrokeSet strokes = readStrokeFile(argv[2]);
    const double iso = strokes.source.iso;
    const double outside = volume.polarity == Polarity::LevelSet ? 1.0 : -1.0;
    const openvdb::FloatGrid& grid = *volume.grid;
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    const Vec3d lo = grid.indexToWorld(box.min().asVec3d()), hi = grid.indexToWorld(box.max().asVec3d());
    const Vec3d centre = 0.5 * (lo + hi);
    const double radius = 0.5 * (hi - lo).length();
    const double fov = 30.0 * M_PI / 180.0;
    const double dist = radius / std::sin(0.5 * fov) / zoom;
    const double az = azimuth * M_PI / 180.0, el = elevation * M_PI / 180.0;
    const Vec3d toEye(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
    const Vec3d eye = centre + dist * toEye;
    const Vec3d forward = -toEye;
    Vec3d right = forward.cross(Vec3d(0, 0, 1));
    if (right.length() < 1e-6) right = Vec3d(1, 0, 0);
    right.normalize();
    const Vec3d up = right.cross(forward);
    const double tanHalf = std::tan(0.5 * fov);
    const double voxel = grid.voxelSize()[0];

    // Depth and shade by ray casting: march at half a voxel, refine the crossing by bisection.
    std::vector<float> depth(size * size, std::numeric_limits<float>::infinity());
    std::vector<unsigned char> rgb(size * size * 3, 255);
    const Vec3d L = Vec3d(0.4, 0.6, 0.7).unit();
    tbb::parallel_for(0, size, [&](int y) {
        auto acc = grid.getConstAccessor();
        openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler>
            sampler(acc, grid.transform());
        auto inside = [&](const Vec3d& p) { return outside * (sampler.wsSample(p) - iso) < 0.0; };
        for (int x = 0; x < size; ++x) {
            const double u = (2.0 * (x + 0.5) / size - 1.0) * tanHalf;
            const double v = (1.0 - 2.0 * (y + 0.5) / size) * tanHalf;
            const Vec3d dir = (forward + u * right + v * up).unit();
            const double t0 = std::max(0.0, dist - radius), t1 = dist + radius;
            const double dt = 0.5 * voxel;
            double prev = t0;
            for (double t = t0; t <= t1; t += dt) {
                if (!inside(eye + t * dir)) {
                    prev = t;
                    continue;
                }
                double a = prev, b = t;
                for (int k = 0; k < 20; ++k) {
                    const double m = 0.5 * (a + b);
                    (inside(eye + m * dir) ? b : a) = m;
                }
                const Vec3d p = eye + a * dir;
                depth[y * size + x] = static_cast<float>(a);
                const double e = 0.5 * voxel;
                Vec3d g((sampler.wsSample(p + Vec3d(e, 0, 0)) - sampler.wsSample(p - Vec3d(e, 0, 0))),
                        (sampler.wsSample(p + Vec3d(0, e, 0)) - sampler.wsSample(p - Vec3d(0, e, 0))),
                        (sampler.wsSample(p + Vec3d(0, 0, e)) - sampler.wsSample(p - Vec3d(0, 0, e))));
                Vec3d n = outside * g;
                if (n.length() > 0) n.normalize();
                const double shade = grey ? 0.55 + 0.45 * std::max(0.0, n.dot(L)) : 1.0;
                const unsigned char c = static_cast<unsigned char>(255 * shade);
                rgb[(y * size + x) * 3 + 0] = rgb[(y * size + x) * 3 + 1] = rgb[(y * size + x) * 3 + 2] = c;
                break;
            }
        }
    });
    // Strokes: project, depth-test each pixel against the surface with a small bias.
    auto project = [&](const Vec3d& p, double& px, double& py, double& pz) {
        const Vec3d d = p - eye;
        pz = d.dot(forward);
        px = (d.dot(right) / (pz * tanHalf) + 1.0) * 0.5 * size;
        py = (1.0 - d.dot(up) / (pz * tanHalf)) * 0.5 * size;
    };
    std::size_t drawn = 0;
    for (const Stroke& s : strokes.strokes) {
        const unsigned char col[3] = {0, 0, static_cast<unsigned char>(s.kind == StrokeKind::Cross ? 110 : 0)};
        for (std::uint32_t i = 0; i + 1 < s.count; ++i) {
            const Vec3d a = strokes.positions[s.first + i], b = strokes.positions[s.first + i + 1];
            double ax, ay, az2, bx, by, bz;
            project(a, ax, ay, az2);
            project(b, bx, by, bz);
            const int steps = static_cast<int>(std::max(std::abs(bx - ax), std::abs(by - ay))) + 1;
            for (int k = 0; k <= steps; ++k) {
                const double t = double(k) / steps;
                const int x = static_cast<int>(ax + (bx - ax) * t), y = static_cast<int>(ay + (by - ay) * t);
                if (x < 0 || y < 0 || x >= size || y >= size) continue;
                const Vec3d p = a + t * (b - a);
                const double along = (p - eye).length();
                if (along > depth[y * size + x] + 1.0 * voxel) continue;
                std::memcpy(&rgb[(y * size + x) * 3], col, 3);
                ++drawn;
            }
        }
    }
    if (!stbi_write_png(argv[3], size, size, 3, rgb.data(), size * 3)) {
        std::cerr << "cannot write " << argv[3] << "\n";
        return 4;
    }
    std::cerr << strokes.strokes.size() << " strokes, " << drawn << " stroke pixels drawn -> " << argv[3] << "\n";
    return 0;
}
