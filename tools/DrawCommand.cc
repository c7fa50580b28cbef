// `vdb_hatch draw`: a stroke file as a vector line drawing (SVG, PDF) or PNG, from the
// viewer's camera, with hidden lines removed against the volume's iso-surface.
#include <tbb/global_control.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/DrawingWriter.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/trace/Tone.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Stopwatch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "CameraOptions.h"
#include "Commands.h"
#include "Mpi.h"
#include "Progress.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

struct DrawCommandOptions {
    std::string strokes, output, report, size = "600x600", kinds, linesObj;
    VolumeOptions volume;
    KernelOption kernel;
    MemoryOption memory;
    CameraOptions camera;
    std::vector<double> light;
    bool noSilhouettes = false, suggestive = false, noCross = false, noLines = false;
    bool quiet = false;
    int threads = 0;
    DrawOptions draw;
};

void writeReport(std::ostream& out, const DrawCommandOptions& o, const CameraRequest& c,
                 const Drawing& d, std::size_t bytes, double loadSeconds, double writeSeconds,
                 double totalSeconds) {
    const DrawStats& s = d.stats;
    Json j;
    j["strokes"] = o.strokes;
    j["volume"] = o.volume.path;
    j["output"] = o.output;
    j["size"] = {d.width, d.height};
    j["camera"] = {
        {"azimuth", c.azimuth},   {"elevation", c.elevation},  {"roll", c.roll},
        {"zoom", c.zoom},         {"pan", {c.pan.x, c.pan.y}}, {"up", {c.up.x, c.up.y, c.up.z}},
        {"frame", o.camera.frame}};
    j["tolerance"] = o.draw.tolerance;
    j["strokes_in"] = s.strokesIn;
    j["contours_in"] = s.contoursIn;
    j["suggestive_in"] = s.suggestiveIn;
    j["contour_mesh_faces"] = s.contourMeshFaces;
    j["contour_segments"] = s.contourSegments;
    j["leaves"] = s.leaves;
    j["surface_leaves"] = s.surfaceLeaves;
    j["trimmed_leaves"] = s.trimmedLeaves;
    for (const LineKindInfo& kind : lineKinds()) {
        j[std::string(kind.name) + "_paths"] = d.paths(kind.kind).size();
    }
    j["paths"] = d.pathCount();
    j["points"] = d.pointCount();
    j["points_before_simplify"] = s.pointsBeforeSimplify;
    j["visibility_tests"] = s.pointsTested;
    j["bytes"] = bytes;
    j["memory_limit"] = o.draw.memoryLimit;
    j["peak_bytes"] = peakResidentBytes();
    j["ranks"] = worldSize();
    j["seconds"] = {{"load", loadSeconds},
                    {"surface", s.surfaceSeconds},
                    {"strokes", s.strokeSeconds},
                    {"contours", s.contourSeconds},
                    {"silhouettes", s.silhouetteSeconds},
                    {"suggestive", s.suggestiveSeconds},
                    {"write", writeSeconds},
                    {"total", totalSeconds}};
    out << j.dump(2) << "\n";
}

}  // namespace

Runner addDrawCommand(CLI::App& cmd) {
    auto o = std::make_shared<DrawCommandOptions>();
    cmd.add_option("STROKES", o->strokes, "stroke file written by `vdb_hatch hatch`")->required();
    cmd.add_option("--volume", o->volume.path,
                   "the volume the strokes were traced on (.vdb, .nrrd/.nhdr): hides what its "
                   "iso-surface covers and gives the silhouettes")
        ->required();
    cmd.add_option("--grid", o->volume.grid, ".vdb: grid name (default: first scalar grid)");
    o->volume.addCropTo(cmd);
    cmd.add_option("-o,--output", o->output, "drawing to write: .svg, .pdf or .png")->required();
    cmd.add_option("--size", o->size, "page WxH in px (pt in PDF), as the viewer's --size")
        ->capture_default_str();
    o->camera.addTo(cmd);
    cmd.add_option("--light", o->light,
                   "direction towards the light, world space, for the line weights (default "
                   "-0.3 -0.8 0.5, as hatch and the viewer)")
        ->expected(3);
    cmd.add_flag("--no-silhouettes", o->noSilhouettes, "no silhouette and contour curves");
    cmd.add_flag("--suggestive", o->suggestive,
                 "also draw suggestive contours: where the surface would turn into a contour "
                 "from a nearby view (DeCarlo et al. 2003; docs/FEATURES.md); on noisy scans "
                 "smooth with --kernel gauss:2 or more");
    cmd.add_option("--suggestive-width", o->draw.suggestiveWidth, "suggestive contour width, px")
        ->capture_default_str();
    cmd.add_flag("--no-cross", o->noCross, "leave the cross-hatches out");
    cmd.add_option("--kinds", o->kinds,
                   "draw only these kinds, comma-separated: hatch, cross, silhouette, ridge, "
                   "valley, suggestive (default: all but suggestive; the --no-... flags take "
                   "theirs out)");
    cmd.add_flag("--no-lines", o->noLines,
                 "leave the ridge and valley lines out (those `hatch --lines` stored)");
    cmd.add_option("--line-width", o->draw.featureWidth, "ridge and valley line width, px")
        ->capture_default_str();
    cmd.add_flag("--grey", o->draw.grey, "also tone lines by grey: lighter where lit");
    cmd.add_option("--width", o->draw.lineWidth, "hatch line width in full shadow, px")
        ->capture_default_str();
    cmd.add_option("--light-width", o->draw.lightWidth,
                   "hatch line width in full light, as a fraction of --width")
        ->capture_default_str();
    cmd.add_option("--silhouette-width", o->draw.silhouetteWidth, "silhouette line width, px")
        ->capture_default_str();
    cmd.add_option("--tolerance", o->draw.tolerance,
                   "simplification: the farthest a dropped point may lie from the drawn line, px")
        ->capture_default_str();
    cmd.add_option("--min-contour", o->draw.minContour,
                   "contour curves shorter than this on the page are dropped (noise), px")
        ->capture_default_str();
    o->kernel.addTo(cmd, "the one the strokes were traced with, from the stroke file");
    o->memory.addTo(cmd,
                    "the strokes and volume past it, or the reconstructed surface or the "
                    "contours' mesh that would take the run past it, are refused (exit 3) with "
                    "no drawing written; a drawing made under a limit is the one made without");
    cmd.add_option("--report", o->report, "also write the figures as JSON to this file");
    cmd.add_option("--lines-obj", o->linesObj,
                   "also write every drawn line, its visible parts only, in world space as OBJ: "
                   "`# eye X Y Z` first, then a group per kind (g hatch, g cross, g silhouette, "
                   "g suggestive, g ridge, g valley)");
    cmd.add_option("--threads", o->threads, "worker threads (default 0: all cores)")
        ->capture_default_str();
    cmd.add_flag("--quiet", o->quiet, "no progress display and no summary");
    return [o] {
        int w = 0, h = 0;
        parseImageSize(o->size, w, h);
        const CameraRequest aim = o->camera.request();
        DrawOptions& d = o->draw;
        d.width = w;
        d.height = h;
        d.memoryLimit = o->memory.bytes();  // a bad size fails before any work
        if (!o->light.empty()) d.light = lightOption(o->light);
        auto positive = [](double v, const char* name) {
            if (!(v > 0.0) || !std::isfinite(v))
                throw usageError(std::string(name) + " must be positive");
        };
        positive(d.lineWidth, "--width");
        positive(d.silhouetteWidth, "--silhouette-width");
        positive(d.featureWidth, "--line-width");
        positive(d.suggestiveWidth, "--suggestive-width");
        positive(d.tolerance, "--tolerance");
        if (!(d.lightWidth > 0.0 && d.lightWidth <= 1.0))
            throw usageError("--light-width must be in (0, 1]");
        if (!(d.minContour >= 0.0) || !std::isfinite(d.minContour)) {
            throw usageError("--min-contour must be >= 0");
        }
        if (o->threads < 0) throw usageError("--threads must be >= 0");
        if (!o->kinds.empty()) d.kinds = lineKindSet(o->kinds, "--kinds");
        if (o->noSilhouettes) d.kinds[lineKindIndex(LineKind::Silhouette)] = false;
        if (o->suggestive) d.kinds[lineKindIndex(LineKind::Suggestive)] = true;
        if (o->noCross) d.kinds[lineKindIndex(LineKind::Cross)] = false;
        if (o->noLines) {
            d.kinds[lineKindIndex(LineKind::Ridge)] = false;
            d.kinds[lineKindIndex(LineKind::Valley)] = false;
        }
        const DrawingFormat format = drawingFormatFor(o->output);
        const std::optional<KernelSpec> chosen = o->kernel.parse();
        checkOutputPath(o->output, o->strokes);
        checkOutputPath(o->output, o->volume.path);
        if (!o->report.empty()) {
            checkOutputPath(o->report, o->strokes);
            checkDistinctOutputs(o->report, o->output, "--report and -o");
        }
        if (!o->linesObj.empty()) {
            checkOutputPath(o->linesObj, o->strokes);
            checkOutputPath(o->linesObj, o->volume.path);
            checkDistinctOutputs(o->linesObj, o->output, "--lines-obj and -o");
            if (!o->report.empty())
                checkDistinctOutputs(o->linesObj, o->report, "--lines-obj and --report");
        }

        std::unique_ptr<tbb::global_control> threads;
        if (o->threads > 0) {
            threads = std::make_unique<tbb::global_control>(
                tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(o->threads));
        }
        const auto start = std::chrono::steady_clock::now();
        // Under mpirun every rank draws its share and the first writes the outputs.
        Ranks* const ranks = worldRanks();
        const bool writes = firstRank(ranks);
        ProgressLine line(o->quiet || !writes);
        line.update("loading", 0.0);
        const StrokeSet set = readStrokeFile(o->strokes);
        Volume volume = o->volume.load(d.memoryLimit);
        MemoryOption::checkHeld(d.memoryLimit, "the strokes and the volume");
        checkTracedOn(set, *volume.grid, o->strokes, o->volume.path);
        d.kernel = chosen;
        const double loadSeconds = secondsSince(start);
        const Camera camera = aimCamera(*volume.grid, set.source.iso, aim);
        d.volumeName = std::filesystem::path(o->volume.path).filename().string();
        d.ranks = ranks;
        // Given up to the drawing, which lets go of what its surface cannot reach.
        const Drawing drawing =
            drawStrokes(set, std::move(volume), camera, d,
                        [&](const char* stage, double f) { line.update(stage, f); });
        if (!writes) return;
        line.update("writing", 0.0);
        const auto t0 = std::chrono::steady_clock::now();
        // Both outputs are finished before either is committed: a report that cannot be
        // written leaves no drawing behind (issue 18, row 6).
        AtomicFile file(o->output, o->strokes);
        writeDrawing(file.stream(), drawing, format);
        const auto bytes = std::size_t(file.stream().tellp());
        file.finish();
        std::optional<AtomicFile> obj;
        if (!o->linesObj.empty()) {
            obj.emplace(o->linesObj, o->strokes);
            writeLinesObj(obj->stream(), drawing);
            obj->finish();
        }
        const double writeSeconds = secondsSince(t0), total = secondsSince(start);
        line.finish();
        std::optional<AtomicFile> json;
        if (!o->report.empty()) {
            json.emplace(o->report, o->strokes);
            writeReport(json->stream(), *o, aim, drawing, bytes, loadSeconds, writeSeconds, total);
            json->finish();
        }
        file.commit();
        if (json) json->commit();
        if (obj) obj->commit();
        if (!o->quiet) {
            std::cerr << o->output << ": ";
            for (const LineKindInfo& kind : lineKinds()) {
                std::cerr << drawing.paths(kind.kind).size() << " " << kind.countNoun << ", ";
            }
            std::cerr << drawing.pointCount() << " points, " << bytes / 1024 << " KiB ("
                      << set.strokes.size() << " strokes in) in " << total << " s\n";
        }
    };
}

}  // namespace vdbhatch::cli
