/// @file Mpi.h
/// @brief vdb_hatch under mpirun (issue 15): the MPI world as the library's Ranks, started
/// when the program was built with -DVDBHATCH_MPI=ON and launched by mpirun. Alone, or built
/// without MPI, a run has no ranks and works as one process.
#pragma once

#include <vdbhatch/util/Ranks.h>

#include <memory>

namespace vdbhatch::cli {

/// Starts MPI for the life of main, when mpirun (Open MPI or MPICH) launched this process.
class MpiSession {
public:
    MpiSession(int& argc, char**& argv);
    ~MpiSession();
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;

    /// Ends every rank with @a code, for an error one rank meets while the others may be
    /// waiting for it in a collective (after the first); returns when there is none.
    void abortOthers(int code);
    /// Whether this process prints: the first rank, or the only process.
    bool speaks() const;
    /// Whether this process prints its error: the first rank, or any once ranks may differ.
    bool tellsErrors() const;
};

/// The world's ranks while an MpiSession with more than one rank lives, else null.
Ranks* worldRanks();
/// 1 without MPI.
int worldSize();

}  // namespace vdbhatch::cli
