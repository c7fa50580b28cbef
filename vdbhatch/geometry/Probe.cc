#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Probe.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <istream>
#include <ostream>
#include <string>

namespace vdbhatch {

const char* const kProbeCsvHeader = "x,y,z,value,gx,gy,gz,k1,k2,e1x,e1y,e1z,e2x,e2y,e2z,flags";

std::vector<openvdb::Vec3d> readPoints(std::istream& in, const std::string& what) {
    std::vector<openvdb::Vec3d> points;
    std::string line;
    std::size_t lineNo = 0;
    auto blank = [](char c) {
        return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
    };
    while (std::getline(in, line)) {
        ++lineNo;
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        // std::from_chars: no locale, no copies, the exact double for the shortest text.
        const char* p = line.data();
        const char* const end = p + line.size();
        double v[3];
        int n = 0;
        for (;;) {
            while (p != end && blank(*p)) ++p;
            if (p == end) break;
            const char* token = p;
            while (p != end && !blank(*p)) ++p;
            if (n == 3) {
                throw inputError(what + ":" + std::to_string(lineNo) + ": more than 3 numbers");
            }
            const char* first = token != p && *token == '+' ? token + 1 : token;  // as strtod
            const auto r = std::from_chars(first, p, v[n]);
            if (r.ec != std::errc() || r.ptr != p || first == p || !std::isfinite(v[n])) {
                throw inputError(what + ":" + std::to_string(lineNo) + ": '" +
                                 std::string(token, p) + "' is not a finite number");
            }
            ++n;
        }
        if (n == 0) continue;
        if (n != 3) {
            throw inputError(what + ":" + std::to_string(lineNo) + ": expected 3 numbers 'x y z'");
        }
        points.emplace_back(v[0], v[1], v[2]);
    }
    if (in.bad()) throw inputError(what + ": read error");
    return points;
}

std::vector<ProbeResult> probePoints(const Volume& volume, const KernelSpec& kernel,
                                     const std::vector<openvdb::Vec3d>& points) {
    std::vector<ProbeResult> results;
    probePoints(volume, kernel, points, results);
    return results;
}

void probePoints(const Volume& volume, const KernelSpec& kernel,
                 const std::vector<openvdb::Vec3d>& points, std::vector<ProbeResult>& results) {
    results.resize(points.size());
    const DerivativeSampler prototype(*volume.grid, kernel);
    const CurvatureOptions options = CurvatureOptions::forGrid(*volume.grid);
    tbb::enumerable_thread_specific<DerivativeSampler> samplers(prototype);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          DerivativeSampler& sampler = samplers.local();
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              const Derivatives d = sampler.atWorld(points[i]);
                              ProbeResult& out = results[i];
                              out.position = points[i];
                              out.value = d.value;
                              out.gradient = d.gradient;
                              out.curvature = principalCurvatures(d, volume.polarity, options);
                              if (out.curvature.flags & kNonFinite) {
                                  out.value = 0.0;  // never NaN in any output
                                  out.gradient = openvdb::Vec3d(0.0);
                              }
                          }
                      });
}

void writeProbeCsv(std::ostream& out, const std::vector<ProbeResult>& results) {
    out << kProbeCsvHeader << '\n';
    // Shortest text that reads back as the same double (std::to_chars): the values are the
    // computed ones exactly, and no longer than they need to be.
    std::string line;
    char number[32];
    auto put = [&](double v, char end) {
        const auto r = std::to_chars(number, number + sizeof(number), v);
        line.append(number, r.ptr);
        line += end;
    };
    for (const ProbeResult& r : results) {
        const CurvatureSample& c = r.curvature;
        line.clear();
        for (int a = 0; a < 3; ++a) put(r.position[a], ',');
        put(std::isfinite(r.value) ? r.value : 0.0, ',');
        for (int a = 0; a < 3; ++a) put(r.gradient[a], ',');
        put(c.k1, ',');
        put(c.k2, ',');
        for (int a = 0; a < 3; ++a) put(c.e1[a], ',');
        for (int a = 0; a < 3; ++a) put(c.e2[a], ',');
        line += std::to_string(c.flags);
        line += '\n';
        out << line;
    }
}

}  // namespace vdbhatch
