// Bulk curvature benchmark: principal curvatures at every active voxel of a 256^3 volume
// (a real CT scan and a synthetic grid with every voxel active), per kernel, median of runs.
// Prints JSON; bench/run_curvature.py puts it in docs/RESULTS.md.
#include <tbb/global_control.h>
#include <vdbhatch/geometry/BulkCurvature.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Json.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace vdbhatch;

namespace {

double medianSeconds(const Volume& v, const KernelSpec& k, int repeats) {
    std::vector<double> t;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        // A reduction per leaf (largest |mean curvature|), as the statistics hierarchy does,
        // so the work is not optimised away and no output grid is timed.
        std::atomic<double> sink{0.0};
        forEachLeafCurvature(v, k, [&](const FloatLeaf& leaf, const CurvatureValues* c) {
            double m = 0.0;
            for (auto it = leaf.getValueMask().beginOn(); it; ++it) {
                m = std::max(m, std::abs(c[it.pos()].meanCurvature()));
            }
            double cur = sink.load();
            while (m > cur && !sink.compare_exchange_weak(cur, m)) {
            }
        });
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (!(sink.load() >= 0.0)) std::abort();
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

/// 256^3 voxels, all active: a smooth 8-bit-range field (sum of waves) offset above zero.
Volume syntheticDense(int n) {
    DenseVolume d;
    d.dims = {std::size_t(n), std::size_t(n), std::size_t(n)};
    d.values.resize(d.voxelCount());
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                d.at(i, j, k) = float(128 + 60 * std::sin(i * 0.05) * std::cos(j * 0.07) +
                                      60 * std::sin(k * 0.04 + i * 0.01));
    Volume v;
    v.grid = gridFromDense(d, -1.0f);
    v.polarity = Polarity::Density;
    return v;
}

}  // namespace

int main(int argc, char** argv) {
    std::string foot = "../shared/data/volumes/foot.nrrd";
    int repeats = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (std::string(argv[i]) == "--foot") foot = argv[i + 1];
        if (std::string(argv[i]) == "--repeat") repeats = std::atoi(argv[i + 1]);
    }
    initialize();
    std::vector<std::pair<std::string, Volume>> volumes;
    volumes.emplace_back("synthetic 256^3, all active", syntheticDense(256));
    try {
        volumes.emplace_back("foot.nrrd 256^3", loadVolume(foot));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_bulk: skipping foot: %s\n", e.what());
    }
    Json rows = Json::array();
    for (auto& [name, v] : volumes) {
        for (const char* kn : {"central", "bspline", "bspline-qi", "gauss:1", "gauss:1.5"}) {
            const KernelSpec k = KernelSpec::parse(kn);
            const double all = medianSeconds(v, k, repeats);
            double one;
            {
                tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
                one = medianSeconds(v, k, std::max(1, repeats / 2));
            }
            Json row;
            row["volume"] = name;
            row["active_voxels"] = v.grid->activeVoxelCount();
            row["kernel"] = kn;
            row["seconds_all"] = jsonNumber(all);
            row["seconds_1thread"] = jsonNumber(one);
            rows.push_back(row);
        }
    }
    Json doc;
    doc["bulk"] = rows;
    std::printf("%s\n", doc.dump(1).c_str());
    return 0;
}
