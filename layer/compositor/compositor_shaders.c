/*
 * compositor_shaders: the SPIR-V of the shaders/ sources, compiled by
 * glslangValidator --vn into $(BUILD)/shaders/NAME.h at build time and
 * embedded here, so an installed hmd-composite needs no shader files.
 */
#include <stddef.h>
#include <stdint.h>

#include "compositor_internal.h"

#include "fullscreen.vert.h"
#include "hidden.vert.h"
#include "pattern.frag.h"
#include "warp_mesh.frag.h"
#include "warp_mesh.vert.h"
#include "warp_ref.frag.h"
#include "cutoff_fan.vert.h"

#define SPV(name) {name, sizeof name}
const compositor_spirv compositor_spv_fullscreen_vert = SPV(spv_fullscreen_vert);
const compositor_spirv compositor_spv_warp_mesh_vert = SPV(spv_warp_mesh_vert);
const compositor_spirv compositor_spv_warp_mesh_frag = SPV(spv_warp_mesh_frag);
const compositor_spirv compositor_spv_warp_ref_frag = SPV(spv_warp_ref_frag);
const compositor_spirv compositor_spv_cutoff_fan_vert = SPV(spv_cutoff_fan_vert);
const compositor_spirv compositor_spv_pattern_frag = SPV(spv_pattern_frag);
const compositor_spirv compositor_spv_hidden_vert = SPV(spv_hidden_vert);

/* tests/compositor/lsan.supp and tsan.supp as C strings (generated:
 * lsan_supp.inc, tsan_supp.inc). */
const char compositor_lsan_supp[] =
#include "lsan_supp.inc"
    ;
const char compositor_tsan_supp[] =
#include "tsan_supp.inc"
    ;
