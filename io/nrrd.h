/* NRRD header parsing (http://teem.sourceforge.net/nrrd/format.html).
 * Internal to the io module.
 *
 * Only what trex reads is accepted: 3-D scalar volumes, or 4-D with the
 * last axis being time, of 8/16/32-bit integers or float/double, raw or
 * gzip encoded, attached or in one detached data file.  Everything else
 * that is valid NRRD is refused with -ENOTSUP and a message that says so. */
#ifndef TREX_NRRD_H
#define TREX_NRRD_H

#include <stddef.h>
#include <stdint.h>

#include "trex_io.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TREX_NRRD_MAX_AXIS (UINT64_C(1) << 31) /* largest accepted size */

enum trex_nrrd_encoding { TREX_NRRD_RAW, TREX_NRRD_GZIP };

struct trex_nrrd {
    unsigned dim;              /* 3 or 4 (4th axis = time) */
    uint64_t sizes[4];         /* sizes[3] == 1 when dim == 3 */
    enum trex_dtype type;
    int big_endian;            /* from "endian:"; required when type size > 1 */
    enum trex_nrrd_encoding encoding;
    double spacing[3];         /* from "spacings:" or the norms of "space
                                  directions:"; default 1 */
    double origin[3];          /* from "space origin:"; default 0 */
    double direction[9];       /* unit "space directions" (column a: axis a,
                                  as trex_manifest's); default identity */
    char data_file[4096];      /* "data file:"/"datafile:" value, "" when the
                                  data is attached */
    uint64_t header_bytes;     /* bytes of the header incl. the terminating
                                  blank line (offset of attached data) */
    uint64_t line_skip, byte_skip; /* "line skip:", "byte skip:" (byte skip
                                      -1 is unsupported -> error) */
};

/* Parse the header at buf[0..len).  `name` (the file path) goes into error
 * messages.  buf need not be NUL-terminated and is never read past len.
 * The header ends at the first empty line; if len bytes contain no empty
 * line, the header ends at len only when `at_eof` is true (a detached .nhdr
 * without trailing blank line), otherwise it is an error ("header too long
 * or not terminated").
 * Returns 0, or -EINVAL (malformed), -ENOTSUP (valid NRRD but unsupported
 * by us), -EOVERFLOW (sizes whose product overflows 64 bits, or a size over
 * TREX_NRRD_MAX_AXIS) with a one-line message in *e of the form
 * "<name>: <problem>", e.g. "vol.nrrd: line 4: unknown type 'complex'".
 * *out is written only on success.  No allocation, no globals: safe to
 * call from several threads. */
int trex_nrrd_parse(const char *buf, size_t len, int at_eof, const char *name,
                    struct trex_nrrd *out, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
