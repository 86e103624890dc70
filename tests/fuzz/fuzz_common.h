/*
 * What the capture harnesses share: the replay transport opens captures by
 * path, so each input is written to one file in a per-process temp folder
 * (made once, removed at exit) and opened from there.
 */
#ifndef HMD_FUZZ_COMMON_H
#define HMD_FUZZ_COMMON_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char fuzz_dir[64];
static char fuzz_path[128];

static void fuzz_cleanup(void)
{
    unlink(fuzz_path);
    rmdir(fuzz_dir);
}

/* Writes the input to the temp file; returns its path, NULL on I/O trouble
 * (the harness then skips the input: that is the fuzzer's disk, not a bug). */
static const char *fuzz_write_input(const uint8_t *data, size_t size, const char *name)
{
    if (!fuzz_dir[0]) {
        strcpy(fuzz_dir, "/tmp/hmd-fuzz-XXXXXX");
        if (!mkdtemp(fuzz_dir)) {
            fuzz_dir[0] = '\0';
            return NULL;
        }
        snprintf(fuzz_path, sizeof fuzz_path, "%s/%s", fuzz_dir, name);
        atexit(fuzz_cleanup);
    }
    FILE *f = fopen(fuzz_path, "wb");
    if (!f)
        return NULL;
    size_t w = size ? fwrite(data, 1, size, f) : 0;
    if (fclose(f) != 0 || w != size)
        return NULL;
    return fuzz_path;
}

#endif
