#include "optics_report.h"

void optics_report_print(FILE *f, const char *prefix, int eye, const hmd_eye_optics *s)
{
    const char *name = eye == 0 ? "left" : "right";
    fprintf(f, "%s%s eye: FOV tangents left %.4f right %.4f top %.4f bottom %.4f "
               "(OpenVR GetProjectionRaw, y down)\n", prefix, name, s->fov.left, s->fov.right,
            s->fov.top, s->fov.bottom);
    fprintf(f, "%s%s eye: recommended render target %ux%u px (scalar %.4f: 1:1 at the lens "
               "centre)\n", prefix, name, s->recommended_width_px, s->recommended_height_px,
            s->recommended_scalar);
    fprintf(f, "%s%s eye: hidden-area mesh %u boundary vertices (%u mesh vertices, %u "
               "triangles, within %.2g px), fill saved %.1f %%\n", prefix, name,
            s->hidden_boundary_vertices, s->hidden_mesh_vertices, s->hidden_mesh_triangles,
            s->hidden_tolerance_px, 100.0 * s->fill_saved);
    if (s->warp_grid)
        fprintf(f, "%s%s eye: warp mesh grid %ux%u, %u vertices, %u triangles, error max %.3f "
                   "p99 %.3f p50 %.3f panel px; pixels culled %.1f %% (outside %.1f, hidden "
                   "%.1f, shrink-wrap %.1f)\n", prefix, name, s->warp_grid, s->warp_grid,
                s->warp_vertices, s->warp_triangles, s->warp_error_max_px, s->warp_error_p99_px,
                s->warp_error_p50_px, 100.0 * s->culled_share, 100.0 * s->culled_outside,
                100.0 * s->culled_hidden, 100.0 * s->culled_wrap);
}
