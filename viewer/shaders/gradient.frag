#version 330 core
// One layer of DVR's gradient texture, RGBA16, in the layout of the value texture (compiled
// after sample.glsl, with ATLAS over an atlas): each texel's world normal (its central-difference
// gradient through the map, towards the outside, unit) mapped to [0, 1], and its value in
// alpha. Trilinear filtering of per-texel central differences is the central difference of the
// trilinear volume, which normalAt takes with six fetches; DVR takes value and normal with one.
uniform int layer;
uniform float gradStep;        // index units between texels
uniform mat3 gradientToWorld;  // J^-T: index-space gradients to world space
uniform float outside;         // +1: object where value < iso (level set), -1: where value > iso
#ifdef ATLAS
uniform usampler3D slotBlocks; // per slot: the table coordinates of its block
#endif

out vec4 color;

void main() {
    ivec3 p = ivec3(ivec2(gl_FragCoord.xy), layer);
#ifdef ATLAS
    // The texel's voxel: local texel (0..8) of its slot's block; 8 is the next block's first,
    // which value() reads from there, so neighbouring slots agree.
    ivec3 slot = p / 9;
    uvec4 block = texelFetch(slotBlocks, slot, 0);
    vec3 x = texOrigin + 8.0 * vec3(block.xyz) + vec3(p - 9 * slot);
#else
    vec3 x = texOrigin + (vec3(p) + 0.5) * gradStep;
#endif
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        vec3 e = vec3(0.0);
        e[a] = gradStep;
        g[a] = value(x + e) - value(x - e);
    }
    vec3 n = gradientToWorld * (outside * g);
    float l = length(n);
    color = vec4(l > 0.0 ? 0.5 + 0.5 * n / l : vec3(0.5), value(x));
}
