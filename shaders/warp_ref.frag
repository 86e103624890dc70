#version 450
#extension GL_GOOGLE_include_directive : require
#include "compositor_common.glsl"
// The per-pixel reference: PROTOCOL.md 4 evaluated here for every pixel and
// channel, black past undistort_r2_cutoff (the map is not trusted there).

layout(location = 0) out vec4 out_color;

// How many channels (R, then G, then B) read the eye image: 3 in the
// compositor's pipeline. The bench also builds 0 and 1 (bench_compositor.c)
// to split the pass's cost into fetches and everything else; a channel not
// fetched takes a value computed from its uv, so the lens map stays live.
layout(constant_id = 0) const int fetched_channels = 3;

float stand_in(vec2 uv)
{
    return fract(dot(uv, vec2(37.0, 53.0)));
}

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

// Each channel is fetched for every pixel and multiplied by its cutoff test
// (inside_cutoffs says why).
void main()
{
    vec2 p = panel_point();
    vec2 uv_r = lens_uv(p, pc.c_rg.xy, pc.k_r);
    vec2 uv_g = lens_uv(p, pc.c_rg.zw, pc.k_g);
    vec2 uv_b = lens_uv(p, pc.c_b_grow.xy, pc.k_b);
    vec3 c;
    c.r = fetched_channels > 0 ? SAMPLE_CHANNEL(0, uv_r) : stand_in(uv_r);
    c.g = fetched_channels > 1 ? SAMPLE_CHANNEL(1, uv_g) : stand_in(uv_g);
    c.b = fetched_channels > 2 ? SAMPLE_CHANNEL(2, uv_b) : stand_in(uv_b);
    c *= inside_cutoffs(p);
    out_color = panel_output(c);
}
