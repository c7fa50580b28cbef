/// @file Probe.h
/// @brief Curvature at a list of world-space points: what `vdb_hatch probe` computes.
#pragma once

#include <vdbhatch/geometry/Curvature.h>

#include <iosfwd>
#include <string>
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

/// Evaluates every point in parallel (TBB); results are in input order and do not depend on
/// the thread count.
std::vector<ProbeResult> probePoints(const Volume& volume, const KernelSpec& kernel,
                                     const std::vector<openvdb::Vec3d>& points);
/// The same into @a results (resized to match), so repeated probes reuse its memory.
void probePoints(const Volume& volume, const KernelSpec& kernel,
                 const std::vector<openvdb::Vec3d>& points, std::vector<ProbeResult>& results);

/// The CSV columns of `vdb_hatch probe`, in order.
extern const char* const kProbeCsvHeader;

/// Writes one header row and one row per result, every number as the shortest text that
/// reads back as the same double.
void writeProbeCsv(std::ostream& out, const std::vector<ProbeResult>& results);

}  // namespace vdbhatch
