/*
 * compositor_png: PNG output (libpng) and image differences, for the tool,
 * the tests and the bench.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "compositor.h"

FILE *compositor_create_file(const char *path, const char *mode, char *err, size_t err_cap)
{
    /* O_NOFOLLOW: a symlink planted at the name is refused, never written
     * through (the runtime writes these where an app's user points it). */
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
    FILE *f = fd >= 0 ? fdopen(fd, mode) : NULL;
    if (!f) {
        int e = errno;
        if (fd >= 0)
            close(fd);
        snprintf(err, err_cap, "%s: %s", path,
                 e == ELOOP ? "is a symbolic link (not followed)" : strerror(e));
        return NULL;
    }
    return f;
}

int compositor_write_png(const char *path, const uint8_t *rgba, uint32_t w, uint32_t h,
                         char *err, size_t err_cap)
{
    FILE *f = compositor_create_file(path, "wb", err, err_cap);
    if (!f)
        return -1;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    uint8_t *row = malloc((size_t)w * 3);
    if (!png || !info || !row) {
        png_destroy_write_struct(&png, &info);
        free(row);
        fclose(f);
        snprintf(err, err_cap, "%s: out of memory", path);
        return -1;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        free(row);
        fclose(f);
        snprintf(err, err_cap, "%s: libpng failed to write", path);
        return -1;
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, w, h, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_set_compression_level(png, 3);
    png_write_info(png, info);
    for (uint32_t y = 0; y < h; y++) {
        const uint8_t *s = rgba + (size_t)y * w * 4;
        for (uint32_t x = 0; x < w; x++) memcpy(row + 3 * x, s + 4 * x, 3);
        png_write_row(png, row);
    }
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    free(row);
    if (fclose(f) != 0) {
        snprintf(err, err_cap, "%s: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

void compositor_image_diff(const uint8_t *a, const uint8_t *b, uint32_t w, uint32_t h,
                           const uint8_t *mask, int gain, uint8_t *diff_rgba, int *max_out,
                           int *p99_out)
{
    uint64_t hist[256] = {0}, n = 0;
    int mx = 0;
    for (size_t i = 0; i < (size_t)w * h; i++) {
        int m = 0;
        for (int ch = 0; ch < 3; ch++) {
            int d = abs((int)a[4 * i + ch] - (int)b[4 * i + ch]);
            if (d > m) m = d;
            if (diff_rgba) {
                int v = d * gain;
                diff_rgba[4 * i + ch] = (uint8_t)(v > 255 ? 255 : v);
            }
        }
        if (diff_rgba) diff_rgba[4 * i + 3] = 255;
        if (mask && !mask[i]) continue;
        hist[m]++;
        n++;
        if (m > mx) mx = m;
    }
    int p99 = 0;
    uint64_t want = (n * 99 + 99) / 100, acc = 0;
    for (int v = 0; v < 256 && n; v++) {
        acc += hist[v];
        if (acc >= want) {
            p99 = v;
            break;
        }
    }
    if (max_out) *max_out = mx;
    if (p99_out) *p99_out = p99;
}

/* Histogram for the displacement p99: 1/1000 px bins up to 16 px. */
#define DISP_BINS 16000
#define DISP_BIN_PX 0.001

int compositor_image_displacement(const uint8_t *a, const uint8_t *ref, uint32_t w, uint32_t h,
                                  const uint8_t *mask, int min_grad, double *max_px,
                                  double *p99_px)
{
    *max_px = *p99_px = 0;
    uint32_t *hist = calloc(DISP_BINS + 1, sizeof *hist);
    if (!hist) return -1;
    uint64_t n = 0;
    double mx = 0;
    for (uint32_t y = 1; y + 1 < h; y++) {
        for (uint32_t x = 1; x + 1 < w; x++) {
            size_t i = (size_t)y * w + x;
            if (mask && !mask[i]) continue;
            for (int ch = 0; ch < 3; ch++) {
                double gx = 0.5 * ((int)ref[4 * (i + 1) + ch] - (int)ref[4 * (i - 1) + ch]);
                double gy = 0.5 * ((int)ref[4 * (i + w) + ch] - (int)ref[4 * (i - w) + ch]);
                double g = sqrt(gx * gx + gy * gy);
                if (g < min_grad) continue;
                double d = abs((int)a[4 * i + ch] - (int)ref[4 * i + ch]) / g;
                if (d > mx) mx = d;
                size_t b = (size_t)(d / DISP_BIN_PX);
                hist[b < DISP_BINS ? b : DISP_BINS]++;
                n++;
            }
        }
    }
    if (n) {
        uint64_t want = (n * 99 + 99) / 100, acc = 0;
        for (size_t b = 0; b <= DISP_BINS; b++) {
            acc += hist[b];
            if (acc >= want) {
                *p99_px = b < DISP_BINS ? (b + 1) * DISP_BIN_PX : mx;
                break;
            }
        }
    }
    *max_px = mx;
    free(hist);
    return n ? 0 : -1;
}
