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
    return blocks;
}

namespace {

/// A coarse cell of the band: what its voxels say, and its normal.
struct Cell {
    Vec3d normal{0.0};    ///< unit; the mean of its voxels'
    Vec3d data{0.0};      ///< unit cross representative of its confident voxels (or zero)
    Vec3d isophote{0.0};  ///< unit n x l, or zero near the light's poles
    double strength = 0;  ///< how much the data says: |confidence-weighted mean|, in [0, 1]
    /// How well its confident voxels agree, up to quarter turns: the confidence-weighted mean
    /// of (cos 4a, sin 4a), a their angles in the tangent plane; 1 aligned, near 0 for noise.
    double agreement = 0;
    Vec3d quarter{0.0};  ///< the sum behind agreement (x, y) and the confidence sum (z)
    int voxels = 0;      ///< band voxels in it; cells with none take no part
};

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

/// The band's coarse cells over the blocks, and how to find them.
class CellGrid {
public:
    CellGrid(std::vector<Coord> blocks, int cellVoxels)
        : mBlocks(std::move(blocks)), mEdge(cellVoxels), mPerAxis(8 / cellVoxels) {
        mIndex.reserve(mBlocks.size());
        for (std::size_t b = 0; b < mBlocks.size(); ++b) mIndex.emplace(mBlocks[b], int(b));
        cells.resize(mBlocks.size() * std::size_t(perBlock()));
    }

    /// The index of the block whose lowest voxel is @a origin, or -1.
    int block(const Coord& origin) const {
        const auto it = mIndex.find(origin);
        return it == mIndex.end() ? -1 : it->second;
    }

    int perBlock() const { return mPerAxis * mPerAxis * mPerAxis; }
    int edge() const { return mEdge; }
    /// The cell holding voxel @a v of block @a b (v in the block).
    int cellOfVoxel(std::size_t b, const Coord& v) const {
        const Coord l = v - mBlocks[b];
        return int(b) * perBlock() + ((l[0] / mEdge) * mPerAxis + l[1] / mEdge) * mPerAxis +
               l[2] / mEdge;
    }
    /// The cell at cell coordinate @a g (voxel / edge), or -1 outside the blocks.
    int at(const Coord& g) const {
        const Coord o((g[0] * mEdge) & ~7, (g[1] * mEdge) & ~7, (g[2] * mEdge) & ~7);
        const auto it = mIndex.find(o);
        if (it == mIndex.end()) return -1;
        const Coord l(g[0] - o[0] / mEdge, g[1] - o[1] / mEdge, g[2] - o[2] / mEdge);
        return it->second * perBlock() + (l[0] * mPerAxis + l[1]) * mPerAxis + l[2];
    }
    /// The indices of the 27 blocks around block @a b (itself in the middle), -1 where none:
    /// what at() needs for any cell a voxel of the block or its neighbours' cells reach.
    std::array<int, 27> around(std::size_t b) const {
        std::array<int, 27> near;
        for (int k = 0; k < 27; ++k) {
            const auto it = mIndex.find(
                mBlocks[b].offsetBy(8 * (k / 9 - 1), 8 * (k / 3 % 3 - 1), 8 * (k % 3 - 1)));
            near[std::size_t(k)] = it == mIndex.end() ? -1 : it->second;
        }
        return near;
    }
    /// at(g) for a cell within a block of block @a b, from its around(b).
    int at(const Coord& g, std::size_t b, const std::array<int, 27>& near) const {
        const Coord o((g[0] * mEdge) & ~7, (g[1] * mEdge) & ~7, (g[2] * mEdge) & ~7);
        const Coord d = (o - mBlocks[b]) >> 3;
        if (std::abs(d[0]) > 1 || std::abs(d[1]) > 1 || std::abs(d[2]) > 1) return at(g);
        const int blk = near[std::size_t((d[0] + 1) * 9 + (d[1] + 1) * 3 + d[2] + 1)];
        if (blk < 0) return -1;
        const Coord l(g[0] - o[0] / mEdge, g[1] - o[1] / mEdge, g[2] - o[2] / mEdge);
        return blk * perBlock() + (l[0] * mPerAxis + l[1]) * mPerAxis + l[2];
    }
    /// The cell coordinate of cell @a i.
    Coord coord(int i) const {
        const int b = i / perBlock(), l = i % perBlock();
        const Coord& o = mBlocks[std::size_t(b)];
        return Coord(o[0] / mEdge + l / (mPerAxis * mPerAxis),
                     o[1] / mEdge + (l / mPerAxis) % mPerAxis, o[2] / mEdge + l % mPerAxis);
    }

    std::vector<Cell> cells;

private:
    std::vector<Coord> mBlocks;
    int mEdge, mPerAxis;
    std::unordered_map<Coord, int, CoordHash> mIndex;
};

/// How far the principal directions at one voxel can be trusted, in [0, 1].
double confidence(const FieldCache::Entry& e, const CoherenceOptions& o) {
    if (e.flags != 0) return 0.0;
    const double gap = std::abs(double(e.k1) - double(e.k2));
    const double floor = std::max(o.minAnisotropy, o.minRelativeAnisotropy * std::abs(e.k1));
    if (!(floor > 0.0)) return gap > 0.0 ? 1.0 : 0.0;
    return std::clamp((gap - floor) / floor, 0.0, 1.0);
}

/// How far a cell's agreement (see Cell) lets its voxels be trusted: not at all below 0.3,
/// which noise reaches in a cell of a few dozen voxels, fully from 0.7, which smooth surfaces
/// exceed (0.9 and more on a torus; mostly 0.5 to 1 on engine, 0.1 to 0.4 on foot's skin).
double agreementTrust(double agreement) { return std::clamp((agreement - 0.3) / 0.4, 0.0, 1.0); }

double sqr(double x) { return x * x; }

Vec3d unit(const float v[3]) {
    Vec3d u(v[0], v[1], v[2]);
    const double l = u.length();
    return l > 0.0 ? u / l : Vec3d(0.0);
}

/// What the coherence pass leaves for the cache to rewrite blocks with, as they are computed
/// (FieldCache::setRewrite): the coarse cells' field and labels.
struct CoherentField {
    CellGrid grid;
    std::vector<Vec3d> dir, label;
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

    /// The cells' field interpolated at each band voxel of the block at @a origin, blended
    /// with its own principal direction by its confidence. Blocks away from the band keep
    /// their principal directions.
    void rewrite(const Coord& origin, FieldCache::Block& block) const;
};

void CoherentField::rewrite(const Coord& origin, FieldCache::Block& block) const {
    const int found = grid.block(origin);
    if (found < 0) return;
    const auto b = std::size_t(found);
    const int edge = grid.edge();
    const std::array<int, 27> near = grid.around(b);
    for (int i = 0; i < 512; ++i) {
        FieldCache::Entry& e = block[std::size_t(i)];
        const Coord v = origin.offsetBy(i >> 6, (i >> 3) & 7, i & 7);
        float c = float(trust(e, v));
        if (c < 0.f) continue;
        const Vec3d n = unit(e.gradient) * side;
        // A voxel is trusted no more than its cell's voxels agree: noise on a scan's skin
        // has a large |k1 - k2| but directions that disagree from voxel to voxel.
        c *= float(agreementTrust(grid.cells[std::size_t(grid.cellOfVoxel(b, v))].agreement));
        // Cell centres sit at (g + 1/2) edge - 1/2 in voxel coordinates.
        Vec3d q;
        for (int a = 0; a < 3; ++a) q[a] = (v[a] + 0.5) / edge - 0.5;
        const Coord base(int(std::floor(q[0])), int(std::floor(q[1])), int(std::floor(q[2])));
        const Vec3d f = q - base.asVec3d();
        Vec3d field(0.0), ref(0.0), hatch(0.0);
        for (int k = 0; k < 8; ++k) {
            const int at = grid.at(base.offsetBy(k >> 2, (k >> 1) & 1, k & 1), b, near);
            if (at < 0 || dir[std::size_t(at)].lengthSqr() == 0.0) continue;
            const double w = ((k >> 2) ? f[0] : 1 - f[0]) * (((k >> 1) & 1) ? f[1] : 1 - f[1]) *
                             ((k & 1) ? f[2] : 1 - f[2]);
            const Vec3d& d = dir[std::size_t(at)];
            if (ref.lengthSqr() == 0.0) ref = d;
            field += (w + 1e-6) * matchCross(d, grid.cells[std::size_t(at)].normal, ref);
            const Vec3d& l = label[std::size_t(at)];
            hatch += (w + 1e-6) * (l.dot(hatch) < 0.0 ? -l : l);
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

/// The coarse cells' edge in voxels: 1, 2, 4 or 8, the first whose 1.5 edges reach the
/// smoothing scale.
int cellEdge(const CoherenceOptions& o, double voxel) {
    int edge = 1;
    while (edge < 8 && 1.5 * edge * voxel < o.smoothing) edge *= 2;
    return edge;
}

}  // namespace

std::size_t coherenceBytes(std::size_t blocks, const CoherenceOptions& o, double voxel) {
    const int edge = cellEdge(o, voxel);
    const std::size_t cells = std::size_t(512 / (edge * edge * edge));
    // Per cell: the cell, its neighbours, and the double-buffered field and labels.
    const std::size_t perCell =
        sizeof(Cell) + 26 * sizeof(int) + 4 * sizeof(Vec3d) + 4 * sizeof(double) + sizeof(int);
    const std::size_t perBlock = cells * perCell + sizeof(Coord) + 64;  // and the block index
    return blocks * perBlock;
}

void makeCoherent(FieldCache& cache, const std::vector<Coord>& blocks, double iso,
                  const CoherenceOptions& o, CoherenceStats* stats) {
    const Volume& volume = cache.volume();
    const double voxel = LinearMap(volume.grid->transform()).minVoxelSize();
    Vec3d light = o.light;
    light = light.length() > 0.0 ? light / light.length() : Vec3d(0, 0, 1);
    const int edge = cellEdge(o, voxel);
    const auto field = std::make_shared<CoherentField>(
        CoherentField{CellGrid(blocks, edge),
                      {},
                      {},
                      o,
                      iso,
                      2.0 * voxel,
                      volume.polarity == Polarity::LevelSet ? 1.0 : -1.0,
                      light});
    CellGrid& grid = field->grid;
    const double side = field->side;

    // 1. Each block (in parallel; the tracer would compute most of them anyway): its band
    // voxels' confidence, and the coarse cells' data. A block is held only while it is read,
    // so a bounded cache may evict it again.
    struct Scratch {
        BlockDerivatives block;
        std::vector<Derivatives> derivatives;
    };
    tbb::enumerable_thread_specific<std::unique_ptr<Scratch>> scratch;
    tbb::enumerable_thread_specific<std::pair<std::size_t, std::size_t>> counts;
    tbb::parallel_for(std::size_t(0), blocks.size(), [&](std::size_t b) {
        auto& s = scratch.local();
        if (!s) s.reset(new Scratch{BlockDerivatives(*volume.grid, cache.kernel()), {}});
        const FieldCache::Held held = cache.acquire(blocks[b], s->block, s->derivatives);
        const FieldCache::Block& data = *held.block;
        std::array<float, 512> trust;
        std::vector<Vec3d> first(std::size_t(grid.perBlock()), Vec3d(0.0));
        for (int i = 0; i < 512; ++i) {
            const FieldCache::Entry& e = data[std::size_t(i)];
            const Coord v = blocks[b].offsetBy(i >> 6, (i >> 3) & 7, i & 7);
            const double c = field->trust(e, v);
            trust[std::size_t(i)] = float(c);
            if (c < 0.0) continue;
            const int ci = grid.cellOfVoxel(b, v);
            Cell& cell = grid.cells[std::size_t(ci)];
            const Vec3d g(e.gradient[0], e.gradient[1], e.gradient[2]);
            const Vec3d n = (side / g.length()) * g;
            cell.normal += n;
            ++cell.voxels;
            if (c > 0.0) {
                const Vec3d d = unit(e.e1);
                Vec3d& ref = first[std::size_t(ci % grid.perBlock())];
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
        for (int l = 0; l < grid.perBlock(); ++l) {
            Cell& cell = grid.cells[b * std::size_t(grid.perBlock()) + std::size_t(l)];
            if (cell.voxels == 0) continue;
            const double nl = cell.normal.length();
            cell.normal = nl > 0.0 ? cell.normal / nl : Vec3d(0, 0, 1);
            const Vec3d d = tangential(cell.data, cell.normal);
            const double dl = d.length();
            const Vec3d& q = cell.quarter;
            cell.agreement = q[2] > 0.0 ? std::hypot(q[0], q[1]) / q[2] : 0.0;
            cell.strength = std::min(1.0, dl / cell.voxels) * agreementTrust(cell.agreement);
            cell.data = dl > 0.0 ? d / dl : Vec3d(0.0);
            const Vec3d ring = cell.normal.cross(light);
            cell.isophote = ring.length() > 0.05 ? ring / ring.length() : Vec3d(0.0);
        }
        auto& count = counts.local();
        for (int i = 0; i < 512; ++i) {
            if (trust[std::size_t(i)] < 0.f) continue;
            const Coord v = blocks[b].offsetBy(i >> 6, (i >> 3) & 7, i & 7);
            const double agreement = grid.cells[std::size_t(grid.cellOfVoxel(b, v))].agreement;
            ++count.first;
            count.second += trust[std::size_t(i)] * float(agreementTrust(agreement)) >= 1.f;
        }
    });
    // 3. Propagation: Jacobi sweeps of the confidence-weighted cross average over the 26
    // neighbours, each matched to the cell's current direction, with the cell's own data and
    // the isophote fallback as weak anchors. Double-buffered: no order dependence.
    std::vector<int> live;
    for (std::size_t i = 0; i < grid.cells.size(); ++i)
        if (grid.cells[i].voxels > 0) live.push_back(int(i));
    std::vector<int> neighbours(live.size() * 26, -1);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, live.size()),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          std::size_t block = std::size_t(-1);
                          std::array<int, 27> near{};
                          for (std::size_t k = range.begin(); k != range.end(); ++k) {
                              const Coord g = grid.coord(live[k]);
                              const auto b = std::size_t(live[k] / grid.perBlock());
                              if (b != block) near = grid.around(block = b);
                              int m = 0;
                              for (int dx = -1; dx <= 1; ++dx)
                                  for (int dy = -1; dy <= 1; ++dy)
                                      for (int dz = -1; dz <= 1; ++dz) {
                                          if (!dx && !dy && !dz) continue;
                                          const int n = grid.at(g.offsetBy(dx, dy, dz), b, near);
                                          if (n >= 0 && grid.cells[std::size_t(n)].voxels > 0)
                                              neighbours[k * 26 + m++] = n;
                                      }
                          }
                      });
    const std::size_t total = grid.cells.size();
    std::vector<Vec3d> dir(total, Vec3d(0.0)), nextDir(total, Vec3d(0.0));
    std::vector<double> strength(total, 0.0), nextStrength(total, 0.0);
    for (int i : live) {
        const Cell& c = grid.cells[std::size_t(i)];
        if (c.strength > 0.0) {
            dir[std::size_t(i)] = c.data;
            strength[std::size_t(i)] = c.strength;
        } else if (c.isophote.lengthSqr() > 0.0) {
            dir[std::size_t(i)] = c.isophote;
            strength[std::size_t(i)] = kIsophoteWeight;
        }
    }
    int sweeps = 0;
    for (; sweeps < o.maxIterations; ++sweeps) {
        // Cells that still turn by more than about 2.5 degrees (an integer count, so the
        // stopping sweep does not depend on the order of a floating-point reduction).
        const std::size_t moving = tbb::parallel_reduce(
            tbb::blocked_range<std::size_t>(0, live.size()), std::size_t(0),
            [&](const tbb::blocked_range<std::size_t>& r, std::size_t count) {
                for (std::size_t k = r.begin(); k != r.end(); ++k) {
                    const auto i = std::size_t(live[k]);
                    const Cell& c = grid.cells[i];
                    Vec3d ref = dir[i];
                    const int* nb = &neighbours[k * 26];
                    for (int m = 0; m < 26 && nb[m] >= 0 && ref.lengthSqr() == 0.0; ++m)
                        ref = dir[std::size_t(nb[m])];
                    nextDir[i] = dir[i];
                    nextStrength[i] = strength[i];
                    if (ref.lengthSqr() == 0.0) continue;
                    // The cell's own direction, as much as any neighbour: damps the flips a
                    // cross field's Jacobi sweeps otherwise keep making near singularities.
                    Vec3d sum = strength[i] * ref;
                    double reach = kIsophoteWeight;
                    if (c.strength > 0.0)
                        sum += 4.0 * c.strength * matchCross(c.data, c.normal, ref);
                    if (c.isophote.lengthSqr() > 0.0)
                        sum += kIsophoteWeight * matchCross(c.isophote, c.normal, ref);
                    for (int m = 0; m < 26 && nb[m] >= 0; ++m) {
                        const auto n = std::size_t(nb[m]);
                        if (strength[n] <= 0.0) continue;
                        sum += strength[n] * matchCross(dir[n], grid.cells[n].normal, ref);
                        reach = std::max(reach, kFade * strength[n]);
                    }
                    sum = tangential(sum, c.normal);
                    const double l = sum.length();
                    if (!(l > 1e-12)) continue;
                    nextDir[i] = sum / l;
                    nextStrength[i] = std::max(c.strength, reach);
                    const double moved = dir[i].lengthSqr() == 0.0
                                             ? 1.0
                                             : 1.0 - std::abs(nextDir[i].dot(
                                                         matchCross(dir[i], c.normal, nextDir[i])));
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
        if (moving <= live.size() / 33) {
            ++sweeps;
            break;
        }
    }

    // 3b. Which branch of each cell's cross is the hatch, where data says so: the data's e1
    // where it is trusted, carried to the cells around by neighbours' votes, so that the
    // branch changes only where a cross field must (its singularities), not wherever noise
    // swaps e1 and e2. Cells without trusted data vote weakly for the branch nearer the
    // isophote, so far from any data (a sphere, a plane's face) the hatch rings the light's
    // axis or runs parallel. Jacobi sweeps, as above. A voxel whose cells hold no label at
    // all takes the branch nearer its own isophote (step 5).
    std::vector<Vec3d> label(total, Vec3d(0.0)), nextLabel(total, Vec3d(0.0));
    std::vector<double> vote(total, 0.0), nextVote(total, 0.0);
    // The data names the hatch where at least half of it is trusted (weak data may set the
    // field's lines, but not which of them is the hatch).
    const auto anchorOf = [&](const Cell& c, double& weight) {
        const bool trusted = c.strength >= 0.5;
        weight = trusted ? 4.0 * c.strength : c.isophote.lengthSqr() > 0.0 ? kIsophoteLabel : 0.0;
        return trusted ? c.data : c.isophote;
    };
    for (int i : live) {
        const auto u = std::size_t(i);
        const Cell& c = grid.cells[u];
        double w;
        const Vec3d a = anchorOf(c, w);
        if (dir[u].lengthSqr() == 0.0 || a.lengthSqr() == 0.0) continue;
        const Vec3d other = c.normal.cross(dir[u]);
        label[u] = std::abs(a.dot(dir[u])) >= std::abs(a.dot(other)) ? dir[u] : other;
        vote[u] = w;
    }
    int labelSweeps = 0;
    for (; labelSweeps < o.maxIterations; ++labelSweeps) {
        const std::size_t changed = tbb::parallel_reduce(
            tbb::blocked_range<std::size_t>(0, live.size()), std::size_t(0),
            [&](const tbb::blocked_range<std::size_t>& r, std::size_t count) {
                for (std::size_t k = r.begin(); k != r.end(); ++k) {
                    const auto i = std::size_t(live[k]);
                    const Cell& c = grid.cells[i];
                    nextLabel[i] = label[i];
                    nextVote[i] = vote[i];
                    if (dir[i].lengthSqr() == 0.0) continue;
                    const Vec3d b0 = dir[i], b1 = c.normal.cross(dir[i]);
                    double w;
                    const Vec3d a = anchorOf(c, w);
                    // Squared dots: labels are lines, without sign.
                    double s0 = w * sqr(a.dot(b0)) + vote[i] * sqr(label[i].dot(b0));
                    double s1 = w * sqr(a.dot(b1)) + vote[i] * sqr(label[i].dot(b1));
                    double reach = a.lengthSqr() > 0.0 ? w : 0.0;
                    const int* nb = &neighbours[k * 26];
                    for (int m = 0; m < 26 && nb[m] >= 0; ++m) {
                        const auto n = std::size_t(nb[m]);
                        if (vote[n] <= 0.0) continue;
                        s0 += vote[n] * sqr(label[n].dot(b0));
                        s1 += vote[n] * sqr(label[n].dot(b1));
                        reach = std::max(reach, kFade * vote[n]);
                    }
                    if (!(s0 > 0.0 || s1 > 0.0)) continue;
                    nextLabel[i] = s0 >= s1 ? b0 : b1;
                    nextVote[i] = reach;
                    count += std::abs(nextLabel[i].dot(label[i])) < 0.5;
                }
                return count;
            },
            std::plus<std::size_t>());
        label.swap(nextLabel);
        vote.swap(nextVote);
        // The last 0.5% take as many sweeps again, one cell at a time, for no visible change.
        if (changed <= live.size() / 200) {
            ++labelSweeps;
            break;
        }
    }

    // 4. Back to the voxels: the cache rewrites the band's blocks with the cells' field now
    // and whenever it computes one of them again.
    field->dir = std::move(dir);
    field->label = std::move(label);
    cache.setRewrite(
        [field](const Coord& origin, FieldCache::Block& block) { field->rewrite(origin, block); });
    if (stats) {
        *stats = CoherenceStats{};
        stats->blocks = blocks.size();
        for (const auto& c : counts) {
            stats->bandVoxels += c.first;
            stats->confidentVoxels += c.second;
        }
        stats->cells = live.size();
        for (int i : live) {
            const Cell& c = grid.cells[std::size_t(i)];
            if (c.strength == 0.0 && strength[std::size_t(i)] <= kIsophoteWeight)
                ++stats->isophoteCells;
        }
        stats->iterations = sweeps;
        stats->labelSweeps = labelSweeps;
        stats->cellVoxels = edge;
    }
}

}  // namespace vdbhatch
