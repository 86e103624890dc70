// The panel shaders' per-eye push constants (compositor_vk.c eye_push): 128
// bytes, the guaranteed minimum. Shared by the vertex and fragment stages.
layout(push_constant) uniform Eye {
    vec4 rect;      // sampled sub-rectangle of the eye image: offset.xy, size.zw (normalised)
    vec4 c_rg;      // lens centre, red.xy and green.xy (PROTOCOL.md 4, p units)
    vec4 c_b_grow;  // lens centre blue.xy, grow_for_undistort, aspect (x over y)
    vec4 k_r;       // k1..k4 per channel
    vec4 k_g;
    vec4 k_b;
    vec4 misc;      // r2_cutoff, eye image width (texels), frame index (dither), eye image height
    vec4 eye_px;    // the eye's viewport on the panel: x0, y0, w, h (pixels)
} pc;
