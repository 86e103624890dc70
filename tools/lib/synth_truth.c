/* synth_truth: a truth CSV's orientations (contract in synth_truth.h). */
#include "synth_truth.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

synth_truth_q *synth_truth_read_q(const char *path, size_t *n_out)
{
    *n_out = 0;
    FILE *f = fopen(path, "r");
    if (!f)
        return NULL;
    size_t cap = 1 << 14, n = 0;
    synth_truth_q *t = malloc(cap * sizeof *t);
    char line[2048];
    while (t && fgets(line, sizeof line, f)) {
        if (strncmp(line, "imu,", 4) != 0)
            continue;
        unsigned seq;
        uint64_t ticks;
        int64_t dev_ns, arrival;
        double w, x, y, z;
        if (sscanf(line + 4, "%u,%" SCNu64 ",%" SCNd64 ",%" SCNd64 ",%lf,%lf,%lf,%lf", &seq, &ticks,
                   &dev_ns, &arrival, &w, &x, &y, &z) != 8)
            continue;
        if (n == cap) {
            synth_truth_q *b = realloc(t, 2 * cap * sizeof *t);
            if (!b) {
                free(t);
                t = NULL;
                break;
            }
            t = b;
            cap *= 2;
        }
        t[n].ticks = ticks;
        t[n].q = quat_normalize((quat){w, x, y, z});
        n++;
    }
    fclose(f);
    *n_out = t ? n : 0;
    return t;
}

/* Keeps the samples whose ticks have a truth row (rows are in tick order)
 * and fills sc->truth. */
