#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/util/Clones.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

namespace vdbhatch {

using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::math::Mat3d;

LinearMap::LinearMap(const openvdb::math::Transform& transform) {
    mOrigin = transform.indexToWorld(Vec3d(0.0));
    for (int c = 0; c < 3; ++c) {
        Vec3d e(0.0);
        e[c] = 1.0;
        const Vec3d col = transform.indexToWorld(e) - mOrigin;
        for (int r = 0; r < 3; ++r) mJac(r, c) = col[r];
    }
    mInv = mJac.inverse();
    mInvT = mInv.transpose();
    mMinVoxel = std::min({mJac.col(0).length(), mJac.col(1).length(), mJac.col(2).length()});
    mDiagonal = true;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            if (r != c && mJac(r, c) != 0.0) mDiagonal = false;
        }
        mInvScale[r] = mInv(r, r);
    }
}

void LinearMap::toWorld(Derivatives& d) const {
    if (mDiagonal) {
        for (int r = 0; r < 3; ++r) {
            d.gradient[r] *= mInvScale[r];
            for (int c = 0; c < 3; ++c) d.hessian(r, c) *= mInvScale[r] * mInvScale[c];
        }
        return;
    }
    d.gradient = mInvT * d.gradient;
    d.hessian = mInvT * d.hessian * mInv;
}

double Derivatives3::along(const Vec3d& a) const {
    double sum = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) sum += third[i][j][k] * a[i] * a[j] * a[k];
    return sum;
}

void LinearMap::toWorld(Derivatives3& d) const {
    toWorld(static_cast<Derivatives&>(d));
    if (mDiagonal) {
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                for (int c = 0; c < 3; ++c)
                    d.third[a][b][c] *= mInvScale[a] * mInvScale[b] * mInvScale[c];
        return;
    }
    // d/dw_a = sum_i mInv(i, a) d/dx_i, applied to each of the three indices.
    double t[3][3][3];
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
            for (int c = 0; c < 3; ++c) {
                double sum = 0.0;
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j)
                        for (int k = 0; k < 3; ++k)
                            sum += mInv(i, a) * mInv(j, b) * mInv(k, c) * d.third[i][j][k];
                t[a][b][c] = sum;
            }
    std::copy(&t[0][0][0], &t[0][0][0] + 27, &d.third[0][0][0]);
}

namespace {

constexpr int kMaxTaps = 2 * 16;
constexpr int kDim = FloatLeaf::DIM;  // 2 * ceil(kGaussianCut * kMaxGaussianSigma)

/// Per-axis weights for a sample at continuous index x.
struct AxisWeights {
    int first;  ///< index of the first tap
    double w0[kMaxTaps], w1[kMaxTaps], w2[kMaxTaps];
};

void axisWeights(const KernelSpec& kernel, int taps, double x, AxisWeights& a) {
    const double base = std::floor(x);
    a.first = static_cast<int>(base) - taps / 2 + 1;
    kernelWeightsAt(kernel, x - base, a.w0, a.w1, a.w2);
}

/// Contracts an N^3 block of values with per-axis weights into the ten derivative terms, one
/// axis at a time: the slowest axis first (3 sums), then the middle one (6), then the fastest
/// (10), so the first two passes run along contiguous memory and vectorise. a[0] weighs the
/// fastest axis, and the results are in that axis order (a[0] first). N is a template
/// argument for the common kernels so the loops unroll; 0 means use @a n.
template <int N>
inline __attribute__((always_inline)) void contract(const double* v, int n,
                                                    const AxisWeights* const a[3], Derivatives& d) {
    if constexpr (N > 0) n = N;
    constexpr int M = N > 0 ? N : kMaxTaps;  // row length of the scratch arrays
    // az[k][y*M + x] = sum_z wz_k[z] v[z][y][x]
    double az[3][M * M];
    for (int i = 0; i < n * M; ++i) az[0][i] = az[1][i] = az[2][i] = 0.0;
    for (int z = 0; z < n; ++z) {
        const double c0 = a[2]->w0[z], c1 = a[2]->w1[z], c2 = a[2]->w2[z];
        for (int y = 0; y < n; ++y) {
            const double* row = v + (z * n + y) * n;
            double* r0 = az[0] + y * M;
            double* r1 = az[1] + y * M;
            double* r2 = az[2] + y * M;
            for (int x = 0; x < n; ++x) {
                r0[x] += c0 * row[x];
                r1[x] += c1 * row[x];
                r2[x] += c2 * row[x];
            }
        }
    }
    // b[(kz, ly)][x]: (0,0) (0,1) (0,2) (1,0) (1,1) (2,0)
    double b[6][M];
    for (int k = 0; k < 6; ++k)
        for (int x = 0; x < n; ++x) b[k][x] = 0.0;
    for (int y = 0; y < n; ++y) {
        const double c0 = a[1]->w0[y], c1 = a[1]->w1[y], c2 = a[1]->w2[y];
        const double* z0 = az[0] + y * M;
        const double* z1 = az[1] + y * M;
        const double* z2 = az[2] + y * M;
        for (int x = 0; x < n; ++x) {
            b[0][x] += c0 * z0[x];
            b[1][x] += c1 * z0[x];
            b[2][x] += c2 * z0[x];
            b[3][x] += c0 * z1[x];
            b[4][x] += c1 * z1[x];
            b[5][x] += c0 * z2[x];
        }
    }
    double val = 0, gx = 0, gy = 0, gz = 0, hxx = 0, hyy = 0, hzz = 0, hxy = 0, hxz = 0, hyz = 0;
    for (int x = 0; x < n; ++x) {
        const double c0 = a[0]->w0[x], c1 = a[0]->w1[x], c2 = a[0]->w2[x];
        val += c0 * b[0][x];
        gx += c1 * b[0][x];
        hxx += c2 * b[0][x];
        gy += c0 * b[1][x];
        hxy += c1 * b[1][x];
        hyy += c0 * b[2][x];
        gz += c0 * b[3][x];
        hxz += c1 * b[3][x];
        hyz += c0 * b[4][x];
        hzz += c0 * b[5][x];
    }
    d.value = val;
    d.gradient = Vec3d(gx, gy, gz);
    d.hessian = Mat3d(hxx, hxy, hxz, hxy, hyy, hyz, hxz, hyz, hzz);
}

/// Reads the n^3 voxels starting at @a first (z fastest). A block of at most 17 taps spans at
/// most three leaves per axis, so the leaves are looked up once and their buffers read
/// directly; voxels in tiles or outside the tree come from the accessor.
template <int N>
inline __attribute__((always_inline)) void gather(openvdb::FloatGrid::ConstAccessor& acc,
                                                  const int first[3], int n, double* out) {
    if constexpr (N > 0) n = N;
    constexpr int kMaxGather = 17;
    if (n > kMaxGather) {
        Coord xyz;
        for (int x = 0; x < n; ++x) {
            xyz[0] = first[0] + x;
            for (int y = 0; y < n; ++y) {
                xyz[1] = first[1] + y;
                for (int z = 0; z < n; ++z) {
                    xyz[2] = first[2] + z;
                    *out++ = acc.getValue(xyz);
                }
            }
        }
        return;
    }
    constexpr int G = N > 0 ? N : kMaxGather;
    int base[3], sel[3][G], loc[3][G];
    for (int c = 0; c < 3; ++c) {
        base[c] = first[c] & ~7;
        for (int j = 0; j < n; ++j) {
            const int v = first[c] + j;
            sel[c][j] = (v - base[c]) >> 3;
            loc[c][j] = v & 7;
        }
    }
    // Buffers read through raw pointers: LeafNode::getValue checks for delayed loading on
    // every call, data() once.
    const float* data[3][3][3] = {};  // [x][y][z] leaf
    bool allLeaves = true;
    int last[3];
    for (int c = 0; c < 3; ++c) last[c] = (first[c] + n - 1 - base[c]) >> 3;
    for (int dx = 0; dx <= last[0]; ++dx)
        for (int dy = 0; dy <= last[1]; ++dy)
            for (int dz = 0; dz <= last[2]; ++dz) {
                const FloatLeaf* leaf =
                    acc.probeConstLeaf(Coord(base[0] + 8 * dx, base[1] + 8 * dy, base[2] + 8 * dz));
                data[dx][dy][dz] = leaf ? leaf->buffer().data() : nullptr;
                allLeaves = allLeaves && leaf;
            }
    // z fastest, as in the leaf buffers (offset x*64 + y*8 + z): rows are contiguous there.
    for (int x = 0; x < n; ++x) {
        for (int y = 0; y < n; ++y) {
            const int xy = (loc[0][x] << 6) | (loc[1][y] << 3);
            const float* const* row = data[sel[0][x]][sel[1][y]];
            for (int z = 0; z < n; ++z) {
                const float* leaf = row[sel[2][z]];
                *out++ = allLeaves || leaf
                             ? leaf[xy | loc[2][z]]
                             : acc.getValue(Coord(first[0] + x, first[1] + y, first[2] + z));
            }
        }
    }
}

/// Reads the block^3 voxels starting at @a first (x fastest) for the bulk path: row by row,
/// straight from each leaf's buffer where the row lies in a leaf, through the accessor in
/// tiles and outside the tree.
void gatherBlock(openvdb::FloatGrid::ConstAccessor& acc, const Coord& first, int block,
                 double* out) {
    for (int z = 0; z < block; ++z) {
        for (int y = 0; y < block; ++y) {
            int x = 0;
            while (x < block) {
                const Coord c(first[0] + x, first[1] + y, first[2] + z);
                const int run =
                    std::min(block - x, 8 - (c[0] & 7));  // voxels left in this leaf row
                if (const FloatLeaf* leaf = acc.probeConstLeaf(c)) {
                    const float* buf = leaf->buffer().data();
                    const int off = ((c[0] & 7) << 6) | ((c[1] & 7) << 3) | (c[2] & 7);
                    for (int i = 0; i < run; ++i) out[i] = buf[off + (i << 6)];
                } else {
                    for (int i = 0; i < run; ++i) out[i] = acc.getValue(c.offsetBy(i, 0, 0));
                }
                out += run;
                x += run;
            }
        }
    }
}

template <int N>
inline __attribute__((always_inline)) Derivatives sampleAt(openvdb::FloatGrid::ConstAccessor& acc,
                                                           const KernelSpec& kernel,
                                                           const Vec3d& ijk) {
    const int n = N > 0 ? N : kernel.taps();
    AxisWeights a[3];
    for (int c = 0; c < 3; ++c) axisWeights(kernel, n, ijk[c], a[c]);
    double values[kMaxTaps * kMaxTaps * kMaxTaps];
    const int first[3] = {a[0].first, a[1].first, a[2].first};
    gather<N>(acc, first, n, values);
    // The block is z fastest: contract with z as the fast axis, then put x, y, z back in order.
    const AxisWeights* const zyx[3] = {&a[2], &a[1], &a[0]};
    Derivatives r;
    contract<N>(values, n, zyx, r);
    Derivatives d;
    d.value = r.value;
    for (int i = 0; i < 3; ++i) {
        d.gradient[i] = r.gradient[2 - i];
        for (int j = 0; j < 3; ++j) d.hessian(i, j) = r.hessian(2 - i, 2 - j);
    }
    return d;
}

}  // namespace

DerivativeSampler::DerivativeSampler(const openvdb::FloatGrid& grid, const KernelSpec& kernel)
    : mGrid(&grid), mKernel(kernel), mMap(grid.transform()), mAccessor(grid.getConstAccessor()) {}

DerivativeSampler::DerivativeSampler(const DerivativeSampler& other)
    : mGrid(other.mGrid),
      mKernel(other.mKernel),
      mMap(other.mMap),
      mAccessor(other.mGrid->getConstAccessor()) {}

namespace {

/// s[ox][oy][oz] for ox + oy + oz <= 3: the n^3 block @a v (z fastest) weighed by each axis'
/// derivative weights of those orders (@a w: axis-major, then order, then tap), one axis at a
/// time as contract() does: z along contiguous rows (4 sums), then y (10), then x (20).
/// @a az (4 n^2) and @a b (16 n) are scratch.
template <int N>
inline __attribute__((always_inline)) void contractThird(const double* v, int n, const double* w,
                                                         double* az, double* b, double s[4][4][4]) {
    if constexpr (N > 0) n = N;
    const double* wx = w;
    const double* wy = w + 4 * n;
    const double* wz = w + 8 * n;
    for (int xy = 0; xy < n * n; ++xy) {  // az[oz][x * n + y]
        const double* row = v + xy * n;
        for (int oz = 0; oz < 4; ++oz) {
            double sum = 0.0;
            for (int k = 0; k < n; ++k) sum += wz[oz * n + k] * row[k];
            az[oz * n * n + xy] = sum;
        }
    }
    for (int oy = 0; oy < 4; ++oy) {  // b[oy][oz][x], oy + oz <= 3
        for (int oz = 0; oy + oz < 4; ++oz) {
            for (int x = 0; x < n; ++x) {
                double sum = 0.0;
                for (int y = 0; y < n; ++y) sum += wy[oy * n + y] * az[oz * n * n + x * n + y];
                b[(oy * 4 + oz) * n + x] = sum;
            }
        }
    }
    for (int ox = 0; ox < 4; ++ox) {
        for (int oy = 0; ox + oy < 4; ++oy) {
            for (int oz = 0; ox + oy + oz < 4; ++oz) {
                double sum = 0.0;
                for (int x = 0; x < n; ++x) sum += wx[ox * n + x] * b[(oy * 4 + oz) * n + x];
                s[ox][oy][oz] = sum;
            }
        }
    }
}

/// The sums of contractThird at index point @a ijk: on the stack for the unrolled tap counts,
/// in scratch kept per thread for any other (up to the widest Gaussian's 32 taps).
template <int N>
void sampleThird(openvdb::FloatGrid::ConstAccessor& acc, const KernelSpec& kernel, const Vec3d& ijk,
                 double s[4][4][4]) {
    const int n = N > 0 ? N : kernel.taps();
    constexpr std::size_t M = N > 0 ? std::size_t(N) : 1;
    double wFixed[12 * M], valuesFixed[M * M * M], azFixed[4 * M * M], bFixed[16 * M];
    double *w = wFixed, *values = valuesFixed, *az = azFixed, *b = bFixed;
    if constexpr (N == 0) {
        thread_local std::vector<double> scratch;
        const auto m = std::size_t(n);
        scratch.resize(12 * m + m * m * m + 4 * m * m + 16 * m);
        w = scratch.data();
        values = w + 12 * m;
        az = values + m * m * m;
        b = az + 4 * m * m;
    }
    int first[3];  // w[axis][order][tap]
    for (int c = 0; c < 3; ++c) {
        const double base = std::floor(ijk[c]);
        first[c] = static_cast<int>(base) - n / 2 + 1;
        double* wc = w + c * 4 * n;
        kernelWeightsAt(kernel, ijk[c] - base, wc, wc + n, wc + 2 * n, wc + 3 * n);
    }
    gather<N>(acc, first, n, values);  // z fastest
    contractThird<N>(values, n, w, az, b, s);
}

}  // namespace

Derivatives3 DerivativeSampler::thirdAtWorld(const Vec3d& p) {
    const Vec3d ijk = mMap.worldToIndex(p);
    double s[4][4][4] = {};
    switch (mKernel.taps()) {  // B-spline, gauss:1, gauss:1.5 unrolled
        case 4:
            sampleThird<4>(mAccessor, mKernel, ijk, s);
            break;
        case 8:
            sampleThird<8>(mAccessor, mKernel, ijk, s);
            break;
        case 12:
            sampleThird<12>(mAccessor, mKernel, ijk, s);
            break;
        default:
            sampleThird<0>(mAccessor, mKernel, ijk, s);
    }
    Derivatives3 d;
    auto orders = [&](std::initializer_list<int> axes) {
        int o[3] = {0, 0, 0};
        for (int a : axes) ++o[a];
        return s[o[0]][o[1]][o[2]];
    };
    d.value = s[0][0][0];
    for (int a = 0; a < 3; ++a) {
        d.gradient[a] = orders({a});
        for (int b = 0; b < 3; ++b) {
            d.hessian(a, b) = orders({a, b});
            for (int c = 0; c < 3; ++c) d.third[a][b][c] = orders({a, b, c});
        }
    }
    mMap.toWorld(d);
    return d;
}

Derivatives DerivativeSampler::atWorld(const Vec3d& p) {
    Derivatives d = atIndex(mMap.worldToIndex(p));
    mMap.toWorld(d);
    return d;
}

// The probe path is where tracing spends its time (util/Clones.h).

VDBHATCH_HOT_CLONES
Derivatives sampleDispatch(openvdb::FloatGrid::ConstAccessor& acc, const KernelSpec& kernel,
                           const Vec3d& ijk) {
    switch (kernel.taps()) {
        case 4:
            return sampleAt<4>(acc, kernel, ijk);
        case 6:
            return sampleAt<6>(acc, kernel, ijk);
        default:
            return sampleAt<0>(acc, kernel, ijk);
    }
}

/// Scratch and weights of the bulk pass over one leaf: the padded block of values and the
/// partial sums after contracting x (3 kinds) and then y (6 kinds), reused leaf after leaf.
struct LeafPass {
    int r, n, block;
    std::vector<double> w0, w1, w2;
    std::vector<double> values, ax, by;
    const LinearMap& map;

    LeafPass(const KernelSpec& kernel, const LinearMap& m) : map(m) {
        r = kernel.voxelRadius();
        n = 2 * r + 1;  // taps per axis at a voxel centre
        block = kDim + 2 * r;
        voxelCentreWeights(kernel, w0, w1, w2);
        values.resize(static_cast<size_t>(block) * block * block);
        ax.resize(3 * kDim * block * block);
        by.resize(6 * kDim * kDim * block);
    }
};

/// One tap of a sum: the first sets it (0 + w a is w a, so no zeroing pass is needed), the
/// others add to it.
template <bool First>
inline void addTap(double& sum, double w, double a) {
    if constexpr (First) {
        sum = w * a;
    } else {
        sum += w * a;
    }
}

/// The separable passes over one leaf's block (already gathered into c.values), writing
/// world-space derivatives by the leaf's linear offset. Every pass keeps x, the fastest axis
/// of its input, innermost over the leaf's 8 voxels, so the taps' sums run 8 wide in vector
/// registers; each voxel's sum still adds its taps in order j = 0 .. n-1 (the first sets it),
/// so the values are those of one sum per voxel, bit for bit.
VDBHATCH_HOT_CLONES
void leafPasses(LeafPass& c, Derivatives* out) {
    const int n = c.n, block = c.block;
    // x: ax[k][(z*block + y)*D + x]
    const size_t axStride = static_cast<size_t>(kDim) * block * block;
    for (int zy = 0; zy < block * block; ++zy) {
        const double* row = c.values.data() + zy * block;
        double s0[kDim], s1[kDim], s2[kDim];
        auto tap = [&](auto first, int j) {
            const double w0 = c.w0[j], w1 = c.w1[j], w2 = c.w2[j];
            for (int x = 0; x < kDim; ++x) {
                addTap<decltype(first)::value>(s0[x], w0, row[x + j]);
                addTap<decltype(first)::value>(s1[x], w1, row[x + j]);
                addTap<decltype(first)::value>(s2[x], w2, row[x + j]);
            }
        };
        tap(std::true_type{}, 0);
        for (int j = 1; j < n; ++j) tap(std::false_type{}, j);
        const size_t at = static_cast<size_t>(zy) * kDim;
        for (int x = 0; x < kDim; ++x) {
            c.ax[at + x] = s0[x];
            c.ax[axStride + at + x] = s1[x];
            c.ax[2 * axStride + at + x] = s2[x];
        }
    }
    // y: by[k][(z*D + y)*D + x], k = 0:(x0,y0) 1:(x0,y1) 2:(x0,y2) 3:(x1,y0) 4:(x1,y1) 5:(x2,y0).
    const size_t byStride = static_cast<size_t>(kDim) * kDim * block;
    for (int z = 0; z < block; ++z) {
        for (int y = 0; y < kDim; ++y) {
            double s[6][kDim];
            auto tap = [&](auto first, int j) {
                const double w0 = c.w0[j], w1 = c.w1[j], w2 = c.w2[j];
                const double* a0 = c.ax.data() + (static_cast<size_t>(z) * block + y + j) * kDim;
                const double* a1 = a0 + axStride;
                const double* a2 = a1 + axStride;
                for (int x = 0; x < kDim; ++x) {
                    addTap<decltype(first)::value>(s[0][x], w0, a0[x]);
                    addTap<decltype(first)::value>(s[1][x], w1, a0[x]);
                    addTap<decltype(first)::value>(s[2][x], w2, a0[x]);
                    addTap<decltype(first)::value>(s[3][x], w0, a1[x]);
                    addTap<decltype(first)::value>(s[4][x], w1, a1[x]);
                    addTap<decltype(first)::value>(s[5][x], w0, a2[x]);
                }
            };
            tap(std::true_type{}, 0);
            for (int j = 1; j < n; ++j) tap(std::false_type{}, j);
            const size_t at = (static_cast<size_t>(z) * kDim + y) * kDim;
            for (int k = 0; k < 6; ++k)
                for (int x = 0; x < kDim; ++x) c.by[k * byStride + at + x] = s[k][x];
        }
    }
    // z, then world space; the leaf's linear offset is x*64 + y*8 + z.
    for (int z = 0; z < kDim; ++z) {
        for (int y = 0; y < kDim; ++y) {
            double t[10][kDim];
            auto tap = [&](auto first, int j) {
                const double w0 = c.w0[j], w1 = c.w1[j], w2 = c.w2[j];
                const double* b0 = c.by.data() + (static_cast<size_t>(z + j) * kDim + y) * kDim;
                const double* b1 = b0 + byStride;
                const double* b2 = b1 + byStride;
                const double* b3 = b2 + byStride;
                const double* b4 = b3 + byStride;
                const double* b5 = b4 + byStride;
                for (int x = 0; x < kDim; ++x) {
                    addTap<decltype(first)::value>(t[0][x], w0, b0[x]);  // value
                    addTap<decltype(first)::value>(t[1][x], w1, b0[x]);  // gz
                    addTap<decltype(first)::value>(t[2][x], w2, b0[x]);  // hzz
                    addTap<decltype(first)::value>(t[3][x], w0, b1[x]);  // gy
                    addTap<decltype(first)::value>(t[4][x], w1, b1[x]);  // hyz
                    addTap<decltype(first)::value>(t[5][x], w0, b2[x]);  // hyy
                    addTap<decltype(first)::value>(t[6][x], w0, b3[x]);  // gx
                    addTap<decltype(first)::value>(t[7][x], w1, b3[x]);  // hxz
                    addTap<decltype(first)::value>(t[8][x], w0, b4[x]);  // hxy
                    addTap<decltype(first)::value>(t[9][x], w0, b5[x]);  // hxx
                }
            };
            tap(std::true_type{}, 0);
            for (int j = 1; j < n; ++j) tap(std::false_type{}, j);
            for (int x = 0; x < kDim; ++x) {
                Derivatives& d = out[(x << 6) | (y << 3) | z];
                d.value = t[0][x];
                d.gradient = Vec3d(t[6][x], t[3][x], t[1][x]);
                d.hessian = Mat3d(t[9][x], t[8][x], t[7][x], t[8][x], t[5][x], t[4][x], t[7][x],
                                  t[4][x], t[2][x]);
                c.map.toWorld(d);
            }
        }
    }
}

BlockDerivatives::BlockDerivatives(const openvdb::FloatGrid& grid, const KernelSpec& kernel)
    : mGrid(&grid),
      mKernel(kernel),
      mMap(grid.transform()),
      mAccessor(grid.getConstAccessor()),
      mPass(std::make_unique<LeafPass>(kernel, mMap)) {}

BlockDerivatives::BlockDerivatives(const BlockDerivatives& other)
    : BlockDerivatives(*other.mGrid, other.mKernel) {}

BlockDerivatives::~BlockDerivatives() = default;

void BlockDerivatives::compute(const Coord& origin, Derivatives* out) {
    gatherBlock(mAccessor, origin - Coord(mPass->r), mPass->block, mPass->values.data());
    leafPasses(*mPass, out);
}

void BlockDerivatives::computeValues(const Coord& origin, float* out) {
    LeafPass& c = *mPass;
    gatherBlock(mAccessor, origin - Coord(c.r), c.block, c.values.data());
    const int n = c.n, block = c.block;
    // x into ax[(z*block + y)*D + x], y into by[(z*D + y)*D + x], then z into out.
    for (int zy = 0; zy < block * block; ++zy) {
        const double* row = c.values.data() + zy * block;
        for (int x = 0; x < kDim; ++x) {
            double s = 0;
            for (int j = 0; j < n; ++j) s += c.w0[j] * row[x + j];
            c.ax[static_cast<size_t>(zy) * kDim + x] = s;
        }
    }
    for (int z = 0; z < block; ++z)
        for (int y = 0; y < kDim; ++y)
            for (int x = 0; x < kDim; ++x) {
                double s = 0;
                for (int j = 0; j < n; ++j)
                    s += c.w0[j] * c.ax[(static_cast<size_t>(z) * block + y + j) * kDim + x];
                c.by[(static_cast<size_t>(z) * kDim + y) * kDim + x] = s;
            }
    for (int z = 0; z < kDim; ++z)
        for (int y = 0; y < kDim; ++y)
            for (int x = 0; x < kDim; ++x) {
                double s = 0;
                for (int j = 0; j < n; ++j)
                    s += c.w0[j] * c.by[(static_cast<size_t>(z + j) * kDim + y) * kDim + x];
                out[x * 64 + y * 8 + z] = static_cast<float>(s);
            }
}

Derivatives DerivativeSampler::atIndex(const Vec3d& ijk) {
    // Beyond a billion voxels from the origin the tree holds nothing but its background, and
    // the stencil's integer coordinates would overflow: the field there is constant.
    constexpr double kFar = 1e9;
    if (!(std::abs(ijk[0]) < kFar && std::abs(ijk[1]) < kFar && std::abs(ijk[2]) < kFar)) {
        Derivatives d;
        d.value = std::isnan(ijk[0] + ijk[1] + ijk[2]) ? std::nan("") : mGrid->background();
        return d;
    }
    return sampleDispatch(mAccessor, mKernel, ijk);
}

void forEachLeafDerivatives(const openvdb::FloatGrid& grid, const KernelSpec& kernel,
                            const std::function<void(const FloatLeaf&, const Derivatives*)>& visit,
                            bool threaded) {
    using Tree = openvdb::FloatGrid::TreeType;
    openvdb::tree::LeafManager<const Tree> leaves(grid.tree());
    auto body = [&](const tbb::blocked_range<size_t>& range) {
        BlockDerivatives block(grid, kernel);
        std::vector<Derivatives> out(FloatLeaf::SIZE);
        for (size_t li = range.begin(); li != range.end(); ++li) {
            const FloatLeaf& leaf = leaves.leaf(li);
            block.compute(leaf.origin(), out.data());
            visit(leaf, out.data());
        }
    };
    const tbb::blocked_range<size_t> all(0, leaves.leafCount());
    if (threaded) {
        tbb::parallel_for(all, body);
    } else {
        body(all);
    }
}

std::size_t reconstructedGridBytes(const openvdb::FloatGrid& grid) {
    return grid.tree().memUsage();
}

openvdb::FloatGrid::Ptr reconstructedGrid(const openvdb::FloatGrid& grid,
                                          const KernelSpec& kernel) {
    openvdb::FloatGrid::Ptr out = grid.deepCopy();
    // The copy's leaves, each written by one task from the original's voxels.
    openvdb::tree::LeafManager<openvdb::FloatGrid::TreeType> leaves(out->tree());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.leafCount()), [&](const auto& range) {
        BlockDerivatives block(grid, kernel);
        for (size_t li = range.begin(); li != range.end(); ++li) {
            FloatLeaf& leaf = leaves.leaf(li);
            block.computeValues(leaf.origin(), leaf.buffer().data());  // in the leaf's order
        }
    });
    return out;
}

namespace {

/// Where a reconstruction at voxel centres can lie, as offsets from @a iso: samples within
/// [lo, hi] (as offsets a = lo - iso, b = hi - iso) give values within
/// [P a - N b, P b - N a] + iso (S - 1), P and N the sums of the positive and negative 3D
/// weights and S = P - N their total (1 up to rounding; a windowed Gaussian's too).
struct ReconstructionBound {
    double positive = 1.0, negative = 0.0;

    explicit ReconstructionBound(const KernelSpec& kernel) {
        std::vector<double> w0, w1, w2;
        voxelCentreWeights(kernel, w0, w1, w2);
        double p = 0.0, n = 0.0;
        for (const double w : w0) (w >= 0.0 ? p : n) += std::abs(w);
        // The 3D weights are products of three axes' weights, negative where an odd number is.
        positive = p * p * p + 3.0 * p * n * n;
        negative = 3.0 * p * p * n + n * n * n;
    }
    /// A value on the side of @a iso where every reconstructed value from samples within
    /// [lo, hi] lies, strictly and with room for the reconstruction's rounding to single
    /// precision; NaN where they may reach it.
    float side(float lo, float hi, double iso) const {
        const double a = double(lo) - iso, b = double(hi) - iso;
        const double shift = iso * (positive - negative - 1.0);
        const double low = positive * a - negative * b + shift;
        const double high = positive * b - negative * a + shift;
        const double room =
            1e-5 * (std::max(std::abs(double(lo)), std::abs(double(hi))) + std::abs(iso) + 1e-30);
        if (low > room) return float(iso + low);
        if (high < -room) return float(iso + high);
        return std::numeric_limits<float>::quiet_NaN();
    }
};

constexpr int kLeafDim = FloatLeaf::DIM;

/// The samples of @a leaf within @a grow voxels of the leaf @a d leaves away from it (per
/// axis), merged into [lo, hi]: along an axis where d is 0 the whole leaf, else its layers
/// facing that leaf.
void mergeFacing(const FloatLeaf& leaf, const Coord& d, int grow, float& lo, float& hi) {
    int from[3], to[3];
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0) {
            from[a] = 0;
            to[a] = kLeafDim;
        } else if (d[a] > 0) {  // this leaf lies above the other: its lowest layers face it
            from[a] = 0;
            to[a] = std::min(kLeafDim, grow + kLeafDim - kLeafDim * d[a]);
        } else {
            from[a] = std::max(0, -kLeafDim * d[a] - grow);
            to[a] = kLeafDim;
        }
        if (from[a] >= to[a]) return;
    }
    const float* v = leaf.buffer().data();
    for (int x = from[0]; x < to[0]; ++x)
        for (int y = from[1]; y < to[1]; ++y)
            for (int z = from[2]; z < to[2]; ++z) {
                const float s = v[x * 64 + y * 8 + z];
                lo = std::min(lo, s);
                hi = std::max(hi, s);
            }
}

}  // namespace

SurfaceBand surfaceBand(const openvdb::FloatGrid& grid, const KernelSpec& kernel, double iso) {
    using Tree = openvdb::FloatGrid::TreeType;
    openvdb::tree::LeafManager<const Tree> leaves(grid.tree());
    // A leaf may be left out where no cell of voxels with a corner in it meets the surface:
    // where the reconstruction within a voxel of it lies on one side, so where the samples
    // within the kernel's reach of those voxels do.
    const int grow = kernel.voxelRadius() + 1;
    const int reach = (grow + kLeafDim - 1) / kLeafDim;  // in leaves
    const ReconstructionBound bound(kernel);
    SurfaceBand band;
    band.tiles.resize(leaves.leafCount());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const auto& r) {
        auto acc = grid.getConstAccessor();
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Coord o = leaves.leaf(i).origin();
            float lo = std::numeric_limits<float>::max(), hi = -lo;
            for (int dx = -reach; dx <= reach; ++dx)
                for (int dy = -reach; dy <= reach; ++dy)
                    for (int dz = -reach; dz <= reach; ++dz) {
                        const Coord at = o.offsetBy(dx * kLeafDim, dy * kLeafDim, dz * kLeafDim);
                        if (const FloatLeaf* n = acc.probeConstLeaf(at)) {
                            mergeFacing(*n, Coord(dx, dy, dz), grow, lo, hi);
                        } else {  // a tile, or the background: one value for the block
                            const float v = acc.getValue(at);
                            lo = std::min(lo, v);
                            hi = std::max(hi, v);
                        }
                    }
            band.tiles[i] = bound.side(lo, hi, iso);
        }
    });
    band.kept = std::size_t(
        std::count_if(band.tiles.begin(), band.tiles.end(), [](float v) { return std::isnan(v); }));
    return band;
}

SurfaceBand leafRangeBand(const openvdb::FloatGrid& grid, const KernelSpec& kernel, double iso) {
    using Tree = openvdb::FloatGrid::TreeType;
    openvdb::tree::LeafManager<const Tree> leaves(grid.tree());
    openvdb::CoordBBox box;  // the leaves' box, in voxels
    grid.tree().evalLeafBoundingBox(box);
    if (leaves.leafCount() == 0 || double(box.volume()) / double(kLeafDim * kLeafDim * kLeafDim) >
                                       4.0 * double(leaves.leafCount())) {
        return surfaceBand(grid, kernel, iso);
    }
    const Coord low = box.min() >> 3, dims = (box.max() >> 3) - low + Coord(1);
    auto slot = [&](const Coord& leaf) {
        return (std::size_t(leaf[0]) * std::size_t(dims[1]) + std::size_t(leaf[1])) *
                   std::size_t(dims[2]) +
               std::size_t(leaf[2]);
    };
    // Each leaf's range, in a dense array over the leaves' box (NaN where no leaf is).
    const float none = std::numeric_limits<float>::quiet_NaN();
    const std::size_t slots = std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]);
    std::vector<std::pair<float, float>> range(slots, {none, none});
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const FloatLeaf& leaf = leaves.leaf(i);
            const float* v = leaf.buffer().data();
            const auto [lo, hi] = std::minmax_element(v, v + FloatLeaf::SIZE);
            range[slot((leaf.origin() >> 3) - low)] = {*lo, *hi};
        }
    });
    const int reach = (kernel.voxelRadius() + 1 + kLeafDim - 1) / kLeafDim;  // as surfaceBand's
    const ReconstructionBound bound(kernel);
    SurfaceBand band;
    band.tiles.resize(leaves.leafCount());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const auto& r) {
        auto acc = grid.getConstAccessor();
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Coord o = leaves.leaf(i).origin();
            float lo = std::numeric_limits<float>::max(), hi = -lo;
            for (int dx = -reach; dx <= reach; ++dx)
                for (int dy = -reach; dy <= reach; ++dy)
                    for (int dz = -reach; dz <= reach; ++dz) {
                        const Coord at = o.offsetBy(dx * kLeafDim, dy * kLeafDim, dz * kLeafDim);
                        const Coord l = (at >> 3) - low;
                        const bool inside = l[0] >= 0 && l[1] >= 0 && l[2] >= 0 && l[0] < dims[0] &&
                                            l[1] < dims[1] && l[2] < dims[2];
                        const std::pair<float, float> leafRange =
                            inside ? range[slot(l)] : std::pair<float, float>(none, none);
                        // NaN: no leaf there, or a leaf whose first sample is NaN, which
                        // minmax_element then gives as its range: read the grid instead.
                        if (!std::isnan(leafRange.first) && !std::isnan(leafRange.second)) {
                            lo = std::min(lo, leafRange.first);
                            hi = std::max(hi, leafRange.second);
                        } else if (const FloatLeaf* n = acc.probeConstLeaf(at)) {
                            // Not mergeFacing: a second caller kept it from being inlined
                            // into surfaceBand's walk, which then took a third longer.
                            const float* v = n->buffer().data();
                            for (openvdb::Index k = 0; k < FloatLeaf::SIZE; ++k) {
                                lo = std::min(lo, v[k]);
                                hi = std::max(hi, v[k]);
                            }
                        } else {
                            const float v = acc.getValue(at);
                            lo = std::min(lo, v);
                            hi = std::max(hi, v);
                        }
                    }
            band.tiles[i] = bound.side(lo, hi, iso);
        }
    });
    band.kept = std::size_t(
        std::count_if(band.tiles.begin(), band.tiles.end(), [](float v) { return std::isnan(v); }));
    return band;
}

std::size_t reconstructedSurfaceBytes(const SurfaceBand& band) {
    // A leaf's values and masks, and the internal nodes over the leaves and tiles, about a
    // share of 64 bytes per leaf at most.
    return band.kept * sizeof(FloatLeaf) + band.tiles.size() * 64;
}

openvdb::FloatGrid::Ptr reconstructedSurface(const openvdb::FloatGrid& grid,
                                             const KernelSpec& kernel, const SurfaceBand& band) {
    using Tree = openvdb::FloatGrid::TreeType;
    openvdb::tree::LeafManager<const Tree> leaves(grid.tree());
    if (leaves.leafCount() != band.tiles.size()) {
        throw usageError("reconstructedSurface: the band is another grid's");
    }
    openvdb::FloatGrid::Ptr out = openvdb::FloatGrid::create(grid.background());
    out->setTransform(grid.transform().copy());
    out->setGridClass(grid.getGridClass());
    out->setName(grid.getName());
    auto acc = out->getAccessor();
    // The tiles above the leaves, as they are.
    auto tiles = grid.tree().cbeginValueAll();
    tiles.setMaxDepth(Tree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        if (!tiles.isValueOn() && *tiles == grid.background()) continue;
        acc.addTile(tiles.getLevel(), tiles.getCoord(), *tiles, tiles.isValueOn());
    }
    // The leaves kept, computed in parallel, then placed in tree order; a tile for each other.
    std::vector<std::unique_ptr<FloatLeaf>> computed(leaves.leafCount());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const auto& r) {
        BlockDerivatives block(grid, kernel);
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            if (!std::isnan(band.tiles[i])) continue;
            auto leaf = std::make_unique<FloatLeaf>(leaves.leaf(i));
            block.computeValues(leaf->origin(), leaf->buffer().data());
            computed[i] = std::move(leaf);
        }
    });
    for (std::size_t i = 0; i < leaves.leafCount(); ++i) {
        if (computed[i]) {
            acc.addLeaf(computed[i].release());
        } else {
            acc.addTile(1, leaves.leaf(i).origin(), band.tiles[i], false);
        }
    }
    for (const auto& [origin, value] : band.trimmed) acc.addTile(1, origin, value, false);
    return out;
}

namespace {

/// Lets go of the leaves of @a grid further than @a reach leaves from every leaf @a band
/// keeps and not @a stays, each replaced by an inactive tile of its band value.
template <class Stays>
SurfaceBand trimBeyond(openvdb::FloatGrid& grid, SurfaceBand band, int reach, const char* caller,
                       const Stays& stays) {
    using Tree = openvdb::FloatGrid::TreeType;
    std::vector<std::pair<Coord, float>> trimmed;
    {
        const openvdb::tree::LeafManager<const Tree> leaves(grid.constTree());
        if (leaves.leafCount() != band.tiles.size()) {
            throw usageError(std::string(caller) + ": the band is another grid's");
        }
        // The leaves kept, a voxel each, grown by the reach.
        openvdb::MaskTree near;
        {
            openvdb::tree::ValueAccessor<openvdb::MaskTree> mark(near);
            for (std::size_t i = 0; i < leaves.leafCount(); ++i) {
                if (std::isnan(band.tiles[i])) mark.setValueOn(leaves.leaf(i).origin() >> 3);
            }
        }
        openvdb::tools::dilateActiveValues(near, reach, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::IGNORE_TILES);
        const openvdb::tree::ValueAccessor<const openvdb::MaskTree> isNear(near);
        std::vector<float> tiles;
        tiles.reserve(band.kept);
        for (std::size_t i = 0; i < leaves.leafCount(); ++i) {
            const Coord origin = leaves.leaf(i).origin();
            if (!isNear.isValueOn(origin >> 3) && !stays(origin)) {
                trimmed.emplace_back(origin, band.tiles[i]);
            } else {
                tiles.push_back(band.tiles[i]);
            }
        }
        band.tiles = std::move(tiles);
    }
    auto acc = grid.getAccessor();
    for (const auto& [origin, value] : trimmed) acc.addTile(1, origin, value, false);
    band.trimmed.insert(band.trimmed.end(), trimmed.begin(), trimmed.end());
    return band;
}

/// What reads the grid for the surface, in voxels beyond a leaf: a reconstructed voxel reads
/// voxelRadius around it, a sample between voxels taps()/2 around the voxel below it.
int kernelReachVoxels(const KernelSpec& kernel) {
    return std::max(kernel.voxelRadius(), kernel.taps() / 2) + 1;
}

int leavesFor(int voxels) { return (voxels + kLeafDim - 1) / kLeafDim; }

}  // namespace

SurfaceBand trimToSurfaceReach(openvdb::FloatGrid& grid, const KernelSpec& kernel,
                               SurfaceBand band) {
    // The surface's points lie in cells whose corners are in leaves kept.
    return trimBeyond(grid, std::move(band), leavesFor(kernelReachVoxels(kernel)),
                      "trimToSurfaceReach", [](const Coord&) { return false; });
}

SurfaceBand trimToTracingReach(openvdb::FloatGrid& grid, const KernelSpec& kernel,
                               SurfaceBand band) {
    // A block tracing computes holds a corner of a cell a sample reaches: a leaf kept or one
    // next to it, whose derivatives read the kernel's reach beyond it.
    const int reach = 1 + leavesFor(kernelReachVoxels(kernel));
    // The leaves on the active box's faces hold what the box and the faces' crossings are
    // found from (tracingBox): they stay.
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    return trimBeyond(grid, std::move(band), reach, "trimToTracingReach", [&](const Coord& o) {
        for (int a = 0; a < 3; ++a) {
            if (o[a] <= box.min()[a] || o[a] + kLeafDim - 1 >= box.max()[a]) return true;
        }
        return false;
    });
}

}  // namespace vdbhatch
