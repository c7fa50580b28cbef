/// @file Probe.h
/// @brief Curvature at a list of world-space points: what `vdb_hatch probe` computes.
#pragma once

#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/util/LargeArray.h>

#include <iosfwd>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace vdbhatch {

struct ProbeResult {
    openvdb::Vec3d position{0.0};
    double value = 0.0;
    openvdb::Vec3d gradient{0.0};
    CurvatureSample curvature;
};

/// Reads whitespace-separated "x y z" points, one per line; '#' starts a comment, blank lines
/// are skipped. Throws Error(Input) naming @a what and the line for anything else.
std::vector<openvdb::Vec3d> readPoints(std::istream& in, const std::string& what);
/// The same from text in memory; large texts are parsed in parallel, with the same result and
/// the same first error as in one pass.
std::vector<openvdb::Vec3d> parsePoints(std::string_view text, const std::string& what);

/// Reads a point file by its name: a NRRD (.nrrd, .nhdr) of 3 x N values, as teem-gprobe's
/// -pi takes; a NumPy .npy of shape (N, 3); anything else as text (readPoints). Every
/// coordinate must be finite.
std::vector<openvdb::Vec3d> readPointFile(const std::string& path);

/// Evaluates every point in parallel (TBB); results are in input order and do not depend on
/// the thread count.
std::vector<ProbeResult> probePoints(const Volume& volume, const KernelSpec& kernel,
                                     const std::vector<openvdb::Vec3d>& points);
/// The same into @a results (resized to match), so repeated probes reuse its memory.
void probePoints(const Volume& volume, const KernelSpec& kernel,
                 const std::vector<openvdb::Vec3d>& points, std::vector<ProbeResult>& results);

/// The CSV columns of `vdb_hatch probe`, in order; the NRRD and .npy tables hold the same.
extern const char* const kProbeCsvHeader;
constexpr std::size_t kProbeColumns = 16;

/// What `vdb_hatch probe` writes: one row of kProbeColumns doubles per point, the CSV's
/// columns, never NaN (undefined values are 0; flags as a double).
struct ProbeTable {
    std::size_t rows = 0;
    LargeArray<double> values;  ///< rows * kProbeColumns, row-major

    const double* row(std::size_t i) const { return values.get() + i * kProbeColumns; }
};

/// Probes @a points straight into a table, in parallel, with no ProbeResult in between: the
/// table is the only per-point memory, first touched by the threads that fill it.
ProbeTable probeTable(const Volume& volume, const KernelSpec& kernel,
                      const std::vector<openvdb::Vec3d>& points);
/// The table of results already computed.
ProbeTable probeTable(const std::vector<ProbeResult>& results);

/// Writes one header row and one row per point, every number as the shortest text that
/// reads back as the same double (formatted in parallel).
void writeProbeCsv(std::ostream& out, const ProbeTable& table);

/// How `probe -o FILE` writes: by the name, .nrrd (writeNrrdTable), .npy, else CSV.
enum class ProbeFormat { Csv, Nrrd, Npy };
ProbeFormat probeFormatFor(const std::string& path);
void writeProbe(std::ostream& out, const ProbeTable& table, ProbeFormat format);

}  // namespace vdbhatch
