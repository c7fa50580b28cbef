#include "Mpi.h"

#include <vdbhatch/Error.h>

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <string>

#ifdef VDBHATCH_MPI
#include <mpi.h>
#endif

namespace vdbhatch::cli {

namespace {

/// The world size mpirun announces in the environment (Open MPI, then MPICH/PMI), or 1.
int launchedSize() {
    for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
        if (const char* v = std::getenv(name)) return std::max(1, std::atoi(v));
    }
    return 1;
}

#ifdef VDBHATCH_MPI
class WorldRanks final : public Ranks {
public:
    WorldRanks() {
        MPI_Comm_rank(MPI_COMM_WORLD, &mRank);
        MPI_Comm_size(MPI_COMM_WORLD, &mSize);
    }
    int rank() const override { return mRank; }
    int size() const override { return mSize; }

    std::vector<std::vector<unsigned char>> allGather(
        const std::vector<unsigned char>& mine) override {
        started = true;
        const auto n = std::size_t(mSize);
        unsigned long long length = mine.size();
        std::vector<unsigned long long> lengths(n);
        MPI_Allgather(&length, 1, MPI_UNSIGNED_LONG_LONG, lengths.data(), 1, MPI_UNSIGNED_LONG_LONG,
                      MPI_COMM_WORLD);
        std::vector<std::vector<unsigned char>> all(n);
        for (std::size_t r = 0; r < n; ++r) all[r].resize(std::size_t(lengths[r]));
        // MPI counts are int: rounds of at most INT_MAX / ranks bytes from each rank.
        const std::size_t piece = std::size_t(INT_MAX) / n;
        std::vector<int> counts(n), offsets(n);
        std::vector<unsigned char> round;
        for (std::size_t at = 0;; at += piece) {
            std::size_t total = 0;
            for (std::size_t r = 0; r < n; ++r) {
                const std::size_t left = all[r].size() > at ? all[r].size() - at : 0;
                counts[r] = int(std::min(left, piece));
                offsets[r] = int(total);
                total += std::size_t(counts[r]);
            }
            if (total == 0) break;
            round.resize(total);
            const int own = counts[std::size_t(mRank)];
            MPI_Allgatherv(own ? mine.data() + at : nullptr, own, MPI_UNSIGNED_CHAR, round.data(),
                           counts.data(), offsets.data(), MPI_UNSIGNED_CHAR, MPI_COMM_WORLD);
            for (std::size_t r = 0; r < n; ++r) {
                std::copy(round.begin() + offsets[r], round.begin() + offsets[r] + counts[r],
                          all[r].begin() + std::ptrdiff_t(at));
            }
        }
        return all;
    }

    bool started = false;  ///< a collective ran: the ranks may no longer fail alike

private:
    int mRank = 0, mSize = 1;
};

std::unique_ptr<WorldRanks> gWorld;
#endif

}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
    const int launched = launchedSize();
#ifdef VDBHATCH_MPI
    if (launched > 1) {
        // Only the main thread calls MPI: TBB's workers compute between the collectives.
        int provided = 0;
        MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
        gWorld = std::make_unique<WorldRanks>();
    }
#else
    (void)argc;
    (void)argv;
    if (launched > 1) {
        throw usageError(
            "this vdb_hatch was built without MPI; rebuild with -DVDBHATCH_MPI=ON "
            "(Debian: libopenmpi-dev) to run it under mpirun");
    }
#endif
}

MpiSession::~MpiSession() {
#ifdef VDBHATCH_MPI
    if (gWorld) {
        gWorld.reset();
        MPI_Finalize();
    }
#endif
}

void MpiSession::abortOthers(int code) {
#ifdef VDBHATCH_MPI
    // Before any collective every rank has read the same options and input, and fails alike:
    // each ends on its own (mpirun ends the job at a non-zero exit), quietly.
    if (gWorld && gWorld->started) MPI_Abort(MPI_COMM_WORLD, code);
#endif
    (void)code;
}

bool MpiSession::speaks() const { return firstRank(worldRanks()); }

bool MpiSession::tellsErrors() const {
#ifdef VDBHATCH_MPI
    if (gWorld && gWorld->started) return true;
#endif
    return speaks();
}

Ranks* worldRanks() {
#ifdef VDBHATCH_MPI
    return gWorld.get();
#else
    return nullptr;
#endif
}

int worldSize() {
    const Ranks* r = worldRanks();
    return r ? r->size() : 1;
}

}  // namespace vdbhatch::cli
