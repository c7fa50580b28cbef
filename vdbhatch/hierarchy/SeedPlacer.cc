#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/hierarchy/SeedPlacer.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ostream>

namespace vdbhatch {

using openvdb::Coord;
using openvdb::Vec3d;

namespace {

bool lessCell(const Seed& a, const Seed& b) {
    if (a.cell[0] != b.cell[0]) return a.cell[0] < b.cell[0];
    if (a.cell[1] != b.cell[1]) return a.cell[1] < b.cell[1];
    return a.cell[2] < b.cell[2];
}

/// A level-1 region to seed, its statistics packed: on foot at 512^3 the list with them
/// decoded (48 bytes a region) was the seeding's peak, past a limit the rest kept to.
struct Candidate {
    Coord region;
    std::uint32_t packed;
};

/// Everything one thread needs while it walks regions and places seeds.
struct Walker {
    const Volume& volume;
    const StatisticsHierarchy& h;
    const SeedOptions& options;
    double iso, voxel;
    DerivativeSampler sampler;
    openvdb::FloatGrid::ConstAccessor values;
    std::vector<Seed> seeds;
    std::vector<Candidate> candidates;  ///< level-1 regions to seed
    double gradientScale = 0.0;         ///< the largest |gradient| among all candidates
    double meanWeight = 0.0;            ///< seedWeight's mean over every surface cell
    SeedStats stats;

    Walker(const Volume& v, const StatisticsHierarchy& hh, const SeedOptions& o, double isoValue,
           const KernelSpec& kernel)
        : volume(v),
          h(hh),
          options(o),
          iso(isoValue),
          voxel(LinearMap(v.grid->transform()).minVoxelSize()),
          sampler(*v.grid, kernel),
          values(v.grid->getConstAccessor()) {}
    Walker(const Walker& o)
        : volume(o.volume),
          h(o.h),
          options(o.options),
          iso(o.iso),
          voxel(o.voxel),
          sampler(o.sampler),
          values(o.volume.grid->getConstAccessor()) {}

    /// Whether the walk goes into region @a r of level @a l (paper 4.1: not empty, holds
    /// the iso-value, curved enough), with its statistics.
    bool enter(int l, const Coord& r, std::uint32_t& packed) {
        ++stats.regionsVisited;
        if (!h.packedRegion(l, r, packed)) return false;
        const RegionStats s = h.decode(packed);
        if (!s.mayContain(iso)) return false;
        return options.dense || s.maxMeanCurvature * voxel >= options.minMeanCurvature;
    }

    void walk(int l, const Coord& r) {
        std::uint32_t packed;
        if (!enter(l, r, packed)) return;
        if (l == 1) {
            candidates.push_back({r, packed});
            return;
        }
        const Coord c(2 * r[0], 2 * r[1], 2 * r[2]);
        for (int i = 0; i < 8; ++i) walk(l - 1, c.offsetBy(i >> 2, (i >> 1) & 1, i & 1));
    }

    /// The cells of a level-1 region the iso-surface crosses, as a bit per cell.
    unsigned surfaceCells(const Coord& r) {
        const Coord v0(2 * r[0], 2 * r[1], 2 * r[2]);
        float corner[3][3][3];
        for (int x = 0; x < 3; ++x)
            for (int y = 0; y < 3; ++y)
                for (int z = 0; z < 3; ++z) corner[x][y][z] = values.getValue(v0.offsetBy(x, y, z));
        unsigned mask = 0;
        for (int i = 0; i < 8; ++i) {
            const int cx = i >> 2, cy = (i >> 1) & 1, cz = i & 1;
            float lo = corner[cx][cy][cz], hi = lo;
            for (int j = 0; j < 8; ++j) {
                const float v = corner[cx + (j >> 2)][cy + ((j >> 1) & 1)][cz + (j & 1)];
                lo = std::min(lo, v);
                hi = std::max(hi, v);
            }
            if (lo <= iso && iso <= hi && lo != hi) mask |= 1u << i;
        }
        return mask;
    }

    /// Second pass: each surface cell of the region (a bit of @a mask, from surfaceCells)
    /// draws its seed.
    void seedRegion(const Coord& r, const RegionStats& s, unsigned mask) {
        if (!mask) return;
        const double p =
            options.dense ? 1.0 : seedProbability(s, gradientScale, meanWeight, voxel, options);
        const Coord v0(2 * r[0], 2 * r[1], 2 * r[2]);
        for (int i = 0; i < 8; ++i) {
            if (!(mask & (1u << i))) continue;
            const Coord cell = v0.offsetBy(i >> 2, (i >> 1) & 1, i & 1);
            if (cellHash(cell, options.userSeed) >= p) continue;
            ++stats.cellsDrawn;
            Seed seed;
            if (place(cell, seed)) {
                seed.probability = static_cast<float>(p);
                seeds.push_back(seed);
            } else {
                ++stats.dropped;
            }
        }
    }

    /// From the cell centre along the gradient to the front side (paper 4.1): Newton steps
    /// to the value an offset of frontOffset voxels outside the surface has.
    bool place(const Coord& cell, Seed& seed) {
        const LinearMap& map = sampler.map();
        const Vec3d start = map.indexToWorld(cell.asVec3d() + Vec3d(0.5));
        // Outside is where values are higher for level sets, lower for density.
        const double outside = volume.polarity == Polarity::LevelSet ? 1.0 : -1.0;
        Vec3d p = start;
        for (int it = 0; it < 12; ++it) {
            const Derivatives d = sampler.atWorld(p);
            const double g2 = d.gradient.lengthSqr();
            if (!(g2 > 0.0) || !std::isfinite(g2)) return false;
            const double g = std::sqrt(g2);
            const double target = iso + outside * options.frontOffset * voxel * g;
            const double miss = d.value - target;
            if (std::abs(miss) <= options.tolerance * voxel * g) {
                seed.position = p;
                seed.normal = outside * d.gradient / g;
                seed.cell = cell;
                return true;
            }
            p -= d.gradient * (miss / g2);
            if ((p - start).length() > 2.0 * voxel) return false;  // left its cell behind
        }
        return false;
    }
};

}  // namespace

double cellHash(const Coord& c, std::uint64_t userSeed) {
    std::uint64_t z = userSeed * 0x9e3779b97f4a7c15ull;
    for (int a = 0; a < 3; ++a) {
        z ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(c[a])) + 0x9e3779b97f4a7c15ull +
             (z << 6) + (z >> 2);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        z ^= z >> 31;
    }
    return double(z >> 11) * (1.0 / 9007199254740992.0);
}

double seedWeight(const RegionStats& region, double gradientScale, double voxel) {
    const double g = gradientScale > 0.0 ? std::min(1.0, region.maxGradient / gradientScale) : 0.0;
    const double k = std::min(1.0, region.maxMeanCurvature * voxel / 0.2);
    return std::sqrt(g) * (0.25 + 0.75 * k);
}

double seedProbability(const RegionStats& region, double gradientScale, double meanWeight,
                       double voxel, const SeedOptions& options) {
    if (!(meanWeight > 0.0)) return 0.0;
    const double w = seedWeight(region, gradientScale, voxel);
    return std::clamp(options.density * w / meanWeight, 0.0, 1.0);
}

std::vector<Seed> placeSeeds(const Volume& volume, const StatisticsHierarchy& hierarchy, double iso,
                             const KernelSpec& kernel, const SeedOptions& options,
                             SeedStats* stats) {
    // Walk the coarse levels serially down to a level with enough regions to share out,
    // then the rest in parallel, one region per task.
    const Walker prototype(volume, hierarchy, options, iso, kernel);
    tbb::enumerable_thread_specific<Walker> walkers(prototype);
    Walker& top = walkers.local();
    int l = hierarchy.levelCount();
    std::vector<Coord> regions;
    for (auto it = hierarchy.level(l).cbeginValueOn(); it; ++it) regions.push_back(it.getCoord());
    const int parallelLevel = std::min(l, 4);
    while (l > parallelLevel) {
        std::vector<Coord> next;
        for (const Coord& r : regions) {
            std::uint32_t packed;
            if (!top.enter(l, r, packed)) continue;
            const Coord c(2 * r[0], 2 * r[1], 2 * r[2]);
            for (int i = 0; i < 8; ++i) next.push_back(c.offsetBy(i >> 2, (i >> 1) & 1, i & 1));
        }
        regions.swap(next);
        --l;
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, regions.size()),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          Walker& w = walkers.local();
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              w.walk(l, regions[i]);
                          }
                      });
    // The threads' candidates into one list of exactly their size, each thread's let go as it
    // is copied: grown by doubling, the copy took page faults at every step, beside lists
    // kept at full capacity.
    std::size_t candidateCount = 0;
    for (const Walker& w : walkers) candidateCount += w.candidates.size();
    std::vector<Candidate> candidates;
    candidates.reserve(candidateCount);
    for (Walker& w : walkers) {
        candidates.insert(candidates.end(), w.candidates.begin(), w.candidates.end());
        std::vector<Candidate>().swap(w.candidates);
    }
    // Gradients are weighed against the steepest part of this surface, not of the whole
    // volume: a faint iso-surface (an orbital's outer shell beside its peak) gets its share.
    using Range = tbb::blocked_range<std::size_t>;
    const double gradientScale = tbb::parallel_reduce(
        Range(0, candidates.size(), 4096), 0.0,
        [&](const Range& range, double largest) {
            for (std::size_t i = range.begin(); i != range.end(); ++i)
                largest = std::max(largest, hierarchy.decode(candidates[i].packed).maxGradient);
            return largest;
        },
        [](double a, double b) { return std::max(a, b); });
    // Density is the mean probability over the surface's cells; the weights shape it. The
    // cells each candidate's surface crosses, in parallel, kept for the seeding pass.
    std::vector<unsigned char> masks(candidates.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, candidates.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          Walker& w = walkers.local();
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              masks[i] =
                                  static_cast<unsigned char>(w.surfaceCells(candidates[i].region));
                          }
                      });
    // In fixed point (weights are in [0, 1]): integer sums do not depend on the order the
    // threads collected the candidates in, nor on how the threads share the sum out.
    struct Sums {
        std::uint64_t weight = 0;
        std::size_t cells = 0;
    };
    const Sums sums = tbb::parallel_reduce(
        Range(0, candidates.size(), 4096), Sums{},
        [&](const Range& range, Sums sum) {
            for (std::size_t i = range.begin(); i != range.end(); ++i) {
                const unsigned n = static_cast<unsigned>(__builtin_popcount(masks[i]));
                sum.cells += n;
                const double w =
                    seedWeight(hierarchy.decode(candidates[i].packed), gradientScale, top.voxel);
                sum.weight += n * static_cast<std::uint64_t>(std::llround(w * 4294967296.0));
            }
            return sum;
        },
        [](Sums a, const Sums& b) {
            a.weight += b.weight;
            a.cells += b.cells;
            return a;
        });
    const double meanWeight =
        sums.cells ? double(sums.weight) / 4294967296.0 / double(sums.cells) : 0.0;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, candidates.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          Walker& w = walkers.local();
                          w.gradientScale = gradientScale;
                          w.meanWeight = meanWeight;
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              w.seedRegion(candidates[i].region,
                                           hierarchy.decode(candidates[i].packed), masks[i]);
                          }
                      });
    std::vector<Seed> seeds;
    SeedStats total;
    total.cellsWithSurface = sums.cells;
    for (Walker& w : walkers) {
        seeds.insert(seeds.end(), w.seeds.begin(), w.seeds.end());
        total.regionsVisited += w.stats.regionsVisited;
        total.cellsDrawn += w.stats.cellsDrawn;
        total.dropped += w.stats.dropped;
    }
    // One seed per cell, so the order is total and any sort gives the same list.
    tbb::parallel_sort(seeds.begin(), seeds.end(), lessCell);
    if (stats) *stats = total;
    return seeds;
}

void writeSeedsCsv(std::ostream& out, const std::vector<Seed>& seeds) {
    out << "x,y,z,nx,ny,nz,i,j,k,probability\n";
    char buf[256];
    for (const Seed& s : seeds) {
        std::snprintf(buf, sizeof(buf), "%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%d,%d,%d,%.4g\n",
                      s.position[0], s.position[1], s.position[2], s.normal[0], s.normal[1],
                      s.normal[2], s.cell[0], s.cell[1], s.cell[2], s.probability);
        out << buf;
    }
}

void checkSeedDensity(double density) {
    if (!(density >= 0.0) || !std::isfinite(density))
        throw usageError("--density must be a non-negative number");
}

}  // namespace vdbhatch
