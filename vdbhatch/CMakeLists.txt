add_library(vdbhatch
    AtomicFile.cc
    Camera.cc
    Contours.cc
    BulkCurvature.cc
    Curvature.cc
    CurvatureField.cc
    DenseVolume.cc
    DrawingWriter.cc
    Derivatives.cc
    Hatching.cc
    Kernel.cc
    KernelChoice.cc
    LineDrawing.cc
    Nrrd.cc
    Occlusion.cc
    Probe.cc
    Raw.cc
    SeedPlacer.cc
    Shapes.cc
    StatisticsHierarchy.cc
    StrokeExport.cc
    StrokeFile.cc
    StrokeSet.cc
    StrokeTracer.cc
    Volume.cc
)
add_library(vdbhatch::vdbhatch ALIAS vdbhatch)
target_include_directories(vdbhatch PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(glm REQUIRED)
# Cairo writes the PDF and PNG drawings; an absolute library path exports cleanly.
find_path(CAIRO_INCLUDE_DIR cairo.h PATH_SUFFIXES cairo REQUIRED)
find_library(CAIRO_LIBRARY cairo REQUIRED)
target_link_libraries(vdbhatch PUBLIC OpenVDB::openvdb TBB::tbb glm::glm PRIVATE ZLIB::ZLIB ${CAIRO_LIBRARY})
target_include_directories(vdbhatch PRIVATE ${CAIRO_INCLUDE_DIR})
target_compile_features(vdbhatch PUBLIC cxx_std_17)

file(GLOB VDBHATCH_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
install(TARGETS vdbhatch EXPORT vdbhatchTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${VDBHATCH_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vdbhatch)
install(EXPORT vdbhatchTargets NAMESPACE vdbhatch:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vdbhatch)
