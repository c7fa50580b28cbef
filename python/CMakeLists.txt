# The Python module `vdbhatch` (pybind11, docs/PYTHON.md): built into this folder of the build
# tree, where tests/python finds it; installed into the prefix's Python site directory.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
# pyopenvdb's grids come through boost.python, which pyopenvdb is built on.
find_library(VDBHATCH_BOOST_PYTHON
             NAMES boost_python${Python3_VERSION_MAJOR}${Python3_VERSION_MINOR} boost_python3
             REQUIRED)

# NO_EXTRAS: no link-time optimisation (minutes of link on 2 cores for nothing measurable:
# the work is in the library).
pybind11_add_module(vdbhatch_python MODULE NO_EXTRAS Module.cc PyOpenVdb.cc)
set_target_properties(vdbhatch_python PROPERTIES
    OUTPUT_NAME vdbhatch
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    INSTALL_RPATH "${CMAKE_INSTALL_FULL_LIBDIR}")
target_link_libraries(vdbhatch_python PRIVATE vdbhatch_draw Python3::Module ${VDBHATCH_BOOST_PYTHON})

# Debian's interpreter looks in PREFIX/lib/python3.X/dist-packages for local installs; others
# in site-packages.
if(EXISTS /etc/debian_version)
    set(site dist-packages)
else()
    set(site site-packages)
endif()
set(VDBHATCH_PYTHON_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${site}"
    CACHE STRING "where `cmake --install` puts the vdbhatch module, under the prefix")
install(TARGETS vdbhatch_python LIBRARY DESTINATION ${VDBHATCH_PYTHON_INSTALL_DIR})
