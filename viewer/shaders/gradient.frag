#version 330 core
// One layer of the dense brick's DVR texture, RGBA16: the central difference of the texels
// one texel either side along each axis (the clamp-to-edge neighbour at the faces) as a unit
// vector mapped to [0, 1], and the texel's value in alpha. Trilinear filtering of per-texel
// central differences is the central difference of the trilinear brick, which normalAt takes
// with six fetches; DVR takes value and normal with one.
uniform sampler3D volume;
uniform int layer;

out vec4 color;

void main() {
    ivec3 last = textureSize(volume, 0) - 1;
    ivec3 p = ivec3(ivec2(gl_FragCoord.xy), layer);
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        ivec3 e = ivec3(0);
        e[a] = 1;
        g[a] = texelFetch(volume, min(p + e, last), 0).r - texelFetch(volume, max(p - e, 0), 0).r;
    }
    float l = length(g);
    color = vec4(l > 0.0 ? 0.5 + 0.5 * g / l : vec3(0.5), texelFetch(volume, p, 0).r);
}
