/*
 * optics_fixtures: device descriptions for the optics tests and bench.
 *
 * - the synthetic Vive (synth_config_json: the real Vive's lens values);
 * - a hand-written Index-like config (DPOLY3_SCALED, numbers read off the
 *   public index-yank-up-down capture's CONFIG line), so the Index path runs
 *   without the captures;
 * - a real capture's config, read through hmd_device_open exactly as a user
 *   opens it (the description is taken from the opened device).
 * Thread rules: none. Each call fills a caller-allocated description.
 */
#ifndef HMD_TOOLS_OPTICS_FIXTURES_H
#define HMD_TOOLS_OPTICS_FIXTURES_H

#include <stddef.h>

#include "vive/vive_config.h"

/* The Index-like JSON, NUL-terminated, static. */
const char *optics_fixture_index_json(void);

hmd_result optics_fixture_vive_synth(vive_device_desc *out, char *err, size_t err_cap);
hmd_result optics_fixture_index_hand(vive_device_desc *out, char *err, size_t err_cap);

/* Opens CAPTURE (replay, fast) and copies its description. Returns
 * HMD_ERROR_IO when the file is absent, so callers can skip. */
hmd_result optics_fixture_from_capture(const char *path, vive_device_desc *out, char *err,
                                       size_t err_cap);

/* $HMD_CAPTURES (default ../shared/captures) / name, into buf. */
const char *optics_fixture_capture_path(char *buf, size_t cap, const char *name);

#endif
