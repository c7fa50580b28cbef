#version 330 core
// Stroke points in world space; the geometry shader widens each segment into a quad.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 tangent;
layout(location = 3) in float along;   // 0 at one end of the stroke, 1 at the other

uniform mat4 viewProj;

out VS {
    vec3 world;
    vec3 normal;
    vec3 tangent;
    float along;
} vs;

void main() {
    vs.world = position;
    vs.normal = normal;
    vs.tangent = tangent;
    vs.along = along;
    gl_Position = viewProj * vec4(position, 1.0);
}
