# libFuzzer targets (clang only): configure with -DVDBHATCH_BUILD_FUZZERS=ON and clang++;
# scripts/fuzz.sh does it and runs each for a bounded time.
foreach(target nrrd raw strokes cli vdb points)
    add_executable(fuzz_${target} fuzz_${target}.cc)
    target_link_libraries(fuzz_${target} PRIVATE vdbhatch)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_cli PRIVATE vdb_hatch_cli)
target_link_libraries(fuzz_strokes PRIVATE ZLIB::ZLIB)
