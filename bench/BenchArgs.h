/// @file BenchArgs.h
/// @brief The command line the engine benchmarks share: `--engine PATH --repeat N`.
#pragma once

#include <cstdlib>
#include <cstring>
#include <string>

namespace vdbhatch::bench {

struct BenchArgs {
    std::string engine;  ///< engine.nrrd; empty skips the engine measurements
    int repeat = 5;      ///< timed runs whose median is reported
};

inline BenchArgs parseBenchArgs(int argc, char** argv) {
    BenchArgs a;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--engine") && i + 1 < argc)
            a.engine = argv[++i];
        else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
            a.repeat = std::atoi(argv[++i]);
    }
    return a;
}

}  // namespace vdbhatch::bench
