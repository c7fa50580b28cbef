cmake_minimum_required(VERSION 3.25)
project(vdbhatch VERSION 0.2.0 LANGUAGES CXX)

option(VDBHATCH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VDBHATCH_BUILD_BENCH "Build the benchmarks" ON)
option(VDBHATCH_BUILD_VIEWER "Build vdb_hatch_view (OpenGL, EGL, GLFW, Dear ImGui)" ON)
option(VDBHATCH_BUILD_PYTHON "Build the Python module vdbhatch (pybind11)" ON)
option(VDBHATCH_BUILD_FUZZERS "Build the libFuzzer targets (clang; instruments every target)" OFF)
set(VDBHATCH_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# compile_commands.json for clang-tidy (scripts/tidy.sh) and editors.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Debian's OpenVDB ships a find module, not a config package (docs/ARCHITECTURE.md).
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(TBB REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# MPI (issue 15): `mpirun -np N vdb_hatch hatch ...` splits the work by region; on by default
# where an MPI is found (Debian: libopenmpi-dev).
find_package(MPI COMPONENTS CXX QUIET)
option(VDBHATCH_MPI "Build vdb_hatch with MPI (mpirun splits hatching over ranks)" ${MPI_CXX_FOUND})
if(VDBHATCH_MPI AND NOT MPI_CXX_FOUND)
    message(FATAL_ERROR "VDBHATCH_MPI=ON but no MPI was found (Debian: apt-get install libopenmpi-dev)")
endif()
# Debian's interpreter, where python3-vtk9, numpy and pyopenvdb are, rather than a pyenv or
# virtual environment's earlier on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

add_compile_options(-Wall -Wextra)
option(VDBHATCH_STRICT "Warnings are errors, with -Wshadow -Wconversion -Wpedantic (CI builds this way)" OFF)
if(VDBHATCH_STRICT)
    add_compile_options(-Werror -Wshadow -Wconversion -Wpedantic)
endif()
if(VDBHATCH_SANITIZE)
    add_compile_options(-fsanitize=${VDBHATCH_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    add_link_options(-fsanitize=${VDBHATCH_SANITIZE})
endif()
if(VDBHATCH_BUILD_FUZZERS)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        message(FATAL_ERROR "VDBHATCH_BUILD_FUZZERS needs clang++ (libFuzzer)")
    endif()
    # Coverage for every target, so the fuzzers see inside the library.
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                        -fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/scripts/ubsan_ignore.txt)
    add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
add_subdirectory(vdbhatch)
add_subdirectory(tools)
if(VDBHATCH_BUILD_VIEWER)
    add_subdirectory(viewer)
endif()
if(VDBHATCH_BUILD_PYTHON)
    add_subdirectory(python)
endif()
if(VDBHATCH_BUILD_FUZZERS)
    add_subdirectory(fuzz)
endif()

if(VDBHATCH_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
if(VDBHATCH_BUILD_BENCH)
    add_subdirectory(bench)
endif()

include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/vdbhatchConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/vdbhatchConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vdbhatch)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vdbhatchConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vdbhatchConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vdbhatchConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vdbhatch)
