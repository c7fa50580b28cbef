#version 330 core
// Single-pass ray casting of the volume brick, composited with the stroke layer drawn before
// it: first hit of the iso-surface refined by bisection and shaded by the mode, or direct
// volume rendering with view-dependent opacity; strokes show where they are not behind the
// surface (opaque modes) and under what the rays accumulated in front of them (dvr).
uniform sampler3D volume;      // values mapped to [0, 1]
uniform sampler2D strokeColor; // alpha 1 where a stroke was drawn
uniform sampler2D strokeDepth;

uniform mat4 invViewProj;
uniform mat4 viewProj;
uniform mat4 worldToIndex;
uniform mat3 gradientToWorld;  // J^-T: index-space gradients to world space
uniform vec3 texOrigin;        // index position of the brick's texture coordinate 0
uniform vec3 texScale;         // texture coordinates per index unit
uniform vec3 boxMin, boxMax;   // index-space box the rays march through
uniform float stepIndex;       // march step, index units
uniform float gradStep;        // central-difference step, index units
uniform float iso;             // in texture units
uniform float outside;         // +1: object where value < iso (level set), -1: where value > iso
uniform vec3 eye;
uniform vec3 light;
uniform int mode;              // 0 phong, 1 toon, 2 silhouette, 3 white, 4 dvr, 5 none
uniform float toonThreshold;
uniform float toonOffset;
uniform float silhouetteThreshold;
uniform int silhouetteOverWhite;
uniform float dvrOpacity;
uniform float strokeBias;      // world units a stroke may lie behind the surface and show
uniform vec3 background;
uniform vec3 surfaceColor;

out vec4 color;

float value(vec3 x) { return texture(volume, (x - texOrigin) * texScale).r; }
bool inside(float v) { return outside * (v - iso) < 0.0; }

vec3 normalAt(vec3 x) {
    vec3 g = vec3(value(x + vec3(gradStep, 0, 0)) - value(x - vec3(gradStep, 0, 0)),
                  value(x + vec3(0, gradStep, 0)) - value(x - vec3(0, gradStep, 0)),
                  value(x + vec3(0, 0, gradStep)) - value(x - vec3(0, 0, gradStep)));
    vec3 n = gradientToWorld * (outside * g);
    float l = length(n);
    return l > 0.0 ? n / l : vec3(0.0, 0.0, 1.0);
}

float windowDepth(vec3 world) {
    vec4 c = viewProj * vec4(world, 1.0);
    return clamp(0.5 * c.z / c.w + 0.5, 0.0, 1.0);
}

void main() {
    vec2 ndc = gl_FragCoord.xy / vec2(textureSize(strokeColor, 0)) * 2.0 - 1.0;
    vec4 nearH = invViewProj * vec4(ndc, -1.0, 1.0);
    vec4 farH = invViewProj * vec4(ndc, 1.0, 1.0);
    vec3 nearW = nearH.xyz / nearH.w;
    vec3 dir = normalize(farH.xyz / farH.w - nearW);

    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 stroke = texelFetch(strokeColor, px, 0);
    float sd = texelFetch(strokeDepth, px, 0).r;
    float tStroke = 1e30;
    if (stroke.a > 0.0) {
        vec4 sp = invViewProj * vec4(ndc, sd * 2.0 - 1.0, 1.0);
        tStroke = dot(sp.xyz / sp.w - eye, dir);
    }
    vec3 behind = stroke.a > 0.0 ? stroke.rgb : background;
    gl_FragDepth = stroke.a > 0.0 ? sd : 1.0;
    if (mode == 5) {
        color = vec4(behind, 1.0);
        return;
    }

    // The ray in index space (the map is affine, so t is the world distance from the eye).
    vec3 o = (worldToIndex * vec4(eye, 1.0)).xyz;
    vec3 d = mat3(worldToIndex) * dir;
    vec3 inv = 1.0 / d;
    vec3 ta = (boxMin - o) * inv, tb = (boxMax - o) * inv;
    vec3 tlo = min(ta, tb), thi = max(ta, tb);
    float t0 = max(max(max(tlo.x, tlo.y), tlo.z), 0.0);
    float t1 = min(min(thi.x, thi.y), thi.z);
    if (t0 >= t1) {
        color = vec4(behind, 1.0);
        return;
    }
    float dt = stepIndex / length(d);

    if (mode == 4) {
        // Front to back; opacity peaks at the iso-value and grows where the surface is seen
        // edge-on (view-dependent enhancement), shading by the local normal.
        vec3 acc = vec3(0.0);
        float alpha = 0.0;
        float tEnd = min(t1, tStroke);
        for (float t = t0; t < tEnd && alpha < 0.99; t += dt) {
            vec3 x = o + t * d;
            float v = value(x);
            float a = dvrOpacity * exp(-pow((v - iso) / 0.04, 2.0));
            if (a < 1e-4) continue;
            vec3 n = normalAt(x);
            float nv = abs(dot(n, -dir));
            a = clamp(a * (0.25 + 1.5 * pow(1.0 - nv, 2.0)), 0.0, 1.0);
            float lit = 0.35 + 0.65 * max(dot(n, light), 0.0);
            acc += (1.0 - alpha) * a * lit * surfaceColor;
            alpha += (1.0 - alpha) * a;
        }
        color = vec4(acc + (1.0 - alpha) * behind, 1.0);
        return;
    }

    // First hit: march, then bisect the last step.
    float prev = t0;
    bool hit = false;
    for (float t = t0; t <= t1; t += dt) {
        if (inside(value(o + t * d))) {
            hit = true;
            float a = prev, b = t;
            for (int i = 0; i < 8; ++i) {
                float m = 0.5 * (a + b);
                if (inside(value(o + m * d))) b = m; else a = m;
            }
            prev = a;
            break;
        }
        prev = t;
    }
    if (!hit) {
        color = vec4(behind, 1.0);
        return;
    }
    vec3 pw = eye + prev * dir;
    if (stroke.a > 0.0 && tStroke <= prev + strokeBias) {
        color = vec4(stroke.rgb, 1.0);
        return;
    }
    gl_FragDepth = windowDepth(pw);
    vec3 n = normalAt(o + prev * d);
    vec3 v = -dir;
    float ln = dot(light, n);
    vec3 c;
    if (mode == 0) {
        vec3 h = normalize(light + v);
        c = surfaceColor * (0.25 + 0.75 * max(ln, 0.0)) + 0.35 * pow(max(dot(n, h), 0.0), 40.0);
    } else if (mode == 3) {
        c = vec3(1.0);
    } else {
        bool lit = ln > toonThreshold + toonOffset;
        c = lit ? surfaceColor : 0.55 * surfaceColor;
        if (mode == 2) {
            float nv = dot(n, v);
            if (silhouetteOverWhite != 0) c = vec3(1.0);
            if (nv * nv < silhouetteThreshold) c = vec3(0.0);
        }
    }
    color = vec4(c, 1.0);
}
