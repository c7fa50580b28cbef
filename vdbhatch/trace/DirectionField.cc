#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <vdbhatch/trace/DirectionField.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <unordered_map>

namespace vdbhatch {

using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::Vec3f;

std::vector<Coord> blocksAround(const std::vector<Coord>& cells) {
    std::vector<Coord> blocks;
    blocks.reserve(2 * cells.size());
    for (const Coord& c : cells) {
        for (int i = 0; i < 8; ++i) {
            const Coord v = c.offsetBy(i >> 2, (i >> 1) & 1, i & 1);
            blocks.emplace_back(v[0] & ~7, v[1] & ~7, v[2] & ~7);
        }
    }
    std::sort(blocks.begin(), blocks.end());
    blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
    blocks.shrink_to_fit();  // an eighth of the corners, or less: kept through tracing
    return blocks;
}

namespace {

/// Weight of the isophote fallback against full-confidence data (which weighs 4): enough to
/// settle parts no data reaches, too little to bend a field the data sets.
constexpr double kIsophoteWeight = 0.02;
/// The isophote's say in which branch is the hatch, against trusted data's 2 to 4: data
/// labels carry about 14 cells (0.9^14 of 2) before the light's own isophote wins.
constexpr double kIsophoteLabel = 0.5;
/// How a cell's strength fades per cell away from the data it was propagated from.
constexpr double kFade = 0.9;

struct CoordHash {
    std::size_t operator()(const Coord& c) const {
        return std::size_t(c[0] >> 3) * 73856093u ^ std::size_t(c[1] >> 3) * 19349663u ^
               std::size_t(c[2] >> 3) * 83492791u;
    }
};

Vec3d tangential(const Vec3d& v, const Vec3d& n) { return v - n * v.dot(n); }
Vec3d wide(const Vec3f& v) { return Vec3d(v[0], v[1], v[2]); }
Vec3f narrow(const Vec3d& v) { return Vec3f(float(v[0]), float(v[1]), float(v[2])); }

/// The band's coarse cells over the blocks, and how to find them. Only live cells, those
/// holding band voxels, have a place in the per-cell arrays (memory follows the band: about
/// half the cells of a band block are live).
class CellGrid {
public:
    CellGrid(std::vector<Coord> blocks, int cellVoxels)
        : mBlocks(std::move(blocks)), mShift(log2Of(cellVoxels)), mAxisShift(3 - mShift) {
        mIndex.reserve(mBlocks.size());
        for (std::size_t b = 0; b < mBlocks.size(); ++b) mIndex.emplace(mBlocks[b], int(b));
        mNear.resize(mBlocks.size());
        tbb::parallel_for(std::size_t(0), mBlocks.size(), [&](std::size_t b) {
            for (int k = 0; k < 27; ++k) {
                mNear[b][std::size_t(k)] = block(
                    mBlocks[b].offsetBy(8 * (k / 9 - 1), 8 * (k / 3 % 3 - 1), 8 * (k % 3 - 1)));
            }
        });
        live.assign(mBlocks.size() * std::size_t(perBlock()), -1);
        makeSteps();
    }

    // Edges are powers of two, so the cell arithmetic is shifts; an arithmetic right shift
    // of a negative coordinate rounds down, which is what a cell coordinate wants.
    int perBlock() const { return 1 << (3 * mAxisShift); }
    int edge() const { return 1 << mShift; }
    /// The index of the block whose lowest voxel is @a origin, or -1.
    int block(const Coord& origin) const {
        const auto it = mIndex.find(origin);
        return it == mIndex.end() ? -1 : it->second;
    }
    /// The cell (its place among every block's cells) holding voxel @a v of block @a b.
    int cellOfVoxel(std::size_t b, const Coord& v) const {
        const Coord l = v - mBlocks[b];
        return (int(b) << (3 * mAxisShift)) |
               (((l[0] >> mShift) << mAxisShift | (l[1] >> mShift)) << mAxisShift) |
               (l[2] >> mShift);
    }
    /// The live cell at cell coordinate @a g (voxel / edge), looked up from block @a b, whose
    /// neighbours' cells are found without hashing; -1 where there is none.
    int liveAt(const Coord& g, std::size_t b) const {
        // Cell coordinates may be negative: multiplied, as shifting them left is undefined.
        const int edge = 1 << mShift;
        const Coord o((g[0] * edge) & ~7, (g[1] * edge) & ~7, (g[2] * edge) & ~7);
        const Coord d = (o - mBlocks[b]) >> 3;
        const int blk = std::abs(d[0]) > 1 || std::abs(d[1]) > 1 || std::abs(d[2]) > 1
                            ? block(o)
                            : mNear[b][std::size_t((d[0] + 1) * 9 + (d[1] + 1) * 3 + d[2] + 1)];
        if (blk < 0) return -1;
        const int mask = (1 << mAxisShift) - 1;
        return live[std::size_t((blk << (3 * mAxisShift)) |
                                (((g[0] & mask) << mAxisShift | (g[1] & mask)) << mAxisShift) |
                                (g[2] & mask))];
    }
    /// The edge of liveAround's table, in cells: a block's cells and one more on each side.
    int aroundAxis() const { return (8 >> mShift) + 2; }
    /// The live cells that voxels of block @a b, at @a origin, interpolate between: cell
    /// coordinates from one before its first cell to one past its last along each axis, x
    /// slowest, into @a out (aroundAxis()^3 of them; -1 where none). Returns the first.
    Coord liveAround(std::size_t b, const Coord& origin, std::array<int, 1000>& out) const {
        const int axis = aroundAxis();
        const Coord first(origin[0] >> mShift, origin[1] >> mShift, origin[2] >> mShift);
        const Coord low = first.offsetBy(-1);
        int k = 0;
        for (int x = 0; x < axis; ++x)
            for (int y = 0; y < axis; ++y)
                for (int z = 0; z < axis; ++z)
                    out[std::size_t(k++)] = liveAt(low.offsetBy(x, y, z), b);
        return low;
    }
    /// The cell coordinate of cell @a i (its place among every block's cells).
    Coord coord(int i) const {
        const int l = i & (perBlock() - 1), mask = (1 << mAxisShift) - 1;
        const Coord& o = mBlocks[std::size_t(i >> (3 * mAxisShift))];
        return Coord((o[0] >> mShift) + (l >> (2 * mAxisShift)),
                     (o[1] >> mShift) + ((l >> mAxisShift) & mask), (o[2] >> mShift) + (l & mask));
    }
    /// Calls @a visit with each live neighbour of live cell @a k, in a fixed order (dx, then
    /// dy, then dz, from -1 to 1). The sweeps visit them dozens of times: a table gives each
    /// neighbour's block (of the 27 around) and place in it, so no coordinate is formed.
    template <typename F>
    void forNeighbours(std::size_t k, F&& visit) const {
        const int c = cells[k];
        const auto b = std::size_t(c >> (3 * mAxisShift));
        const auto& near = mNear[b];
        for (const NeighbourStep& step : mSteps[std::size_t(c & (perBlock() - 1))]) {
            const int blk = near[step.block];
            if (blk < 0) continue;
            const int n = live[std::size_t((blk << (3 * mAxisShift)) | step.cell)];
            if (n >= 0) visit(std::size_t(n));
        }
    }

    std::vector<std::int32_t> live;   ///< per cell of every block: its live index, or -1
    std::vector<std::int32_t> cells;  ///< per live cell: its place among every block's cells

private:
    static int log2Of(int edge) {
        int shift = 0;
        while ((1 << shift) < edge) ++shift;
        return shift;
    }
    /// Where a neighbour of a cell lies: which of the 27 blocks around (mNear's order), and
    /// which cell of it.
    struct NeighbourStep {
        std::uint8_t block;
        std::uint16_t cell;
    };
    /// Per cell of a block, its 26 neighbours' steps in forNeighbours' order.
    void makeSteps() {
        const int axis = 1 << mAxisShift, mask = axis - 1;
        mSteps.resize(std::size_t(perBlock()));
        for (int l = 0; l < perBlock(); ++l) {
            const Coord g(l >> (2 * mAxisShift), (l >> mAxisShift) & mask, l & mask);
            int j = 0;
            for (int dx = -1; dx <= 1; ++dx)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dz = -1; dz <= 1; ++dz) {
                        if (!dx && !dy && !dz) continue;
                        const Coord n = g.offsetBy(dx, dy, dz);
                        // Which block along each axis: -1, 0 or 1 (a shift rounds down).
                        const Coord side(n[0] >> mAxisShift, n[1] >> mAxisShift,
                                         n[2] >> mAxisShift);
                        mSteps[std::size_t(l)][std::size_t(j++)] = NeighbourStep{
                            std::uint8_t((side[0] + 1) * 9 + (side[1] + 1) * 3 + side[2] + 1),
                            std::uint16_t(
                                (((n[0] & mask) << mAxisShift | (n[1] & mask)) << mAxisShift) |
                                (n[2] & mask))};
                    }
        }
    }

    std::vector<Coord> mBlocks;
    int mShift, mAxisShift;  ///< log2 of the cell's edge, and of the cells per block's edge
    std::unordered_map<Coord, int, CoordHash> mIndex;
    std::vector<std::array<int, 27>> mNear;  ///< per block: the 27 blocks around it, or -1
    std::vector<std::array<NeighbourStep, 26>> mSteps;  ///< per cell of a block
};

/// How far the principal directions at one voxel can be trusted, in [0, 1].
double confidence(const FieldCache::Entry& e, const CoherenceOptions& o) {
    if (e.flags != 0) return 0.0;
    const double gap = std::abs(double(e.k1) - double(e.k2));
    const double floor = std::max(o.minAnisotropy, o.minRelativeAnisotropy * std::abs(e.k1));
    if (!(floor > 0.0)) return gap > 0.0 ? 1.0 : 0.0;
    return std::clamp((gap - floor) / floor, 0.0, 1.0);
}

/// How far a cell's agreement lets its voxels be trusted: not at all below 0.3, which noise
/// reaches in a cell of a few dozen voxels, fully from 0.7, which smooth surfaces exceed (0.9
/// and more on a torus; mostly 0.5 to 1 on engine, 0.1 to 0.4 on foot's skin).
double agreementTrust(double agreement) { return std::clamp((agreement - 0.3) / 0.4, 0.0, 1.0); }

double sqr(double x) { return x * x; }

Vec3d unit(const float v[3]) {
    Vec3d u(v[0], v[1], v[2]);
    const double l = u.length();
    return l > 0.0 ? u / l : Vec3d(0.0);
}

/// The coarse cells' edge in voxels: 1, 2, 4 or 8, the first whose 1.5 edges reach the
/// smoothing scale.
int cellEdge(const CoherenceOptions& o, double voxel) {
    int edge = 1;
    while (edge < 8 && 1.5 * edge * voxel < o.smoothing) edge *= 2;
    return edge;
}

/// What one live cell's voxels say, from the first pass.
struct CellData {
    std::uint16_t local;  ///< the cell within its block
    Vec3f normal;         ///< unit; the mean of its voxels'
    Vec3f data;           ///< unit cross representative of its confident voxels (or zero)
    Vec3f isophote;       ///< unit n x l, or zero near the light's poles
    float strength;       ///< how much the data says: |confidence-weighted mean|, in [0, 1]
    /// How well its confident voxels agree, up to quarter turns: the confidence-weighted mean
    /// of (cos 4a, sin 4a), a their angles in the tangent plane; 1 aligned, near 0 for noise.
    float agreement;
};

/// Bytes per cell of a band block that makeCoherent holds at most: its place in the live
/// arrays, and the flat arrays of the cells' data (normal, data, isophote; agreement,
/// strength) beside the larger of what comes and goes around them. That is the first pass's
/// CellData, which the flat arrays take in, or the field's direction and strength with the
/// labels' double buffers (the directions' double buffers are gone by then).
constexpr std::size_t kFlatBytes = 3 * sizeof(Vec3f) + 2 * sizeof(float);
constexpr std::size_t kBytesPerCell =
    2 * sizeof(std::int32_t) + kFlatBytes +
    std::max(sizeof(CellData), sizeof(Vec3f) + sizeof(float) + 2 * (sizeof(Vec3f) + sizeof(float)));

/// What the coherence pass leaves for the cache to rewrite blocks with, as they are computed
/// (FieldCache::setRewrite): the live cells' normals, agreement, field and labels.
struct CoherentField {
    CellGrid grid;
    std::vector<Vec3f> normal, dir, label;
    std::vector<float> agreement;
    CoherenceOptions options;
    double iso, band, side;
    Vec3d light;

    /// A voxel's confidence, or -1 off the band (or outside the box): the voxels that take
    /// part.
    double trust(const FieldCache::Entry& e, const Coord& v) const {
        if (e.flags & (kNoGradient | kNonFinite)) return -1.0;
        const Vec3d g(e.gradient[0], e.gradient[1], e.gradient[2]);
        const double gl = g.length();
        if (!(gl > 0.0) || std::abs(e.value - iso) > band * gl) return -1.0;
        if (!options.box.contains(v.asVec3d())) return -1.0;
        return confidence(e, options);
    }

    /// The 8 cells a voxel interpolates between, from @a corner of a block's table of the
    /// cells around (CellGrid::liveAround) and its 8 @a step s: which hold a direction, and
    /// theirs matched to the first one's (up to quarter turns), with their labels.
    struct Corners {
        std::uint8_t present = 0;
        Vec3d field[8], label[8];
    };
    Corners cornersAt(const std::array<int, 1000>& around, int corner, const int (&step)[8]) const;

    /// The cells' field interpolated at each band voxel of the block at @a origin, blended
    /// with its own principal direction by its confidence. Blocks away from the band keep
    /// their principal directions.
    void rewrite(const Coord& origin, FieldCache::Block& block) const;
};

CoherentField::Corners CoherentField::cornersAt(const std::array<int, 1000>& around, int corner,
                                                const int (&step)[8]) const {
    Corners out;
    Vec3d ref(0.0);
    for (int k = 0; k < 8; ++k) {
        const int at = around[std::size_t(corner + step[k])];
        if (at < 0 || dir[std::size_t(at)].lengthSqr() == 0.f) continue;
        const Vec3d d = wide(dir[std::size_t(at)]);
        if (ref.lengthSqr() == 0.0) ref = d;
        out.present |= std::uint8_t(1 << k);
        out.field[k] = matchCross(d, wide(normal[std::size_t(at)]), ref);
        out.label[k] = wide(label[std::size_t(at)]);
    }
    return out;
}

void CoherentField::rewrite(const Coord& origin, FieldCache::Block& block) const {
    const int found = grid.block(origin);
    if (found < 0) return;
    const auto b = std::size_t(found);
    const int edge = grid.edge();
    // The cells around, looked up once for the block's voxels (each reads 8 of them).
    std::array<int, 1000> around;
    const Coord low = grid.liveAround(b, origin, around);
    const int axis = grid.aroundAxis();
    const double perEdge = 1.0 / edge;  // a power of two: the product is the quotient's bits
    const int cornerStep[8] = {0,
                               1,
                               axis,
                               axis + 1,
                               axis * axis,
                               axis * axis + 1,
                               axis * axis + axis,
                               axis * axis + axis + 1};
    // Voxels between the same cells (64 of them for 4-voxel cells) read the same matched
    // directions: each set is made once, when a band voxel first needs it.
    static thread_local std::vector<Corners> corners;
    corners.resize(std::size_t(axis * axis * axis));
    std::array<bool, 1000> known{};
    for (int i = 0; i < 512; ++i) {
        FieldCache::Entry& e = block[std::size_t(i)];
        const Coord v = origin.offsetBy(i >> 6, (i >> 3) & 7, i & 7);
        float c = float(trust(e, v));
        if (c < 0.f) continue;
        const Vec3d n = unit(e.gradient) * side;
        // A voxel is trusted no more than its cell's voxels agree: noise on a scan's skin
        // has a large |k1 - k2| but directions that disagree from voxel to voxel. (A band
        // voxel's cell is live: the first pass counted the voxel.)
        const int own = grid.live[std::size_t(grid.cellOfVoxel(b, v))];
        c *= float(agreementTrust(agreement[std::size_t(own)]));
        // Cell centres sit at (g + 1/2) edge - 1/2 in voxel coordinates.
        Vec3d q;
        for (int a = 0; a < 3; ++a) q[a] = (v[a] + 0.5) * perEdge - 0.5;
        const Coord base(int(std::floor(q[0])), int(std::floor(q[1])), int(std::floor(q[2])));
        const Vec3d f = q - base.asVec3d();
        const Coord r = base - low;
        const int corner = (r[0] * axis + r[1]) * axis + r[2];
        Corners& cells = corners[std::size_t(corner)];
        if (!known[std::size_t(corner)]) {
            cells = cornersAt(around, corner, cornerStep);
            known[std::size_t(corner)] = true;
        }
        Vec3d field(0.0), hatch(0.0);
        for (int k = 0; k < 8; ++k) {
            if (!(cells.present & (1 << k))) continue;
            const double w = ((k >> 2) ? f[0] : 1 - f[0]) * (((k >> 1) & 1) ? f[1] : 1 - f[1]) *
                             ((k & 1) ? f[2] : 1 - f[2]);
            field += (w + 1e-6) * cells.field[k];
            const Vec3d& l = cells.label[k];
            hatch += (w + 1e-6) * negatedIf(l.dot(hatch) < 0.0, l);
        }
        field = tangential(field, n);
        if (!(field.length() > 1e-9)) continue;  // nothing to say: keep the voxel as it is
        field /= field.length();
        Vec3d d = (1.0 - c) * field;
        if (c > 0.f) d += double(c) * matchCross(unit(e.e1), n, field);
        d = tangential(d, n);
        const double dl = d.length();
        if (!(dl > 1e-9)) continue;
        d /= dl;
        // The hatch is the branch the cells' labels pick (3b); the one nearer the isophote
        // where they have none, so that a face's hatches run parallel.
        hatch = tangential(hatch, n);
        const Vec3d pick = hatch.length() > 0.05 ? hatch : n.cross(light);
        if (pick.length() > 0.05) d = matchCross(d, n, pick);
        for (int a = 0; a < 3; ++a) e.e1[a] = float(d[a]);
        e.flags &= ~(kUmbilic | kFlat);
    }
}

}  // namespace

std::size_t coherenceBytes(std::size_t blocks, const CoherenceOptions& o, double voxel) {
    const int edge = cellEdge(o, voxel);
    const std::size_t cells = std::size_t(512 / (edge * edge * edge));
    // Every cell counted live, its index among every block's cells, and the block's index.
    const std::size_t perBlock =
        cells * (kBytesPerCell + sizeof(std::int32_t)) + sizeof(Coord) + 27 * sizeof(int) + 64;
    return blocks * perBlock;
}

void makeCoherent(FieldCache& cache, const std::vector<Coord>& blocks, double iso,
                  const CoherenceOptions& o, CoherenceStats* stats, Ranks* ranks) {
    const Volume& volume = cache.volume();
    const double voxel = LinearMap(volume.grid->transform()).minVoxelSize();
    Vec3d light = o.light;
    light = light.length() > 0.0 ? light / light.length() : Vec3d(0, 0, 1);
    const int edge = cellEdge(o, voxel);
    const auto field = std::make_shared<CoherentField>(
        CoherentField{CellGrid(blocks, edge),
                      {},
                      {},
                      {},
                      {},
                      o,
                      iso,
                      2.0 * voxel,
                      volume.polarity == Polarity::LevelSet ? 1.0 : -1.0,
                      light});
    // Blocks keep a wider band than the one below, so that strokes rarely step past it.
    cache.keepBand(iso, 1.5 * field->band);
    CellGrid& grid = field->grid;
    const double side = field->side;
    const auto perBlock = std::size_t(grid.perBlock());

    // 1. Each block (in parallel; the tracer would compute most of them anyway): its band
    // voxels' confidence, and its live cells' data. A block is held only while it is read,
    // so a bounded cache may evict it again.
    struct Scratch {
        FieldCache::Workspace work;
        struct Sum {
            Vec3d normal, data, quarter;  ///< quarter: (cos 4a, sin 4a) sums and their weight
            Vec3d first;                  ///< the cross reference of the cell's voxels
            int voxels;
        };
        std::vector<Sum> sums;
    };
    tbb::enumerable_thread_specific<std::unique_ptr<Scratch>> scratch;
    tbb::enumerable_thread_specific<std::pair<std::size_t, std::size_t>> counts;
    std::vector<std::vector<CellData>> found(blocks.size());
    const auto share = ownShare(ranks, blocks.size());
    tbb::parallel_for(share.first, share.second, [&](std::size_t b) {
        auto& s = scratch.local();
        if (!s) s.reset(new Scratch{FieldCache::Workspace(volume, cache.kernel()), {}});
        s->sums.assign(perBlock, Scratch::Sum{Vec3d(0.0), Vec3d(0.0), Vec3d(0.0), Vec3d(0.0), 0});
        const FieldCache::Held held = cache.acquire(blocks[b], s->work);
        std::array<float, 512> trust;
        for (int i = 0; i < 512; ++i) {
            // A voxel the cache left out lies off the band (FieldCache::keepBand).
            const FieldCache::Entry* kept = held.block->find(i);
            if (!kept) {
                trust[std::size_t(i)] = -1.f;
                continue;
            }
            const FieldCache::Entry& e = *kept;
            const Coord v = blocks[b].offsetBy(i >> 6, (i >> 3) & 7, i & 7);
            const double c = field->trust(e, v);
            trust[std::size_t(i)] = float(c);
            if (c < 0.0) continue;
            auto& cell = s->sums[std::size_t(grid.cellOfVoxel(b, v)) - b * perBlock];
            const Vec3d g(e.gradient[0], e.gradient[1], e.gradient[2]);
            const Vec3d n = (side / g.length()) * g;
            cell.normal += n;
            ++cell.voxels;
            if (c > 0.0) {
                const Vec3d d = unit(e.e1);
                Vec3d& ref = cell.first;
                if (ref.lengthSqr() == 0.0) ref = d;
                cell.data += c * matchCross(d, n, ref);
                Vec3d t1 = tangential(ref, n);
                const double tl = t1.length();
                if (tl > 1e-9) {
                    t1 /= tl;
                    const double a = 4.0 * std::atan2(d.dot(n.cross(t1)), d.dot(t1));
                    cell.quarter += Vec3d(c * std::cos(a), c * std::sin(a), c);
                }
            }
        }
        cache.release(held);
        std::array<float, 512> agreementOf{};
        // Exactly the block's live cells: grown one by one, the lists of all blocks took
        // up to twice that, at the pass's peak, beside a full cache.
        found[b].reserve(std::size_t(std::count_if(
            s->sums.begin(), s->sums.end(), [](const auto& sum) { return sum.voxels > 0; })));
        for (std::size_t l = 0; l < perBlock; ++l) {
            const auto& sum = s->sums[l];
            if (sum.voxels == 0) continue;
            const double nl = sum.normal.length();
            const Vec3d normal = nl > 0.0 ? sum.normal / nl : Vec3d(0, 0, 1);
            const Vec3d d = tangential(sum.data, normal);
            const double dl = d.length();
            const Vec3d& q = sum.quarter;
            const double agreement = q[2] > 0.0 ? std::hypot(q[0], q[1]) / q[2] : 0.0;
            const Vec3d ring = normal.cross(light);
            found[b].push_back(
                CellData{std::uint16_t(l), narrow(normal), narrow(dl > 0.0 ? d / dl : Vec3d(0.0)),
                         narrow(ring.length() > 0.05 ? ring / ring.length() : Vec3d(0.0)),
                         float(std::min(1.0, dl / sum.voxels) * agreementTrust(agreement)),
                         float(agreement)});
            agreementOf[l] = float(agreement);
        }
        auto& count = counts.local();
        for (int i = 0; i < 512; ++i) {
            if (trust[std::size_t(i)] < 0.f) continue;
            const Coord v = blocks[b].offsetBy(i >> 6, (i >> 3) & 7, i & 7);
            const float agreement = agreementOf[std::size_t(grid.cellOfVoxel(b, v)) - b * perBlock];
            ++count.first;
            count.second += trust[std::size_t(i)] * float(agreementTrust(agreement)) >= 1.f;
        }
    });

    std::size_t bandVoxels = 0, confidentVoxels = 0;
    for (const auto& c : counts) {
        bandVoxels += c.first;
        confidentVoxels += c.second;
    }
    if (ranks) {
        std::vector<unsigned char> mine;
        ByteWriter out(mine);
        out.put(bandVoxels);
        out.put(confidentVoxels);
        for (std::size_t b = share.first; b < share.second; ++b) out.putVector(found[b]);
        gatherFromOthers(*ranks, mine, [&](int r, ByteReader& in) {
            bandVoxels += in.get<std::size_t>();
            confidentVoxels += in.get<std::size_t>();
            const auto [from, to] = rankShare(blocks.size(), r, ranks->size());
            for (std::size_t b = from; b < to; ++b) in.getVector(found[b]);
        });
    }

    // The live cells in block order, into flat arrays.
    std::vector<std::size_t> first(blocks.size() + 1, 0);
    for (std::size_t b = 0; b < blocks.size(); ++b) first[b + 1] = first[b] + found[b].size();
    const std::size_t live = first.back();
    grid.cells.resize(live);
    std::vector<Vec3f>& normal = field->normal;
    normal.resize(live);
    field->agreement.resize(live);
    std::vector<Vec3f> data(live), isophote(live);
    std::vector<float> cellStrength(live);
    tbb::parallel_for(std::size_t(0), blocks.size(), [&](std::size_t b) {
        for (std::size_t j = 0; j < found[b].size(); ++j) {
            const CellData& c = found[b][j];
            const std::size_t k = first[b] + j;
            const std::size_t at = b * perBlock + c.local;
            grid.cells[k] = std::int32_t(at);
            grid.live[at] = std::int32_t(k);
            normal[k] = c.normal;
            field->agreement[k] = c.agreement;
            data[k] = c.data;
            isophote[k] = c.isophote;
            cellStrength[k] = c.strength;
        }
        std::vector<CellData>().swap(found[b]);
    });
    found = {};

    // 2. Propagation: Jacobi sweeps of the confidence-weighted cross average over the 26
    // neighbours, each matched to the cell's current direction, with the cell's own data and
    // the isophote fallback as weak anchors. Double-buffered: no order dependence.
    std::vector<Vec3f> dir(live, Vec3f(0.f)), nextDir(live, Vec3f(0.f));
    std::vector<float> strength(live, 0.f), nextStrength(live, 0.f);
    for (std::size_t i = 0; i < live; ++i) {
        if (cellStrength[i] > 0.f) {
            dir[i] = data[i];
            strength[i] = cellStrength[i];
        } else if (isophote[i].lengthSqr() > 0.f) {
            dir[i] = isophote[i];
            strength[i] = float(kIsophoteWeight);
        }
    }
    int sweeps = 0;
    for (; sweeps < o.maxIterations; ++sweeps) {
        // Cells that still turn by more than about 2.5 degrees (an integer count, so the
        // stopping sweep does not depend on the order of a floating-point reduction).
        const std::size_t moving = tbb::parallel_reduce(
            tbb::blocked_range<std::size_t>(0, live), std::size_t(0),
            [&](const tbb::blocked_range<std::size_t>& r, std::size_t count) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) {
                    const Vec3d n = wide(normal[i]);
                    Vec3d ref = wide(dir[i]);
                    // A cell without a direction yet takes its first neighbour's with one.
                    if (ref.lengthSqr() == 0.0) {
                        grid.forNeighbours(i, [&](std::size_t m) {
                            if (ref.lengthSqr() == 0.0) ref = wide(dir[m]);
                        });
                    }
                    nextDir[i] = dir[i];
                    nextStrength[i] = strength[i];
                    if (ref.lengthSqr() == 0.0) continue;
                    // The cell's own direction, as much as any neighbour: damps the flips a
                    // cross field's Jacobi sweeps otherwise keep making near singularities.
                    Vec3d sum = double(strength[i]) * ref;
                    double reach = kIsophoteWeight;
                    if (cellStrength[i] > 0.f)
                        sum += 4.0 * cellStrength[i] * matchCross(wide(data[i]), n, ref);
                    if (isophote[i].lengthSqr() > 0.f)
                        sum += kIsophoteWeight * matchCross(wide(isophote[i]), n, ref);
                    grid.forNeighbours(i, [&](std::size_t m) {
                        if (strength[m] <= 0.f) return;
                        sum += double(strength[m]) * matchCross(wide(dir[m]), wide(normal[m]), ref);
                        reach = std::max(reach, kFade * strength[m]);
                    });
                    sum = tangential(sum, n);
                    const double l = sum.length();
                    if (!(l > 1e-12)) continue;
                    const Vec3d now = sum / l;
                    nextDir[i] = narrow(now);
                    nextStrength[i] = float(std::max(double(cellStrength[i]), reach));
                    const double moved =
                        dir[i].lengthSqr() == 0.f
                            ? 1.0
                            : 1.0 - std::abs(now.dot(matchCross(wide(dir[i]), n, now)));
                    count += moved > 1e-3;
                }
                return count;
            },
            std::plus<std::size_t>());
        dir.swap(nextDir);
        strength.swap(nextStrength);
        // Settled enough: the last 3% creep towards a field no stroke would tell apart
        // (measured on engine: 2% gives the same neighbour angles and fidelity after 20
        // sweeps instead of 14).
        if (moving <= live / 33) {
            ++sweeps;
            break;
        }
    }
    std::vector<Vec3f>().swap(nextDir);
    std::vector<float>().swap(nextStrength);

    // 3. Which branch of each cell's cross is the hatch, where data says so: the data's e1
    // where it is trusted, carried to the cells around by neighbours' votes, so that the
    // branch changes only where a cross field must (its singularities), not wherever noise
    // swaps e1 and e2. Cells without trusted data vote weakly for the branch nearer the
    // isophote, so far from any data (a sphere, a plane's face) the hatch rings the light's
    // axis or runs parallel. Jacobi sweeps, as above. A voxel whose cells hold no label at
    // all takes the branch nearer its own isophote (CoherentField::rewrite).
    std::vector<Vec3f> label(live, Vec3f(0.f)), nextLabel(live, Vec3f(0.f));
    std::vector<float> vote(live, 0.f), nextVote(live, 0.f);
    // The data names the hatch where at least half of it is trusted (weak data may set the
    // field's lines, but not which of them is the hatch).
    const auto anchorOf = [&](std::size_t i, double& weight) {
        const bool trusted = cellStrength[i] >= 0.5f;
        weight = trusted                         ? 4.0 * cellStrength[i]
                 : isophote[i].lengthSqr() > 0.f ? kIsophoteLabel
                                                 : 0.0;
        return trusted ? wide(data[i]) : wide(isophote[i]);
    };
    for (std::size_t i = 0; i < live; ++i) {
        double w;
        const Vec3d a = anchorOf(i, w);
        const Vec3d d = wide(dir[i]);
        if (d.lengthSqr() == 0.0 || a.lengthSqr() == 0.0) continue;
        const Vec3d other = wide(normal[i]).cross(d);
        label[i] = narrow(std::abs(a.dot(d)) >= std::abs(a.dot(other)) ? d : other);
        vote[i] = float(w);
    }
    int labelSweeps = 0;
    for (; labelSweeps < o.maxIterations; ++labelSweeps) {
        const std::size_t changed = tbb::parallel_reduce(
            tbb::blocked_range<std::size_t>(0, live), std::size_t(0),
            [&](const tbb::blocked_range<std::size_t>& r, std::size_t count) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) {
                    nextLabel[i] = label[i];
                    nextVote[i] = vote[i];
                    if (dir[i].lengthSqr() == 0.f) continue;
                    const Vec3d b0 = wide(dir[i]), b1 = wide(normal[i]).cross(b0);
                    double w;
                    const Vec3d a = anchorOf(i, w);
                    const Vec3d own = wide(label[i]);
                    // Squared dots: labels are lines, without sign.
                    double s0 = w * sqr(a.dot(b0)) + vote[i] * sqr(own.dot(b0));
                    double s1 = w * sqr(a.dot(b1)) + vote[i] * sqr(own.dot(b1));
                    double reach = a.lengthSqr() > 0.0 ? w : 0.0;
                    grid.forNeighbours(i, [&](std::size_t m) {
                        if (vote[m] <= 0.f) return;
                        const Vec3d l = wide(label[m]);
                        s0 += vote[m] * sqr(l.dot(b0));
                        s1 += vote[m] * sqr(l.dot(b1));
                        reach = std::max(reach, kFade * vote[m]);
                    });
                    if (!(s0 > 0.0 || s1 > 0.0)) continue;
                    const Vec3d pick = s0 >= s1 ? b0 : b1;
                    nextLabel[i] = narrow(pick);
                    nextVote[i] = float(reach);
                    count += std::abs(pick.dot(own)) < 0.5;
                }
                return count;
            },
            std::plus<std::size_t>());
        label.swap(nextLabel);
        vote.swap(nextVote);
        // The last 0.5% take as many sweeps again, one cell at a time, for no visible change.
        if (changed <= live / 200) {
            ++labelSweeps;
            break;
        }
    }

    if (stats) {
        *stats = CoherenceStats{};
        stats->blocks = blocks.size();
        stats->bandVoxels = bandVoxels;
        stats->confidentVoxels = confidentVoxels;
        stats->cells = live;
        for (std::size_t i = 0; i < live; ++i)
            stats->isophoteCells += cellStrength[i] == 0.f && strength[i] <= float(kIsophoteWeight);
        stats->iterations = sweeps;
        stats->labelSweeps = labelSweeps;
        stats->cellVoxels = edge;
    }

    // 4. Back to the voxels: the cache rewrites the band's blocks with the cells' field now
    // and whenever it computes one of them again.
    field->dir = std::move(dir);
    field->label = std::move(label);
    cache.setRewrite(
        [field](const Coord& origin, FieldCache::Block& block) { field->rewrite(origin, block); });
}

}  // namespace vdbhatch
