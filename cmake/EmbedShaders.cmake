# cmake -DOUTPUT=Shaders.h -DINPUTS="a.vert|b.frag" -P EmbedShaders.cmake
# Writes a header with one string constant per shader (kName for name.glsl, dots to
# underscores), so the viewer carries its shaders inside the binary.
set(text "// Generated from viewer/shaders by cmake/EmbedShaders.cmake; do not edit.\n#pragma once\n\nnamespace vdbhatch::view::shaders {\n\n")
string(REPLACE "|" ";" INPUTS "${INPUTS}")
foreach(input ${INPUTS})
    get_filename_component(name ${input} NAME)
    string(REPLACE "." "_" name ${name})
    file(READ ${input} source)
    string(APPEND text "inline constexpr const char* ${name} = R\"glsl(${source})glsl\";\n\n")
endforeach()
string(APPEND text "}  // namespace vdbhatch::view::shaders\n")
file(WRITE ${OUTPUT}.tmp "${text}")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different ${OUTPUT}.tmp ${OUTPUT})
file(REMOVE ${OUTPUT}.tmp)
