# vdb_hatch_view and the render library it shares with the headless tests and benchmarks.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glfw3 REQUIRED)
find_library(IMGUI_LIBRARY imgui REQUIRED)
find_path(IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)  # Debian's Dear ImGui uses the shared stb

# Shaders are embedded into the binary at build time.
file(GLOB SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.glsl ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.vert
     ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.geom ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.frag)
set(SHADER_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/Shaders.h)
string(REPLACE ";" "|" SHADER_LIST "${SHADER_SOURCES}")  # a shell would split on ';' 
add_custom_command(
    OUTPUT ${SHADER_HEADER}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${SHADER_HEADER} "-DINPUTS=${SHADER_LIST}"
            -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
    DEPENDS ${SHADER_SOURCES} ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
    COMMENT "Embedding viewer shaders" VERBATIM)

add_library(vdbhatch_render STATIC BrickAtlas.cc EmptySpace.cc HeadlessContext.cc Renderer.cc ${SHADER_HEADER})
target_include_directories(vdbhatch_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(vdbhatch_render PUBLIC vdbhatch_draw glm::glm OpenGL::OpenGL OpenGL::EGL)

add_executable(vdb_hatch_view main.cc Window.cc)
target_include_directories(vdb_hatch_view PRIVATE ${IMGUI_INCLUDE_DIR})
target_link_libraries(vdb_hatch_view PRIVATE vdbhatch_render vdb_hatch_cli vdb_hatch_leaf_pool nlohmann_json::nlohmann_json ${IMGUI_LIBRARY} ${STB_LIBRARY} glfw ${CMAKE_DL_LIBS})
install(TARGETS vdb_hatch_view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
