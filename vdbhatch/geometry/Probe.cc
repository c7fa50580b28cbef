#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/io/Npy.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/util/Path.h>
#include <vdbhatch/util/ReadRest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <istream>
#include <optional>
#include <ostream>
#include <string>

namespace vdbhatch {

const char* const kProbeCsvHeader = "x,y,z,value,gx,gy,gz,k1,k2,e1x,e1y,e1z,e2x,e2y,e2z,flags";

namespace {

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/// Where and why a line of a point text is refused; the line number is counted from the
/// start only when there is an error.
struct PointTextError {
    const char* line = nullptr;
    std::string why;
};

/// Parses the whole lines in [begin, end) into @a points; stops at the first bad line.
std::optional<PointTextError> parseLines(const char* begin, const char* end,
                                         std::vector<openvdb::Vec3d>& points) {
    const char* p = begin;
    while (p != end) {
        const char* const line = p;
        const char* eol = static_cast<const char*>(std::memchr(p, '\n', std::size_t(end - p)));
        if (!eol) eol = end;
        const char* hash = static_cast<const char*>(std::memchr(p, '#', std::size_t(eol - p)));
        const char* const stop = hash ? hash : eol;
        double v[3];
        int n = 0;
        for (;;) {
            while (p != stop && isBlank(*p)) ++p;
            if (p == stop) break;
            const char* token = p;
            while (p != stop && !isBlank(*p)) ++p;
            if (n == 3) return PointTextError{line, "more than 3 numbers"};
            // std::from_chars: no locale, no copies, the exact double for the shortest text.
            const char* first = *token == '+' ? token + 1 : token;  // as strtod
            const auto r = std::from_chars(first, p, v[n]);
            if (r.ec != std::errc() || r.ptr != p || first == p || !std::isfinite(v[n])) {
                return PointTextError{line,
                                      "'" + std::string(token, p) + "' is not a finite number"};
            }
            ++n;
        }
        if (n != 0 && n != 3) return PointTextError{line, "expected 3 numbers 'x y z'"};
        if (n == 3) points.emplace_back(v[0], v[1], v[2]);
        p = eol == end ? end : eol + 1;
    }
    return std::nullopt;
}

}  // namespace

std::vector<openvdb::Vec3d> parsePoints(std::string_view text, const std::string& what) {
    // Chunks of whole lines, parsed in parallel and joined in order; the first error in the
    // text is the first failing chunk's, as in one pass.
    constexpr std::size_t kChunk = std::size_t(1) << 20;
    std::vector<const char*> cuts{text.data()};
    const char* const end = text.data() + text.size();
    while (std::size_t(end - cuts.back()) > kChunk) {
        const char* at = cuts.back() + kChunk;
        const void* eol = std::memchr(at, '\n', std::size_t(end - at));
        if (!eol) break;
        cuts.push_back(static_cast<const char*>(eol) + 1);
    }
    cuts.push_back(end);
    const std::size_t chunks = cuts.size() - 1;
    std::vector<std::vector<openvdb::Vec3d>> parts(chunks);
    std::vector<std::optional<PointTextError>> errors(chunks);
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
        parts[c].reserve(std::size_t(cuts[c + 1] - cuts[c]) / 24);
        errors[c] = parseLines(cuts[c], cuts[c + 1], parts[c]);
    });
    for (const auto& e : errors) {
        if (!e) continue;
        const auto line = 1 + std::count(text.data(), e->line, '\n');
        throw inputError(what + ":" + std::to_string(line) + ": " + e->why);
    }
    std::size_t total = 0;
    for (const auto& part : parts) total += part.size();
    std::vector<openvdb::Vec3d> points;
    points.reserve(total);
    for (const auto& part : parts) points.insert(points.end(), part.begin(), part.end());
    return points;
}

std::vector<openvdb::Vec3d> readPoints(std::istream& in, const std::string& what) {
    const ByteArray text = readRest(in);
    if (in.bad()) throw inputError(what + ": read error");
    return parsePoints(text.text(), what);
}

namespace {

std::string sizesText(const std::vector<std::size_t>& sizes) {
    std::string text;
    for (std::size_t n : sizes) text += (text.empty() ? "" : " x ") + std::to_string(n);
    return text;
}

/// Points from rows of three coordinates, each finite.
std::vector<openvdb::Vec3d> pointRows(const std::vector<double>& values, const std::string& path) {
    std::vector<openvdb::Vec3d> points(values.size() / 3);
    for (std::size_t i = 0; i < points.size(); ++i) {
        for (int a = 0; a < 3; ++a) {
            const double v = values[3 * i + std::size_t(a)];
            if (!std::isfinite(v)) {
                throw inputError(path + ": point " + std::to_string(i) +
                                 " has a coordinate that is not finite");
            }
            points[i][a] = v;
        }
    }
    return points;
}

}  // namespace

std::vector<openvdb::Vec3d> readPointFile(const std::string& path) {
    if (hasExtension(path, ".nrrd") || hasExtension(path, ".nhdr")) {
        const NrrdArray array = readNrrdArray(path);
        if (array.sizes.size() > 2 || array.sizes[0] != 3) {
            throw inputError(path +
                             ": NRRD points must be 3 x N (sizes: 3 N), as teem-gprobe's "
                             "-pi takes; this one has sizes " +
                             sizesText(array.sizes));
        }
        return pointRows(array.values, path);
    }
    if (hasExtension(path, ".npy")) {
        const NpyArray array = readNpy(path);
        const bool rows = array.shape.size() == 2 && array.shape[1] == 3;
        const bool one = array.shape.size() == 1 && array.shape[0] == 3;
        if (!rows && !one) {
            throw inputError(path + ": .npy points must have shape (N, 3); this one has shape " +
                             sizesText(array.shape));
        }
        return pointRows(array.values, path);
    }
    checkReadableFile(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw openFailure(path);
    return readPoints(in, path);
}

std::vector<ProbeResult> probePoints(const Volume& volume, const KernelSpec& kernel,
                                     const std::vector<openvdb::Vec3d>& points) {
    std::vector<ProbeResult> results;
    probePoints(volume, kernel, points, results);
    return results;
}

namespace {

/// Calls @a f(i, result) for every point in parallel, each thread with its own
/// sampler: probePoints and probeTable share it, so the two hold the same numbers.
template <typename F>
void forEachProbe(const Volume& volume, const KernelSpec& kernel,
                  const std::vector<openvdb::Vec3d>& points, F&& f) {
    const DerivativeSampler prototype(*volume.grid, kernel);
    const CurvatureOptions options = CurvatureOptions::forVolume(volume);
    tbb::enumerable_thread_specific<DerivativeSampler> samplers(prototype);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          DerivativeSampler& sampler = samplers.local();
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              const Derivatives d = sampler.atWorld(points[i]);
                              ProbeResult out;
                              out.position = points[i];
                              out.value = d.value;
                              out.gradient = d.gradient;
                              out.curvature = principalCurvatures(d, volume.polarity, options);
                              if (out.curvature.flags & kNonFinite) {
                                  out.value = 0.0;  // never NaN in any output
                                  out.gradient = openvdb::Vec3d(0.0);
                              }
                              f(i, out);
                          }
                      });
}

/// One result's kProbeColumns values, in the CSV's order, never NaN.
void writeRow(const ProbeResult& r, double* row) {
    const CurvatureSample& c = r.curvature;
    for (int a = 0; a < 3; ++a) *row++ = r.position[a];
    *row++ = std::isfinite(r.value) ? r.value : 0.0;
    for (int a = 0; a < 3; ++a) *row++ = r.gradient[a];
    *row++ = c.k1;
    *row++ = c.k2;
    for (int a = 0; a < 3; ++a) *row++ = c.e1[a];
    for (int a = 0; a < 3; ++a) *row++ = c.e2[a];
    *row = double(c.flags);
}

ProbeTable emptyTable(std::size_t rows) {
    ProbeTable table;
    table.rows = rows;
    // Not zeroed: every value is written once, by the thread that computes its row.
    table.values = largeArray<double>(rows * kProbeColumns);
    return table;
}

}  // namespace

void probePoints(const Volume& volume, const KernelSpec& kernel,
                 const std::vector<openvdb::Vec3d>& points, std::vector<ProbeResult>& results) {
    results.resize(points.size());
    forEachProbe(volume, kernel, points,
                 [&](std::size_t i, const ProbeResult& r) { results[i] = r; });
}

ProbeTable probeTable(const Volume& volume, const KernelSpec& kernel,
                      const std::vector<openvdb::Vec3d>& points) {
    ProbeTable table = emptyTable(points.size());
    forEachProbe(volume, kernel, points, [&](std::size_t i, const ProbeResult& r) {
        writeRow(r, table.values.get() + i * kProbeColumns);
    });
    return table;
}

ProbeTable probeTable(const std::vector<ProbeResult>& results) {
    ProbeTable table = emptyTable(results.size());
    tbb::parallel_for(std::size_t(0), results.size(), [&](std::size_t i) {
        writeRow(results[i], table.values.get() + i * kProbeColumns);
    });
    return table;
}

void writeProbeCsv(std::ostream& out, const ProbeTable& table) {
    out << kProbeCsvHeader << '\n';
    // Shortest text that reads back as the same double (std::to_chars): the values are the
    // computed ones exactly, and no longer than they need to be. Formatting is most of a
    // probe's time, so blocks of rows are formatted in parallel, a batch at a time, and the
    // next batch is formatted while this one is written: two sets of two blocks a thread,
    // whose buffers every batch reuses (fresh pages for the whole text cost more than the
    // formatting on a VM).
    constexpr std::size_t kRowsPerBlock = 2048;
    constexpr std::size_t kMaxNumber = 24;  // "-1.2345678901234567e-308"
    const std::size_t blocksPerBatch =
        2 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
    const std::size_t rowsPerBatch = kRowsPerBlock * blocksPerBatch;
    auto format = [&](std::size_t batch, std::vector<std::string>& blocks) {
        const std::size_t batchEnd = std::min(table.rows, batch + rowsPerBatch);
        const std::size_t count = (batchEnd - batch + kRowsPerBlock - 1) / kRowsPerBlock;
        blocks.resize(count);
        tbb::parallel_for(std::size_t(0), count, [&](std::size_t b) {
            const std::size_t first = batch + b * kRowsPerBlock;
            const std::size_t last = std::min(batchEnd, first + kRowsPerBlock);
            std::string& text = blocks[b];
            text.resize((last - first) * kProbeColumns * (kMaxNumber + 1));
            char* p = text.data();
            for (std::size_t i = first; i != last; ++i) {
                const double* row = table.row(i);
                for (std::size_t c = 0; c < kProbeColumns; ++c) {
                    p = std::to_chars(p, p + kMaxNumber, row[c]).ptr;
                    *p++ = c + 1 == kProbeColumns ? '\n' : ',';
                }
            }
            text.resize(std::size_t(p - text.data()));
        });
    };
    std::vector<std::string> current, next;
    if (table.rows > 0) format(0, current);
    for (std::size_t batch = 0; batch < table.rows; batch += rowsPerBatch) {
        tbb::task_group formatting;
        const std::size_t following = batch + rowsPerBatch;
        if (following < table.rows) formatting.run([&] { format(following, next); });
        for (const std::string& block : current) out << block;
        formatting.wait();
        current.swap(next);
    }
}

ProbeFormat probeFormatFor(const std::string& path) {
    if (hasExtension(path, ".nrrd")) return ProbeFormat::Nrrd;
    if (hasExtension(path, ".npy")) return ProbeFormat::Npy;
    return ProbeFormat::Csv;
}

void writeProbe(std::ostream& out, const ProbeTable& table, ProbeFormat format) {
    switch (format) {
        case ProbeFormat::Csv:
            writeProbeCsv(out, table);
            break;
        case ProbeFormat::Nrrd:
            writeNrrdTable(out, kProbeColumns, table.rows, table.values.get(), kProbeCsvHeader);
            break;
        case ProbeFormat::Npy:
            writeNpyTable(out, kProbeColumns, table.rows, table.values.get());
            break;
    }
}

}  // namespace vdbhatch
