# The library, one folder per stage of the data flow (docs/ARCHITECTURE.md). Two targets:
# vdbhatch (util, io, geometry, hierarchy, trace and the shared vocabulary at the top) and
# vdbhatch_draw (draw), the only one that links Cairo.

set(VDBHATCH_CORE_SOURCES
    LineKind.cc
    Volume.cc
    util/Allocator.cc
    util/AtomicFile.cc
    util/BlockPool.cc
    util/LargeArray.cc
    util/Memory.cc
    util/Path.cc
    util/ReadRest.cc
    util/Text.cc
    util/ValueRange.cc
    io/DenseVolume.cc
    io/Npy.cc
    io/Nrrd.cc
    io/Raw.cc
    io/VdbLayout.cc
    io/VolumeFile.cc
    geometry/BulkCurvature.cc
    geometry/Curvature.cc
    geometry/Derivatives.cc
    geometry/Kernel.cc
    geometry/KernelChoice.cc
    geometry/Probe.cc
    geometry/Shapes.cc
    geometry/MeshRegions.cc
    geometry/SurfaceMesh.cc
    geometry/SurfaceBounds.cc
    hierarchy/SeedPlacer.cc
    hierarchy/StatisticsHierarchy.cc
    trace/CurvatureField.cc
    trace/DirectionField.cc
    trace/FeatureLines.cc
    trace/Hatching.cc
    trace/StrokeExport.cc
    trace/StrokeFile.cc
    trace/SpacingGrid.cc
    trace/StrokeSet.cc
    trace/StrokeTracer.cc
    trace/Tone.cc)
set(VDBHATCH_DRAW_SOURCES
    draw/Camera.cc
    draw/Contours.cc
    draw/DrawingWriter.cc
    draw/LineDrawing.cc
    draw/Occlusion.cc
    draw/SuggestiveContours.cc)
# Headers only the library's own sources (and the in-tree programs) include: not installed.
set(VDBHATCH_PRIVATE_HEADERS
    util/Allocator.h
    util/BlockPool.h
    util/Clones.h
    util/Json.h
    util/LittleEndian.h)

# The one version: vdb_hatch --version, the stroke file's header and the installed package.
configure_file(Version.h.in ${PROJECT_BINARY_DIR}/include/vdbhatch/Version.h @ONLY)


add_library(vdbhatch ${VDBHATCH_CORE_SOURCES})
add_library(vdbhatch::vdbhatch ALIAS vdbhatch)
# The bulk magnitudes' square roots and divisions run 8 voxels to a vector only when they need
# neither set errno nor keep floating-point traps (nothing reads either; the results are the
# same bits).
set_source_files_properties(geometry/BulkCurvature.cc PROPERTIES COMPILE_OPTIONS
                            "-fno-math-errno;-fno-trapping-math")
target_include_directories(vdbhatch PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# libdeflate inflates whole gzip payloads; zlib streams and diagnoses bad ones.
find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h REQUIRED)
find_library(LIBDEFLATE_LIBRARY deflate REQUIRED)
target_link_libraries(vdbhatch PUBLIC OpenVDB::openvdb TBB::tbb
                      PRIVATE ZLIB::ZLIB ${LIBDEFLATE_LIBRARY} nlohmann_json::nlohmann_json)
target_include_directories(vdbhatch PRIVATE ${LIBDEFLATE_INCLUDE_DIR})
target_compile_features(vdbhatch PUBLIC cxx_std_17)

# Cairo writes the PDF and PNG drawings; an absolute library path exports cleanly.
find_path(CAIRO_INCLUDE_DIR cairo.h PATH_SUFFIXES cairo REQUIRED)
find_library(CAIRO_LIBRARY cairo REQUIRED)
add_library(vdbhatch_draw ${VDBHATCH_DRAW_SOURCES})
add_library(vdbhatch::draw ALIAS vdbhatch_draw)
set_target_properties(vdbhatch_draw PROPERTIES EXPORT_NAME draw)
target_link_libraries(vdbhatch_draw PUBLIC vdbhatch glm::glm PRIVATE ${CAIRO_LIBRARY})
target_include_directories(vdbhatch_draw PRIVATE ${CAIRO_INCLUDE_DIR})

install(TARGETS vdbhatch vdbhatch_draw EXPORT vdbhatchTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
foreach(stage . util io geometry hierarchy trace draw)
    file(GLOB headers RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/*.h)
    list(REMOVE_ITEM headers ${VDBHATCH_PRIVATE_HEADERS})
    install(FILES ${headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vdbhatch/${stage})
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/include/vdbhatch/Version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vdbhatch)
install(EXPORT vdbhatchTargets NAMESPACE vdbhatch:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vdbhatch)
