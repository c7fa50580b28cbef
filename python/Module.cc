// The Python module `vdbhatch` (docs/PYTHON.md): volumes from files, NumPy arrays or
// pyopenvdb grids; probe, hatch, export and draw as the CLI does them, with its defaults and
// its messages. The GIL is released while the library works.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/draw/DrawingWriter.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeExport.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/trace/Tone.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Path.h>

#include <cmath>
#include <cstring>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "PyOpenVdb.h"

namespace py = pybind11;
using namespace py::literals;

namespace vdbhatch::python {

namespace {

/// A volume argument: a vdbhatch.Volume, or a pyopenvdb.FloatGrid taken as it is.
Volume volumeOf(const py::handle& object) {
    if (py::isinstance<Volume>(object)) return object.cast<Volume>();
    if (openvdb::FloatGrid::Ptr grid = floatGridOf(object.ptr())) {
        return volumeFromGrid(grid, "pyopenvdb grid '" + grid->getName() + "'");
    }
    throw py::type_error("expected a vdbhatch.Volume or a pyopenvdb.FloatGrid, not " +
                         std::string(py::str(py::type::of(object).attr("__name__"))));
}

/// Takes the options a call knows from @a kwargs, refusing any other name as the CLI refuses
/// an unknown option.
class Options {
public:
    Options(const py::kwargs& kwargs, std::set<std::string> known, const char* what)
        : mKwargs(kwargs) {
        for (const auto& item : kwargs) {
            const std::string key = py::str(item.first);
            if (!known.count(key)) {
                std::string names;
                for (const std::string& k : known) names += (names.empty() ? "" : ", ") + k;
                throw py::type_error(std::string(what) + "() got an unexpected option '" + key +
                                     "'; its options are " + names);
            }
        }
    }
    template <typename T>
    std::optional<T> get(const char* key) const {
        if (!mKwargs.contains(key) || mKwargs[key].is_none()) return std::nullopt;
        return mKwargs[key].cast<T>();
    }

private:
    const py::kwargs& mKwargs;
};

py::array_t<double> vectors(const std::vector<openvdb::Vec3d>& v) {
    py::array_t<double> a({py::ssize_t(v.size()), py::ssize_t(3)});
    auto out = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < v.size(); ++i)
        for (int c = 0; c < 3; ++c) out(py::ssize_t(i), c) = v[i][c];
    return a;
}

py::dict probe(const py::object& volumeArg,
               const py::array_t<double, py::array::c_style | py::array::forcecast>& xyz,
               const std::optional<std::string>& kernelName) {
    if (xyz.ndim() != 2 || xyz.shape(1) != 3) {
        throw usageError("points must be an N x 3 array of world-space x y z");
    }
    const Volume volume = volumeOf(volumeArg);
    std::vector<openvdb::Vec3d> points(std::size_t(xyz.shape(0)));
    const auto in = xyz.unchecked<2>();
    for (std::size_t i = 0; i < points.size(); ++i)
        points[i] =
            openvdb::Vec3d(in(py::ssize_t(i), 0), in(py::ssize_t(i), 1), in(py::ssize_t(i), 2));
    std::vector<ProbeResult> results;
    {
        py::gil_scoped_release free;
        const KernelSpec kernel =
            kernelName ? KernelSpec::parse(*kernelName) : defaultKernel(volume);
        probePoints(volume, kernel, points, results);
    }
    const std::size_t n = results.size();
    std::vector<openvdb::Vec3d> gradient(n), e1(n), e2(n), normal(n);
    const auto count = py::ssize_t(n);
    py::array_t<double> value{count}, k1{count}, k2{count};
    py::array_t<std::uint32_t> flags{count};
    for (std::size_t i = 0; i < n; ++i) {
        const ProbeResult& r = results[i];
        value.mutable_at(i) = r.value;
        k1.mutable_at(i) = r.curvature.k1;
        k2.mutable_at(i) = r.curvature.k2;
        flags.mutable_at(i) = r.curvature.flags;
        gradient[i] = r.gradient;
        e1[i] = r.curvature.e1;
        e2[i] = r.curvature.e2;
        normal[i] = r.curvature.normal;
    }
    return py::dict("value"_a = value, "gradient"_a = vectors(gradient), "k1"_a = k1, "k2"_a = k2,
                    "e1"_a = vectors(e1), "e2"_a = vectors(e2), "normal"_a = vectors(normal),
                    "flags"_a = flags);
}

StrokeSet hatch(const py::object& volumeArg, double iso, const py::kwargs& kwargs) {
    const Options o(kwargs,
                    {"kernel", "hatching", "density", "max_strokes", "cross", "light",
                     "line_spacing", "seed", "lines", "line_strength"},
                    "hatch");
    if (!std::isfinite(iso)) throw usageError("--iso must be a finite number");
    const Volume volume = volumeOf(volumeArg);
    const HatchingMode mode = parseHatchingMode(o.get<std::string>("hatching").value_or("tone"));
    HatchOptions options;
    options.kernel = o.get<std::string>("kernel") ? KernelSpec::parse(*o.get<std::string>("kernel"))
                                                  : defaultKernel(volume);
    if (auto d = o.get<double>("density")) {
        checkSeedDensity(*d);
        options.seeds.density = *d;
    }
    if (auto s = o.get<std::uint64_t>("seed")) options.seeds.userSeed = *s;
    options.trace = TraceOptions::forVolume(volume, mode);
    TraceOptions& t = options.trace;
    if (auto m = o.get<std::size_t>("max_strokes")) t.maxSeeds = *m;
    if (auto c = o.get<bool>("cross")) t.crossHatch = *c;
    if (auto l = o.get<std::vector<double>>("light")) t.light = lightOption(*l);
    if (auto s = o.get<double>("line_spacing")) {
        if (!(*s > 0.0) || !std::isfinite(*s)) throw usageError("--line-spacing must be positive");
        t.tone.spacing = *s;
        if (mode == HatchingMode::Tone) {  // as the CLI: lengths follow the spacing
            t.maxLength = 12.0 * t.tone.spacing;
            t.minLength = t.tone.spacing;
        }
    }
    if (auto l = o.get<std::string>("lines")) parseFeatureLines(*l, options.lines);
    if (auto s = o.get<double>("line_strength")) {
        if (!(*s >= 0.0) || !std::isfinite(*s))
            throw usageError("--line-strength must be a non-negative number");
        options.lines.minStrength = *s;
    }
    py::gil_scoped_release free;
    return hatchVolume(volume, iso, options);
}

/// Writes through an AtomicFile: the file appears whole or not at all, as from the CLI.
template <typename Write>
void writeAtomically(const std::string& path, Write write) {
    AtomicFile file(path);
    write(file.stream());
    file.commit();
}

void exportStrokes(const StrokeSet& set, const std::string& path) {
    py::gil_scoped_release free;
    if (hasExtension(path, ".obj")) {
        writeAtomically(path, [&](std::ostream& out) { writeObj(out, set); });
    } else if (hasExtension(path, ".ply")) {
        writeAtomically(path, [&](std::ostream& out) { writePly(out, set); });
    } else if (hasExtension(path, ".vtp")) {
        writeAtomically(path, [&](std::ostream& out) { writeVtp(out, set); });
    } else {
        throw usageError("cannot tell the format of '" + path +
                         "' from its extension: use .obj, .ply or .vtp");
    }
}

py::dict draw(const StrokeSet& set, const py::object& volumeArg, const std::string& path,
              const py::kwargs& kwargs) {
    const Options o(kwargs,
                    {"azimuth", "elevation", "roll", "zoom", "pan", "up", "frame", "size", "light",
                     "cross", "silhouettes", "lines", "suggestive", "grey", "width", "tolerance"},
                    "draw");
    const DrawingFormat format = drawingFormatFor(path);
    CameraRequest camera;
    camera.azimuth = o.get<double>("azimuth").value_or(camera.azimuth);
    camera.elevation = o.get<double>("elevation").value_or(camera.elevation);
    camera.roll = o.get<double>("roll").value_or(camera.roll);
    camera.zoom = o.get<double>("zoom").value_or(camera.zoom);
    if (auto p = o.get<std::array<double, 2>>("pan")) camera.pan = glm::dvec2((*p)[0], (*p)[1]);
    if (auto u = o.get<std::array<double, 3>>("up"))
        camera.up = glm::dvec3((*u)[0], (*u)[1], (*u)[2]);
    if (auto f = o.get<std::string>("frame")) camera.framing = parseFraming(*f);
    camera.check();
    DrawOptions d;
    if (auto s = o.get<std::array<int, 2>>("size")) {
        parseImageSize(std::to_string((*s)[0]) + "x" + std::to_string((*s)[1]), d.width, d.height);
    }
    if (auto l = o.get<std::vector<double>>("light")) d.light = lightOption(*l);
    d.kinds[lineKindIndex(LineKind::Cross)] = o.get<bool>("cross").value_or(true);
    d.kinds[lineKindIndex(LineKind::Silhouette)] = o.get<bool>("silhouettes").value_or(true);
    const bool lines = o.get<bool>("lines").value_or(true);
    d.kinds[lineKindIndex(LineKind::Ridge)] = lines;
    d.kinds[lineKindIndex(LineKind::Valley)] = lines;
    d.kinds[lineKindIndex(LineKind::Suggestive)] = o.get<bool>("suggestive").value_or(false);
    d.grey = o.get<bool>("grey").value_or(false);
    if (auto w = o.get<double>("width")) {
        if (!(*w > 0.0) || !std::isfinite(*w)) throw usageError("--width must be positive");
        d.lineWidth = *w;
    }
    if (auto t = o.get<double>("tolerance")) {
        if (!(*t > 0.0) || !std::isfinite(*t)) throw usageError("--tolerance must be positive");
        d.tolerance = *t;
    }
    const Volume volume = volumeOf(volumeArg);
    Drawing drawing;
    {
        py::gil_scoped_release free;
        checkTracedOn(set, *volume.grid, "strokes", volume.name.empty() ? "volume" : volume.name);
        if (!volume.name.empty()) d.volumeName = volume.name;
        drawing = drawStrokes(set, volume, aimCamera(*volume.grid, set.source.iso, camera), d);
        writeAtomically(path, [&](std::ostream& out) { writeDrawing(out, drawing, format); });
    }
    py::dict counts;
    for (const LineKindInfo& kind : lineKinds()) {
        counts[(std::string(kind.name) + "_paths").c_str()] = drawing.paths(kind.kind).size();
    }
    counts["points"] = drawing.pointCount();
    return counts;
}

Volume fromNumpy(const py::array_t<float, py::array::c_style | py::array::forcecast>& a,
                 const std::array<double, 3>& spacing, const std::array<double, 3>& origin,
                 const std::string& polarity) {
    if (a.ndim() != 3) throw usageError("from_numpy needs a 3-D array indexed [x, y, z]");
    DenseVolume dense;
    for (int i = 0; i < 3; ++i) dense.dims[i] = std::size_t(a.shape(i));
    dense.spacing = spacing;
    dense.origin = origin;
    const Polarity p = parsePolarity(polarity);
    const auto view = a.unchecked<3>();
    dense.values.resize(dense.dims[0] * dense.dims[1] * dense.dims[2]);
    // NumPy's [x, y, z] (pyopenvdb's copyFromArray order) to x fastest.
    for (py::ssize_t i = 0; i < a.shape(0); ++i)
        for (py::ssize_t j = 0; j < a.shape(1); ++j)
            for (py::ssize_t k = 0; k < a.shape(2); ++k)
                dense.at(std::size_t(i), std::size_t(j), std::size_t(k)) = view(i, j, k);
    py::gil_scoped_release free;
    Volume volume = volumeFromDense(std::move(dense), "array");
    volume.polarity = p;
    return volume;
}

/// A view of @a set's @a data as an array of @a shape, alive as long as the set.
template <typename T>
py::array_t<T> viewOf(const py::object& owner, const T* data, std::vector<py::ssize_t> shape) {
    auto a = py::array_t<T>(shape, data, owner);
    a.attr("setflags")("write"_a = false);  // the set's memory: read, never written
    return a;
}

}  // namespace

}  // namespace vdbhatch::python

PYBIND11_MODULE(vdbhatch, m) {
    using namespace vdbhatch;
    using namespace vdbhatch::python;
    m.doc() =
        "Pen-and-ink illustration of volumes: hatching strokes along the principal curvature "
        "directions of an iso-surface, after Nagy, Schneider and Westermann (VMV 2002). The "
        "functions do what `vdb_hatch` does, with its defaults and its messages.";
    initialize();
    // As the CLI does (util/Allocator.h): freed buffers stay mapped for the next stage. Without
    // it hatching engine.nrrd took 21% longer here than in the CLI, all in page faults.
    keepFreedMemory();

    // vdbhatch.Error and one subclass per kind of failure, each with the CLI's message.
    static py::exception<Error> base(m, "Error", PyExc_RuntimeError);
    static py::exception<Error> usage(m, "UsageError", base.ptr());
    static py::exception<Error> input(m, "InputError", base.ptr());
    static py::exception<Error> output(m, "OutputError", base.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const Error& e) {
            switch (e.kind()) {
                case ErrorKind::Usage:
                    usage(e.what());
                    break;
                case ErrorKind::Input:
                    input(e.what());
                    break;
                case ErrorKind::Output:
                    output(e.what());
                    break;
                default:
                    PyErr_SetString(base.ptr(), e.what());
            }
        }
    });

    py::class_<Volume>(m, "Volume",
                       "A scalar volume as the pipeline sees it: a float grid, its name and "
                       "polarity (levelset: the object where value < iso; density: where "
                       "value > iso).")
        .def_property_readonly("name", [](const Volume& v) { return v.name; })
        .def_property_readonly("polarity", [](const Volume& v) { return polarityName(v.polarity); })
        .def_property_readonly("voxel_size",
                               [](const Volume& v) {
                                   const openvdb::Vec3d s = v.grid->voxelSize();
                                   return py::make_tuple(s[0], s[1], s[2]);
                               })
        .def_property_readonly("active_voxels",
                               [](const Volume& v) { return v.grid->activeVoxelCount(); })
        .def_property_readonly("masked_voxels", [](const Volume& v) { return v.maskedVoxels; })
        .def("__repr__", [](const Volume& v) {
            return "<vdbhatch.Volume '" + v.name + "' " + polarityName(v.polarity) + ", " +
                   std::to_string(v.grid->activeVoxelCount()) + " active voxels>";
        });

    py::class_<StrokeSet>(m, "StrokeSet",
                          "Strokes on an iso-surface. points, normals and texcoords are "
                          "read-only NumPy views of its memory; stroke i is points[offsets[i]:"
                          "offsets[i+1]], of kind kinds[i] (0 hatch, 1 cross).")
        .def_property_readonly("points",
                               [](const py::object& self) {
                                   const auto& s = self.cast<const StrokeSet&>();
                                   return viewOf(
                                       self, reinterpret_cast<const double*>(s.positions.data()),
                                       {py::ssize_t(s.positions.size()), 3});
                               })
        .def_property_readonly("normals",
                               [](const py::object& self) {
                                   const auto& s = self.cast<const StrokeSet&>();
                                   return viewOf(self,
                                                 reinterpret_cast<const float*>(s.normals.data()),
                                                 {py::ssize_t(s.normals.size()), 3});
                               })
        .def_property_readonly("texcoords",
                               [](const py::object& self) {
                                   const auto& s = self.cast<const StrokeSet&>();
                                   return viewOf(self, s.texcoords.data(),
                                                 {py::ssize_t(s.texcoords.size())});
                               })
        .def_property_readonly("offsets",
                               [](const StrokeSet& s) {
                                   py::array_t<std::uint32_t> a(py::ssize_t(s.strokes.size() + 1));
                                   a.mutable_at(0) = 0;
                                   for (std::size_t i = 0; i < s.strokes.size(); ++i)
                                       a.mutable_at(i + 1) =
                                           s.strokes[i].first + s.strokes[i].count;
                                   return a;
                               })
        .def_property_readonly("kinds",
                               [](const StrokeSet& s) {
                                   py::array_t<std::uint8_t> a(py::ssize_t(s.strokes.size()));
                                   for (std::size_t i = 0; i < s.strokes.size(); ++i)
                                       a.mutable_at(i) = std::uint8_t(s.strokes[i].kind);
                                   return a;
                               })
        .def_property_readonly("closed",
                               [](const StrokeSet& s) {
                                   py::array_t<bool> a(py::ssize_t(s.strokes.size()));
                                   for (std::size_t i = 0; i < s.strokes.size(); ++i)
                                       a.mutable_at(i) = s.strokes[i].closed;
                                   return a;
                               })
        .def_property_readonly("iso", [](const StrokeSet& s) { return s.source.iso; })
        .def("__len__", [](const StrokeSet& s) { return s.strokes.size(); })
        .def(
            "write",
            [](const StrokeSet& s, const std::string& path) {
                py::gil_scoped_release free;
                return writeStrokeFile(path, s);
            },
            "path"_a,
            "Writes the stroke file `vdb_hatch hatch -o` writes (docs/FORMAT.md); returns its "
            "size in bytes.")
        .def("export", &exportStrokes, "path"_a,
             "Writes the strokes as OBJ, PLY or VTK PolyData (.vtp), by the extension, as "
             "`vdb_hatch export` does.")
        .def("__repr__", [](const StrokeSet& s) {
            return "<vdbhatch.StrokeSet " + std::to_string(s.strokes.size()) + " strokes, " +
                   std::to_string(s.positions.size()) + " points>";
        });

    m.def(
        "load",
        [](const std::string& path, const std::optional<std::string>& grid,
           const std::optional<std::string>& polarity) {
            LoadOptions options;
            options.gridName = grid.value_or("");
            if (polarity) options.polarity = parsePolarity(*polarity);
            options.memoryLimit = defaultMemoryLimit();
            py::gil_scoped_release free;
            return loadVolume(path, options);
        },
        "path"_a, "grid"_a = py::none(), "polarity"_a = py::none(),
        "Loads a .vdb (the first scalar grid, or `grid`), .nrrd or .nhdr file, as `vdb_hatch` "
        "does. `polarity` ('levelset' or 'density') overrides the one the file implies. A "
        "volume whose grid would take the process past 3/4 of the machine's memory is refused "
        "(vdbhatch.InputError) while it is read.");
    m.def("from_numpy", &fromNumpy, "array"_a, "spacing"_a = std::array<double, 3>{1, 1, 1},
          "origin"_a = std::array<double, 3>{0, 0, 0}, "polarity"_a = "density",
          "A volume from a 3-D array indexed [x, y, z] (pyopenvdb's order), voxel (i, j, k) at "
          "origin + (i, j, k) * spacing; the smallest value is the background, as for NRRD.");
    m.def("probe", &probe, "volume"_a, "points"_a, "kernel"_a = py::none(),
          "Curvature at world-space points (an N x 3 array): a dict of arrays value, gradient "
          "(N x 3), k1, k2, e1, e2, normal (N x 3) and flags, the values of `vdb_hatch probe`.");
    m.def("hatch", &hatch, "volume"_a, "iso"_a,
          "Hatches the iso-surface at `iso` as `vdb_hatch hatch` does, with its defaults; "
          "options: kernel, hatching ('tone' or 'curvature'), density, max_strokes, cross, "
          "light, line_spacing, seed, lines ('ridges,valleys', 'ridges', 'valleys' or 'none'), "
          "line_strength. Returns a StrokeSet.");
    m.def("draw", &draw, "strokes"_a, "volume"_a, "path"_a,
          "Draws `strokes` over `volume` to `path` (.svg, .pdf or .png) with hidden lines "
          "removed, as `vdb_hatch draw` does; options: azimuth, elevation, roll, zoom, pan, "
          "up, frame, size (w, h), light, cross, silhouettes, lines, suggestive, grey, width, "
          "tolerance. Returns "
          "the number of paths of each kind and of points.");
}
