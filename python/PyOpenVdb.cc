#include "PyOpenVdb.h"

#include <boost/python.hpp>

namespace vdbhatch::python {

openvdb::FloatGrid::Ptr floatGridOf(PyObject* object) {
    namespace bp = boost::python;
    const bp::object o{bp::handle<>(bp::borrowed(object))};
    // pyopenvdb registers its grids with their shared pointer as the holder, so this finds
    // the very grid Python holds, not a copy.
    bp::extract<openvdb::FloatGrid::Ptr> grid(o);
    if (!grid.check()) return nullptr;
    return grid();
}

}  // namespace vdbhatch::python
