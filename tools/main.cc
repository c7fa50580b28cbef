// vdb_hatch: the converter. Subcommands read volumes, inspect them, and turn iso-surfaces
// into hatching strokes. Errors map to documented exit codes.
#include <vdbhatch/Error.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/AtomicFile.h>

#include <iostream>
#include <new>

#include "App.h"

int main(int argc, char** argv) {
    using namespace vdbhatch;
    keepFreedMemory();
    const auto app = cli::makeApp();
    try {
        app->app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app->app.exit(e);
        return rc == 0 ? 0 : static_cast<int>(ErrorKind::Usage);
    }
    installInterruptCleanup();
    try {
        app->run();
    } catch (const Error& e) {
        std::cerr << "vdb_hatch: " << e.what() << "\n";
        return e.exitCode();
    } catch (const std::bad_alloc&) {
        // Not a bug: the input needs more memory than the machine has (docs/INPUT.md).
        std::cerr << "vdb_hatch: out of memory: this input needs more memory than is available\n";
        return static_cast<int>(ErrorKind::Input);
    } catch (const std::exception& e) {
        std::cerr << "vdb_hatch: internal error: " << e.what() << "\n";
        return static_cast<int>(ErrorKind::Internal);
    }
    return 0;
}
