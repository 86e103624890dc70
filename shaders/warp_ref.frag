#version 450
#extension GL_GOOGLE_include_directive : require
#include "compositor_common.glsl"
// The per-pixel reference: PROTOCOL.md 4 evaluated here for every pixel and
// channel, black past undistort_r2_cutoff (the map is not trusted there).

layout(location = 0) out vec4 out_color;

// Texture uv of panel point p for a channel with lens centre c and
// coefficients k.
vec2 lens_uv(vec2 p, vec2 c, vec4 k)
{
    vec2 t = p - c;
    float r2 = dot(t, t);
    float d = 1.0 / (1.0 + r2 * (k.x + r2 * (k.y + r2 * k.z))) + k.w;
    float grow = pc.c_b_grow.z, aspect = pc.c_b_grow.w;
    return vec2(0.5) + (t * d + c) * (0.5 / (1.0 + grow)) * vec2(1.0, aspect);
}

void main()
{
    vec2 p = panel_point();
    vec3 c;
    c.r = inside_cutoff(p, pc.c_rg.xy) ? SAMPLE_CHANNEL(0, lens_uv(p, pc.c_rg.xy, pc.k_r)) : 0.0;
    c.g = inside_cutoff(p, pc.c_rg.zw) ? SAMPLE_CHANNEL(1, lens_uv(p, pc.c_rg.zw, pc.k_g)) : 0.0;
    c.b = inside_cutoff(p, pc.c_b_grow.xy) ? SAMPLE_CHANNEL(2, lens_uv(p, pc.c_b_grow.xy, pc.k_b)) : 0.0;
    out_color = panel_output(c);
}
