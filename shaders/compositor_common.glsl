// Shared by the compositor's panel shaders (warp_mesh.frag, warp_ref.frag).
// Per-eye push constants: 128 bytes, the guaranteed minimum.
layout(push_constant) uniform Eye {
    vec4 rect;      // sampled sub-rectangle of the eye image: offset.xy, size.zw (normalised)
    vec4 c_rg;      // lens centre, red.xy and green.xy (PROTOCOL.md 4, p units)
    vec4 c_b_grow;  // lens centre blue.xy, grow_for_undistort, aspect (x over y)
    vec4 k_r;       // k1..k4 per channel
    vec4 k_g;
    vec4 k_b;
    vec4 misc;      // r2_cutoff, eye index, frame index (dither), unused
    vec4 eye_px;    // the eye's viewport on the panel: x0, y0, w, h (pixels)
} pc;

layout(set = 0, binding = 0) uniform sampler2D eye_image;

// One channel of the eye image at texture uv (over the sub-rectangle); black
// outside it, so a side-by-side image never bleeds the other eye in.
// Branch-free with an explicit LOD (the eye images have one level): no
// derivatives, no divergent control flow around the fetch (that matters on
// lavapipe, which shades 8-16 pixels at a time).
float sample_channel(int ch, vec2 uv)
{
    vec2 in_rect = step(vec2(0.0), uv) * step(uv, vec2(1.0));
    return textureLod(eye_image, pc.rect.xy + uv * pc.rect.zw, 0.0)[ch] * in_rect.x * in_rect.y;
}

float srgb_encode(float l)
{
    return l <= 0.0031308 ? l * 12.92 : 1.055 * pow(l, 1.0 / 2.4) - 0.055;
}

// Screen-space dither (Vlachos, "Advanced VR Rendering", GDC 2015): +-0.375
// of an 8-bit step, per channel decorrelated, added after the sRGB encode so
// it is a fraction of the step the UNORM store rounds to.
vec3 screen_space_dither(vec2 pos, float t)
{
    vec3 d = vec3(dot(vec2(171.0, 231.0), pos + vec2(t)));
    d = fract(d / vec3(103.0, 71.0, 97.0)) - vec3(0.5);
    return (d / 255.0) * 0.375;
}

vec4 panel_output(vec3 linear_rgb)
{
    vec3 c = clamp(linear_rgb, 0.0, 1.0);
    vec3 e = vec3(srgb_encode(c.r), srgb_encode(c.g), srgb_encode(c.b));
    return vec4(e + screen_space_dither(gl_FragCoord.xy, pc.misc.z), 1.0);
}
