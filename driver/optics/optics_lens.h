/*
 * optics_lens: the headset's lens model, one eye at a time (PROTOCOL.md 4).
 *
 * Contract
 *   Everything comes from the parsed config (vive_eye + the panel aspect);
 *   nothing here knows a headset model. Per colour channel the config gives
 *   a centre c and k1..k4 (k4 = 0 for DPOLY3). For a panel point (u, v):
 *     p  = (2u - 1, (2v - 1) / aspect)         "lens space", x spans -1..1
 *     t  = p - c,  r2 = |t|^2
 *     d  = 1 / (1 + r2 (k1 + r2 (k2 + r2 k3))) + k4
 *     uv = 0.5 + (t d + c) * 0.5 / (1 + grow) * (1, aspect)
 *   The model is trusted only for r2 <= undistort_r2_cutoff. Past it a point
 *   is reported invalid: never folded back, never clamped.
 *
 * Coordinates
 *   Panel UV ("_panel_uv"): one eye's part of the panel, origin top left,
 *   u right, v down, 0..1 across that eye's pixels (OpenVR ComputeDistortion
 *   input). Render-target UV ("_rt_uv"): the eye's render target, origin top
 *   left, v down, 0..1 (OpenVR DistortionCoordinates_t output; a pixel of
 *   the panel shows the render target sampled at these UVs, per channel).
 *
 * Thread rules: pure functions of their arguments; any thread.
 * Cost: forward about 20 ns per channel; inverse a few forwards (Newton
 *   converges in 3-6 steps inside the cutoff).
 */
#ifndef HMD_OPTICS_LENS_H
#define HMD_OPTICS_LENS_H

#include "vive/vive_config.h"

/* One eye's lens, flattened for speed: built once from the config. */
typedef struct lens_channel_model {
    double center[2];   /* c, lens space */
    double k[4];        /* k1..k4 */
    double q_cutoff;    /* |t d| at the cutoff: the image radius of the trusted disc */
    double q_slope_cutoff; /* d|t d| / d|t| there (> 0: the profile still rises) */
} lens_channel_model;

typedef struct lens_eye_model {
    lens_channel_model ch[3];  /* VIVE_CHANNEL_RED, _GREEN, _BLUE */
    double aspect;             /* panel x/y aspect of one eye */
    double grow;               /* grow_for_undistort */
    double r2_cutoff;          /* undistort_r2_cutoff (lens space, squared) */
    double panel_px[2];        /* the eye's panel size in pixels (w, h) */
} lens_eye_model;

/* Builds the model of eye `eye` (0 left, 1 right). HMD_ERROR_INVALID_ARGUMENT
 * when the config is unusable (aspect or sizes not positive, cutoff not
 * positive, a channel whose map folds or is undefined inside the cutoff);
 * `err` says which. */
hmd_result lens_eye_model_init(lens_eye_model *m, const vive_device_desc *desc, int eye,
                               char *err, size_t err_cap);
/* The same from one eye's config and the panel geometry, for hand-written
 * configs (aspect = physical x/y of one eye, width/height its pixels). */
hmd_result lens_eye_model_from_eye(lens_eye_model *m, const vive_eye *eye, double aspect,
                                   double width_px, double height_px, char *err,
                                   size_t err_cap);

/* The forward map of one channel. Writes rt_uv and returns 1 when the point
 * is within the cutoff; returns 0 (rt_uv untouched) past it. */
int lens_forward(const lens_eye_model *m, int channel, double u, double v, double rt_uv[2]);

/* The forward map and its Jacobian d(rt_uv)/d(panel_uv), row-major
 * jac[i][j] = d rt_uv[i] / d panel_uv[j]. Evaluated even past the cutoff
 * (the polynomial as it is, for Newton's iterates); returns 1 inside the
 * cutoff, 0 past it, -1 where the polynomial's denominator is not positive. */
int lens_forward_jacobian(const lens_eye_model *m, int channel, double u, double v,
                          double rt_uv[2], double jac[2][2]);

/* r2 of a panel point relative to a channel's centre (lens space). */
double lens_r2(const lens_eye_model *m, int channel, double u, double v);

/* OpenVR ComputeDistortion: red, green and blue render-target UVs of one
 * panel UV. valid = 1 when all three channels are within the cutoff; per
 * channel flags say which are (an invalid channel's UV is set to -1, -1). */
typedef struct optics_distortion_uv {
    float red_rt_uv[2];
    float green_rt_uv[2];
    float blue_rt_uv[2];
    int valid;              /* all three within the cutoff */
    int channel_valid[3];
} optics_distortion_uv;

void optics_compute_distortion(const lens_eye_model *m, double u, double v,
                               optics_distortion_uv *out);

/* Inverse map: render-target UV -> panel UV for one channel, by Newton's
 * method on the analytic Jacobian, started from the undistorted guess. */
typedef enum lens_inverse_status {
    LENS_INVERSE_OK = 0,
    LENS_INVERSE_OUTSIDE_CUTOFF = 1, /* converged, but the answer is past the cutoff */
    LENS_INVERSE_NO_CONVERGENCE = 2, /* no panel point maps there (beyond the fold) */
    LENS_INVERSE_SINGULAR = 3        /* Jacobian not invertible on the way */
} lens_inverse_status;

#define LENS_INVERSE_TOL_UV 1e-10  /* |residual| in render-target UV at success */
#define LENS_INVERSE_MAX_ITER 32

/* Writes panel_uv only on LENS_INVERSE_OK (and on OUTSIDE_CUTOFF, for the
 * curious: that point is not trusted). The answer may lie outside 0..1:
 * the caller decides whether off-panel counts. *iter_out may be NULL. */
lens_inverse_status lens_inverse(const lens_eye_model *m, int channel, const double rt_uv[2],
                                 double panel_uv[2], int *iter_out);

const char *lens_inverse_status_string(lens_inverse_status s);

#endif
