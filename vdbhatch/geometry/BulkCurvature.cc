#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <vdbhatch/geometry/BulkCurvature.h>
#include <vdbhatch/util/Clones.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

namespace vdbhatch {

using openvdb::Coord;

void forEachLeafCurvature(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const CurvatureValues*)>& visit) {
    const CurvatureOptions options = CurvatureOptions::forVolume(volume);
    forEachLeafDerivatives(*volume.grid, kernel, [&](const FloatLeaf& leaf, const Derivatives* d) {
        std::array<CurvatureValues, FloatLeaf::SIZE> c;
        for (auto it = leaf.getValueMask().beginOn(); it; ++it) {
            c[it.pos()] = principalCurvatureValues(d[it.pos()], volume.polarity, options);
        }
        visit(leaf, c.data());
    });
}

namespace {

constexpr int kDim = FloatLeaf::DIM;

/// Where H_ij lies among the 9 index-space derivatives (gx gy gz hxx hyy hzz hxy hxz hyz).
constexpr int kHessianAt[3][3] = {{3, 6, 7}, {6, 4, 8}, {7, 8, 5}};

/// The leaves around one leaf column of a run (MagnitudePass): span x span of them in y and
/// z (span = 2 reach + 1), the column's own in the middle. They are found a column ahead of
/// the planes that read them, and their rows are prefetched, since the grid is far larger than
/// the caches and gathering waited on memory for most of its time: `find` probes the tree and
/// prefetches the leaf nodes; `prefetchRows`, a column later, reads the buffers' addresses and
/// prefetches the rows of z the planes take.
struct LeafColumn {
    int span = 0;
    std::vector<const FloatLeaf*> leaves;  ///< [y][z]; null where there is no leaf
    std::vector<const float*> buffers;     ///< their values (prefetchRows)
    std::vector<float> constants;          ///< the tile or background value where no leaf
    /// Per axis (y, z), for each of the span leaves, the first and last local coordinate read.
    std::vector<int> first, last;

    void resize(int r, int reach) {
        span = 2 * reach + 1;
        const size_t count = static_cast<size_t>(span) * span;
        leaves.resize(count);
        buffers.resize(count);
        constants.resize(count);
        first.assign(static_cast<size_t>(span), kDim);
        last.assign(static_cast<size_t>(span), -1);
        // Block offset b (0 .. 8 + 2r - 1) lies in leaf (b - r) >> 3 (+ reach) at (b - r) & 7.
        for (int b = 0; b < kDim + 2 * r; ++b) {
            const size_t l = static_cast<size_t>(((b - r) >> 3) + reach);
            first[l] = std::min(first[l], (b - r) & 7);
            last[l] = std::max(last[l], (b - r) & 7);
        }
    }

    void find(openvdb::FloatGrid::ConstAccessor& acc, const Coord& origin) {
        const int reach = span / 2;
        size_t at = 0;
        for (int j = 0; j < span; ++j)
            for (int k = 0; k < span; ++k, ++at) {
                const Coord o = origin + Coord(0, (j - reach) * kDim, (k - reach) * kDim);
                const FloatLeaf* leaf = acc.probeConstLeaf(o);
                leaves[at] = leaf;
                constants[at] = leaf ? 0.0f : acc.getValue(o);
                if (leaf) __builtin_prefetch(&leaf->buffer());
            }
    }

    void prefetchRows() {
        size_t at = 0;
        for (int j = 0; j < span; ++j)
            for (int k = 0; k < span; ++k, ++at) {
                buffers[at] = leaves[at] ? leaves[at]->buffer().data() : nullptr;
                const float* values = buffers[at];
                if (!values) continue;
                const size_t uj = static_cast<size_t>(j), uk = static_cast<size_t>(k);
                for (int x = 0; x < kDim; ++x)
                    for (int y = first[uj]; y <= last[uj]; ++y) {
                        const float* row = values + ((x << 6) | (y << 3));
                        __builtin_prefetch(row + first[uk]);
                        __builtin_prefetch(row + last[uk]);
                    }
            }
    }
};

struct MagnitudePass;

/// The passes of MagnitudePass for one kernel size, each compiled for the CPU
/// (magnitudePassesFor).
struct MagnitudeKernels {
    /// Gathers local x plane @a x of @a column (gatherPlane), then z and y over it, into ring
    /// plane @a slot.
    void (*planePasses)(MagnitudePass& c, const LeafColumn& column, int x, int slot);
    /// x over the n ring planes from slot @a first, then world space, into local x plane
    /// @a x of @a out.
    void (*outputPlane)(MagnitudePass& c, int first, int x, LeafMagnitudes& out);
};

MagnitudeKernels magnitudePassesFor(int n);

/// Weights and scratch of the passes over one run of leaves: leaves side by side along x,
/// swept one x plane at a time, so that the planes of the kernel's reach on each side are
/// shared by the leaves beside each other rather than gathered and summed again for each.
/// Planes are z fastest, the leaf buffer's own order, so gathering copies runs of z and every
/// sum takes 8 voxels of z at once. In a plane z is contracted (3 kinds: d^0, d^1, d^2), then
/// y (6 kinds) into a ring of the last n planes, from which x gives the 9 first and second
/// derivatives of an output plane (the value is not needed).
struct MagnitudePass {
    int r, n, block;
    std::vector<double> w0, w1, w2;
    std::vector<float> plane;              ///< [block][block]: one gathered x plane (gatherPlane)
    std::vector<double> az;                ///< [3][block][8]: the plane after z
    std::vector<double> ring;              ///< [n][6][8][8]: the last n planes after y
    std::vector<const double*> tapPlanes;  ///< the ring planes of an output plane's n taps
    /// The leaf columns of the next kSlots columns of a run (LeafColumn), one slot each.
    static constexpr int kSlots = 3;
    LeafColumn columns[kSlots];
    double offset = 0.0;   ///< subtracted from every value of the run (planePasses)
    double inverse[3][3];  ///< J^-1
    bool diagonal;         ///< J^-1 is diagonal (a scale map)
    double minGradient;
    MagnitudeKernels kernels;

    /// Leaves on each side of a leaf that its block reaches into.
    int reach() const { return (r + kDim - 1) / kDim; }

    MagnitudePass(const KernelSpec& kernel, const LinearMap& map, double minGradient_)
        : minGradient(minGradient_) {
        r = kernel.voxelRadius();
        n = 2 * r + 1;
        block = kDim + 2 * r;
        voxelCentreWeights(kernel, w0, w1, w2);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) inverse[i][j] = map.inverse()(i, j);
        diagonal = inverse[0][1] == 0.0 && inverse[0][2] == 0.0 && inverse[1][0] == 0.0 &&
                   inverse[1][2] == 0.0 && inverse[2][0] == 0.0 && inverse[2][1] == 0.0;
        plane.resize(static_cast<size_t>(block) * block);
        az.resize(3 * static_cast<size_t>(block) * kDim);
        ring.resize(static_cast<size_t>(n) * 6 * kDim * kDim);
        tapPlanes.resize(static_cast<size_t>(n));
        for (LeafColumn& column : columns) column.resize(r, reach());
        kernels = magnitudePassesFor(n);
    }
};

/// worldMagnitudes' transform for any J^-1.
inline __attribute__((always_inline)) void generalWorldDerivatives(const MagnitudePass& c,
                                                                   const double (&t)[9][kDim],
                                                                   double (&g)[3][kDim],
                                                                   double (&h)[3][3][kDim]) {
    for (int i = 0; i < 3; ++i) {
        for (int z = 0; z < kDim; ++z) g[i][z] = 0.0;
        for (int k = 0; k < 3; ++k) {
            const double m = c.inverse[k][i];
            if (m == 0.0) continue;
            for (int z = 0; z < kDim; ++z) g[i][z] += m * t[k][z];
        }
    }
    double hj[3][3][kDim];  // H J^-1
    for (int a = 0; a < 3; ++a)
        for (int j = 0; j < 3; ++j) {
            for (int z = 0; z < kDim; ++z) hj[a][j][z] = 0.0;
            for (int l = 0; l < 3; ++l) {
                const double m = c.inverse[l][j];
                if (m == 0.0) continue;
                for (int z = 0; z < kDim; ++z) hj[a][j][z] += t[kHessianAt[a][l]][z] * m;
            }
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            for (int z = 0; z < kDim; ++z) h[i][j][z] = 0.0;
            for (int a = 0; a < 3; ++a) {
                const double m = c.inverse[a][i];
                if (m == 0.0) continue;
                for (int z = 0; z < kDim; ++z) h[i][j][z] += m * hj[a][j][z];
            }
        }
}

/// |g| and |mean curvature| of 8 voxels from their world-space derivatives.
inline __attribute__((always_inline)) void meanCurvatureMagnitudes(const MagnitudePass& c,
                                                                   const double (&g)[3][kDim],
                                                                   const double (&h)[3][3][kDim],
                                                                   float* gradient,
                                                                   float* meanCurvature) {
    constexpr double kFloatMax = std::numeric_limits<float>::max();
    for (int z = 0; z < kDim; ++z) {
        const double g2 = g[0][z] * g[0][z] + g[1][z] * g[1][z] + g[2][z] * g[2][z];
        const double gl = std::sqrt(g2);
        const double gHg = g[0][z] * (h[0][0][z] * g[0][z] + 2.0 * h[0][1][z] * g[1][z]) +
                           g[1][z] * (h[1][1][z] * g[1][z] + 2.0 * h[1][2][z] * g[2][z]) +
                           g[2][z] * (h[2][2][z] * g[2][z] + 2.0 * h[0][2][z] * g[0][z]);
        // Mean curvature: half the Hessian's trace across the normal, over |g|.
        const double mean = std::abs(0.5 * (h[0][0][z] + h[1][1][z] + h[2][2][z] - gHg / g2) / gl);
        // Selections without branches (bitwise &), so the loop runs as vectors; NaN fails
        // every comparison and so gives 0, as infinity does.
        const bool finiteGradient = gl <= kFloatMax;
        const bool curved = (gl > c.minGradient) & finiteGradient & (mean <= kFloatMax);
        gradient[z] = static_cast<float>(finiteGradient ? gl : 0.0);
        meanCurvature[z] = static_cast<float>(curved ? mean : 0.0);
    }
}

/// From the 9 index-space derivatives of 8 voxels (gx gy gz hxx hyy hzz hxy hxz hyz) to
/// |gradient| and |mean curvature| in world space, from the closed form of the mean curvature
/// rather than the principal curvatures (which the statistics do not need).
inline __attribute__((always_inline)) void worldMagnitudes(const MagnitudePass& c,
                                                           const double (&t)[9][kDim],
                                                           float* gradient, float* meanCurvature) {
    double g[3][kDim], h[3][3][kDim];
    // g_w = J^-T g and H_w = J^-T H J^-1 (LinearMap::toWorld). J^-1 is diagonal for scale
    // maps, the usual case: g_i = m_i g_i and H_ij = m_i (H_ij m_j), the products
    // generalWorldDerivatives forms when it skips the zero terms, in the same order.
    if (c.diagonal) {
        const double m[3] = {c.inverse[0][0], c.inverse[1][1], c.inverse[2][2]};
        for (int i = 0; i < 3; ++i) {
            for (int z = 0; z < kDim; ++z) g[i][z] = m[i] * t[i][z];
            for (int j = 0; j < 3; ++j)
                for (int z = 0; z < kDim; ++z) h[i][j][z] = m[i] * (t[kHessianAt[i][j]][z] * m[j]);
        }
    } else {
        generalWorldDerivatives(c, t, g, h);
    }
    meanCurvatureMagnitudes(c, g, h, gradient, meanCurvature);
}

/// Four voxels of z in double: one AVX register (two SSE ones in the baseline clone). A row of
/// 8 is summed as two of these, each sum's taps held in registers. Written as a vector type
/// because the compiler, left to itself, unrolled the voxels and vectorized the taps instead,
/// as an in-order reduction (1.7 times slower); and each sum is set by its first tap, since
/// sums zeroed first lived in memory (docs/SCALE.md, "The statistics hierarchy's cost").
typedef double Quad __attribute__((vector_size(32)));

inline __attribute__((always_inline)) void loadQuad(Quad& v, const double* p) {
    std::memcpy(&v, p, sizeof(v));
}

/// Four floats of a gathered row, widened, less @a offset (exact: two floats' difference
/// fits a double).
inline __attribute__((always_inline)) void loadQuad(Quad& v, const float* p, double offset) {
    for (int i = 0; i < 4; ++i) v[i] = double(p[i]) - offset;
}

inline __attribute__((always_inline)) void storeQuad(double* p, const Quad& v) {
    std::memcpy(p, &v, sizeof(v));
}

/// One tap of a sum, lane by lane: the first sets it (0 + w v is w v, so nothing is zeroed
/// first), the others add to it.
template <bool First>
inline __attribute__((always_inline)) void addTap(Quad& s, double w, const Quad& v) {
    if constexpr (First) {
        s = w * v;
    } else {
        s += w * v;
    }
}

template <class Body, int... J>
inline __attribute__((always_inline)) void forLaterTaps(Body& body,
                                                        std::integer_sequence<int, J...>) {
    (body(std::false_type{}, J + 1), ...);
}

/// Runs @a body(first, j) for the taps j = 0 .. n-1, the first with std::true_type. With a
/// tap count known at compile time (N > 0) the taps are unrolled, so each weight is a
/// constant offset and the sums stay in registers.
template <int N, class Body>
inline __attribute__((always_inline)) void forTaps(int n, Body body) {
    body(std::true_type{}, 0);
    if constexpr (N > 0) {
        forLaterTaps(body, std::make_integer_sequence<int, N - 1>{});
    } else {
        for (int j = 1; j < n; ++j) body(std::false_type{}, j);
    }
}

/// Local x plane @a x of @a column's leaves, block x block voxels from the column's origin
/// - r in y and z, z fastest: each z run is copied from a leaf's buffer or filled with the
/// tile or background value where there is no leaf. With N taps known at compile time (N > 0)
/// the runs' lengths are constants, so the copies are a few fixed moves.
template <int N>
inline __attribute__((always_inline)) void gatherPlane(const LeafColumn& column, int x,
                                                       MagnitudePass& c) {
    const int r = N > 0 ? (N - 1) / 2 : c.r, block = kDim + 2 * r;
    float* out = c.plane.data();
    const int reach = c.reach(), span = column.span;
    // Block offset b along an axis lies in leaf (b - r) >> 3 (+ reach) at local (b - r) & 7.
    auto leafOf = [&](int b) { return ((b - r) >> 3) + reach; };
    auto localOf = [&](int b) { return (b - r) & 7; };
    for (int y = 0; y < block; ++y) {
        int z = 0;
        while (z < block) {
            const int lz = localOf(z), run = std::min(block - z, kDim - lz);
            const size_t at = static_cast<size_t>(leafOf(y)) * span + leafOf(z);
            if (const float* buf = column.buffers[at]) {
                const float* from = buf + ((x << 6) | (localOf(y) << 3) | lz);
                std::memcpy(out, from, sizeof(float) * static_cast<size_t>(run));
            } else {
                std::fill(out, out + run, column.constants[at]);
            }
            out += run;
            z += run;
        }
    }
}

/// z and y over the gathered plane into ring plane @a slot, with N taps (0: c.n, known at run
/// time).
///
/// The run's values are taken less c.offset, the value at the centre of its first leaf: the
/// derivative weights sum to zero, so this changes no derivative, but the products summed are
/// then of the size of the field's variation rather than of its level, which keeps the digits
/// of the mean curvature (|H| / |g|) where the field is nearly flat at a large value.
///
/// Each lane adds its taps in order j = 0 .. n-1, so the values do not depend on the thread,
/// the order of runs or N; the two clones may differ in the last bit (the AVX2 one fuses
/// multiply and add).
template <int N>
inline __attribute__((always_inline)) void planePassesOf(MagnitudePass& c, int slot) {
    const int n = N > 0 ? N : c.n, block = kDim + n - 1;
    const double* w0 = c.w0.data();
    const double* w1 = c.w1.data();
    const double* w2 = c.w2.data();
    const double offset = c.offset;
    const size_t azStride = static_cast<size_t>(block) * kDim;  // kinds in az
    constexpr size_t kPlane = kDim * kDim;                      // kinds in a ring plane
    // z: az[k][y*8 + z], both halves of a row at once (6 sums in flight).
    for (int y = 0; y < block; ++y) {
        const float* row = c.plane.data() + static_cast<size_t>(y) * block;
        Quad s0, s1, s2, t0, t1, t2;
        forTaps<N>(n, [&](auto first, int j) {
            constexpr bool kFirst = decltype(first)::value;
            Quad v, u;
            loadQuad(v, row + j, offset);
            loadQuad(u, row + 4 + j, offset);
            addTap<kFirst>(s0, w0[j], v);
            addTap<kFirst>(s1, w1[j], v);
            addTap<kFirst>(s2, w2[j], v);
            addTap<kFirst>(t0, w0[j], u);
            addTap<kFirst>(t1, w1[j], u);
            addTap<kFirst>(t2, w2[j], u);
        });
        double* a = c.az.data() + static_cast<size_t>(y) * kDim;
        storeQuad(a, s0);
        storeQuad(a + 4, t0);
        storeQuad(a + azStride, s1);
        storeQuad(a + azStride + 4, t1);
        storeQuad(a + 2 * azStride, s2);
        storeQuad(a + 2 * azStride + 4, t2);
    }
    // y: ring[slot][k][y*8 + z], k = 0:(z0,y0) 1:(z0,y1) 2:(z0,y2) 3:(z1,y0) 4:(z1,y1)
    // 5:(z2,y0).
    double* plane = c.ring.data() + static_cast<size_t>(slot) * 6 * kPlane;
    for (int y = 0; y < kDim; ++y)
        for (int h = 0; h < kDim; h += 4) {
            // Named sums, not an array: an array of vectors indexed in a loop lives on the
            // stack.
            Quad s0, s1, s2, s3, s4, s5;
            forTaps<N>(n, [&](auto first, int j) {
                constexpr bool kFirst = decltype(first)::value;
                const double* a = c.az.data() + static_cast<size_t>(y + j) * kDim + h;
                Quad a0, a1, a2;
                loadQuad(a0, a);
                loadQuad(a1, a + azStride);
                loadQuad(a2, a + 2 * azStride);
                addTap<kFirst>(s0, w0[j], a0);
                addTap<kFirst>(s1, w1[j], a0);
                addTap<kFirst>(s2, w2[j], a0);
                addTap<kFirst>(s3, w0[j], a1);
                addTap<kFirst>(s4, w1[j], a1);
                addTap<kFirst>(s5, w0[j], a2);
            });
            double* to = plane + y * kDim + h;
            storeQuad(to, s0);
            storeQuad(to + kPlane, s1);
            storeQuad(to + 2 * kPlane, s2);
            storeQuad(to + 3 * kPlane, s3);
            storeQuad(to + 4 * kPlane, s4);
            storeQuad(to + 5 * kPlane, s5);
        }
}

/// x over the ring planes first .. first + n - 1 (mod n), then world space, into local x
/// plane @a x of @a out, with N taps as planePassesOf.
template <int N>
inline __attribute__((always_inline)) void outputPlaneOf(MagnitudePass& c, int first, int x,
                                                         LeafMagnitudes& out) {
    const int n = N > 0 ? N : c.n;
    const double* w0 = c.w0.data();
    const double* w1 = c.w1.data();
    const double* w2 = c.w2.data();
    constexpr size_t kPlane = kDim * kDim;
    // The planes' places in the ring, found once per output plane, not per tap.
    const double** taps = c.tapPlanes.data();
    for (int j = 0; j < n; ++j)
        taps[j] = c.ring.data() + static_cast<size_t>((first + j) % n) * 6 * kPlane;
    for (int y = 0; y < kDim; ++y) {
        double rows[9][kDim];  // gx gy gz hxx hyy hzz hxy hxz hyz (index space)
        for (int h = 0; h < kDim; h += 4) {
            Quad t0, t1, t2, t3, t4, t5, t6, t7, t8;
            const size_t at = static_cast<size_t>(y) * kDim + h;
            forTaps<N>(n, [&](auto tap, int j) {
                constexpr bool kFirst = decltype(tap)::value;
                const double* in = taps[j] + at;
                Quad b0, b1, b2, b3, b4, b5;
                loadQuad(b0, in);
                loadQuad(b1, in + kPlane);
                loadQuad(b2, in + 2 * kPlane);
                loadQuad(b3, in + 3 * kPlane);
                loadQuad(b4, in + 4 * kPlane);
                loadQuad(b5, in + 5 * kPlane);
                addTap<kFirst>(t0, w1[j], b0);
                addTap<kFirst>(t1, w0[j], b1);
                addTap<kFirst>(t2, w0[j], b3);
                addTap<kFirst>(t3, w2[j], b0);
                addTap<kFirst>(t4, w0[j], b2);
                addTap<kFirst>(t5, w0[j], b5);
                addTap<kFirst>(t6, w1[j], b1);
                addTap<kFirst>(t7, w1[j], b3);
                addTap<kFirst>(t8, w0[j], b4);
            });
            storeQuad(rows[0] + h, t0);
            storeQuad(rows[1] + h, t1);
            storeQuad(rows[2] + h, t2);
            storeQuad(rows[3] + h, t3);
            storeQuad(rows[4] + h, t4);
            storeQuad(rows[5] + h, t5);
            storeQuad(rows[6] + h, t6);
            storeQuad(rows[7] + h, t7);
            storeQuad(rows[8] + h, t8);
        }
        worldMagnitudes(c, rows, out.gradient + ((x << 6) | (y << 3)),
                        out.meanCurvature + ((x << 6) | (y << 3)));
    }
}

/// The passes for the kernels' own tap counts (central and the cubics 3, bspline-qi and
/// catmull-rom 5, gauss:1 7), each cloned for the CPU; other Gaussians take the count at run
/// time.
template <int N>
struct MagnitudeKernelsOf {
    VDBHATCH_HOT_CLONES static void planePasses(MagnitudePass& c, const LeafColumn& column, int x,
                                                int slot) {
        gatherPlane<N>(column, x, c);
        planePassesOf<N>(c, slot);
    }
    VDBHATCH_HOT_CLONES static void outputPlane(MagnitudePass& c, int first, int x,
                                                LeafMagnitudes& out) {
        outputPlaneOf<N>(c, first, x, out);
    }
    static MagnitudeKernels get() { return {&planePasses, &outputPlane}; }
};

MagnitudeKernels magnitudePassesFor(int n) {
    switch (n) {
        case 3:
            return MagnitudeKernelsOf<3>::get();
        case 5:
            return MagnitudeKernelsOf<5>::get();
        case 7:
            return MagnitudeKernelsOf<7>::get();
        default:
            return MagnitudeKernelsOf<0>::get();
    }
}

/// Leaves side by side along x (the same y and z, x 8 apart), in the order the sweep visits
/// them: sorted by y, z, then x, so each run is consecutive.
struct LeafRuns {
    std::vector<const FloatLeaf*> leaves;
    std::vector<std::pair<size_t, size_t>> runs;  ///< [first, last) in leaves

    explicit LeafRuns(const openvdb::FloatGrid::TreeType& tree) {
        openvdb::tree::LeafManager<const openvdb::FloatGrid::TreeType> manager(tree);
        leaves.reserve(manager.leafCount());
        for (size_t i = 0; i < manager.leafCount(); ++i) leaves.push_back(&manager.leaf(i));
        // Origins are distinct, so the order is one for any thread count.
        tbb::parallel_sort(leaves.begin(), leaves.end(),
                           [](const FloatLeaf* a, const FloatLeaf* b) {
                               return sweepsBefore(a->origin(), b->origin());
                           });
        for (size_t i = 0; i < leaves.size(); ++i) {
            const bool follows =
                i > 0 && leaves[i]->origin() == leaves[i - 1]->origin() + Coord(kDim, 0, 0);
            if (follows) {
                runs.back().second = i + 1;
            } else {
                runs.emplace_back(i, i + 1);
            }
        }
    }
};

/// The magnitudes of the leaves [first, last) of a run, plane by plane, each leaf visited
/// once its 8 planes are out.
void sweepRun(const LeafRuns& all, size_t first, size_t last,
              openvdb::FloatGrid::ConstAccessor& acc, MagnitudePass& c, LeafMagnitudes& out,
              const std::function<void(const FloatLeaf&, const LeafMagnitudes&)>& visit) {
    const int r = c.r, n = c.n;
    const Coord origin = all.leaves[first]->origin();
    const float centre = all.leaves[first]->getValue(FloatLeaf::coordToOffset(Coord(4, 4, 4)));
    c.offset = std::isfinite(centre) ? double(centre) : 0.0;
    const int count = static_cast<int>(last - first);
    const int planes = kDim * count + 2 * r;
    // Plane p lies in the leaf column (p - r) >> 3 at local x (p - r) & 7; the columns run
    // from -reach to count + reach - 1, each in slot (column + reach) % kSlots, found two
    // columns ahead and prefetched one ahead (LeafColumn).
    const int reach = c.reach(), columnEnd = count + reach;
    auto slot = [&](int column) -> LeafColumn& {
        return c.columns[(column + reach) % MagnitudePass::kSlots];
    };
    auto find = [&](int column) {
        if (column < columnEnd) slot(column).find(acc, origin + Coord(kDim * column, 0, 0));
    };
    find(-reach);
    find(-reach + 1);
    slot(-reach).prefetchRows();
    for (int p = 0; p < planes; ++p) {
        const int column = (p - r) >> 3, x = (p - r) & 7;
        if (p == 0 || x == 0) {
            find(column + 2);
            if (column + 1 < columnEnd) slot(column + 1).prefetchRows();
        }
        c.kernels.planePasses(c, slot(column), x, p % n);
        if (p < n - 1) continue;
        const int xo = p - (n - 1);  // the output plane, from ring planes xo .. xo + n - 1
        c.kernels.outputPlane(c, xo % n, xo & 7, out);
        if ((xo & 7) == kDim - 1) visit(*all.leaves[first + static_cast<size_t>(xo >> 3)], out);
    }
}

}  // namespace

void forEachLeafMagnitudes(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const LeafMagnitudes&)>& visit) {
    const openvdb::FloatGrid& grid = *volume.grid;
    const LinearMap map(grid.transform());
    const double minGradient = CurvatureOptions::forVolume(volume).minGradient;
    const LeafRuns runs(grid.tree());
    // Four phases by the parity of a run's leaf y and z (origin / 8), one after the other: the
    // runs of a phase lie two or more leaves apart in y or z (the header's promise).
    std::vector<size_t> phases[4];
    for (size_t i = 0; i < runs.runs.size(); ++i) {
        const Coord& o = runs.leaves[runs.runs[i].first]->origin();
        phases[((o[1] >> 3) & 1) * 2 + ((o[2] >> 3) & 1)].push_back(i);
    }
    for (const std::vector<size_t>& phase : phases) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, phase.size()), [&](const auto& range) {
            MagnitudePass pass(kernel, map, minGradient);
            auto acc = grid.getConstAccessor();
            LeafMagnitudes out;
            for (size_t i = range.begin(); i != range.end(); ++i) {
                const std::pair<size_t, size_t>& run = runs.runs[phase[i]];
                sweepRun(runs, run.first, run.second, acc, pass, out, visit);
            }
        });
    }
}

}  // namespace vdbhatch
