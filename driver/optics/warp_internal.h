/*
 * warp_internal: what warp_mesh.c and warp_measure.c share. Not installed,
 * not for callers. Positions are panel UV (doubles); pixel coordinates are
 * panel UV times the panel size, pixel (x, y) has its centre at +0.5.
 */
#ifndef HMD_OPTICS_WARP_INTERNAL_H
#define HMD_OPTICS_WARP_INTERNAL_H

#include "optics/warp_mesh.h"

/* Per panel pixel: bit c = channel c within the cutoff with its UV in 0..1;
 * bit 3 + c = that, and its UV not under the hidden-area mesh. */
#define WARP_MASK_IN_RT(c) (1u << (c))
#define WARP_MASK_VISIBLE(c) (1u << (3 + (c)))
#define WARP_MASK_ANY_IN_RT 0x07u
#define WARP_MASK_ANY_VISIBLE 0x38u

typedef struct warp_grid {
    uint32_t n;            /* cells per side */
    int w, h;              /* panel pixels */
    double (*pos)[2];      /* (n+1)^2 vertex positions, panel UV */
    double (*uv)[3][2];    /* per vertex, per channel render-target UV */
    uint8_t *kept;         /* n^2 cells */
} warp_grid;

/* Triangle t (0 or 1) of cell (i, j): vertex indices into the grid. */
static inline void warp_cell_tri(uint32_t n, uint32_t i, uint32_t j, int t, uint32_t out[3])
{
    uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
    out[0] = a;
    out[1] = t ? c : b;
    out[2] = t ? d : c;
}

uint8_t *warp_mask_build(const lens_eye_model *m, const hidden_area *ha);

/* Rasterises the kept cells' triangles over pixel centres (every `step`-th
 * pixel each way) and measures the warp error; with `covered` non-NULL marks
 * each covered pixel there (step must be 1). */
void warp_measure(const lens_eye_model *m, const warp_grid *g, const uint8_t *mask, int step,
                  warp_stats *st, uint8_t *covered);

/* Calls fn for every pixel centre inside triangle (a, b, c) (panel UV) on
 * the `step` lattice: barycentrics >= -1e-9 (edges included), or with
 * `strict` >= +1e-4 (only centres clearly inside, so float rounding of the
 * output vertices cannot push them out). */
typedef void (*warp_pixel_fn)(void *ctx, int x, int y, const double bary[3]);
void warp_raster(int w, int h, const double a[2], const double b[2], const double c[2], int step,
                 int strict, warp_pixel_fn fn, void *ctx);

#endif
