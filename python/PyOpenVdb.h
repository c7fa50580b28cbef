/// @file PyOpenVdb.h
/// @brief pyopenvdb's grids in the module: the FloatGrid a pyopenvdb.FloatGrid holds, taken
/// through boost.python's registry (pyopenvdb is a boost.python module). Kept apart from the
/// pybind11 code, whose headers do not mix with boost.python's.
#pragma once

#include <Python.h>
#include <openvdb/openvdb.h>

namespace vdbhatch::python {

/// The grid @a object holds when it is a pyopenvdb.FloatGrid; null otherwise (and for any
/// object while pyopenvdb was never imported). Needs the GIL.
openvdb::FloatGrid::Ptr floatGridOf(PyObject* object);

}  // namespace vdbhatch::python
