/* The one place vive_* error messages are formatted. */
#include <stdarg.h>
#include <stdio.h>

#include "vive/vive_config.h"

hmd_result vive_fail(hmd_result r, char *err, size_t err_cap, const char *fmt, ...)
{
    if (err && err_cap) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, err_cap, fmt, ap);
        va_end(ap);
    }
    return r;
}
