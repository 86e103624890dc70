#version 450
#extension GL_GOOGLE_include_directive : require
#include "compositor_common.glsl"
// Three UV sets from the mesh, one per channel (chromatic aberration is three
// maps). Black past undistort_r2_cutoff, tested per channel at this pixel's
// panel point p, as warp_ref.frag does, so both cut the same pixels.

layout(location = 0) in vec2 uv_r;
layout(location = 1) in vec2 uv_g;
layout(location = 2) in vec2 uv_b;
layout(location = 0) out vec4 out_color;

void main()
{
    vec2 p = panel_point();
    vec3 c = vec3(SAMPLE_CHANNEL(0, uv_r), SAMPLE_CHANNEL(1, uv_g), SAMPLE_CHANNEL(2, uv_b));
    c *= inside_cutoffs(p);
    out_color = panel_output(c);
}
