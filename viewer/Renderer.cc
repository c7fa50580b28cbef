#include "Renderer.h"

#include <openvdb/tools/Statistics.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/util/AtomicFile.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/gtc/type_ptr.hpp>
#include <map>
#include <optional>

#include "BrickAtlas.h"
#include "EmptySpace.h"
#include "Gl.h"
#include "Shaders.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>

namespace vdbhatch::view {

namespace {

constexpr int kRangeBlock = 8;  // texels per empty-space-skipping block, per axis

/// DVR's opacity is a peak exp(-((v - iso) / w)^2) of this width w in texture units
/// (volume.frag); past three widths (exp(-9)) a block is empty to its rays.
constexpr float kDvrPeakWidth = 0.04f;
constexpr float kDvrWindow = 3.f * kDvrPeakWidth;

/// Voxels along one axis of @a box: 64-bit, as a box can span more than 2^31 of them.
std::int64_t extent(const openvdb::CoordBBox& box, int a) {
    return std::int64_t(box.max()[a]) - std::int64_t(box.min()[a]) + 1;
}

/// Texels along axis @a a of @a box at downsampling factor @a f.
int texelsAlong(const openvdb::CoordBBox& box, int a, std::int64_t f) {
    return static_cast<int>((extent(box, a) + f - 1) / f);
}

/// The whole-number downsampling factor that makes the brick over @a box fit the GL 3D-texture
/// limit and @a maxTexels: computed, not searched from 1, since a box between two objects far
/// apart or over an active root tile spans up to 2^32 voxels (issue 18, rows 7 and 8).
int brickFactor(const openvdb::CoordBBox& box, int maxSize, std::size_t maxTexels) {
    const std::int64_t side = std::max(std::int64_t(maxSize), std::int64_t(1));
    std::int64_t f = 1;
    double voxels = 1.0;
    for (int a = 0; a < 3; ++a) {
        f = std::max(f, (extent(box, a) + side - 1) / side);
        voxels *= double(extent(box, a));
    }
    f = std::max(f, static_cast<std::int64_t>(std::cbrt(voxels / double(maxTexels))));
    auto texels = [&](std::int64_t k) {
        return double(texelsAlong(box, 0, k)) * texelsAlong(box, 1, k) * texelsAlong(box, 2, k);
    };
    while (texels(f) > double(maxTexels)) ++f;
    return static_cast<int>(f);
}

/// Texels worth spending on @a grid: past about 32 per voxel its leaves and active tiles store,
/// a finer brick shows nothing more, as the rest of its box is constant (tiles or background).
/// A narrow-band level set stores over 1/32 of its box at every size the default budget
/// allows, so only a box that tiles or distance inflate gets a coarser brick (issue 18, rows
/// 7 and 8); at least 128^3, so tiles alone still show.
std::size_t detailTexels(const openvdb::FloatGrid& grid) {
    const openvdb::Index64 stored = grid.tree().leafCount() + grid.tree().activeTileCount();
    return std::max(std::size_t(1) << 21,
                    std::size_t(32) * openvdb::FloatGrid::TreeType::LeafNodeType::SIZE * stored);
}

/// The voxel coordinates along one axis that stand for a texel: every voxel of its block up
/// to two (factor 1 and 2 average exactly), else two spread over the block at its quarters.
/// A texel costs at most 2^3 lookups however large the factor, so the brick's cost follows
/// its texels, not the box's voxels.
struct TexelSamples {
    int at[2];
    int count;
};

void texelSamples(const openvdb::CoordBBox& box, int a, int f, int i, TexelSamples& out) {
    const std::int64_t start = std::int64_t(i) * f;
    const std::int64_t size = std::min(std::int64_t(f), extent(box, a) - start);
    const std::int64_t lo = size <= 2 ? 0 : size / 4, hi = size <= 2 ? size - 1 : 3 * size / 4;
    out.at[0] = static_cast<int>(box.min()[a] + start + lo);
    out.at[1] = static_cast<int>(box.min()[a] + start + hi);
    out.count = hi > lo ? 2 : 1;
}

const std::vector<Mode> kModes = {Mode::Phong, Mode::Toon, Mode::Silhouette,
                                  Mode::White, Mode::Dvr,  Mode::None};

GLuint compile(GLenum type, const char* source, const char* name) {
    const GLuint s = glCreateShader(type);
    glShaderSource(s, 1, &source, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[4096];
        glGetShaderInfoLog(s, sizeof(log), nullptr, log);
        throw Error(ErrorKind::Internal,
                    std::string("shader ") + name + " does not compile: " + log);
    }
    return s;
}

GLuint link(std::initializer_list<GLuint> shaders, const char* name) {
    const GLuint p = glCreateProgram();
    for (GLuint s : shaders) glAttachShader(p, s);
    glLinkProgram(p);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[4096];
        glGetProgramInfoLog(p, sizeof(log), nullptr, log);
        throw Error(ErrorKind::Internal, std::string("program ") + name + " does not link: " + log);
    }
    for (GLuint s : shaders) glDeleteShader(s);
    return p;
}

glm::mat4 toFloat(const glm::dmat4& m) { return glm::mat4(m); }

/// Binds 3D texture @a texture to unit @a unit as sampler @a name of program @a p.
void bindTexture3D(GLuint p, const char* name, int unit, GLuint texture) {
    glActiveTexture(GLenum(GL_TEXTURE0 + unit));
    glBindTexture(GL_TEXTURE_3D, texture);
    glUniform1i(glGetUniformLocation(p, name), unit);
}

void setVec3(GLuint p, const char* name, const glm::dvec3& v) {
    glUniform3f(glGetUniformLocation(p, name), float(v.x), float(v.y), float(v.z));
}

/// A fragment shader that samples the volume: @a body's #version line, @a defines, the
/// shared sampling code (sample.glsl), then the rest of @a body.
std::string samplingShader(const char* body, const std::string& defines) {
    const std::string source = body;
    const std::size_t line = source.find('\n') + 1;
    return source.substr(0, line) + defines + shaders::sample_glsl + source.substr(line);
}

/// The program of the full-screen triangle and @a fragment (source text) named @a name.
GLuint fullScreenProgram(const std::string& fragment, const std::string& name) {
    return link({compile(GL_VERTEX_SHADER, shaders::volume_vert, "volume.vert"),
                 compile(GL_FRAGMENT_SHADER, fragment.c_str(), name.c_str())},
                name.c_str());
}

}  // namespace

const char* modeName(Mode m) {
    switch (m) {
        case Mode::Phong:
            return "phong";
        case Mode::Toon:
            return "toon";
        case Mode::Silhouette:
            return "silhouette";
        case Mode::White:
            return "white";
        case Mode::Dvr:
            return "dvr";
        case Mode::None:
            return "none";
    }
    return "?";
}

const std::vector<Mode>& allModes() { return kModes; }

Mode parseMode(const std::string& name) {
    for (Mode m : kModes) {
        if (name == modeName(m)) return m;
    }
    throw usageError("unknown mode '" + name +
                     "': use phong, toon, silhouette, white, dvr or none");
}

RenderSettings settingsFor(Mode mode) {
    RenderSettings s;
    s.mode = mode;
    switch (mode) {
        case Mode::None:
            // The paper's Figure 5: strokes alone, blue in front, yellow behind.
            s.frontColor = {0.1f, 0.25f, 0.85f};
            s.backColor = {0.95f, 0.8f, 0.1f};
            s.cull = false;
            s.strokeWidth = 1.2f;
            break;
        case Mode::Dvr:
            s.frontColor = {0.1f, 0.2f, 0.7f};
            s.cull = false;
            s.surfaceColor = {0.95f, 0.75f, 0.5f};
            s.background = {0.0f, 0.0f, 0.0f};
            break;
        case Mode::Phong:
            s.frontColor = {0.1f, 0.1f, 0.2f};
            break;
        default:
            // Ink over white or toon: one colour, strokes seen edge-on included.
            s.backColor = s.frontColor;
            break;
    }
    return s;
}

struct StrokeRange {
    GLint first;  ///< the strip's first vertex as drawn
    GLsizei count;
    NormalCone cone;
    glm::dvec3 anchor;
    LineKind kind;
};

struct Renderer::Impl {
    GLuint strokeProgram = 0;
    /// The volume pass's programs, compiled at first use, one per mode and texture (below).
    std::map<int, GLuint> volumePrograms;
    GLuint vao = 0, emptyVao = 0, vbo = 0;
    GLuint texture = 0;
    GLuint layerFbo = 0, layerColor = 0, layerDepth = 0;
    int layerW = 0, layerH = 0;
    std::vector<StrokeRange> strokes;
    // Volume brick.
    glm::dmat4 indexToWorld{1.0}, worldToIndex{1.0};
    glm::dvec3 boxMin{0.0}, boxMax{0.0};
    glm::dvec3 texOrigin{0.0}, texScale{1.0};
    double factor = 1.0, lo = 0.0, hi = 1.0, iso = 0.0, minVoxel = 1.0;
    bool levelSet = true, haveVolume = false;
    std::vector<GLint> firsts;  ///< the strips drawn this frame
    std::vector<GLsizei> counts;
    // Empty-space leaping: every block's value range, and the codes made from it for what
    // the rays last looked for (EmptySpace.h), on the GPU as R8UI.
    std::vector<std::uint16_t> ranges;
    GLuint codeTexture = 0;
    std::optional<RayTarget> codesFor;
    glm::ivec3 blocks{1};
    double blockTexels = kRangeBlock;
    // Brick atlas (BrickAtlas.h) in place of the dense brick: `texture` holds the slots.
    bool atlas = false;
    GLuint tableTexture = 0;
    // DVR's gradient texture in the value texture's layout (brick or atlas), built on the GPU
    // at the first DVR frame.
    enum class Gradients { Stale, Built, Unavailable };
    Gradients gradients = Gradients::Stale;
    GLuint gradientPrograms[2] = {0, 0};  ///< over the brick, over the atlas; at first use
    GLuint gradientTexture = 0, slotBlockTexture = 0;
    openvdb::Coord brickSize{1};
    std::size_t budget = 0, volumeBytes = 0;  ///< --gpu-memory, and what the volume takes

    /// Builds the gradient texture where it fits the budget beside the volume's textures;
    /// true when built.
    bool ensureGradients();

    /// Sets J^-T, which takes index-space gradients to world space, for program @a p.
    void setGradientToWorld(GLuint p) const {
        const glm::mat3 g2w = glm::mat3(glm::transpose(glm::dmat3(worldToIndex)));
        glUniformMatrix3fv(glGetUniformLocation(p, "gradientToWorld"), 1, GL_FALSE,
                           glm::value_ptr(g2w));
    }

    /// +1 where the object is where value < iso (level sets), -1 where value > iso: the
    /// shaders' `outside`.
    float outside() const { return levelSet ? 1.f : -1.f; }

    /// What the volume pass in @a mode looks for at the current iso-value.
    RayTarget rayTarget(Mode mode) const {
        RayTarget t;
        t.dvr = mode == Mode::Dvr;
        t.iso = float((iso - lo) / (hi - lo));
        t.window = kDvrWindow;
        t.outside = outside();
        return t;
    }

    /// Uploads the block codes for @a target unless they are already there.
    void ensureCodes(const RayTarget& target);

    /// Binds the value texture (unit 0; the table on unit 4 for the atlas) and sets what
    /// sample.glsl reads, for program @a p.
    void setSamplingUniforms(GLuint p) const {
        bindTexture3D(p, "volume", 0, texture);
        setVec3(p, "texOrigin", texOrigin);
        setVec3(p, "texScale", texScale);
        if (atlas) {
            bindTexture3D(p, "table", 4, tableTexture);
            setVec3(p, "clampLo", boxMin);
            setVec3(p, "clampHi", boxMax);
        }
    }

    /// volume.frag for @a mode over the atlas or the brick, with or without the gradient
    /// texture: the choices are compiled in (MODE, ATLAS, GRADIENTS after the #version line),
    /// since llvmpipe runs both sides of a branch on a uniform, so a mode chosen at run time
    /// would pay for every other mode's code.
    GLuint volumeProgram(Mode mode, bool overAtlas, bool withGradients) {
        const int key = int(mode) * 4 + (overAtlas ? 2 : 0) + (withGradients ? 1 : 0);
        const auto found = volumePrograms.find(key);
        if (found != volumePrograms.end()) return found->second;
        std::string defines = "#define MODE " + std::to_string(int(mode)) + "\n";
        if (overAtlas) defines += "#define ATLAS 1\n";
        if (withGradients) defines += "#define GRADIENTS 1\n";
        const std::string name = std::string("volume.frag (") + modeName(mode) +
                                 (overAtlas ? ", atlas" : "") +
                                 (withGradients ? ", gradients" : "") + ")";
        const GLuint program =
            fullScreenProgram(samplingShader(shaders::volume_frag, defines), name);
        volumePrograms.emplace(key, program);
        return program;
    }

    /// Uploads the volume as an atlas and returns its summary, or nothing where it does not fit.
    std::string uploadAtlas(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box,
                            double valueLo, double scale, std::size_t maxBytes);
    /// Uploads the volume as one dense brick, downsampled by @a f, and returns its summary.
    std::string uploadDense(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box,
                            double valueLo, double scale, int f);

    void ensureLayer(int w, int h) {
        if (layerFbo && w == layerW && h == layerH) return;
        if (layerFbo) {
            glDeleteFramebuffers(1, &layerFbo);
            glDeleteTextures(1, &layerColor);
            glDeleteTextures(1, &layerDepth);
        }
        glGenFramebuffers(1, &layerFbo);
        glBindFramebuffer(GL_FRAMEBUFFER, layerFbo);
        glGenTextures(1, &layerColor);
        glBindTexture(GL_TEXTURE_2D, layerColor);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, layerColor, 0);
        glGenTextures(1, &layerDepth);
        glBindTexture(GL_TEXTURE_2D, layerDepth);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, w, h, 0, GL_DEPTH_COMPONENT,
                     GL_UNSIGNED_INT, nullptr);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, layerDepth, 0);
        if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            throw Error(ErrorKind::Internal, "the stroke layer framebuffer is incomplete");
        }
        layerW = w;
        layerH = h;
    }
};

Renderer::Renderer() : mImpl(new Impl) {
    Impl& m = *mImpl;
    m.strokeProgram = link({compile(GL_VERTEX_SHADER, shaders::strokes_vert, "strokes.vert"),
                            compile(GL_FRAGMENT_SHADER, shaders::strokes_frag, "strokes.frag")},
                           "strokes");
    glGenVertexArrays(1, &m.vao);
    glGenVertexArrays(1, &m.emptyVao);
    glGenBuffers(1, &m.vbo);
    glGenTextures(1, &m.texture);
    glGenTextures(1, &m.codeTexture);
    glGenTextures(1, &m.tableTexture);
    glGenTextures(1, &m.gradientTexture);
    glGenTextures(1, &m.slotBlockTexture);
}

Renderer::~Renderer() {
    Impl& m = *mImpl;
    glDeleteProgram(m.strokeProgram);
    for (const auto& entry : m.volumePrograms) glDeleteProgram(entry.second);
    glDeleteVertexArrays(1, &m.vao);
    glDeleteVertexArrays(1, &m.emptyVao);
    glDeleteBuffers(1, &m.vbo);
    glDeleteTextures(1, &m.texture);
    glDeleteTextures(1, &m.codeTexture);
    glDeleteTextures(1, &m.tableTexture);
    glDeleteTextures(1, &m.gradientTexture);
    for (GLuint g : m.gradientPrograms) glDeleteProgram(g);
    glDeleteTextures(1, &m.slotBlockTexture);
    if (m.layerFbo) {
        glDeleteFramebuffers(1, &m.layerFbo);
        glDeleteTextures(1, &m.layerColor);
        glDeleteTextures(1, &m.layerDepth);
    }
    delete mImpl;
}

namespace {

/// Uploads one 3D texture; false when GL refuses it (out of memory, or past a size limit
/// that GL_MAX_3D_TEXTURE_SIZE does not name, as llvmpipe's total size).
bool upload3D(GLuint texture, GLenum internalFormat, const openvdb::Coord& size, GLenum format,
              GLenum type, const void* data, GLint filter) {
    for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; ++i) {
        // Clear errors left by earlier calls (a lost context would report one forever).
    }
    glBindTexture(GL_TEXTURE_3D, texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage3D(GL_TEXTURE_3D, 0, GLint(internalFormat), size.x(), size.y(), size.z(), 0, format,
                 type, data);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, filter);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, filter);
    for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R}) {
        glTexParameteri(GL_TEXTURE_3D, w, GL_CLAMP_TO_EDGE);
    }
    return glGetError() == GL_NO_ERROR;
}

/// The dense brick's texels over @a box at factor @a f, quantized.
std::vector<std::uint16_t> denseTexels(const openvdb::FloatGrid& grid,
                                       const openvdb::CoordBBox& box, int f,
                                       const openvdb::Coord& n, double lo, double scale) {
    std::vector<std::uint16_t> texels16(std::size_t(n.x()) * n.y() * n.z());
    tbb::parallel_for(0, n.z(), [&](int z) {
        auto acc = grid.getConstAccessor();
        TexelSamples sz, sy, sx;
        texelSamples(box, 2, f, z, sz);
        for (int y = 0; y < n.y(); ++y) {
            texelSamples(box, 1, f, y, sy);
            for (int x = 0; x < n.x(); ++x) {
                texelSamples(box, 0, f, x, sx);
                double sum = 0.0;
                for (int k = 0; k < sz.count; ++k)
                    for (int j = 0; j < sy.count; ++j)
                        for (int i = 0; i < sx.count; ++i) {
                            sum += acc.getValue(openvdb::Coord(sx.at[i], sy.at[j], sz.at[k]));
                        }
                const double v = sum / double(sx.count * sy.count * sz.count);
                texels16[(std::size_t(z) * n.y() + y) * n.x() + x] = quantizeSample(v, lo, scale);
            }
        }
    });
    return texels16;
}

/// Empty-space skipping over the dense brick: the value range of every 8^3 block of texels,
/// widened by one texel on each side (trilinear samples near a block's faces read its
/// neighbours).
std::vector<std::uint16_t> denseRanges(const std::vector<std::uint16_t>& texels16,
                                       const openvdb::Coord& n, const openvdb::Coord& blocks) {
    constexpr int B = kRangeBlock;
    const int nx = n.x(), ny = n.y(), nz = n.z();
    std::vector<std::uint16_t> ranges(std::size_t(blocks.x()) * blocks.y() * blocks.z() * 2);
    tbb::parallel_for(0, blocks.z(), [&](int k) {
        for (int j = 0; j < blocks.y(); ++j)
            for (int i = 0; i < blocks.x(); ++i) {
                std::uint16_t lo16 = 65535, hi16 = 0;
                for (int z = std::max(0, k * B - 1); z < std::min(nz, (k + 1) * B + 1); ++z)
                    for (int y = std::max(0, j * B - 1); y < std::min(ny, (j + 1) * B + 1); ++y)
                        for (int x = std::max(0, i * B - 1); x < std::min(nx, (i + 1) * B + 1);
                             ++x) {
                            const std::uint16_t v = texels16[(std::size_t(z) * ny + y) * nx + x];
                            lo16 = std::min(lo16, v);
                            hi16 = std::max(hi16, v);
                        }
                const std::size_t at = ((std::size_t(k) * blocks.y() + j) * blocks.x() + i) * 2;
                ranges[at] = lo16;
                ranges[at + 1] = hi16;
            }
    });
    return ranges;
}

double mebibytes(std::size_t bytes) { return double(bytes) / 1048576.0; }

/// GL_MAX_3D_TEXTURE_SIZE of the current context.
int maxTextureSize() {
    GLint size = 256;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &size);
    return size;
}

}  // namespace

VolumeTexture parseVolumeTexture(const std::string& name) {
    if (name == "auto") return VolumeTexture::Auto;
    if (name == "dense") return VolumeTexture::Dense;
    if (name == "atlas") return VolumeTexture::Atlas;
    throw usageError("unknown volume texture '" + name + "': use auto, dense or atlas");
}

std::string Renderer::Impl::uploadAtlas(const openvdb::FloatGrid& grid,
                                        const openvdb::CoordBBox& box, double valueLo, double scale,
                                        std::size_t maxBytes) {
    Impl& m = *this;
    AtlasLimits limits;
    limits.maxSize = maxTextureSize();
    limits.maxBytes = maxBytes;
    const std::optional<BrickAtlas> packed = buildBrickAtlas(grid, box, valueLo, scale, limits);
    if (!packed) return {};
    if (!upload3D(m.texture, GL_R16, packed->atlasSize(), GL_RED, GL_UNSIGNED_SHORT,
                  packed->texels.data(), GL_LINEAR) ||
        !upload3D(m.tableTexture, GL_RGBA16UI, packed->tableSize, GL_RGBA_INTEGER,
                  GL_UNSIGNED_SHORT, packed->table.data(), GL_NEAREST)) {
        return {};
    }
    if (!upload3D(m.slotBlockTexture, GL_RGBA16UI, packed->slots, GL_RGBA_INTEGER,
                  GL_UNSIGNED_SHORT, packed->slotBlocks.data(), GL_NEAREST)) {
        return {};
    }
    m.atlas = true;
    m.ranges = packed->ranges;
    m.codesFor.reset();
    m.brickSize = packed->atlasSize();
    m.volumeBytes = packed->bytes();
    m.factor = 1.0;
    m.blockTexels = kAtlasBlock;
    m.blocks = glm::ivec3(packed->tableSize.x(), packed->tableSize.y(), packed->tableSize.z());
    m.texOrigin =
        glm::dvec3(packed->firstBlock.x(), packed->firstBlock.y(), packed->firstBlock.z()) *
        double(kAtlasBlock);
    const openvdb::Coord size = packed->atlasSize();
    m.texScale = 1.0 / glm::dvec3(size.x(), size.y(), size.z());
    char buf[200];
    std::snprintf(buf, sizeof(buf),
                  "atlas of %zu blocks in %dx%dx%d, table %dx%dx%d (factor 1), %.1f MiB",
                  packed->usedSlots, size.x(), size.y(), size.z(), packed->tableSize.x(),
                  packed->tableSize.y(), packed->tableSize.z(), mebibytes(m.volumeBytes));
    return buf;
}

std::string Renderer::Impl::uploadDense(const openvdb::FloatGrid& grid,
                                        const openvdb::CoordBBox& box, double valueLo, double scale,
                                        int f) {
    Impl& m = *this;
    const openvdb::Coord n(texelsAlong(box, 0, f), texelsAlong(box, 1, f), texelsAlong(box, 2, f));
    const std::vector<std::uint16_t> texels16 = denseTexels(grid, box, f, n, valueLo, scale);
    const openvdb::Coord blockCount((n.x() + kRangeBlock - 1) / kRangeBlock,
                                    (n.y() + kRangeBlock - 1) / kRangeBlock,
                                    (n.z() + kRangeBlock - 1) / kRangeBlock);
    if (!upload3D(m.texture, GL_R16, n, GL_RED, GL_UNSIGNED_SHORT, texels16.data(), GL_LINEAR)) {
        throw Error(ErrorKind::Internal, "OpenGL refuses a 3D texture of " + std::to_string(n.x()) +
                                             "x" + std::to_string(n.y()) + "x" +
                                             std::to_string(n.z()) + " texels");
    }
    m.atlas = false;
    m.ranges = denseRanges(texels16, n, blockCount);
    m.codesFor.reset();
    m.brickSize = n;
    // The brick, and the blocks' codes at a byte each.
    m.volumeBytes = texels16.size() * sizeof(std::uint16_t) + m.ranges.size() / 2;
    m.factor = f;
    m.blockTexels = kRangeBlock;
    m.blocks = glm::ivec3(blockCount.x(), blockCount.y(), blockCount.z());
    // Texel i covers index voxels [min + i f, min + (i + 1) f); its centre is at
    // min + (i + 0.5) f - 0.5 in voxel-centre coordinates.
    m.texOrigin = glm::dvec3(box.min().x(), box.min().y(), box.min().z()) - glm::dvec3(0.5);
    m.texScale = 1.0 / (glm::dvec3(n.x(), n.y(), n.z()) * double(f));
    char buf[160];
    std::snprintf(buf, sizeof(buf), "brick %dx%dx%d (factor %d), %.1f MiB", n.x(), n.y(), n.z(), f,
                  mebibytes(m.volumeBytes));
    return buf;
}

void Renderer::setVolume(const Volume& volume, double iso, VolumeTexture texture,
                         std::size_t bytes) {
    const std::size_t maxTexels = std::min(std::size_t(1) << 28, bytes / 2 / sizeof(std::uint16_t));
    Impl& m = *mImpl;
    const openvdb::FloatGrid& grid = *volume.grid;
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    if (box.empty()) box = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
    float lo = grid.background(), hi = grid.background();
    if (grid.activeVoxelCount() > 0) {
        const auto ex = openvdb::tools::minMax(grid.tree());
        lo = std::min(lo, ex.min());
        hi = std::max(hi, ex.max());
    }
    if (!(hi > lo)) hi = lo + 1.0f;
    const double scale = 65535.0 / (double(hi) - double(lo));
    // Auto takes the atlas only where the dense brick would be downsampled: at factor 1 the
    // dense brick reads one texture per sample, the atlas two.
    const int factor = brickFactor(box, maxTextureSize(), std::min(maxTexels, detailTexels(grid)));
    const bool tryAtlas =
        texture == VolumeTexture::Atlas || (texture == VolumeTexture::Auto && factor > 1);
    mBrickInfo = tryAtlas ? m.uploadAtlas(grid, box, lo, scale, bytes) : std::string();
    if (mBrickInfo.empty()) mBrickInfo = m.uploadDense(grid, box, lo, scale, factor);
    const openvdb::Mat4d xf =
        grid.transform().baseMap()->getAffineMap()->getMat4();  // row vectors: p * M
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m.indexToWorld[r][c] = xf(r, c);  // glm: [column][row]
    m.worldToIndex = glm::inverse(m.indexToWorld);
    m.boxMin = glm::dvec3(box.min()[0], box.min()[1], box.min()[2]);
    m.boxMax = glm::dvec3(box.max()[0], box.max()[1], box.max()[2]);
    m.lo = lo;
    m.hi = hi;
    m.levelSet = volume.polarity == Polarity::LevelSet;
    m.minVoxel = std::min({grid.voxelSize()[0], grid.voxelSize()[1], grid.voxelSize()[2]});
    m.haveVolume = true;
    m.budget = bytes;
    m.gradients = Impl::Gradients::Stale;
    setIso(iso);
}

bool Renderer::Impl::ensureGradients() {
    if (gradients != Gradients::Stale) return gradients == Gradients::Built;
    gradients = Gradients::Unavailable;
    const std::size_t texels = std::size_t(brickSize.x()) * brickSize.y() * brickSize.z();
    if (!haveVolume || volumeBytes + 8 * texels > budget) return false;
    if (!upload3D(gradientTexture, GL_RGBA16, brickSize, GL_RGBA, GL_UNSIGNED_SHORT, nullptr,
                  GL_LINEAR)) {
        return false;
    }
    GLuint& program = gradientPrograms[atlas ? 1 : 0];
    if (!program) {
        program = fullScreenProgram(
            samplingShader(shaders::gradient_frag, atlas ? "#define ATLAS 1\n" : ""),
            atlas ? "gradient.frag (atlas)" : "gradient.frag");
    }
    GLuint fbo = 0;
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glViewport(0, 0, brickSize.x(), brickSize.y());
    glDisable(GL_DEPTH_TEST);
    glUseProgram(program);
    setSamplingUniforms(program);
    glUniform1f(glGetUniformLocation(program, "gradStep"), float(factor));
    setGradientToWorld(program);
    glUniform1f(glGetUniformLocation(program, "outside"), outside());
    if (atlas) bindTexture3D(program, "slotBlocks", 6, slotBlockTexture);
    glBindVertexArray(emptyVao);
    bool complete = true;
    for (int z = 0; z < brickSize.z() && complete; ++z) {
        glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, gradientTexture, 0, z);
        if (z == 0) complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
        glUniform1i(glGetUniformLocation(program, "layer"), z);
        if (complete) glDrawArrays(GL_TRIANGLES, 0, 3);
    }
    glBindVertexArray(0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glDeleteFramebuffers(1, &fbo);
    glActiveTexture(GL_TEXTURE0);
    if (complete) gradients = Gradients::Built;
    return complete;
}

void Renderer::setIso(double iso) { mImpl->iso = iso; }

void Renderer::Impl::ensureCodes(const RayTarget& target) {
    if (codesFor == target) return;
    const openvdb::Coord n(blocks.x, blocks.y, blocks.z);
    const std::vector<std::uint8_t> codes = blockCodes(ranges, n, target);
    if (!upload3D(codeTexture, GL_R8UI, n, GL_RED_INTEGER, GL_UNSIGNED_BYTE, codes.data(),
                  GL_NEAREST)) {
        throw Error(ErrorKind::Internal, "OpenGL refuses the volume's block codes, " +
                                             std::to_string(codes.size()) + " bytes");
    }
    codesFor = target;
}

namespace {

/// A unit vector and a sign as GL_INT_2_10_10_10_REV packs them, normalized: x, y, z in 10
/// bits each, w in 2 (w is -1, 0 or +1).
std::uint32_t packUnit(float x, float y, float z, int w) {
    const auto ten = [](float v) {
        const long q = std::lround(std::clamp(v, -1.f, 1.f) * 511.f);
        return std::uint32_t(q) & 0x3ffu;
    };
    return ten(x) | ten(y) << 10 | ten(z) << 20 | (std::uint32_t(w) & 0x3u) << 30;
}

/// One vertex of a stroke's strip: 24 bytes, two per point (one either side).
struct StrokeVertex {
    float position[3];
    float along;            ///< 0 at one end of the stroke, 1 at the other
    std::uint32_t normal;   ///< packUnit
    std::uint32_t tangent;  ///< packUnit, w the side
};

}  // namespace

void Renderer::setStrokes(const StrokeSet& set) {
    Impl& m = *mImpl;
    // Per stroke, a triangle strip: two vertices per point (strokes.vert steps them apart),
    // and a closed stroke's first point again at its end.
    std::vector<StrokeVertex> vertices;
    vertices.reserve(2 * (set.positions.size() + set.strokes.size()));
    m.strokes.clear();
    for (const Stroke& s : set.strokes) {
        if (s.count < 2) continue;
        float tmin = 1.f, tmax = -1.f;
        for (std::uint32_t i = 0; i < s.count; ++i) {
            tmin = std::min(tmin, set.texcoords[s.first + i]);
            tmax = std::max(tmax, set.texcoords[s.first + i]);
        }
        const float span = tmax > tmin ? tmax - tmin : 1.f;
        const bool loop = s.closed && s.count > 2;
        const auto point = [&](std::uint32_t i) {  // i along the stroke, wrapping when closed
            const std::uint32_t at = s.first + i % s.count;
            const std::uint32_t a = s.first + (i % s.count > 0 ? i % s.count - 1 : 0);
            const std::uint32_t b = s.first + std::min(i % s.count + 1, s.count - 1);
            openvdb::Vec3d t = set.positions[b] - set.positions[a];
            if (t.length() > 0) t.normalize();
            const openvdb::Vec3d& p = set.positions[at];
            const openvdb::Vec3f& n = set.normals[at];
            for (int side : {-1, 1}) {
                StrokeVertex v;
                v.position[0] = float(p[0]);
                v.position[1] = float(p[1]);
                v.position[2] = float(p[2]);
                v.along = (set.texcoords[at] - tmin) / span;
                v.normal = packUnit(n[0], n[1], n[2], 0);
                v.tangent = packUnit(float(t[0]), float(t[1]), float(t[2]), side);
                vertices.push_back(v);
            }
        };
        const std::uint32_t drawn = s.count + (loop ? 1 : 0);
        StrokeRange r;
        r.first = GLint(vertices.size());
        r.count = GLsizei(2 * drawn);
        for (std::uint32_t i = 0; i < drawn; ++i) point(i);
        r.cone = s.cone;
        r.anchor = glm::dvec3(set.positions[s.first][0], set.positions[s.first][1],
                              set.positions[s.first][2]);
        r.kind = s.kind;
        m.strokes.push_back(r);
    }
    glBindVertexArray(m.vao);
    glBindBuffer(GL_ARRAY_BUFFER, m.vbo);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(vertices.size() * sizeof(StrokeVertex)),
                 vertices.data(), GL_STATIC_DRAW);
    constexpr GLsizei stride = sizeof(StrokeVertex);
    const auto at = [](std::size_t bytes) { return reinterpret_cast<void*>(bytes); };
    glEnableVertexAttribArray(0);  // the position and, as w, along
    glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, at(0));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 4, GL_INT_2_10_10_10_REV, GL_TRUE, stride,
                          at(offsetof(StrokeVertex, normal)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 4, GL_INT_2_10_10_10_REV, GL_TRUE, stride,
                          at(offsetof(StrokeVertex, tangent)));
    glBindVertexArray(0);
}

void Renderer::render(const Camera& camera, const RenderSettings& s, int width, int height,
                      unsigned target) {
    Impl& m = *mImpl;
    const bool fresh = m.gradients == Impl::Gradients::Stale;
    const bool gradients = s.mode == Mode::Dvr && m.ensureGradients();
    if (gradients && fresh) {
        char buf[64];
        std::snprintf(
            buf, sizeof(buf), "; dvr gradients %.1f MiB",
            mebibytes(8 * std::size_t(m.brickSize.x()) * m.brickSize.y() * m.brickSize.z()));
        mBrickInfo += buf;
    }
    m.ensureLayer(width, height);
    const double aspect = double(width) / double(height);
    const glm::dmat4 viewProj = camera.viewProjection(aspect);
    const glm::dvec3 eye = camera.eye();
    const glm::vec3 light = glm::normalize(s.light);

    // Pass 1: the stroke layer, colour and depth.
    glBindFramebuffer(GL_FRAMEBUFFER, m.layerFbo);
    glViewport(0, 0, width, height);
    glClearColor(0.f, 0.f, 0.f, 0.f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    mDrawn = 0;
    if (s.strokes && !m.strokes.empty()) {
        m.firsts.clear();
        m.counts.clear();
        for (const StrokeRange& r : m.strokes) {
            if (r.kind == LineKind::Cross && !s.crossHatches) continue;
            if ((r.kind == LineKind::Ridge || r.kind == LineKind::Valley) && !s.featureLines)
                continue;
            if (s.cull && r.cone.cosHalfAngle > -1.f) {
                // Back-facing as a whole: every normal in the cone points away from the eye.
                const glm::dvec3 v = glm::normalize(eye - r.anchor);
                const double c = std::clamp(double(r.cone.cosHalfAngle), -1.0, 1.0);
                const double axisDotV =
                    r.cone.axis[0] * v.x + r.cone.axis[1] * v.y + r.cone.axis[2] * v.z;
                if (axisDotV < -std::sqrt(std::max(0.0, 1.0 - c * c))) continue;
            }
            m.firsts.push_back(r.first);
            m.counts.push_back(r.count);
        }
        mDrawn = m.counts.size();
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        glUseProgram(m.strokeProgram);
        const glm::mat4 vp = toFloat(viewProj);
        glUniformMatrix4fv(glGetUniformLocation(m.strokeProgram, "viewProj"), 1, GL_FALSE,
                           glm::value_ptr(vp));
        glUniform2f(glGetUniformLocation(m.strokeProgram, "viewport"),
                    0.5f * static_cast<float>(width), 0.5f * static_cast<float>(height));
        glUniform1f(glGetUniformLocation(m.strokeProgram, "width"), s.strokeWidth);
        glUniform1f(glGetUniformLocation(m.strokeProgram, "taper"), s.taper);
        glUniform3f(glGetUniformLocation(m.strokeProgram, "eye"), float(eye.x), float(eye.y),
                    float(eye.z));
        glUniform3fv(glGetUniformLocation(m.strokeProgram, "light"), 1, glm::value_ptr(light));
        glUniform3fv(glGetUniformLocation(m.strokeProgram, "frontColor"), 1,
                     glm::value_ptr(s.frontColor));
        glUniform3fv(glGetUniformLocation(m.strokeProgram, "backColor"), 1,
                     glm::value_ptr(s.backColor));
        const bool lit = s.mode == Mode::None || s.mode == Mode::Phong || s.mode == Mode::Dvr;
        glUniform1f(glGetUniformLocation(m.strokeProgram, "ambient"), lit ? 0.35f : 1.0f);
        glUniform1f(glGetUniformLocation(m.strokeProgram, "specular"), lit ? 0.3f : 0.0f);
        glUniform1f(glGetUniformLocation(m.strokeProgram, "shininess"), 20.0f);
        glBindVertexArray(m.vao);
        if (!m.counts.empty()) {
            glMultiDrawArrays(GL_TRIANGLE_STRIP, m.firsts.data(), m.counts.data(),
                              static_cast<GLsizei>(m.counts.size()));
        }
        glBindVertexArray(0);
    }

    // Pass 2: ray cast the brick and composite with the stroke layer.
    glBindFramebuffer(GL_FRAMEBUFFER, target);
    glViewport(0, 0, width, height);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_ALWAYS);
    glClear(GL_DEPTH_BUFFER_BIT);
    const Mode mode = m.haveVolume ? s.mode : Mode::None;
    const GLuint p = m.volumeProgram(mode, m.atlas, gradients);
    if (mode != Mode::None) m.ensureCodes(m.rayTarget(mode));
    glUseProgram(p);
    m.setSamplingUniforms(p);
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, m.layerColor);
    glActiveTexture(GL_TEXTURE2);
    glBindTexture(GL_TEXTURE_2D, m.layerDepth);
    bindTexture3D(p, "codes", 3, m.codeTexture);
    glUniform1f(glGetUniformLocation(p, "peakWidth"), kDvrPeakWidth);
    glUniform1f(glGetUniformLocation(p, "blockTexels"), float(m.blockTexels));
    if (gradients) bindTexture3D(p, "gradients", 5, m.gradientTexture);
    glUniform3i(glGetUniformLocation(p, "blocks"), m.blocks.x, m.blocks.y, m.blocks.z);
    glUniform1f(glGetUniformLocation(p, "factor"), float(m.factor));
    glUniform1i(glGetUniformLocation(p, "strokeColor"), 1);
    glUniform1i(glGetUniformLocation(p, "strokeDepth"), 2);
    const glm::mat4 vp = toFloat(viewProj), ivp = toFloat(glm::inverse(viewProj));
    glUniformMatrix4fv(glGetUniformLocation(p, "viewProj"), 1, GL_FALSE, glm::value_ptr(vp));
    glUniformMatrix4fv(glGetUniformLocation(p, "invViewProj"), 1, GL_FALSE, glm::value_ptr(ivp));
    const glm::mat4 w2i = toFloat(m.worldToIndex);
    glUniformMatrix4fv(glGetUniformLocation(p, "worldToIndex"), 1, GL_FALSE, glm::value_ptr(w2i));
    m.setGradientToWorld(p);
    setVec3(p, "boxMin", m.boxMin - glm::dvec3(0.5));
    setVec3(p, "boxMax", m.boxMax + glm::dvec3(0.5));
    setVec3(p, "eye", eye);
    glUniform1f(glGetUniformLocation(p, "stepIndex"), float(0.5 * m.factor));
    glUniform1f(glGetUniformLocation(p, "gradStep"), float(m.factor));
    glUniform1f(glGetUniformLocation(p, "iso"), float((m.iso - m.lo) / (m.hi - m.lo)));
    glUniform1f(glGetUniformLocation(p, "outside"), m.outside());
    glUniform3fv(glGetUniformLocation(p, "light"), 1, glm::value_ptr(light));
    glUniform1f(glGetUniformLocation(p, "toonThreshold"), s.toonThreshold);
    glUniform1f(glGetUniformLocation(p, "toonOffset"), s.toonOffset);
    glUniform1f(glGetUniformLocation(p, "silhouetteThreshold"), s.silhouetteThreshold);
    glUniform1f(glGetUniformLocation(p, "contourWidth"), s.contourWidth);
    glUniform1i(glGetUniformLocation(p, "silhouetteOverWhite"), s.silhouetteOverWhite ? 1 : 0);
    glUniform1f(glGetUniformLocation(p, "dvrOpacity"), s.dvrOpacity);
    glUniform1f(glGetUniformLocation(p, "strokeBias"), float(1.0 * m.minVoxel * m.factor));
    glUniform3fv(glGetUniformLocation(p, "background"), 1, glm::value_ptr(s.background));
    glUniform3fv(glGetUniformLocation(p, "surfaceColor"), 1, glm::value_ptr(s.surfaceColor));
    glBindVertexArray(m.emptyVao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glActiveTexture(GL_TEXTURE0);
}

Framebuffer::Framebuffer(int width, int height) : mWidth(width), mHeight(height) {
    glGenFramebuffers(1, &mFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, mFbo);
    glGenRenderbuffers(1, &mColor);
    glBindRenderbuffer(GL_RENDERBUFFER, mColor);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, mColor);
    glGenRenderbuffers(1, &mDepth);
    glBindRenderbuffer(GL_RENDERBUFFER, mDepth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, mDepth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        throw Error(ErrorKind::Internal, "the offscreen framebuffer is incomplete");
    }
}

Framebuffer::~Framebuffer() {
    glDeleteFramebuffers(1, &mFbo);
    glDeleteRenderbuffers(1, &mColor);
    glDeleteRenderbuffers(1, &mDepth);
}

std::vector<unsigned char> Framebuffer::readRgb() const {
    std::vector<unsigned char> rgba(std::size_t(mWidth) * mHeight * 4);
    glBindFramebuffer(GL_FRAMEBUFFER, mFbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, mWidth, mHeight, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    std::vector<unsigned char> rgb(std::size_t(mWidth) * mHeight * 3);
    for (int y = 0; y < mHeight; ++y) {
        const unsigned char* src = &rgba[std::size_t(mHeight - 1 - y) * mWidth * 4];
        unsigned char* dst = &rgb[std::size_t(y) * mWidth * 3];
        for (int x = 0; x < mWidth; ++x) std::memcpy(dst + 3 * x, src + 4 * x, 3);
    }
    return rgb;
}

void writePng(const std::string& path, int width, int height,
              const std::vector<unsigned char>& rgb) {
    AtomicFile file(path);
    auto write = [](void* ctx, void* data, int size) {
        static_cast<std::ofstream*>(ctx)->write(static_cast<const char*>(data), size);
    };
    if (!stbi_write_png_to_func(write, &file.stream(), width, height, 3, rgb.data(), width * 3)) {
        throw outputError("cannot encode '" + path + "' as PNG");
    }
    file.commit();
}

}  // namespace vdbhatch::view
