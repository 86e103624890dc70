#version 450
// The compositor's own test pattern, drawn into the eye images: a grid
// centred on green's lens centre with every 5th line coloured (red, green,
// blue in turn) so colour fringes show, and per channel a marker disc at
// that channel's lens centre inside a clear zone. Early fragment tests: the
// hidden-area stencil rejects before shading, so the occlusion query counts
// the fragments shaded.
layout(early_fragment_tests) in;

layout(push_constant) uniform Pattern {
    vec4 geom;     // viewport origin.xy, unused, unused (pixels of the eye image)
    vec4 m_rg;     // marker centres red.xy, green.xy (pixels of the sub-rectangle)
    vec4 m_b_rad;  // marker centre blue.xy, marker radius, clear-zone radius
    vec4 grid;     // spacing, line half width, background (linear), unused
} pc;

layout(location = 0) out vec4 out_color;

float line_cov(float d, float hw)
{
    return clamp(hw + 0.5 - abs(d), 0.0, 1.0);
}

float disc(vec2 q, vec2 c, float r)
{
    return clamp(r + 0.5 - length(q - c), 0.0, 1.0);
}

void main()
{
    vec2 q = gl_FragCoord.xy - pc.geom.xy;
    vec3 bg = vec3(pc.grid.z);
    vec2 o = pc.m_rg.zw;
    float sp = pc.grid.x, hw = pc.grid.y;
    vec3 col = bg;
    if (length(q - o) > pc.m_b_rad.w) {
        vec2 n = floor((q - o) / sp + 0.5);
        vec2 d = q - o - n * sp;
        const vec3 pal[3] = vec3[3](vec3(1, 0, 0), vec3(0, 1, 0), vec3(0, 0, 1));
        vec3 cx = (abs(int(n.x)) % 5 == 0) ? pal[(abs(int(n.x)) / 5) % 3] : vec3(1.0);
        vec3 cy = (abs(int(n.y)) % 5 == 0) ? pal[(abs(int(n.y)) / 5 + 1) % 3] : vec3(1.0);
        col = mix(col, cx, line_cov(d.x, hw));
        col = mix(col, cy, line_cov(d.y, hw));
    } else {
        float r = pc.m_b_rad.z;
        col = vec3(max(bg.r, disc(q, pc.m_rg.xy, r)), max(bg.g, disc(q, pc.m_rg.zw, r)),
                   max(bg.b, disc(q, pc.m_b_rad.xy, r)));
    }
    out_color = vec4(col, 1.0);  // the eye image is _SRGB: the store encodes
}
