find_package(GTest REQUIRED)

# One test executable for every suite (docs/ARCHITECTURE.md), run by ctest through gtest discovery.
# The folders mirror the library's stages (tests/io for vdbhatch/io, ...), plus cli and viewer.
file(GLOB_RECURSE TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Test*.cc)
list(FILTER TEST_SOURCES EXCLUDE REGEX "/consumer/")
if(NOT VDBHATCH_BUILD_VIEWER)
    list(FILTER TEST_SOURCES EXCLUDE REGEX "/viewer/")
endif()
add_executable(vdbhatch_tests ${TEST_SOURCES})
target_include_directories(vdbhatch_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vdbhatch_tests PRIVATE vdbhatch_draw GTest::gtest GTest::gtest_main ZLIB::ZLIB)
target_compile_definitions(vdbhatch_tests PRIVATE
    VDBHATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VDBHATCH_CLI="$<TARGET_FILE:vdb_hatch>")
add_dependencies(vdbhatch_tests vdb_hatch)
if(VDBHATCH_BUILD_VIEWER)
    target_compile_definitions(vdbhatch_tests PRIVATE VDBHATCH_VIEW="$<TARGET_FILE:vdb_hatch_view>")
    target_link_libraries(vdbhatch_tests PRIVATE vdbhatch_render)  # BrickAtlas, CPU side
    add_dependencies(vdbhatch_tests vdb_hatch_view)
endif()

include(GoogleTest)
gtest_discover_tests(vdbhatch_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# find_package(vdbhatch) on the installed tree, from a separate project.
add_test(NAME InstallConsumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(InstallConsumer PROPERTIES TIMEOUT 600)

# MPI (issue 15): 1, 2 and 3 ranks write one process's bytes.
if(VDBHATCH_MPI)
    add_test(NAME MpiSameBytes
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi/same_bytes.sh $<TARGET_FILE:vdb_hatch>)
    set_tests_properties(MpiSameBytes PROPERTIES TIMEOUT 600)
endif()

# The library's dependency direction and include form (docs/ARCHITECTURE.md).
add_test(NAME Layers COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_layers.sh ${PROJECT_SOURCE_DIR})

# The Python-side tests (tests/python, pytest): the module, and VTK's own reader on the .vtp
# export. Debian's interpreter runs them, where python3-vtk9, numpy and pyopenvdb are
# (scripts/setup.sh installs them).
add_test(NAME Python
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
set(python_env "VDBHATCH_CLI=$<TARGET_FILE:vdb_hatch>")
if(VDBHATCH_BUILD_PYTHON)
    list(APPEND python_env "VDBHATCH_MODULE_DIR=$<TARGET_FILE_DIR:vdbhatch_python>")
    add_dependencies(vdbhatch_tests vdbhatch_python)
endif()
set_tests_properties(Python PROPERTIES TIMEOUT 600 ENVIRONMENT "${python_env}")
