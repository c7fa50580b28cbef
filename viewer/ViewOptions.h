/// @file ViewOptions.h
/// @brief What `vdb_hatch_view` was asked to show, and the shared start-up: load the volume,
/// take strokes from a file or trace them.
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeSet.h>

#include <cmath>
#include <string>
#include <vector>

#include "CameraOptions.h"
#include "Renderer.h"
#include "VolumeOptions.h"

namespace vdbhatch::view {

struct ViewOptions {
    std::string volume, grid, strokes, render, draw, mode = "phong", size = "600x600";
    double iso = NAN;
    bool noStrokes = false, noCross = false, noLines = false, quiet = false;
    bool suggestive = false;  ///< also show suggestive contours (found for the view)
    std::string lines =
        "none";              ///< when tracing: ridge and valley lines (`vdb_hatch hatch --lines`)
    bool force = false;      ///< show --strokes even when traced on another volume
    bool rawVoxels = false;  ///< render the voxels as they are, not the reconstruction
    std::string volumeTexture = "auto";  ///< auto, dense or atlas (Renderer.h)
    std::string gpuMemory = "2G";        ///< what the volume's textures may take
    cli::CameraOptions camera;           ///< --azimuth ... --frame, as `vdb_hatch draw` takes them
    cli::MemoryOption memory;            ///< --memory-limit, as `vdb_hatch hatch` takes it
    double width = NAN;
    std::vector<double> light;
    std::vector<double> crop;        ///< X0 Y0 Z0 X1 Y1 Z1, world space; empty: the whole volume
    std::vector<double> background;  ///< R G B in [0, 1]; empty: the mode's
    std::string hatching = "tone";   ///< when tracing: tone or curvature (docs/TONE.md)
    double density = 0.1;            ///< curvature hatching's seed density
    std::size_t maxStrokes = 50000;
    int benchFrames = 0;
    int windowFrames = 0;   ///< window: close after this many frames (tests); 0 never
    double benchIso = NAN;  ///< with benchFrames: also time a re-trace at this iso-value
    double toonThreshold = NAN, toonOffset = NAN, silhouetteThreshold = NAN;
    std::string silhouetteBase = "toon";
    std::string silhouetteStyle;  ///< curvature or threshold; empty: threshold if one is given
    double contourWidth = 2.0;    ///< px, the curvature style's
};

/// How to load the volume: the grid and the crop asked for.
LoadOptions loadOptionsFor(const ViewOptions& o);

/// The iso-value to use: the option, else 0 for level sets and the middle of the value range
/// for density volumes.
double defaultIso(const Volume& volume, double given);

/// Hatching options for run-time tracing, from the view options.
HatchOptions hatchOptionsFor(const Volume& volume, const ViewOptions& o);

/// What the renderer shows: the volume as the hatching kernel reconstructs it, the surface
/// the strokes are traced on and drawings are drawn from (the kernel @a strokes were traced
/// with when they name one, else the default), so that noise and thin parts appear in all of
/// them or in none; with --raw-voxels, the voxels as they are. The reconstruction is a copy of
/// the grid's tree: one that would pass --memory-limit is refused (exit 3), naming
/// --raw-voxels, before it is made.
Volume renderedVolume(const Volume& volume, const ViewOptions& o, const StrokeSet& strokes);
/// renderedVolume's refusal alone: whether the process has room for the reconstruction.
void checkRoomToRender(const Volume& volume, const ViewOptions& o);

/// @a strokes with the suggestive contours (docs/FEATURES.md) of @a surface, the rendered
/// reconstruction of @a volume at @a iso, seen through @a camera, added as strokes of kind
/// Suggestive: found on the CPU for one view, as `vdb_hatch draw --suggestive` finds them.
StrokeSet withSuggestiveContours(const StrokeSet& strokes, const Volume& volume,
                                 const openvdb::FloatGrid& surface, double iso,
                                 const Camera& camera);

/// The render settings the options ask for: the mode's look, then strokes, cross-hatches,
/// width, light, toon and silhouette options; the window starts from these too.
RenderSettings renderSettingsFor(const ViewOptions& o);

/// Writes the vector drawing (`vdb_hatch draw`'s, with its defaults) of @a strokes seen
/// through @a camera on a @a width x @a height page to @a path (.svg, .pdf or .png);
/// @a volumePath names the volume in the title as draw does.
void writeDrawingOfView(const std::string& path, const StrokeSet& strokes, const Volume& volume,
                        const std::string& volumePath, const Camera& camera, int width, int height,
                        const openvdb::Vec3d& light, bool crossHatches, bool featureLines);

/// Renders one frame headless to o.render (PNG) and its drawing to o.draw; with o.benchFrames,
/// times that many frames and prints frames per second. Returns the exit code.
int renderHeadless(const ViewOptions& o);

/// The interactive window (GLFW + Dear ImGui). Returns the exit code.
int runWindow(const ViewOptions& o);

}  // namespace vdbhatch::view
