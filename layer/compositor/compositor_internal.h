/*
 * compositor_internal: what the compositor's C files share (not for callers).
 */
#ifndef HMD_COMPOSITOR_INTERNAL_H
#define HMD_COMPOSITOR_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

/* SPIR-V compiled from shaders/ at build time and embedded (compositor_shaders.c). */
typedef struct compositor_spirv {
    const uint32_t *code;
    size_t size; /* bytes */
} compositor_spirv;

extern const compositor_spirv compositor_spv_fullscreen_vert;
extern const compositor_spirv compositor_spv_warp_mesh_vert;
extern const compositor_spirv compositor_spv_warp_mesh_frag;
extern const compositor_spirv compositor_spv_warp_ref_frag;
extern const compositor_spirv compositor_spv_cutoff_fan_vert;
extern const compositor_spirv compositor_spv_pattern_frag;
extern const compositor_spirv compositor_spv_hidden_vert;

/* The bench's cost split of the per-pixel pass (bench_compositor.c): the
 * same pass, pipeline state and lens map, but only the first `channels` of
 * R, G, B read the eye image (0 or 1; 3 is compositor_submit(REFERENCE)).
 * The panel it draws is not an image of anything. Returns as
 * compositor_submit. */
struct compositor;
struct compositor_timing;
int compositor_submit_ref_fetching(struct compositor *c, int channels, uint32_t frame_index,
                                   struct compositor_timing *timing);

/* LeakSanitizer and ThreadSanitizer suppressions (tests/compositor/lsan.supp,
 * tsan.supp, embedded by the build; compositor_vk.c hands them to the
 * sanitizers). */
extern const char compositor_lsan_supp[];
extern const char compositor_tsan_supp[];

#endif
