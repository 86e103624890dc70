/* The compositor on the driver's own meshes (driver/optics): the warp grid
 * chosen for 0.5 px and culled, and the traced hidden area. hmd-composite
 * and the OpenXR runtime both composite through these. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compositor.h"
#include "optics/optics_eye.h"

/* The driver's own meshes (driver/optics): the warp grid chosen for 0.5 px,
 * culled, and the traced hidden area. What the OpenXR runtime uses too. */
int compositor_set_driver_meshes(compositor *c, const struct vive_device_desc *desc, uint32_t *grid_out,
                                 char *err, size_t err_cap)
{
    optics_eye oe[2];
    memset(oe, 0, sizeof oe);
    float(*hv[2])[2] = {NULL, NULL};
    uint32_t *hi[2] = {NULL, NULL};
    uint32_t hn[2] = {0, 0};
    int rc = 0;
    for (int e = 0; e < 2 && !rc; e++) {
        optics_eye_params p = {0};
        p.skip_warp = grid_out == NULL;
        char oerr[256];
        if (optics_eye_build(&oe[e], desc, e, &p, oerr, sizeof oerr) != HMD_SUCCESS) {
            snprintf(err, err_cap, "optics of eye %d: %s", e, oerr);
            rc = 1;
            break;
        }
        uint32_t n = 0;
        hidden_area_openvr_get(oe[e].hidden, HIDDEN_AREA_HIDDEN, 0, &n, NULL);
        hv[e] = calloc(n ? n : 1, sizeof *hv[e]);
        hi[e] = calloc(n ? n : 1, sizeof *hi[e]);
        if (!hv[e] || !hi[e] ||
            hidden_area_openvr_get(oe[e].hidden, HIDDEN_AREA_HIDDEN, n, &n, hv[e]) != HMD_SUCCESS) {
            snprintf(err, err_cap, "out of memory for the hidden-area mesh");
            rc = 1;
            break;
        }
        for (uint32_t i = 0; i < n; i++) { /* render-target UV -> the eye image's NDC */
            hv[e][i][0] = 2 * hv[e][i][0] - 1;
            hv[e][i][1] = 2 * hv[e][i][1] - 1;
            hi[e][i] = i;
        }
        hn[e] = n;
    }
    if (!rc) {
        _Static_assert(sizeof(warp_vertex) == sizeof(compositor_warp_vertex), "vertex layouts");
        compositor_warp_mesh w[2];
        compositor_hidden_mesh h[2];
        for (int e = 0; e < 2; e++) {
            w[e] = (compositor_warp_mesh){(const compositor_warp_vertex *)oe[e].warp.vertices,
                                          oe[e].warp.vertex_count, oe[e].warp.indices,
                                          oe[e].warp.index_count};
            h[e] = (compositor_hidden_mesh){(const float(*)[2])hv[e], hn[e], hi[e], hn[e]};
        }
        if (grid_out) {
            *grid_out = oe[0].warp.stats.grid;
            rc = compositor_set_warp_mesh(c, w);
        }
        if (!rc)
            rc = compositor_set_hidden_mesh(c, h);
        if (rc)
            snprintf(err, err_cap, "%s", compositor_last_error(c));
    }
    for (int e = 0; e < 2; e++) {
        optics_eye_free(&oe[e]);
        free(hv[e]);
        free(hi[e]);
    }
    return rc;
}

