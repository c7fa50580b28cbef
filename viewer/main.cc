// vdb_hatch_view: look at a volume with its hatching strokes, in a window or headless.
#include <openvdb/tools/Statistics.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/DrawingWriter.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/draw/SuggestiveContours.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Memory.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <new>

#include "Gl.h"
#include "HeadlessContext.h"
#include "ViewOptions.h"

namespace vdbhatch::view {

double defaultIso(const Volume& volume, double given) {
    if (std::isfinite(given)) return given;
    if (volume.polarity == Polarity::LevelSet) return 0.0;
    const auto ex = openvdb::tools::minMax(volume.grid->tree());
    return 0.5 * (double(ex.min()) + double(ex.max()));
}

void checkRoomToRender(const Volume& volume, const ViewOptions& o) {
    if (o.rawVoxels) return;
    checkRoomFor(o.memory.bytes(), "the viewer",
                 "the reconstructed surface (--raw-voxels shows the voxels without it)",
                 reconstructedGridBytes(*volume.grid));
}

Volume renderedVolume(const Volume& volume, const ViewOptions& o, const StrokeSet& strokes) {
    if (o.rawVoxels) return volume;
    const std::optional<KernelSpec> traced = tracedKernel(strokes.source);
    checkRoomToRender(volume, o);
    Volume shown = volume;
    shown.grid = reconstructedGrid(*volume.grid, traced ? *traced : defaultKernel(volume));
    shown.knownRange.reset();  // the loader's range is the raw voxels', not the kernel's
    return shown;
}

HatchOptions hatchOptionsFor(const Volume& volume, const ViewOptions& o) {
    HatchOptions h;
    h.kernel = defaultKernel(volume);
    h.seeds.density = o.density;
    h.trace = TraceOptions::forVolume(volume, parseHatchingMode(o.hatching));
    h.trace.maxSeeds = o.maxStrokes;
    h.trace.memoryLimit = o.memory.bytes();
    h.trace.crossHatch = !o.noCross;
    parseFeatureLines(o.lines, h.lines);
    if (o.light.size() == 3) h.trace.light = openvdb::Vec3d(o.light[0], o.light[1], o.light[2]);
    return h;
}

StrokeSet withSuggestiveContours(const StrokeSet& strokes, const Volume& volume,
                                 const openvdb::FloatGrid& surface, double iso,
                                 const Camera& camera) {
    const std::optional<KernelSpec> traced = tracedKernel(strokes.source);
    const DerivativeSampler sampler(*volume.grid, traced ? *traced : defaultKernel(volume));
    const glm::dvec3 e = camera.eye();
    StrokeSet out = strokes;
    for (const MeshCurve& c : traceSuggestiveContours(surface, iso, volume.polarity, sampler,
                                                      openvdb::Vec3d(e.x, e.y, e.z)))
        appendCurveStrokes(c, LineKind::Suggestive, out);
    return out;
}

RenderSettings renderSettingsFor(const ViewOptions& o) {
    RenderSettings s = settingsFor(parseMode(o.mode));
    s.strokes = !o.noStrokes;
    s.crossHatches = !o.noCross;
    s.featureLines = !o.noLines;
    if (std::isfinite(o.width)) s.strokeWidth = float(o.width);
    if (o.light.size() == 3) s.light = glm::vec3(o.light[0], o.light[1], o.light[2]);
    if (o.background.size() == 3)
        s.background = glm::vec3(o.background[0], o.background[1], o.background[2]);
    if (std::isfinite(o.toonThreshold)) s.toonThreshold = float(o.toonThreshold);
    if (std::isfinite(o.toonOffset)) s.toonOffset = float(o.toonOffset);
    if (std::isfinite(o.silhouetteThreshold)) s.silhouetteThreshold = float(o.silhouetteThreshold);
    // A threshold given asks for the threshold style unless a style is named.
    const bool threshold = o.silhouetteStyle.empty() ? std::isfinite(o.silhouetteThreshold)
                                                     : o.silhouetteStyle == "threshold";
    s.contourWidth = threshold ? 0.f : float(o.contourWidth);
    s.silhouetteOverWhite = o.silhouetteBase == "white";
    return s;
}

void writeDrawingOfView(const std::string& path, const StrokeSet& strokes, const Volume& volume,
                        const std::string& volumePath, const Camera& camera, int width, int height,
                        const openvdb::Vec3d& light, bool crossHatches, bool featureLines) {
    DrawOptions d;
    d.width = width;
    d.height = height;
    d.light = light;
    d.kinds[lineKindIndex(LineKind::Cross)] = crossHatches;
    d.kinds[lineKindIndex(LineKind::Ridge)] = featureLines;
    d.kinds[lineKindIndex(LineKind::Valley)] = featureLines;
    d.volumeName = std::filesystem::path(volumePath).filename().string();
    const Drawing drawing = drawStrokes(strokes, volume, camera, d);
    AtomicFile file(path);
    writeDrawing(file.stream(), drawing, drawingFormatFor(path));
    file.commit();
}

LoadOptions loadOptionsFor(const ViewOptions& o) {
    LoadOptions options;
    options.gridName = o.grid;
    options.memoryLimit = o.memory.bytes();
    if (o.crop.size() == 6) {
        options.crop = openvdb::BBoxd(openvdb::Vec3d(o.crop[0], o.crop[1], o.crop[2]),
                                      openvdb::Vec3d(o.crop[3], o.crop[4], o.crop[5]));
    }
    return options;
}

int renderHeadless(const ViewOptions& o) {
    int w = 0, h = 0;
    parseImageSize(o.size, w, h);
    const Mode mode = parseMode(o.mode);
    const std::size_t gpuBytes = parseByteSize(o.gpuMemory);
    if (!o.render.empty()) checkOutputPath(o.render, o.volume);
    if (!o.draw.empty()) {
        drawingFormatFor(o.draw);
        checkOutputPath(o.draw, o.volume);
        checkDistinctOutputs(o.render, o.draw, "--draw and --render");
    }
    const Volume volume = loadVolume(o.volume, loadOptionsFor(o));
    cli::MemoryOption::checkHeld(o.memory.bytes(), "the volume");
    checkRoomToRender(volume, o);  // before the strokes are traced, not minutes after
    const double iso = defaultIso(volume, o.iso);
    StrokeSet strokes;
    if (!o.noStrokes) {
        if (o.strokes.empty()) {
            strokes = hatchVolume(volume, iso, hatchOptionsFor(volume, o));
        } else {
            strokes = readStrokeFile(o.strokes);
            if (!o.force) checkTracedOn(strokes, *volume.grid, o.strokes, o.volume);
        }
    }
    HeadlessContext context;
    Renderer renderer;
    const Volume rendered = renderedVolume(volume, o, strokes);
    renderer.setVolume(rendered, iso, parseVolumeTexture(o.volumeTexture), gpuBytes);
    Camera camera = aimCamera(*volume.grid, iso, o.camera.request());
    renderer.setStrokes(o.suggestive
                            ? withSuggestiveContours(strokes, volume, *rendered.grid, iso, camera)
                            : strokes);
    const RenderSettings settings = renderSettingsFor(o);
    Framebuffer fb(w, h);
    renderer.render(camera, settings, w, h, fb.id());
    std::vector<unsigned char> rgb = fb.readRgb();  // waits for the frame
    if (o.benchFrames > 0) {
        std::vector<double> seconds;
        for (int i = 0; i < o.benchFrames; ++i) {
            camera.azimuth = o.camera.given.azimuth + 360.0 * i / o.benchFrames;
            const auto t0 = std::chrono::steady_clock::now();
            renderer.render(camera, settings, w, h, fb.id());
            glFinish();
            seconds.push_back(
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(seconds.begin(), seconds.end());
        double retrace = NAN;
        HatchReport stages;
        std::size_t retraced = 0;
        if (std::isfinite(o.benchIso)) {
            // As the window re-traces: the hierarchy and the field cache kept from the trace at
            // the first iso-value (untimed), then the trace at the new one (timed).
            const StatisticsHierarchy hierarchy =
                StatisticsHierarchy::build(volume, statisticsKernel(volume), o.memory.bytes());
            const HatchOptions options = hatchOptionsFor(volume, o);
            FieldCache cache(volume, options.kernel, CurvatureOptions::forVolume(volume));
            cache.setReusable(true);
            hatchVolume(volume, hierarchy, iso, options, nullptr, {}, &cache);
            const auto t0 = std::chrono::steady_clock::now();
            const StrokeSet again =
                hatchVolume(volume, hierarchy, o.benchIso, options, &stages, {}, &cache);
            renderer.setIso(o.benchIso);
            renderer.setStrokes(again);
            glFinish();
            retrace = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            retraced = again.strokes.size();
        }
        const double median = seconds[seconds.size() / 2];
        Json j;
        j["renderer"] = context.description();
        j["mode"] = modeName(mode);
        j["size"] = std::to_string(w) + "x" + std::to_string(h);
        j["strokes"] = strokes.strokes.size();
        j["drawn_last"] = renderer.drawnStrokes();
        j["frames"] = o.benchFrames;
        j["median_seconds"] = median;
        j["fps"] = 1.0 / median;
        j["brick"] = renderer.brickInfo();
        j["retrace_seconds"] = std::isfinite(retrace) ? retrace : -1.0;
        j["retrace_from_iso"] = iso;
        j["retrace_stages"] = {{"seeding", stages.seedingSeconds},
                               {"field", stages.fieldSeconds},
                               {"tracing", stages.tracingSeconds}};
        j["retraced_strokes"] = retraced;
        std::printf("%s\n", j.dump().c_str());
    }
    if (!o.draw.empty()) {
        const openvdb::Vec3d light = o.light.size() == 3
                                         ? openvdb::Vec3d(o.light[0], o.light[1], o.light[2])
                                         : kDefaultLight;
        writeDrawingOfView(o.draw, strokes, volume, o.volume, camera, w, h, light, !o.noCross,
                           !o.noLines);
        if (!o.quiet) std::cerr << o.draw << ": the same view as a line drawing\n";
    }
    if (!o.render.empty()) {
        writePng(o.render, w, h, rgb);
        if (!o.quiet) {
            std::cerr << o.render << ": " << w << "x" << h << " " << modeName(mode) << ", "
                      << strokes.strokes.size() << " strokes (" << renderer.drawnStrokes()
                      << " drawn), " << renderer.brickInfo() << "; " << context.description()
                      << "\n";
        }
    }
    return 0;
}

}  // namespace vdbhatch::view

int main(int argc, char** argv) {
    using namespace vdbhatch;
    keepFreedMemory();
    using namespace vdbhatch::view;
    ViewOptions o;
    CLI::App app{
        "vdb_hatch_view: a volume's iso-surface with its hatching strokes, in a window "
        "(mouse: left orbits, right pans, wheel zooms; keys: R reset, M next mode, "
        "S screenshot, D line drawing as SVG, Esc quit) or headless with --render.\n"
        "Exit codes: 0 ok, 2 usage, 3 bad input, 4 output not writable, 5 internal "
        "(no OpenGL)."};
    app.add_option("VOLUME", o.volume, "input volume: .vdb, .nrrd/.nhdr")->required();
    app.add_option("--grid", o.grid, ".vdb: grid name (default: first scalar grid)");
    app.add_option("--iso", o.iso, "iso-value (default: 0 for level sets, mid-range for density)")
        ->check(CLI::Number);  // an empty string would read as 0
    app.add_option("--strokes", o.strokes, "stroke file to show (default: trace at start-up)");
    app.add_flag("--force", o.force,
                 "show --strokes even when they were traced on another volume (other values, "
                 "box or transform), which is refused otherwise (exit 3)");
    app.add_option("--render", o.render, "render one frame to this PNG, headless (EGL), and exit");
    app.add_option("--draw", o.draw,
                   "headless: also write this view as a vector line drawing (.svg, .pdf or .png; "
                   "what `vdb_hatch draw` makes with the same camera)");
    app.add_option("--size", o.size, "image or window size WxH")->capture_default_str();
    app.add_option("--mode", o.mode, "phong|toon|silhouette|white|dvr|none")->capture_default_str();
    app.add_flag("--no-strokes", o.noStrokes, "the volume alone");
    app.add_flag("--no-cross", o.noCross, "no cross-hatches");
    app.add_option("--lines", o.lines,
                   "when tracing: ridges, valleys (comma-separated) or none, as `vdb_hatch "
                   "hatch --lines` (docs/FEATURES.md)")
        ->capture_default_str();
    app.add_flag("--no-lines", o.noLines, "hide the ridge and valley lines");
    app.add_flag("--suggestive", o.suggestive,
                 "also show suggestive contours, found for the view on the CPU (in the window: "
                 "again whenever the camera comes to rest; docs/FEATURES.md)");
    app.add_flag("--raw-voxels", o.rawVoxels,
                 "render the voxels as they are (trilinear), not the surface the strokes are "
                 "traced on (the hatching kernel's reconstruction)");
    app.add_option("--volume-texture", o.volumeTexture,
                   "how the volume goes to the GPU: dense (one 16-bit brick, downsampled past "
                   "half of --gpu-memory or 2^28 texels), atlas (only the 8^3 blocks whose "
                   "values vary, at full resolution, within --gpu-memory; the dense brick "
                   "where they do not fit) or auto (dense where it fits at full resolution, "
                   "else the atlas where it fits, else the downsampled brick)")
        ->capture_default_str()
        ->check(CLI::IsMember({"auto", "dense", "atlas"}));
    app.add_option("--gpu-memory", o.gpuMemory,
                   "GPU memory the volume's textures may take, for example 512M or 2G")
        ->capture_default_str();
    o.camera.addTo(app);
    app.add_option("--width", o.width, "stroke width in pixels (default: by mode, about 1.5)");
    app.add_option("--light", o.light, "direction towards the light, world space")->expected(3);
    app.add_option("--crop", o.crop,
                   "X0 Y0 Z0 X1 Y1 Z1: show only this world-space box of the volume, as "
                   "vdb_hatch's --crop")
        ->expected(6);
    app.add_option("--background", o.background,
                   "background colour R G B, each 0 to 1 (default: white; black for dvr)")
        ->expected(3);
    app.add_option("--hatching", o.hatching,
                   "when tracing: tone (evenly spaced strokes as dense as the shading is dark) "
                   "or curvature (the paper's; docs/TONE.md)")
        ->capture_default_str();
    app.add_option("--density", o.density, "seed density when tracing with --hatching curvature")
        ->capture_default_str();
    app.add_option("--max-strokes", o.maxStrokes, "seeds traced at most, when tracing")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_option("--toon-threshold", o.toonThreshold,
                   "toon: light tone where L.N exceeds this (default 0.5)");
    app.add_option("--toon-offset", o.toonOffset, "toon: added to the threshold (default 0)");
    app.add_option("--silhouette-style", o.silhouetteStyle,
                   "silhouette mode: curvature (contours --contour-width px wide from the "
                   "view-direction curvature; a flat face at a grazing angle stays clear) or "
                   "threshold (black where (N.V)^2 < --silhouette-threshold); default "
                   "curvature, threshold when a threshold is given");
    app.add_option("--contour-width", o.contourWidth, "curvature style: contour width, px")
        ->capture_default_str();
    app.add_option("--silhouette-threshold", o.silhouetteThreshold,
                   "silhouette: black where (N.V)^2 is below this (default 0.15)");
    app.add_option("--silhouette-base", o.silhouetteBase, "silhouette: over toon or white")
        ->capture_default_str()
        ->check(CLI::IsMember({"toon", "white"}));
    app.add_option("--bench", o.benchFrames,
                   "headless: time this many frames orbiting, print JSON");
    app.add_option("--bench-iso", o.benchIso,
                   "with --bench: also time re-seeding and re-tracing at this iso-value, from "
                   "the hierarchy built once, until the new strokes are on the GPU");
    o.memory.addTo(app);
    app.add_flag("--quiet", o.quiet, "no summary");
    app.add_option("--frames", o.windowFrames,
                   "window: close after this many frames, once the start-up strokes are in (for "
                   "tests and timing)");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : static_cast<int>(ErrorKind::Usage);
    }
    installInterruptCleanup();
    try {
        // The checks vdb_hatch makes, with its messages (issue 18, row 12): NaN used to mean
        // "not given" here, so --iso nan ran at 0.
        o.camera.request();
        if (const auto crop = loadOptionsFor(o).crop) checkCrop(*crop);
        if (app.count("--iso") && !std::isfinite(o.iso))
            throw usageError("--iso must be a finite number");
        lightOption(o.light);
        checkSeedDensity(o.density);
        if (app.count("--width") && !(o.width > 0.0 && std::isfinite(o.width)))
            throw usageError("--width must be a positive number");
        parseMode(o.mode);
        parseHatchingMode(o.hatching);
        o.memory.bytes();
        FeatureLineOptions lines;
        parseFeatureLines(o.lines, lines);
        if (!o.silhouetteStyle.empty() && o.silhouetteStyle != "curvature" &&
            o.silhouetteStyle != "threshold")
            throw usageError("--silhouette-style must be curvature or threshold, not '" +
                             o.silhouetteStyle + "'");
        if (!(o.contourWidth > 0.0 && o.contourWidth <= 64.0))
            throw usageError("--contour-width must be a number of pixels in (0, 64]");
        for (double c : o.background)
            if (!(c >= 0.0 && c <= 1.0)) throw usageError("--background: each of R G B is 0 to 1");
        if (!o.render.empty() || !o.draw.empty() || o.benchFrames > 0) return renderHeadless(o);
        return runWindow(o);
    } catch (const Error& e) {
        std::cerr << "vdb_hatch_view: " << e.what() << "\n";
        return e.exitCode();
    } catch (const std::bad_alloc&) {
        // Not a bug: the input needs more memory than the machine has (docs/INPUT.md).
        std::cerr << "vdb_hatch_view: out of memory: this input needs more memory than is "
                     "available\n";
        return static_cast<int>(ErrorKind::Input);
    } catch (const std::exception& e) {
        std::cerr << "vdb_hatch_view: internal error: " << e.what() << "\n";
        return static_cast<int>(ErrorKind::Internal);
    }
}
