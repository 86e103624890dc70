#include <errno.h>
#include <string.h>

#include "bench.h"

FILE *bench_open_csv(const bench_args *a, const char *name)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", a->out_dir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        fprintf(stderr, "hmd-bench: %s: %s\n", path, strerror(errno));
    else
        fprintf(stderr, "hmd-bench: writing %s\n", path);
    return f;
}
