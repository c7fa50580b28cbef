add_executable(vdb_hatch
    main.cc
    InfoCommand.cc
    ImportCommand.cc
    MakeCommand.cc
    ProbeCommand.cc
    StatsCommand.cc
    SeedCommand.cc
    HatchCommand.cc
    ExportCommand.cc
    Progress.cc
    VolumeOptions.cc
)
target_link_libraries(vdb_hatch PRIVATE vdbhatch)
install(TARGETS vdb_hatch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
