/* The error type. */
#include "trex_common.h"

#include <stdarg.h>
#include <stdio.h>

int trex_err_set(struct trex_err *e, int code, const char *fmt, ...)
{
    if (e) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->msg, sizeof e->msg, fmt, ap);
        va_end(ap);
        /* one line, whatever a file's names hold: control characters
         * (a NetCDF variable or VTK array named with a newline) become '?' */
        for (char *c = e->msg; *c; c++)
            if ((unsigned char)*c < 0x20 || *c == 0x7f)
                *c = '?';
    }
    return code;
}

