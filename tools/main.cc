// vdb_hatch: the converter. Subcommands read volumes, inspect them, and turn iso-surfaces
// into hatching strokes. Errors map to documented exit codes.
#include <vdbhatch/Error.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/AtomicFile.h>

#include <iostream>
#include <memory>
#include <new>
#include <sstream>

#include "App.h"
#include "Mpi.h"

int main(int argc, char** argv) {
    using namespace vdbhatch;
    keepFreedMemory();
    skipFreeingAtExit();
    std::unique_ptr<cli::MpiSession> mpi;
    try {
        mpi = std::make_unique<cli::MpiSession>(argc, argv);
    } catch (const Error& e) {
        std::cerr << "vdb_hatch: " << e.what() << "\n";
        return e.exitCode();
    }
    const auto app = cli::makeApp();
    try {
        app->app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // Every rank parses the same line: one of them tells.
        std::ostringstream quiet;
        const int rc = mpi->speaks() ? app->app.exit(e) : app->app.exit(e, quiet, quiet);
        return rc == 0 ? 0 : static_cast<int>(ErrorKind::Usage);
    }
    // Only hatch and draw split their work over ranks; under mpirun the other commands run
    // once.
    const auto chosen = app->app.get_subcommands();
    const bool split =
        chosen.size() == 1 && (chosen[0]->get_name() == "hatch" || chosen[0]->get_name() == "draw");
    if (!mpi->speaks() && !split) return 0;
    installInterruptCleanup();
    // An error on one rank ends them all: the others may wait for it in a collective.
    const auto fail = [&](int code) {
        mpi->abortOthers(code);
        return code;
    };
    try {
        app->run();
    } catch (const Error& e) {
        if (mpi->tellsErrors()) std::cerr << "vdb_hatch: " << e.what() << "\n";
        return fail(e.exitCode());
    } catch (const std::bad_alloc&) {
        // Not a bug: the input needs more memory than the machine has (docs/INPUT.md).
        if (mpi->tellsErrors())
            std::cerr << "vdb_hatch: out of memory: this input needs more memory than is "
                         "available\n";
        return fail(static_cast<int>(ErrorKind::Input));
    } catch (const std::exception& e) {
        if (mpi->tellsErrors()) std::cerr << "vdb_hatch: internal error: " << e.what() << "\n";
        return fail(static_cast<int>(ErrorKind::Internal));
    }
    return 0;
}
