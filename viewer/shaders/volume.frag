#version 330 core
// Single-pass ray casting of the volume brick, composited with the stroke layer drawn before
// it: first hit of the iso-surface refined by bisection and shaded by the mode, or direct
// volume rendering with view-dependent opacity; strokes show where they are not behind the
// surface (opaque modes) and under what the rays accumulated in front of them (dvr).
// Compiled per variant (Renderer.cc, volumeProgram) after sample.glsl: MODE, the render
// mode; ATLAS, over a brick atlas, else over one dense brick; GRADIENTS, DVR's value and
// normal from the gradient texture (gradient.frag) in one fetch instead of seven.
uniform usampler3D codes;      // per block: what the rays do there (EmptySpace.h, BlockCode)
const uint kMarchBlock = 0u, kSolidBlock = 1u, kFirstLeap = 2u;
uniform ivec3 blocks;
uniform float blockTexels;
uniform float factor;          // index units per texel (blocks are blockTexels texels)
uniform sampler2D strokeColor; // alpha 1 where a stroke was drawn
uniform sampler2D strokeDepth;

uniform mat4 invViewProj;
uniform mat4 viewProj;
uniform mat4 worldToIndex;
uniform mat3 gradientToWorld;  // J^-T: index-space gradients to world space
uniform vec3 boxMin, boxMax;   // index-space box the rays march through
uniform float stepIndex;       // march step, index units
uniform float gradStep;        // central-difference step, index units
uniform float iso;             // in texture units
uniform float outside;         // +1: object where value < iso (level set), -1: where value > iso
uniform vec3 eye;
uniform vec3 light;
const int mode = MODE;         // 0 phong, 1 toon, 2 silhouette, 3 white, 4 dvr, 5 none
uniform float toonThreshold;
uniform float toonOffset;
uniform float silhouetteThreshold;
uniform float contourWidth;    // px; > 0: contours of that width from the view's curvature
uniform int silhouetteOverWhite;
uniform float dvrOpacity;
uniform float peakWidth;       // DVR's opacity peak, texture units (Renderer.cc)
uniform float strokeBias;      // world units a stroke may lie behind the surface and show
uniform vec3 background;
uniform vec3 surfaceColor;

out vec4 color;

bool inside(float v) { return outside * (v - iso) < 0.0; }

vec3 normalAt(vec3 x) {
    vec3 g = vec3(value(x + vec3(gradStep, 0, 0)) - value(x - vec3(gradStep, 0, 0)),
                  value(x + vec3(0, gradStep, 0)) - value(x - vec3(0, gradStep, 0)),
                  value(x + vec3(0, 0, gradStep)) - value(x - vec3(0, 0, gradStep)));
    vec3 n = gradientToWorld * (outside * g);
    float l = length(n);
    return l > 0.0 ? n / l : vec3(0.0, 0.0, 1.0);
}

#ifdef GRADIENTS
// The world normal as the gradient texture stores it, filtered: the texels' unit normals
// mapped to [0, 1], blended, so made unit again. (Taking the map from index space here
// instead, per sample, cost llvmpipe a fifth of DVR's frame.)
vec3 gradientNormal(vec3 stored) {
    vec3 n = stored * 2.0 - 1.0;
    float l2 = dot(n, n);
    return l2 > 1e-6 ? n * inversesqrt(l2) : vec3(0.0, 0.0, 1.0);
}
#endif

// The normal curvature along the view direction projected onto the tangent plane (Kindlmann
// et al. 2003, "Curvature-based transfer functions"), world units, positive where the object
// is convex: how fast the normal turns along w, from normals a step either side along it
// (first differences of the gradient; second differences of the trilinear brick vary with
// where the point lies in its cell, by a third around a sphere).
float viewCurvature(vec3 x, vec3 n, vec3 v) {
    vec3 w = v - dot(v, n) * n;
    float wl = length(w);
    if (!(wl > 1e-4)) return 0.0;
    w /= wl;
    // The step: one texel, in world units, along w; as index offsets through the map.
    vec3 wi = mat3(worldToIndex) * w;
    float h = gradStep / length(wi);
    vec3 step = wi * h;
    vec3 dn = normalAt(x + step) - normalAt(x - step);
    return dot(dn, w) / (2.0 * h);
}

// World units per pixel at world point p (the distance the next pixel's ray is away there).
float pixelSize(vec3 p) {
    vec4 c = viewProj * vec4(p, 1.0);
    float width = float(textureSize(strokeColor, 0).x);
    vec4 q = invViewProj * vec4(c.xy / c.w + vec2(2.0 / width, 0.0), c.z / c.w, 1.0);
    return length(q.xyz / q.w - p);
}

float windowDepth(vec3 world) {
    vec4 c = viewProj * vec4(world, 1.0);
    return clamp(0.5 * c.z / c.w + 0.5, 0.0, 1.0);
}

// The error function, within 1.5e-7 (Abramowitz and Stegun 7.1.26), of (v - iso) / w, and the
// peak exp(-((v - iso) / w)^2) it needs anyway: one exp for both.
vec2 peakErf(float v) {
    float x = (v - iso) * (1.0 / peakWidth);
    float t = 1.0 / (1.0 + 0.3275911 * abs(x));
    float peak = exp(-x * x);
    float y = 1.0 - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) *
                         t + 0.254829592) * t * peak;
    return vec2(x < 0.0 ? -y : y, peak);
}

// DVR's opacity peak exp(-((v - iso) / w)^2), averaged over a segment whose value runs
// linearly from v0 to v1, from peakErf of both ends (e0, e1), which the next segment reuses;
// a segment too flat to divide by takes the peak at its end.
float peakMean(float v0, float v1, vec2 e0, vec2 e1) {
    float dv = v1 - v0;
    return abs(dv) < 1e-5 ? e1.y : 0.886226925 * peakWidth * (e1.x - e0.x) / dv;  // sqrt(pi) / 2
}

// The ray through the blocks, in texel space: u = uo + t ud, blocks of blockTexels texels.
struct BlockRay {
    vec3 uo, ud, invUd;
    vec3 upward;  // 1 on axes along which u grows (or stays), 0 where it falls
};

// The block the ray is in at t (clamped to the grid) and its code, and where the ray leaves
// the cube of blocks the code vouches for: the block alone unless it is empty, then every
// block within code - kFirstLeap of it, which a run of empty space crosses in one step.
// False where the ray has left the grid for good.
bool blockAt(BlockRay r, float t, out uint code, out float tExit) {
    ivec3 raw = ivec3(floor((r.uo + t * r.ud) / blockTexels));
    ivec3 cell = clamp(raw, ivec3(0), blocks - 1);
    code = texelFetch(codes, cell, 0).r;
    float radius = code >= kFirstLeap ? float(code - kFirstLeap) : 0.0;
    vec3 far = (vec3(cell) + r.upward * (radius + 1.0) - (1.0 - r.upward) * radius) * blockTexels;
    vec3 tf = (far - r.uo) * r.invUd;
    tExit = min(min(tf.x, tf.y), tf.z);
    return raw == cell || tExit > t;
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

    // Blocks along the ray in texel space (u = (x - texOrigin) / factor), so that empty space
    // is crossed in few steps and blocks that cannot hold what the rays look for are skipped.
    BlockRay ray;
    ray.uo = (o - texOrigin) / factor;
    ray.ud = d / factor;
    ray.invUd = vec3(ray.ud.x != 0.0 ? 1.0 / ray.ud.x : 1e30, ray.ud.y != 0.0 ? 1.0 / ray.ud.y : 1e30,
                     ray.ud.z != 0.0 ? 1.0 / ray.ud.z : 1e30);
    ray.upward = step(0.0, ray.ud);
    // Blocks are looked up a hundredth of a texel past where the ray is, so that rounding at
    // a face cannot find the block just left again.
    float nudge = 0.02 * dt;

    if (mode == 4) {
        // Front to back; opacity peaks at the iso-value and grows where the surface is seen
        // edge-on (view-dependent enhancement), shading by the local normal.
        float lightSum = 0.0;  // of surfaceColor, which every sample has
        float alpha = 0.0;
        float tEnd = min(t1, tStroke);
        float t = t0;
        // One texel per segment, pre-integrated (Engel et al. 2001): the opacity peak's mean
        // over the segment, the value taken as linear between its ends, so a thin peak
        // between two samples still counts, without the moire that point samples this far
        // apart leave; each segment then weighs as two half-texel samples of that mean
        // would (1 - (1 - a)^2). One fetch per segment: with the gradient texture (GRADIENTS)
        // the value at its end and the normal there together, else the value, and the
        // normal at its middle from six more. llvmpipe runs masked-off code too, so every
        // fetch in the loop costs on every segment.
        // Segments lie on one lattice along the ray, t0 + k ds, whatever the blocks: a marched
        // block takes up the segments from the one it starts in (without repeating any), so
        // the dense brick and the atlas, whose blocks lie differently, sample alike.
        float ds = 2.0 * dt;
        int next = -1;  // the first segment not yet taken, none at first
        float v0 = 0.0;
        vec2 e0 = vec2(0.0);
        while (t < tEnd && alpha < 0.99) {
            uint code;
            float tExit;
            if (!blockAt(ray, t + nudge, code, tExit)) break;
            tExit = min(tExit, tEnd);
            if (code == kMarchBlock) {
                // Past a gap, the first pass of the loop fetches the start of the segment the
                // block begins in; after a marched block, its end is at hand. A fetch outside
                // the loop would cost every lane at every block.
                int k = max(next, int(floor((t - t0) / ds)));
                bool fresh = k != next;
                while (t0 + float(k) * ds < tExit && alpha < 0.99) {
                    float s = t0 + float(k) * ds + (fresh ? 0.0 : ds);
#ifdef GRADIENTS
                    vec4 q = valueAndGradient(o + s * d);
                    float v1 = q.a;
#else
                    float v1 = value(o + s * d);
#endif
                    vec2 e1 = peakErf(v1);
                    float mean = peakMean(v0, v1, e0, e1);
                    v0 = v1;
                    e0 = e1;
                    if (fresh) {
                        fresh = false;
                        continue;
                    }
                    ++k;
                    float a = dvrOpacity * mean;
                    if (a < 1e-4) continue;
#ifdef GRADIENTS
                    vec3 n = gradientNormal(q.rgb);
#else
                    vec3 n = normalAt(o + (s - 0.5 * ds) * d);
#endif
                    float nv = abs(dot(n, -dir));
                    a = clamp(a * (0.25 + 1.5 * (1.0 - nv) * (1.0 - nv)), 0.0, 1.0);
                    a = 1.0 - (1.0 - a) * (1.0 - a);
                    float lit = 0.35 + 0.65 * max(dot(n, light), 0.0);
                    lightSum += (1.0 - alpha) * a * lit;
                    alpha += (1.0 - alpha) * a;
                }
                next = k;
            }
            t = max(tExit, t + nudge);
        }
        color = vec4(lightSum * surfaceColor + (1.0 - alpha) * behind, 1.0);
        return;
    }

    // First hit: block by block; a block that holds the iso-value is marched and the crossing
    // bisected, one wholly inside is hit at its entry, empty space is crossed.
    float prev = t0;
    bool hit = false;
    float t = t0;
    while (t <= t1 && !hit) {
        uint code;
        float tExit;
        if (!blockAt(ray, t + nudge, code, tExit)) break;
        tExit = min(tExit, t1);
        if (code == kSolidBlock) {
            hit = true;
            prev = t;
            break;
        }
        if (code == kMarchBlock) {
            // One texel per step for the first hit (bisection recovers the position), on one
            // lattice along the ray, t0 + k step, from the point at or before the block's
            // entry to the first at or past its exit: the same samples however the volume
            // is blocked. A block wholly outside holds no crossing, so starting a step
            // before it loses none.
            float step = 2.0 * dt;
            int k = int(floor((t - t0) / step));
            float last = t0 + float(k) * step;
            for (;; ++k) {
                float s = min(t0 + float(k) * step, t1);
                if (inside(value(o + s * d))) {
                    hit = true;
                    float a = last, b = s;
                    for (int i = 0; i < 5; ++i) {
                        float m = 0.5 * (a + b);
                        if (inside(value(o + m * d))) b = m; else a = m;
                    }
                    prev = a;
                    break;
                }
                last = s;
                if (s >= tExit) break;
            }
        }
        if (hit || tExit >= t1) break;
        t = max(tExit, t + nudge);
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
            if (contourWidth > 0.0) {
                // A contour of width T (world) is where |n.v| <= sqrt(T kv (2 - T kv)), kv the
                // view-direction curvature: constant width in pixels on curved parts, and
                // nothing on a flat face however grazing (Kindlmann et al. 2003).
                // Capped at n.v = 0.5 (60 degrees): a bump of noise smaller than the width
                // would otherwise be contour all over, facing the eye or not.
                float tk = min(contourWidth * pixelSize(pw) * viewCurvature(o + prev * d, n, v), 1.0);
                if (tk > 0.0 && abs(nv) <= min(sqrt(tk * (2.0 - tk)), 0.5)) c = vec3(0.0);
            } else if (nv * nv < silhouetteThreshold) {
                c = vec3(0.0);
            }
        }
    }
    color = vec4(c, 1.0);
}
