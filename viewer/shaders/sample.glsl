// Sampling the volume's textures, shared by volume.frag and gradient.frag (Renderer.cc puts
// it after their #version line and defines): value(x) at an index-space position, over one
// dense brick or (ATLAS) a brick atlas, where a table names each 8^3 block's 9^3-texel slot
// or its constant value (BrickAtlas.h); with GRADIENTS, valueAndGradient(x) from the texture
// gradient.frag writes in the same layout.
uniform sampler3D volume;      // values mapped to [0, 1]: the brick, or the atlas
uniform sampler3D gradients;   // GRADIENTS: unit gradients mapped to [0, 1], value in alpha
uniform vec3 texOrigin;        // index position where texels (blocks) start: texture coordinate 0
uniform vec3 texScale;         // texture coordinates per index unit (per atlas texel)
#ifdef ATLAS
uniform usampler3D table;      // per block: slot x, y, z and 1, or the constant value and 0
uniform vec3 clampLo, clampHi; // the box's first and last voxel centres

// texOrigin is block (0, 0, 0)'s first voxel. Clamping to the box is what the dense brick's
// clamp-to-edge does at factor 1, so both read the same samples. Returns the block's table
// entry and, in slot, the atlas texture coordinate of x.
uvec4 atlasEntry(vec3 x, out vec3 slot) {
    vec3 r = clamp(x, clampLo, clampHi) - texOrigin;
    ivec3 b = ivec3(floor(r * 0.125));
    uvec4 e = texelFetch(table, b, 0);
    slot = (vec3(e.rgb) * 9.0 + (r - 8.0 * vec3(b)) + 0.5) * texScale;
    return e;
}
float value(vec3 x) {
    vec3 slot;
    uvec4 e = atlasEntry(x, slot);
    if (e.a == 0u) return float(e.r) * (1.0 / 65535.0);
    return texture(volume, slot).r;
}
#ifdef GRADIENTS
vec4 valueAndGradient(vec3 x) {
    vec3 slot;
    uvec4 e = atlasEntry(x, slot);
    if (e.a == 0u) return vec4(0.5, 0.5, 0.5, float(e.r) * (1.0 / 65535.0));
    return texture(gradients, slot);
}
#endif
#else
float value(vec3 x) { return texture(volume, (x - texOrigin) * texScale).r; }
#ifdef GRADIENTS
vec4 valueAndGradient(vec3 x) { return texture(gradients, (x - texOrigin) * texScale); }
#endif
#endif
