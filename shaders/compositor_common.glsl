// Shared by the compositor's panel shaders (warp_mesh.frag, warp_ref.frag).
#include "compositor_push.glsl"

layout(set = 0, binding = 0) uniform sampler2D eye_image;

// This fragment's panel point p (PROTOCOL.md 4 units) within its eye's
// viewport: both panel shaders cut and map from the same p.
vec2 panel_point()
{
    vec2 e = (gl_FragCoord.xy - pc.eye_px.xy) / pc.eye_px.zw;
    return vec2(2.0 * e.x - 1.0, (2.0 * e.y - 1.0) / pc.c_b_grow.w);
}

// Whether p is within undistort_r2_cutoff of lens centre c (the map is not
// trusted past it: black there).
bool inside_cutoff(vec2 p, vec2 c)
{
    vec2 t = p - c;
    return dot(t, t) <= pc.misc.x;
}

// inside_cutoff for the red, green and blue centres, as 1 or 0 per channel:
// the panel shaders multiply their samples by it rather than fetch under an
// if (lavapipe runs a divergent if masked on every lane anyway, so the
// branch only added work: bench CPU ms per frame 117-122 -> 90-95 for the
// per-pixel pass, 139 -> 112 for the driver's mesh).
vec3 inside_cutoffs(vec2 p)
{
    return vec3(inside_cutoff(p, pc.c_rg.xy), inside_cutoff(p, pc.c_rg.zw),
                inside_cutoff(p, pc.c_b_grow.xy));
}

// One channel of the eye image at texture uv (over the sub-rectangle),
// bilinear, in linear light; black outside the sub-rectangle, so a
// side-by-side image never bleeds the other eye in.
//
// Why a gather and not texture(): each channel has its own uv (three lens
// maps), so texture() fetches and decodes 4 RGBA texels to keep one channel;
// textureGather(.., ch) fetches only that channel of the same 2x2 footprint
// (sRGB-decoded by the sampler, as texture() would), and the filter is the
// four-tap lerp below. On lavapipe this halves the pass (bench: CPU ms per
// frame 207 -> 116 with the driver's mesh). The weights are Vulkan's linear
// filter (spec 16.9: s' = s w - 0.5, i0 = floor(s'), alpha = frac(s')); the
// gather is given the centre of that 2x2 footprint, so its own floor picks
// the same i0 with half a texel of margin instead of trusting two roundings
// to agree. Clamp-to-edge then clamps the footprint exactly as linear
// filtering does. Gather order (spec 16.10): x = (i0, j1), y = (i1, j1),
// z = (i1, j0), w = (i0, j0). No LOD: the eye images have one level.
float bilinear_gathered(vec4 g, vec2 a)
{
    return mix(mix(g.w, g.z, a.x), mix(g.x, g.y, a.x), a.y);
}

#define SAMPLE_CHANNEL(CH, UV) sample_channel_##CH(UV)
#define DEFINE_SAMPLE_CHANNEL(CH)                                                  \
    float sample_channel_##CH(vec2 uv)                                             \
    {                                                                              \
        vec2 in_rect = step(vec2(0.0), uv) * step(uv, vec2(1.0));                  \
        vec2 size = pc.misc.yw;                                                    \
        vec2 s = (pc.rect.xy + uv * pc.rect.zw) * size - 0.5;                      \
        vec2 i0 = floor(s);                                                        \
        vec4 g = textureGather(eye_image, (i0 + 1.0) * (1.0 / size), CH);          \
        return bilinear_gathered(g, s - i0) * in_rect.x * in_rect.y;               \
    }
// The component of a gather must be a constant expression: one function per
// channel.
DEFINE_SAMPLE_CHANNEL(0)
DEFINE_SAMPLE_CHANNEL(1)
DEFINE_SAMPLE_CHANNEL(2)

// sRGB encode (IEC 61966-2-1). Above the linear toe, 1.055 l^(1/2.4) - 0.055
// = 1.055 s^(5/3) - 0.055 with s = l^(1/4), and s^(5/3) is smooth on
// [0.0031308^(1/4), 1]: a degree-4 Chebyshev fit there is within 0.021 of an
// 8-bit code (max over l, float32; the dither is +-0.375, so codes still
// round as with the exact curve: test_uploaded_eye_srgb_roundtrip). Two
// square roots and four FMAs instead of pow's log2 and exp2: on lavapipe the
// exact encode was about a sixth of the per-pixel pass (16 of 97 CPU ms).
float srgb_encode(float l)
{
    float s = sqrt(sqrt(l));
    float e = -0.06523049 + s * (0.2005178 + s * (1.11202353 + s * (-0.32480646 + s * 0.07755037)));
    return l <= 0.0031308 ? l * 12.92 : e;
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
