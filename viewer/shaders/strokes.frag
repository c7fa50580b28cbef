#version 330 core
// Illuminated lines (Zockler et al.): with unit tangent T, light L and eye V, diffuse
// sqrt(1 - (L.T)^2) and specular (sqrt(1 - (L.T)^2) sqrt(1 - (V.T)^2) - (L.T)(V.T))^n;
// front and back colours blended by N.V (the paper's Figure 5).
in FS {
    vec3 world;
    vec3 normal;
    vec3 tangent;
} fs;

uniform vec3 eye;
uniform vec3 light;       // towards the light, unit
uniform vec3 frontColor;
uniform vec3 backColor;
uniform float ambient;
uniform float specular;   // weight; 0 for ink
uniform float shininess;

out vec4 color;

void main() {
    vec3 T = normalize(fs.tangent);
    vec3 V = normalize(eye - fs.world);
    float lt = dot(light, T), vt = dot(V, T);
    float diffuse = sqrt(max(0.0, 1.0 - lt * lt));
    float spec = pow(max(0.0, diffuse * sqrt(max(0.0, 1.0 - vt * vt)) - lt * vt), shininess);
    float nv = dot(normalize(fs.normal), V);
    vec3 base = mix(backColor, frontColor, smoothstep(-0.15, 0.15, nv));
    color = vec4(base * (ambient + (1.0 - ambient) * diffuse) + specular * spec, 1.0);
}
