#version 330 core
// One segment in, a screen-aligned quad out: width in pixels, tapered towards the stroke's
// ends by its arc-length coordinate.
layout(lines) in;
layout(triangle_strip, max_vertices = 4) out;

in VS {
    vec3 world;
    vec3 normal;
    vec3 tangent;
    float along;
} gs[];

out FS {
    vec3 world;
    vec3 normal;
    vec3 tangent;
} fs;

uniform vec2 viewport;
uniform float width;   // pixels
uniform float taper;   // fraction of the stroke at each end over which the width falls to 0

float widthAt(float along) {
    if (taper <= 0.0) return width;
    float end = min(along, 1.0 - along);
    return width * mix(0.25, 1.0, smoothstep(0.0, taper, end));
}

void main() {
    vec4 p0 = gl_in[0].gl_Position, p1 = gl_in[1].gl_Position;
    if (p0.w <= 0.0 || p1.w <= 0.0) return;  // behind the eye
    vec2 s0 = p0.xy / p0.w * viewport, s1 = p1.xy / p1.w * viewport;
    vec2 d = s1 - s0;
    float len = length(d);
    d = len > 1e-6 ? d / len : vec2(1.0, 0.0);
    vec2 n = vec2(-d.y, d.x);
    for (int i = 0; i < 2; ++i) {
        vec4 p = gl_in[i].gl_Position;
        vec2 offset = n * (0.5 * widthAt(gs[i].along)) / viewport * p.w;
        for (int side = 0; side < 2; ++side) {
            fs.world = gs[i].world;
            fs.normal = gs[i].normal;
            fs.tangent = gs[i].tangent;
            gl_Position = vec4(p.xy + (side == 0 ? offset : -offset), p.z, p.w);
            EmitVertex();
        }
    }
    EndPrimitive();
}
