#version 330 core
// Stroke points in world space, two vertices each, drawn as one triangle strip per stroke:
// each vertex steps to its side of the stroke, across the stroke's tangent as the screen
// shows it at its point, by half the width in pixels, tapered towards the stroke's ends by
// its arc-length coordinate. A geometry shader that widened each segment into a quad cost
// llvmpipe most of the stroke pass.
//
// Illuminated lines (Zockler et al.), lit here at the points, since a stroke is a pixel or
// two wide and a segment about as long: with unit tangent T, light L and eye V, diffuse
// sqrt(1 - (L.T)^2) and specular (sqrt(1 - (L.T)^2) sqrt(1 - (V.T)^2) - (L.T)(V.T))^n; front
// and back colours blended by N.V (the paper's Figure 5). Lit per fragment, the nine values
// it needs had to be carried to every fragment, which cost llvmpipe's setup.
layout(location = 0) in vec4 point;    // xyz: world position; w: 0 at one end, 1 at the other
layout(location = 1) in vec4 normal;
layout(location = 2) in vec4 tangent;  // xyz: unit tangent; w: the side, -1 or +1

uniform mat4 viewProj;
uniform vec2 viewport;
uniform float width;   // pixels
uniform float taper;   // fraction of the stroke at each end over which the width falls to 0
uniform vec3 eye;
uniform vec3 light;       // towards the light, unit
uniform vec3 frontColor;
uniform vec3 backColor;
uniform float ambient;
uniform float specular;   // weight; 0 for ink
uniform float shininess;

out vec3 shade;

vec3 illuminated(vec3 world, vec3 normal, vec3 tangent) {
    vec3 T = normalize(tangent);
    vec3 V = normalize(eye - world);
    float lt = dot(light, T), vt = dot(V, T);
    float diffuse = sqrt(max(0.0, 1.0 - lt * lt));
    float spec = pow(max(0.0, diffuse * sqrt(max(0.0, 1.0 - vt * vt)) - lt * vt), shininess);
    float nv = dot(normalize(normal), V);
    vec3 base = mix(backColor, frontColor, smoothstep(-0.15, 0.15, nv));
    return base * (ambient + (1.0 - ambient) * diffuse) + specular * spec;
}

float widthAt(float along) {
    if (taper <= 0.0) return width;
    float end = min(along, 1.0 - along);
    return width * mix(0.25, 1.0, smoothstep(0.0, taper, end));
}

void main() {
    vec4 p = viewProj * vec4(point.xyz, 1.0);
    // The tangent on screen: the derivative of p.xy / p.w along it. Behind the eye it means
    // nothing: no width there, and clipping cuts the strip at the near plane.
    vec4 dp = viewProj * vec4(tangent.xyz, 0.0);
    vec2 d = p.w > 0.0 ? (dp.xy * p.w - p.xy * dp.w) * viewport : vec2(0.0);
    float len = length(d);
    d = len > 1e-12 ? d / len : vec2(1.0, 0.0);
    vec2 across = vec2(-d.y, d.x) * (0.5 * widthAt(point.w)) / viewport * p.w;
    gl_Position = vec4(p.xy + (p.w > 0.0 ? tangent.w : 0.0) * across, p.z, p.w);
    shade = illuminated(point.xyz, normal.xyz, tangent.xyz);
}
