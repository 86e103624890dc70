/*
 * Quad layers (XrCompositionLayerQuad), drawn on the compositor thread into
 * each eye's copied image before the distortion pass (xr_present.h).
 *
 * Why here and not as a pass in layer/compositor: the eye image is the
 * projection the app rendered through the view's fov, so a quad drawn into
 * it through that same fov lands where the app's own geometry at that place
 * would, and the distortion pass then treats both alike. On lavapipe the
 * "GPU" is this CPU anyway; the cost is one ray-plane test per eye pixel
 * inside the quad's projected bounds.
 *
 * View frame (OpenXR): x right, y up, the eye looks down -z. The quad lies in
 * its pose's xy plane, centred, size_m wide and high; its image's top-left is
 * at (-w/2, +h/2). Seen from either side. Pixels are sampled nearest.
 * Blending as the layer's flags say: opaque without
 * XR_COMPOSITION_LAYER_BLEND_TEXTURE_SOURCE_ALPHA_BIT, else "over" with the
 * source premultiplied unless _UNPREMULTIPLIED_ALPHA_BIT; in the encoded
 * (sRGB) values, as a simple compositor would with sRGB-format targets.
 */
#include <math.h>
#include <string.h>

#include "xr_math.h"
#include "xr_present.h"

typedef struct quad_geom {
    XrVector3f c, n, ax, ay; /* centre, normal, unit x and y axes, in the view frame */
    float hw, hh;            /* half sizes, m */
} quad_geom;

static float dot3(XrVector3f a, XrVector3f b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

/* Pixel x (or y) of a view-frame point on an image of n pixels spanning the
 * tangents lo..hi. */
static float tan_to_px(float t, float lo, float hi, uint32_t n)
{
    return (t - lo) / (hi - lo) * (float)n;
}

/* The pixel rows and columns the quad can cover: its corners' projections,
 * or the whole image when a corner is at or behind the eye. */
static void quad_bounds(const quad_geom *g, const XrFovf *fov, uint32_t w, uint32_t h, uint32_t b[4])
{
    float tl = tanf(fov->angleLeft), tr = tanf(fov->angleRight);
    float tu = tanf(fov->angleUp), td = tanf(fov->angleDown);
    float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f;
    for (int i = 0; i < 4; i++) {
        float sx = (i & 1) ? g->hw : -g->hw, sy = (i & 2) ? g->hh : -g->hh;
        XrVector3f p = {g->c.x + sx * g->ax.x + sy * g->ay.x, g->c.y + sx * g->ax.y + sy * g->ay.y,
                        g->c.z + sx * g->ax.z + sy * g->ay.z};
        if (p.z > -1e-4f) {
            b[0] = 0, b[1] = w, b[2] = 0, b[3] = h;
            return;
        }
        float px = tan_to_px(p.x / -p.z, tl, tr, w), py = tan_to_px(p.y / -p.z, tu, td, h);
        x0 = fminf(x0, px), x1 = fmaxf(x1, px), y0 = fminf(y0, py), y1 = fmaxf(y1, py);
    }
    float fw = (float)w, fh = (float)h;
    b[0] = (uint32_t)fminf(fmaxf(floorf(x0), 0), fw);
    b[1] = (uint32_t)fminf(fmaxf(ceilf(x1) + 1, 0), fw);
    b[2] = (uint32_t)fminf(fmaxf(floorf(y0), 0), fh);
    b[3] = (uint32_t)fminf(fmaxf(ceilf(y1) + 1, 0), fh);
}

static void blend(uint8_t *d, const uint8_t *s, XrCompositionLayerFlags flags)
{
    if (!(flags & XR_COMPOSITION_LAYER_BLEND_TEXTURE_SOURCE_ALPHA_BIT)) {
        memcpy(d, s, 3);
        return;
    }
    unsigned a = s[3], ia = 255 - a;
    int premul = !(flags & XR_COMPOSITION_LAYER_UNPREMULTIPLIED_ALPHA_BIT);
    for (int c = 0; c < 3; c++) {
        unsigned src = premul ? s[c] * 255u : s[c] * a;
        unsigned v = (src + d[c] * ia + 127) / 255;
        d[c] = (uint8_t)(v > 255 ? 255 : v);
    }
}

static void draw_one(const xr_present_quad *q, const quad_geom *g, const XrFovf *fov, uint8_t *rgba, size_t stride,
                     uint32_t w, uint32_t h)
{
    uint32_t b[4];
    quad_bounds(g, fov, w, h, b);
    float tl = tanf(fov->angleLeft), tr = tanf(fov->angleRight);
    float tu = tanf(fov->angleUp), td = tanf(fov->angleDown);
    float nc = dot3(g->n, g->c);
    const uint8_t *src = q->rb.map;
    for (uint32_t y = b[2]; y < b[3]; y++) {
        float ty = tu + ((float)y + 0.5f) / (float)h * (td - tu);
        uint8_t *row = rgba + (size_t)y * stride;
        for (uint32_t x = b[0]; x < b[1]; x++) {
            XrVector3f d = {tl + ((float)x + 0.5f) / (float)w * (tr - tl), ty, -1.0f};
            float nd = dot3(g->n, d);
            if (fabsf(nd) < 1e-9f) continue;
            float t = nc / nd;
            if (t <= 0) continue;
            XrVector3f r = {t * d.x - g->c.x, t * d.y - g->c.y, t * d.z - g->c.z};
            float u = dot3(r, g->ax) / (2 * g->hw) + 0.5f, v = 0.5f - dot3(r, g->ay) / (2 * g->hh);
            if (!(u >= 0 && u < 1 && v >= 0 && v < 1)) continue;
            uint32_t sx = (uint32_t)(u * (float)q->w), sy = (uint32_t)(v * (float)q->h);
            if (sx >= q->w) sx = q->w - 1;
            if (sy >= q->h) sy = q->h - 1;
            blend(row + (size_t)x * 4, src + ((size_t)sy * q->w + sx) * 4, q->flags);
        }
    }
}

void xr_present_draw_quads(xr_present_slot *s, uint8_t *const rgba[2], const size_t stride[2], uint32_t eye_w,
                           uint32_t eye_h)
{
    for (uint32_t i = 0; i < s->n_quads; i++) {
        const xr_present_quad *q = &s->quad[i];
        if (!q->w || !q->h || q->size_m.width <= 0 || q->size_m.height <= 0) continue;
        for (int e = 0; e < 2; e++) {
            if ((q->eyes == XR_EYE_VISIBILITY_LEFT && e != 0) || (q->eyes == XR_EYE_VISIBILITY_RIGHT && e != 1))
                continue;
            XrPosef p = q->eye_from_quad[e];
            quad_geom g = {.c = p.position,
                           .n = xr_quat_rotate(p.orientation, (XrVector3f){0, 0, 1}),
                           .ax = xr_quat_rotate(p.orientation, (XrVector3f){1, 0, 0}),
                           .ay = xr_quat_rotate(p.orientation, (XrVector3f){0, 1, 0}),
                           .hw = q->size_m.width / 2,
                           .hh = q->size_m.height / 2};
            draw_one(q, &g, &s->fov[e], rgba[e], stride[e], eye_w, eye_h);
        }
    }
}
