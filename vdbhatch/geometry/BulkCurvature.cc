#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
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

/// The leaves a block reads, span^3 of them around its own (span = 2 reach + 1), found a
/// few leaves ahead of the block so that their memory is on its way when the block is
/// gathered: the grid is far larger than the caches, and gathering waited on it for most of
/// its time. `find` probes the tree and prefetches the leaf nodes; `prefetchRows`, a leaf
/// later, reads their buffers' addresses and prefetches the rows of z the block takes.
struct LeavesAround {
    int span = 0;
    std::vector<const FloatLeaf*> leaves;  ///< null where there is no leaf
    std::vector<const float*> buffers;     ///< their values (prefetchRows)
    std::vector<float> constants;          ///< the tile or background value where no leaf
    /// Per axis, for each of the span leaves, the first and last local coordinate read.
    std::vector<int> first, last;

    void resize(int r, int reach) {
        span = 2 * reach + 1;
        const size_t count = static_cast<size_t>(span) * span * span;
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
        for (int i = 0; i < span; ++i)
            for (int j = 0; j < span; ++j)
                for (int k = 0; k < span; ++k, ++at) {
                    const Coord o =
                        origin + Coord((i - reach) * kDim, (j - reach) * kDim, (k - reach) * kDim);
                    const FloatLeaf* leaf = acc.probeConstLeaf(o);
                    leaves[at] = leaf;
                    constants[at] = leaf ? 0.0f : acc.getValue(o);
                    if (leaf) __builtin_prefetch(&leaf->buffer());
                }
    }

    void prefetchRows() {
        size_t at = 0;
        for (int i = 0; i < span; ++i)
            for (int j = 0; j < span; ++j)
                for (int k = 0; k < span; ++k, ++at) {
                    buffers[at] = leaves[at] ? leaves[at]->buffer().data() : nullptr;
                    const float* values = buffers[at];
                    if (!values) continue;
                    const size_t ui = static_cast<size_t>(i), uj = static_cast<size_t>(j),
                                 uk = static_cast<size_t>(k);
                    for (int x = first[ui]; x <= last[ui]; ++x)
                        for (int y = first[uj]; y <= last[uj]; ++y) {
                            const float* row = values + ((x << 6) | (y << 3));
                            __builtin_prefetch(row + first[uk]);
                            __builtin_prefetch(row + last[uk]);
                        }
                }
    }
};

/// Weights and scratch of the pass over one leaf. Blocks are z fastest, the leaf buffer's own
/// order, so gathering copies runs of z and every sum takes 8 voxels of z at once. The block
/// is swept one x plane at a time: z is contracted in the plane (3 kinds: d^0, d^1, d^2), then
/// y (6 kinds) into a ring of the last n planes, from which x gives the 9 first and second
/// derivatives of an output plane (the value is not needed). The scratch is then about 30 KB
/// for gauss:1, where passes over the whole block at once hold 100 KB.
struct MagnitudePass {
    int r, n, block;
    std::vector<double> w0, w1, w2;
    std::vector<float> values;             ///< the block (gatherBlockZ)
    std::vector<double> az;                ///< [3][block][8]: one plane after z
    std::vector<double> ring;              ///< [n][6][8][8]: the last n planes after y
    std::vector<const double*> tapPlanes;  ///< the ring planes of an output plane's n taps
    /// The leaves around the blocks of the next kSlots leaves (LeavesAround), one slot each.
    static constexpr int kSlots = 3;
    LeavesAround around[kSlots];
    double inverse[3][3];  ///< J^-1
    double minGradient;

    /// Leaves on each side of the block's own that it reaches into.
    int reach() const { return (r + kDim - 1) / kDim; }

    MagnitudePass(const KernelSpec& kernel, const LinearMap& map, double minGradient_)
        : minGradient(minGradient_) {
        r = kernel.voxelRadius();
        n = 2 * r + 1;
        block = kDim + 2 * r;
        voxelCentreWeights(kernel, w0, w1, w2);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) inverse[i][j] = map.inverse()(i, j);
        values.resize(static_cast<size_t>(block) * block * block);
        az.resize(3 * static_cast<size_t>(block) * kDim);
        ring.resize(static_cast<size_t>(n) * 6 * kDim * kDim);
        tapPlanes.resize(static_cast<size_t>(n));
        for (LeavesAround& a : around) a.resize(r, reach());
    }
};

/// The block^3 voxels from the leaf's origin - r, z fastest, from the leaves @a around found
/// for it: each z run is copied from a leaf's buffer or filled with the tile or background
/// value where there is no leaf.
void gatherBlockZ(const LeavesAround& around, MagnitudePass& c) {
    const int r = c.r, block = c.block;
    float* out = c.values.data();
    const int reach = c.reach(), span = around.span;
    // Block offset b along an axis lies in leaf (b - r) >> 3 (+ reach) at local (b - r) & 7.
    auto leafOf = [&](int b) { return ((b - r) >> 3) + reach; };
    auto localOf = [&](int b) { return (b - r) & 7; };
    for (int x = 0; x < block; ++x)
        for (int y = 0; y < block; ++y) {
            int z = 0;
            while (z < block) {
                const int lz = localOf(z), run = std::min(block - z, kDim - lz);
                const size_t at =
                    (static_cast<size_t>(leafOf(x)) * span + leafOf(y)) * span + leafOf(z);
                if (const float* buf = around.buffers[at]) {
                    const float* from = buf + ((localOf(x) << 6) | (localOf(y) << 3) | lz);
                    std::memcpy(out, from, sizeof(float) * static_cast<size_t>(run));
                } else {
                    std::fill(out, out + run, around.constants[at]);
                }
                out += run;
                z += run;
            }
        }
}

/// From the 9 index-space derivatives of 8 voxels (gx gy gz hxx hyy hzz hxy hxz hyz) to
/// |gradient| and |mean curvature| in world space, from the closed form of the mean curvature
/// rather than the principal curvatures (which the statistics do not need).
inline __attribute__((always_inline)) void worldMagnitudes(const MagnitudePass& c,
                                                           const double (&t)[9][kDim],
                                                           float* gradient, float* meanCurvature) {
    double g[3][kDim], h[3][3][kDim];
    const int hi[3][3] = {{3, 6, 7}, {6, 4, 8}, {7, 8, 5}};
    // g_w = J^-T g and H_w = J^-T H J^-1 (LinearMap::toWorld); J^-1 is diagonal for scale maps.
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
                for (int z = 0; z < kDim; ++z) hj[a][j][z] += t[hi[a][l]][z] * m;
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

/// The passes and the magnitudes for one gathered block, plane by plane (MagnitudePass), with
/// N taps (0: c.n, known at run time).
///
/// The block's values are taken less the value at its centre: the derivative weights sum to
/// zero, so this changes no derivative, but the products summed are then of the size of the
/// field's variation rather than of its level. Where the field is nearly flat at a large value
/// (a plateau in the tail of the kernel from an edge), the gradient is a small difference of
/// large products, and the mean curvature (|H| / |g|, ill-conditioned there) keeps its digits.
///
/// Each lane adds its taps in order j = 0 .. n-1, so the values do not depend on the thread,
/// the order of leaves or N; the two clones may differ in the last bit (the AVX2 one fuses
/// multiply and add).
template <int N>
inline __attribute__((always_inline)) void magnitudePassesOf(MagnitudePass& c,
                                                             LeafMagnitudes& out) {
    const int n = N > 0 ? N : c.n, r = (n - 1) / 2, block = kDim + n - 1;
    const double* w0 = c.w0.data();
    const double* w1 = c.w1.data();
    const double* w2 = c.w2.data();
    const size_t centre = (static_cast<size_t>(r + kDim / 2) * block + r + kDim / 2) * block +
                          static_cast<size_t>(r + kDim / 2);
    const double offset = std::isfinite(c.values[centre]) ? double(c.values[centre]) : 0.0;
    const size_t azStride = static_cast<size_t>(block) * kDim;  // kinds in az
    constexpr size_t kPlane = kDim * kDim;                      // kinds in a ring plane
    for (int x = 0; x < block; ++x) {
        // z: az[k][y*8 + z] for this plane, both halves of a row at once (6 sums in flight).
        for (int y = 0; y < block; ++y) {
            const float* row = c.values.data() + (static_cast<size_t>(x) * block + y) * block;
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
        // y: ring[x % n][k][y*8 + z], k = 0:(z0,y0) 1:(z0,y1) 2:(z0,y2) 3:(z1,y0) 4:(z1,y1)
        // 5:(z2,y0).
        double* plane = c.ring.data() + static_cast<size_t>(x % n) * 6 * kPlane;
        for (int y = 0; y < kDim; ++y)
            for (int h = 0; h < kDim; h += 4) {
                // Named sums, not an array: an array of vectors indexed in a loop lives on
                // the stack.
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
        if (x < n - 1) continue;
        // x: output plane xo from ring planes xo .. xo + n - 1, then world space. The planes'
        // places in the ring are found once per output plane, not per tap.
        const int xo = x - (n - 1);
        const double** taps = c.tapPlanes.data();
        for (int j = 0; j < n; ++j)
            taps[j] = c.ring.data() + static_cast<size_t>((xo + j) % n) * 6 * kPlane;
        for (int y = 0; y < kDim; ++y) {
            double rows[9][kDim];  // gx gy gz hxx hyy hzz hxy hxz hyz (index space)
            for (int h = 0; h < kDim; h += 4) {
                Quad t0, t1, t2, t3, t4, t5, t6, t7, t8;
                const size_t at = static_cast<size_t>(y) * kDim + h;
                forTaps<N>(n, [&](auto first, int j) {
                    constexpr bool kFirst = decltype(first)::value;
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
            worldMagnitudes(c, rows, out.gradient + ((xo << 6) | (y << 3)),
                            out.meanCurvature + ((xo << 6) | (y << 3)));
        }
    }
}

/// magnitudePassesOf for the kernels' own tap counts (central and the cubics 3, bspline-qi and
/// catmull-rom 5, gauss:1 7), each cloned for the CPU; other Gaussians take the count at run
/// time.
VDBHATCH_HOT_CLONES void magnitudePasses3(MagnitudePass& c, LeafMagnitudes& out) {
    magnitudePassesOf<3>(c, out);
}
VDBHATCH_HOT_CLONES void magnitudePasses5(MagnitudePass& c, LeafMagnitudes& out) {
    magnitudePassesOf<5>(c, out);
}
VDBHATCH_HOT_CLONES void magnitudePasses7(MagnitudePass& c, LeafMagnitudes& out) {
    magnitudePassesOf<7>(c, out);
}
VDBHATCH_HOT_CLONES void magnitudePassesAny(MagnitudePass& c, LeafMagnitudes& out) {
    magnitudePassesOf<0>(c, out);
}

void magnitudePasses(MagnitudePass& c, LeafMagnitudes& out) {
    switch (c.n) {
        case 3:
            return magnitudePasses3(c, out);
        case 5:
            return magnitudePasses5(c, out);
        case 7:
            return magnitudePasses7(c, out);
        default:
            return magnitudePassesAny(c, out);
    }
}

}  // namespace

void forEachLeafMagnitudes(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const LeafMagnitudes&)>& visit) {
    const openvdb::FloatGrid& grid = *volume.grid;
    const LinearMap map(grid.transform());
    const double minGradient = CurvatureOptions::forVolume(volume).minGradient;
    openvdb::tree::LeafManager<const openvdb::FloatGrid::TreeType> leaves(grid.tree());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.leafCount()), [&](const auto& range) {
        MagnitudePass pass(kernel, map, minGradient);
        auto acc = grid.getConstAccessor();
        LeafMagnitudes out;
        // A pipeline of kSlots leaves: the leaves around leaf li + 2 are found, those around
        // li + 1 have their rows prefetched, and leaf li is computed (LeavesAround).
        constexpr size_t kSlots = MagnitudePass::kSlots;
        auto slot = [&](size_t li) -> LeavesAround& { return pass.around[li % kSlots]; };
        const size_t begin = range.begin(), end = range.end();
        for (size_t li = begin; li < std::min(end, begin + 2); ++li)
            slot(li).find(acc, leaves.leaf(li).origin());
        slot(begin).prefetchRows();
        for (size_t li = begin; li != end; ++li) {
            if (li + 2 < end) slot(li + 2).find(acc, leaves.leaf(li + 2).origin());
            if (li + 1 < end) slot(li + 1).prefetchRows();
            const FloatLeaf& leaf = leaves.leaf(li);
            gatherBlockZ(slot(li), pass);
            magnitudePasses(pass, out);
            visit(leaf, out);
        }
    });
}

}  // namespace vdbhatch
