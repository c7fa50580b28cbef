add_library(vdbhatch
    AtomicFile.cc
    BulkCurvature.cc
    Curvature.cc
    CurvatureField.cc
    DenseVolume.cc
    Derivatives.cc
    Hatching.cc
    Kernel.cc
    KernelChoice.cc
    Nrrd.cc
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
target_link_libraries(vdbhatch PUBLIC OpenVDB::openvdb TBB::tbb PRIVATE ZLIB::ZLIB)
target_compile_features(vdbhatch PUBLIC cxx_std_17)

file(GLOB VDBHATCH_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
install(TARGETS vdbhatch EXPORT vdbhatchTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${VDBHATCH_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vdbhatch)
install(EXPORT vdbhatchTargets NAMESPACE vdbhatch:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vdbhatch)
