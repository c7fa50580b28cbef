# The subcommands as a library, so the program and the argument-parser fuzz target share them.
add_library(vdb_hatch_cli STATIC
    App.cc
    InfoCommand.cc
    ImportCommand.cc
    MakeCommand.cc
    ProbeCommand.cc
    StatsCommand.cc
    SeedCommand.cc
    HatchCommand.cc
    ExportCommand.cc
    CameraOptions.cc
    DrawCommand.cc
    Progress.cc
    VolumeOptions.cc
    Mpi.cc
)
target_include_directories(vdb_hatch_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vdb_hatch_cli PUBLIC vdbhatch_draw PRIVATE nlohmann_json::nlohmann_json)
if(VDBHATCH_MPI)
    target_link_libraries(vdb_hatch_cli PUBLIC MPI::MPI_CXX)
    target_compile_definitions(vdb_hatch_cli PRIVATE VDBHATCH_MPI=1)
endif()

# The programs' array new (leaf buffers from huge pages): linked into each program, never into
# the library or the fuzz targets.
add_library(vdb_hatch_leaf_pool OBJECT LeafBufferPool.cc)
target_link_libraries(vdb_hatch_leaf_pool PRIVATE vdbhatch)

add_executable(vdb_hatch main.cc)
target_link_libraries(vdb_hatch PRIVATE vdb_hatch_cli vdb_hatch_leaf_pool)
install(TARGETS vdb_hatch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
