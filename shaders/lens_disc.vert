#version 450
#extension GL_GOOGLE_include_directive : require
#include "compositor_push.glsl"
// The per-pixel pass's geometry: a polygon around the union of the three
// channels' cutoff discs, so the pixels no lens shows (the panel's corners,
// about a fifth of it on the Vive) are never shaded; they keep the pass's
// clear to black, which is what the shader would have written there.
// A fan of LENS_DISC_SIDES triangles (no vertex buffer: draw 3 x SIDES
// vertices), circumscribed (radius / cos(pi / SIDES)) so every point of the
// disc is inside. Points are in PROTOCOL.md 4 p units; eye-local NDC is
// (p.x, p.y * aspect). The rasteriser clips it to the eye's viewport.
#define LENS_DISC_SIDES 32

void main()
{
    vec2 cg = pc.c_rg.zw;
    float spread = max(distance(pc.c_rg.xy, cg), distance(pc.c_b_grow.xy, cg));
    // Clamped: past ~4 p units the disc covers the whole eye anyway, and an
    // infinite cutoff must not become an infinite vertex.
    float radius = min(sqrt(max(pc.misc.x, 0.0)) + spread, 8.0) / cos(3.14159265 / LENS_DISC_SIDES);
    int tri = gl_VertexIndex / 3, corner = gl_VertexIndex % 3;
    vec2 p = cg;
    if (corner != 0) {
        float a = 6.28318531 * float(tri + corner - 1) / LENS_DISC_SIDES;
        p += radius * vec2(cos(a), sin(a));
    }
    gl_Position = vec4(p.x, p.y * pc.c_b_grow.w, 0.0, 1.0);
}
