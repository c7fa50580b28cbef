find_package(GTest REQUIRED)

# One test executable for every suite (STYLE: Tests), run by ctest through gtest discovery.
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Test*.cc)
if(NOT VDBHATCH_BUILD_VIEWER)
    list(REMOVE_ITEM TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/TestViewer.cc)
endif()
add_executable(vdbhatch_tests ${TEST_SOURCES})
target_link_libraries(vdbhatch_tests PRIVATE vdbhatch GTest::gtest GTest::gtest_main ZLIB::ZLIB)
target_compile_definitions(vdbhatch_tests PRIVATE
    VDBHATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VDBHATCH_CLI="$<TARGET_FILE:vdb_hatch>")
add_dependencies(vdbhatch_tests vdb_hatch)
if(VDBHATCH_BUILD_VIEWER)
    target_compile_definitions(vdbhatch_tests PRIVATE VDBHATCH_VIEW="$<TARGET_FILE:vdb_hatch_view>")
    add_dependencies(vdbhatch_tests vdb_hatch_view)
endif()

include(GoogleTest)
gtest_discover_tests(vdbhatch_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# find_package(vdbhatch) on the installed tree, from a separate project.
add_test(NAME InstallConsumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(InstallConsumer PROPERTIES TIMEOUT 600)
