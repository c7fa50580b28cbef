# A tiny project that uses an installed vdbhatch through find_package: built by the
# InstallConsumer test against `cmake --install` output.
cmake_minimum_required(VERSION 3.25)
project(vdbhatch_consumer LANGUAGES CXX)
find_package(vdbhatch REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE vdbhatch::vdbhatch)
