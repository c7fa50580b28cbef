/// @file Renderer.h
/// @brief Draws strokes and the volume (a dense 3D-texture brick or a brick atlas, ray cast in
/// one pass) into the current OpenGL context; the same code serves the window and headless
/// renders.
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/trace/StrokeSet.h>
#include <vdbhatch/trace/StrokeTracer.h>

#include <glm/glm.hpp>
#include <string>
#include <vector>

namespace vdbhatch::view {

/// Render modes; the names are what --mode takes and other tools rely on.
enum class Mode { Phong, Toon, Silhouette, White, Dvr, None };
const char* modeName(Mode m);
/// Throws a usage Error naming the valid modes for anything else.
Mode parseMode(const std::string& name);
const std::vector<Mode>& allModes();

struct RenderSettings {
    Mode mode = Mode::Phong;
    bool strokes = true;
    bool crossHatches = true;
    bool featureLines = true;  ///< the stored ridge and valley lines
    float strokeWidth = 1.5f;  ///< pixels
    float taper = 0.2f;        ///< fraction of a stroke at each end over which it narrows
    glm::vec3 frontColor{0.05f, 0.05f, 0.1f};
    glm::vec3 backColor{0.85f, 0.7f, 0.15f};
    glm::vec3 surfaceColor{0.92f, 0.9f, 0.86f};
    glm::vec3 background{1.0f, 1.0f, 1.0f};
    glm::vec3 light{float(kDefaultLight[0]), float(kDefaultLight[1]), float(kDefaultLight[2])};
    float toonThreshold = 0.5f;
    float toonOffset = 0.0f;
    float silhouetteThreshold = 0.15f;  ///< threshold style: black where (N.V)^2 is below this
    /// Contour width in px for silhouette mode, from the view-direction curvature (Kindlmann
    /// 2003): a flat face at a grazing angle stays clear. 0 picks the threshold style.
    float contourWidth = 2.0f;
    bool silhouetteOverWhite = false;
    float dvrOpacity = 0.25f;
    /// Strokes wholly facing away (by their cone of normals) are skipped in the opaque modes;
    /// `none` and `dvr` draw them all (back colour shows the far side).
    bool cull = true;
};

/// The settings a mode starts from: the paper's looks (blue/yellow strokes alone in `none`,
/// dark ink over `white`, illuminated strokes over Phong).
RenderSettings settingsFor(Mode mode);

/// How the volume goes to the GPU: one dense brick (downsampled where it exceeds its budget),
/// a brick atlas of the blocks that vary (BrickAtlas.h) at full resolution, or `auto`: the
/// dense brick where it fits at full resolution, else the atlas where that fits, else the
/// downsampled brick. The names are what --volume-texture takes.
enum class VolumeTexture { Auto, Dense, Atlas };
VolumeTexture parseVolumeTexture(const std::string& name);

class Renderer {
public:
    /// Compiles the shaders; a context must be current. Throws an Error on a GL failure.
    Renderer();
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    /// Builds the textures over the grid's active bounding box as @a texture asks, within
    /// @a bytes of GPU memory. The dense brick takes at most half of them and 2^28 texels,
    /// and is downsampled by whole factors where it exceeds that, the GL 3D-texture limit or
    /// 32 texels per voxel the grid stores in leaves and active tiles (the rest of the box is
    /// constant); each texel reads at most 8 voxels, so the cost follows the texels, not the
    /// box. The atlas, 9^3 texels per block that varies and a table entry per 8^3 block of
    /// the box (at most 2^24 of them), takes at most all of them.
    void setVolume(const Volume& volume, double iso, VolumeTexture texture = VolumeTexture::Auto,
                   std::size_t bytes = std::size_t(2) << 30);
    void setIso(double iso);
    void setStrokes(const StrokeSet& strokes);

    /// Renders a frame of @a width x @a height into framebuffer @a target (0: the window).
    void render(const Camera& camera, const RenderSettings& settings, int width, int height,
                unsigned target = 0);

    /// Strokes drawn in the last frame (after culling).
    std::size_t drawnStrokes() const { return mDrawn; }
    /// "brick WxHxD (factor F), N MiB" or "atlas of B blocks in WxHxD, table TxUxV (factor 1),
    /// N MiB" (every texture the volume takes) for reports.
    const std::string& brickInfo() const { return mBrickInfo; }

private:
    struct Impl;
    Impl* mImpl;
    std::size_t mDrawn = 0;
    std::string mBrickInfo;
};

/// An offscreen RGBA8 + depth framebuffer, for headless renders and screenshots.
class Framebuffer {
public:
    Framebuffer(int width, int height);
    ~Framebuffer();
    Framebuffer(const Framebuffer&) = delete;
    Framebuffer& operator=(const Framebuffer&) = delete;
    unsigned id() const { return mFbo; }
    int width() const { return mWidth; }
    int height() const { return mHeight; }
    /// RGB rows, top row first.
    std::vector<unsigned char> readRgb() const;

private:
    unsigned mFbo = 0, mColor = 0, mDepth = 0;
    int mWidth, mHeight;
};

/// Writes RGB rows (top first) as PNG through an atomic file; throws an output Error.
void writePng(const std::string& path, int width, int height,
              const std::vector<unsigned char>& rgb);

}  // namespace vdbhatch::view
