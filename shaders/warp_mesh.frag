#version 450
#extension GL_GOOGLE_include_directive : require
#include "compositor_common.glsl"
// Three UV sets from the mesh, one per channel (chromatic aberration is three
// maps). Black past undistort_r2_cutoff, tested per channel at this pixel's
// panel point p, computed as in warp_ref.frag so both cut the same pixels.

layout(location = 0) in vec2 uv_r;
layout(location = 1) in vec2 uv_g;
layout(location = 2) in vec2 uv_b;
layout(location = 0) out vec4 out_color;

void main()
{
    vec2 e = (gl_FragCoord.xy - pc.eye_px.xy) / pc.eye_px.zw;
    vec2 p = vec2(2.0 * e.x - 1.0, (2.0 * e.y - 1.0) / pc.c_b_grow.w);
    vec2 t_r = p - pc.c_rg.xy, t_g = p - pc.c_rg.zw, t_b = p - pc.c_b_grow.xy;
    float cut = pc.misc.x;
    vec3 c;
    c.r = dot(t_r, t_r) <= cut ? SAMPLE_CHANNEL(0, uv_r) : 0.0;
    c.g = dot(t_g, t_g) <= cut ? SAMPLE_CHANNEL(1, uv_g) : 0.0;
    c.b = dot(t_b, t_b) <= cut ? SAMPLE_CHANNEL(2, uv_b) : 0.0;
    out_color = panel_output(c);
}
