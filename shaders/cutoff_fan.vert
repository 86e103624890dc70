#version 450
#extension GL_GOOGLE_include_directive : require
#include "compositor_push.glsl"
// The per-pixel pass's geometry: a fan of SIDES triangles around every pixel
// that any channel shows, i.e. the union of the three undistort_r2_cutoff
// discs (PROTOCOL.md 4), instead of a triangle over the whole viewport.
// Past the cutoff the pass writes black, which is what the render pass's
// clear leaves there, so the panel is the same byte for byte, and most of
// the 22 % of a Vive panel that no channel shows skips the shader (bench:
// CPU ms per frame 88-95 -> 74-83). No vertex buffer: vertex i is corner
// i % 3 of triangle i / 3, drawn with 3 * SIDES vertices (SIDES is
// CUTOFF_FAN_SIDES in compositor_vk.c).
//
// The fan circumscribes the circle about the centres' mean m with radius
// sqrt(r2_cutoff) + the farthest centre's distance from m, which holds all
// three discs: every pixel centre inside a disc is strictly inside the fan.
const int SIDES = 32;
const float PI = 3.14159265358979;

void main()
{
    vec2 c_r = pc.c_rg.xy, c_g = pc.c_rg.zw, c_b = pc.c_b_grow.xy;
    vec2 m = (c_r + c_g + c_b) / 3.0;
    float spread = max(max(distance(m, c_r), distance(m, c_g)), distance(m, c_b));
    // In p units the viewport's corners are within 1 + 1/aspect of any
    // centre on it, so a radius of 8 covers it: no cutoff (or an infinite
    // one) draws the whole viewport.
    float r = min((sqrt(max(pc.misc.x, 0.0)) + spread) / cos(PI / float(SIDES)) * 1.001, 8.0);
    int tri = gl_VertexIndex / 3, corner = gl_VertexIndex % 3;
    vec2 p = m;
    if (corner != 0) {
        float a = 2.0 * PI * float(tri + corner - 1) / float(SIDES);
        p += r * vec2(cos(a), sin(a));
    }
    // p back to the viewport's NDC (the inverse of panel_point()).
    gl_Position = vec4(p.x, p.y * pc.c_b_grow.w, 0.0, 1.0);
}
