/* libFuzzer target for the NRRD header parser:
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -I io \
 *         io/nrrd.c io/util.c tests/fuzz_nrrd.c
 * Besides "no crash", it checks what the parser promises: a one-line
 * message naming the file on error, and sane fields on success. */
#include "nrrd.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check(int rc, const struct trex_nrrd *r, const struct trex_err *e, size_t size)
{
    static const char name[] = "fuzz.nrrd";
    if (rc != 0) {
        if (rc != -EINVAL && rc != -ENOTSUP && rc != -EOVERFLOW)
            abort();
        if (strncmp(e->msg, name, sizeof name - 1) || e->msg[sizeof name - 1] != ':' ||
            strchr(e->msg, '\n'))
            abort();
        return;
    }
    if (r->dim != 3 && r->dim != 4)
        abort();
    if (r->dim == 3 && r->sizes[3] != 1)
        abort();
    for (unsigned i = 0; i < r->dim; i++)
        if (r->sizes[i] == 0 || r->sizes[i] > TREX_NRRD_MAX_AXIS)
            abort();
    if ((unsigned)r->type >= TREX_DT_COUNT)
        abort();
    if (r->encoding != TREX_NRRD_RAW && r->encoding != TREX_NRRD_GZIP)
        abort();
    for (int i = 0; i < 3; i++)
        if (!isfinite(r->spacing[i]) || r->spacing[i] <= 0 || !isfinite(r->origin[i]))
            abort();
    if (r->header_bytes > size || memchr(r->data_file, '\0', sizeof r->data_file) == NULL)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct trex_nrrd r;
    struct trex_err e;
    /* an exact-size copy, so ASan sees any read past the end */
    char *buf = malloc(size ? size : 1);
    if (!buf)
        return 0;
    if (size)
        memcpy(buf, data, size);
    for (int at_eof = 0; at_eof <= 1; at_eof++) {
        memset(&e, 0, sizeof e);
        int rc = trex_nrrd_parse(buf, size, at_eof, "fuzz.nrrd", &r, &e);
        check(rc, &r, &e, size);
    }
    free(buf);
    return 0;
}
