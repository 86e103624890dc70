/*
 * optics_report: the per-eye optics lines `hmd-replay --optics` and
 * `hmd-bench optics` print, from optics_eye_summary (driver/optics/optics_eye.h).
 */
#ifndef HMD_TOOLS_OPTICS_REPORT_H
#define HMD_TOOLS_OPTICS_REPORT_H

#include <stdio.h>

#include "hmd/hmd.h"

/* Several lines, each starting with `prefix` (may be ""). */
void optics_report_print(FILE *f, const char *prefix, int eye, const hmd_eye_optics *s);

#endif
