/* VTK XML image data (.vti) and ParaView collections (.pvd) through expat.
 *
 * A .vti is one step: the XML says the extent, origin, spacing, direction
 * and the point-data arrays; the chosen array's voxels are inline (ascii,
 * or base64 "binary") or appended (raw or base64), zlib-compressed in
 * blocks or not, each preceded by a UInt32 or UInt64 header.  Expat parses
 * the XML up to <AppendedData> (raw appended data is not XML) and records
 * where the array's bytes are; its contents are never held whole.  Raw
 * uncompressed appended data is one array in the file, read by source.c as
 * raw input (in parallel); every other encoding is decoded here in order,
 * a plane range at a time, by a small stream (base64 text, zlib blocks,
 * ascii numbers).
 * A .pvd lists .vti files (DataSet elements, with their timestep) that
 * become the steps in the order of their times. */
#include "formats.h"
#include "io_priv.h"

#include <errno.h>
#include <expat.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <zlib.h>

/* ---- the XML ------------------------------------------------------------ */

struct array {
    char name[64], type[16], format[16];
    unsigned ncomp;
    uint64_t offset;           /* appended: within the appended data */
    uint64_t start, end;       /* inline: the element's content */
    int have_offset;
};

struct vxml {
    XML_Parser p;
    const char *path;
    struct trex_err *e;
    int err;
    int depth_ok;              /* saw VTKFile of type ImageData */
    char byte_order[16], header_type[16], compressor[64];
    int64_t whole[6], piece[6];
    int have_whole, npieces;
    double origin[3], spacing[3], dir[9];
    int in_point, in_cell, ncell;
    char scalars[64];
    struct array arr[16];
    int narr, cur;             /* cur: the array whose content is open */
    int appended;              /* saw <AppendedData> */
    char app_encoding[16];
    uint64_t app_tag;          /* byte offset of <AppendedData ...> */
};

static const char *attr(const XML_Char **a, const char *name)
{
    for (; a && a[0]; a += 2)
        if (!strcmp(a[0], name))
            return a[1];
    return NULL;
}

static int parse_nums(const char *s, double *v, int n)
{
    for (int i = 0; i < n; i++) {
        char *end;
        v[i] = strtod(s, &end);
        if (end == s || !isfinite(v[i]))
            return -1;
        s = end;
    }
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r')
        s++;
    return *s ? -1 : 0;
}

/* Six integers (an extent) within +-2^40 */
static int parse_extent(const char *s, int64_t out[6])
{
    double w[6];
    if (!s || parse_nums(s, w, 6) < 0)
        return -1;
    for (int i = 0; i < 6; i++) {
        if (!(fabs(w[i]) <= 1099511627776.0) || w[i] != floor(w[i]))
            return -1;
        out[i] = (int64_t)w[i];
    }
    return 0;
}

static void fail(struct vxml *x, int code, const char *fmt, const char *arg)
{
    if (x->err)
        return;
    char m[512];
    snprintf(m, sizeof m, fmt, arg ? arg : "");
    x->err = trex_err_set(x->e, code, "%s: %s", x->path, m);
    XML_StopParser(x->p, XML_FALSE);
}

#define FAILRET(...)                                                             \
    do {                                                                         \
        fail(__VA_ARGS__);                                                       \
        return;                                                                  \
    } while (0)

static void copy(char *dst, size_t cap, const char *s)
{
    snprintf(dst, cap, "%s", s ? s : "");
}

static void on_start(void *ud, const XML_Char *el, const XML_Char **a)
{
    struct vxml *x = ud;
    if (x->err)
        return;
    if (!strcmp(el, "VTKFile")) {
        const char *t = attr(a, "type");
        if (!t || strcmp(t, "ImageData"))
            FAILRET(x, -ENOTSUP, "a VTK file of type '%s', not ImageData", t ? t : "?");
        x->depth_ok = 1;
        copy(x->byte_order, sizeof x->byte_order, attr(a, "byte_order"));
        copy(x->header_type, sizeof x->header_type, attr(a, "header_type"));
        copy(x->compressor, sizeof x->compressor, attr(a, "compressor"));
    } else if (!x->depth_ok) {
        FAILRET(x, -EINVAL, "not a VTK XML file (first element <%s>)", el);
    } else if (!strcmp(el, "ImageData")) {
        const char *s = attr(a, "WholeExtent"), *o = attr(a, "Origin"), *sp = attr(a, "Spacing"),
                   *d = attr(a, "Direction");
        if (parse_extent(s, x->whole) < 0)
            FAILRET(x, -EINVAL, "ImageData has no valid WholeExtent%s", NULL);
        x->have_whole = 1;
        if (o && parse_nums(o, x->origin, 3) < 0)
            FAILRET(x, -EINVAL, "ImageData Origin '%s' is not three numbers", o);
        if (sp && parse_nums(sp, x->spacing, 3) < 0)
            FAILRET(x, -EINVAL, "ImageData Spacing '%s' is not three numbers", sp);
        if (d && parse_nums(d, x->dir, 9) < 0)
            FAILRET(x, -EINVAL, "ImageData Direction '%s' is not nine numbers", d);
    } else if (!strcmp(el, "Piece")) {
        const char *s = attr(a, "Extent");
        if (++x->npieces > 1)
            FAILRET(x, -ENOTSUP, "more than one Piece (only single-piece image data)%s",
                        NULL);
        if (parse_extent(s, x->piece) < 0)
            FAILRET(x, -EINVAL, "Piece has no valid Extent%s", NULL);
    } else if (!strcmp(el, "PointData")) {
        x->in_point = 1;
        copy(x->scalars, sizeof x->scalars, attr(a, "Scalars"));
    } else if (!strcmp(el, "CellData")) {
        x->in_cell = 1;
    } else if (!strcmp(el, "DataArray") && x->in_cell) {
        x->ncell++;
    } else if (!strcmp(el, "DataArray") && x->in_point) {
        if (x->narr == (int)(sizeof x->arr / sizeof x->arr[0]))
            FAILRET(x, -ENOTSUP, "more than 16 point-data arrays%s", NULL);
        struct array *r = &x->arr[x->narr++];
        copy(r->name, sizeof r->name, attr(a, "Name"));
        copy(r->type, sizeof r->type, attr(a, "type"));
        copy(r->format, sizeof r->format, attr(a, "format"));
        const char *nc = attr(a, "NumberOfComponents"), *off = attr(a, "offset");
        r->ncomp = nc ? (unsigned)strtoul(nc, NULL, 10) : 1;
        if (off) {
            char *end;
            errno = 0;
            r->offset = strtoull(off, &end, 10);
            r->have_offset = !errno && end != off;
        }
        r->start = (uint64_t)XML_GetCurrentByteIndex(x->p) + (uint64_t)XML_GetCurrentByteCount(x->p);
        x->cur = x->narr - 1;
    } else if (!strcmp(el, "AppendedData")) {
        x->appended = 1;
        copy(x->app_encoding, sizeof x->app_encoding, attr(a, "encoding"));
        x->app_tag = (uint64_t)XML_GetCurrentByteIndex(x->p);
        XML_StopParser(x->p, XML_FALSE); /* raw bytes follow: not XML */
    }
}

static void on_end(void *ud, const XML_Char *el)
{
    struct vxml *x = ud;
    if (!strcmp(el, "PointData"))
        x->in_point = 0;
    else if (!strcmp(el, "CellData"))
        x->in_cell = 0;
    else if (!strcmp(el, "DataArray") && x->cur >= 0) {
        x->arr[x->cur].end = (uint64_t)XML_GetCurrentByteIndex(x->p);
        x->cur = -1;
    }
}

/* Parses path's XML with handlers; stops early when a handler asks. */
static int run_expat(const char *path, void *ud, XML_StartElementHandler s,
                     XML_EndElementHandler en, XML_Parser *pp, int *err, struct trex_err *e)
{
    uint64_t size;
    int fd = trex_open_input(path, 0, &size, e);
    if (fd < 0)
        return fd;
    XML_Parser p = XML_ParserCreate(NULL);
    if (!p) {
        close(fd);
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    }
    *pp = p;
    XML_SetUserData(p, ud);
    XML_SetElementHandler(p, s, en);
    char buf[65536];
    int r = 0;
    for (;;) {
        ssize_t n = read(fd, buf, sizeof buf);
        if (n < 0) {
            r = trex_err_set(e, -errno, "%s: read failed: %s", path, strerror(errno));
            break;
        }
        enum XML_Status st = XML_Parse(p, buf, (int)n, n == 0);
        if (*err) {
            r = *err;
            break;
        }
        if (st == XML_STATUS_ERROR) {
            if (XML_GetErrorCode(p) == XML_ERROR_ABORTED)
                break;
            r = trex_err_set(e, -EINVAL, "%s: line %lu: XML error: %s", path,
                             (unsigned long)XML_GetCurrentLineNumber(p),
                             XML_ErrorString(XML_GetErrorCode(p)));
            break;
        }
        XML_ParsingStatus ps;
        XML_GetParsingStatus(p, &ps);
        if (ps.parsing == XML_FINISHED && n != 0)
            break; /* stopped by a handler */
        if (n == 0)
            break;
    }
    close(fd);
    return r;
}

/* ---- the byte stream of one array --------------------------------------- */

enum venc { V_RAW, V_B64, V_ASCII };

struct vin {
    int fd;
    const char *path;          /* owned by the source's input */
    enum venc enc;
    int zlib, swap;
    unsigned hsize;            /* 4 or 8 */
    enum trex_dtype type;
    uint64_t start, end;       /* the encoded bytes in the file */
    /* the encoded stream */
    uint64_t pos;
    unsigned char in[65536];
    size_t in_n, in_i;
    unsigned char b64[3];
    unsigned b64_n, b64_i;
    int b64_pad;               /* a '=' ended the current base64 stream */
    /* compressed blocks */
    uint64_t nblocks, bsize, last, *csize, block;
    unsigned char *blk, *cblk;
    size_t blk_n, blk_i;
    /* the decoded data */
    uint64_t dpos;             /* bytes of voxel data delivered */
    uint64_t total;            /* bytes of voxel data */
    uint64_t plane;            /* bytes of one plane */
};

static int vin_fill(struct vin *v)
{
    if (v->in_i < v->in_n)
        return 1;
    if (v->pos >= v->end)
        return 0;
    uint64_t want = v->end - v->pos < sizeof v->in ? v->end - v->pos : sizeof v->in;
    ssize_t n = pread(v->fd, v->in, (size_t)want, (off_t)v->pos);
    if (n <= 0)
        return -1;
    v->pos += (uint64_t)n;
    v->in_n = (size_t)n;
    v->in_i = 0;
    return 1;
}

static int b64_val(int c)
{
    if (c >= 'A' && c <= 'Z')
        return c - 'A';
    if (c >= 'a' && c <= 'z')
        return c - 'a' + 26;
    if (c >= '0' && c <= '9')
        return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
}

/* The next n encoded-then-decoded bytes of the stream (base64 or raw).
 * 0, or -1 when the data ends early or is not base64. */
static int vin_bytes(struct vin *v, unsigned char *out, size_t n)
{
    size_t k = 0;
    while (k < n) {
        if (v->enc == V_RAW) {
            int f = vin_fill(v);
            if (f <= 0)
                return -1;
            size_t m = v->in_n - v->in_i < n - k ? v->in_n - v->in_i : n - k;
            memcpy(out + k, v->in + v->in_i, m);
            v->in_i += m;
            k += m;
            continue;
        }
        if (v->b64_i < v->b64_n) {
            out[k++] = v->b64[v->b64_i++];
            continue;
        }
        /* the next quantum of four characters (white space skipped) */
        int q[4], got = 0, pad = 0;
        while (got < 4) {
            int f = vin_fill(v);
            if (f <= 0)
                return -1;
            int c = v->in[v->in_i++];
            if (c == ' ' || c == '\n' || c == '\r' || c == '\t')
                continue;
            if (c == '=') {
                q[got++] = 0;
                pad++;
                continue;
            }
            int b = b64_val(c);
            if (b < 0 || pad)
                return -1;
            q[got++] = b;
        }
        uint32_t w = (uint32_t)q[0] << 18 | (uint32_t)q[1] << 12 | (uint32_t)q[2] << 6 | (uint32_t)q[3];
        v->b64[0] = (unsigned char)(w >> 16);
        v->b64[1] = (unsigned char)(w >> 8);
        v->b64[2] = (unsigned char)w;
        v->b64_n = 3 - (unsigned)(pad > 2 ? 2 : pad);
        v->b64_i = 0;
    }
    return 0;
}

/* A new base64 stream starts (VTK encodes a compressed array's header and
 * its blocks separately): drop what is left of the last quantum. */
static void vin_restart_b64(struct vin *v) { v->b64_i = v->b64_n = 0; }

static uint64_t get_word(const unsigned char *b, unsigned size, int swap)
{
    uint64_t w = 0;
    for (unsigned i = 0; i < size; i++)
        w |= (uint64_t)b[swap ? size - 1 - i : i] << (8 * i);
    return w;
}

/* (Re)starts the stream at the array's first byte and reads its header. */
static int vin_begin(struct vin *v, struct trex_err *e)
{
    v->pos = v->start;
    v->in_n = v->in_i = 0;
    v->b64_n = v->b64_i = 0;
    v->dpos = 0;
    v->blk_n = v->blk_i = 0;
    v->block = 0;
    if (v->enc == V_ASCII)
        return 0;
    unsigned char h[24];
    if (!v->zlib) {
        if (vin_bytes(v, h, v->hsize) < 0)
            return trex_err_set(e, -EINVAL, "%s: the data array ends before its header",
                                v->path);
        uint64_t n = get_word(h, v->hsize, v->swap);
        if (n != v->total)
            return trex_err_set(e, -EINVAL,
                                "%s: the data array holds %llu bytes, the extent and type say "
                                "%llu",
                                v->path, (unsigned long long)n, (unsigned long long)v->total);
        return 0;
    }
    if (vin_bytes(v, h, 3 * v->hsize) < 0)
        return trex_err_set(e, -EINVAL, "%s: the compressed array ends before its header",
                            v->path);
    v->nblocks = get_word(h, v->hsize, v->swap);
    v->bsize = get_word(h + v->hsize, v->hsize, v->swap);
    v->last = get_word(h + 2 * v->hsize, v->hsize, v->swap);
    uint64_t want = v->nblocks ? (v->nblocks - 1) * v->bsize + (v->last ? v->last : v->bsize) : 0;
    if (v->bsize == 0 || v->bsize > (1u << 30) || v->nblocks > v->total / 1 + 1 ||
        want != v->total)
        return trex_err_set(e, -EINVAL,
                            "%s: the compressed array's header (%llu blocks of %llu bytes, last "
                            "%llu) does not make the %llu bytes the extent and type say",
                            v->path, (unsigned long long)v->nblocks,
                            (unsigned long long)v->bsize, (unsigned long long)v->last,
                            (unsigned long long)v->total);
    free(v->csize);
    v->csize = malloc((v->nblocks ? v->nblocks : 1) * sizeof *v->csize);
    free(v->blk);
    free(v->cblk);
    v->blk = malloc(v->bsize);
    v->cblk = NULL;
    if (!v->csize || !v->blk)
        return trex_err_set(e, -ENOMEM, "%s: out of memory", v->path);
    for (uint64_t b = 0; b < v->nblocks; b++) {
        if (vin_bytes(v, h, v->hsize) < 0)
            return trex_err_set(e, -EINVAL, "%s: the compressed array ends in its header",
                                v->path);
        v->csize[b] = get_word(h, v->hsize, v->swap);
        if (v->csize[b] > 2 * v->bsize + 1024)
            return trex_err_set(e, -EINVAL, "%s: compressed block %llu claims %llu bytes",
                                v->path, (unsigned long long)b,
                                (unsigned long long)v->csize[b]);
    }
    if (v->enc == V_B64)
        vin_restart_b64(v);
    return 0;
}

/* The next n bytes of voxel data (zlib blocks inflated). */
static int vin_data(struct vin *v, unsigned char *out, size_t n, struct trex_err *e)
{
    if (!v->zlib) {
        if (vin_bytes(v, out, n) < 0)
            return trex_err_set(e, -EINVAL, "%s: the data array ends early or is not %s",
                                v->path, v->enc == V_B64 ? "valid base64" : "whole (truncated?)");
        return 0;
    }
    size_t k = 0;
    while (k < n) {
        if (v->blk_i == v->blk_n) {
            if (v->block == v->nblocks)
                return trex_err_set(e, -EINVAL, "%s: more data asked than the blocks hold",
                                    v->path);
            uint64_t cs = v->csize[v->block];
            uLongf dn = v->block + 1 == v->nblocks && v->last ? v->last : v->bsize;
            unsigned char *c = malloc(cs ? cs : 1);
            if (!c)
                return trex_err_set(e, -ENOMEM, "%s: out of memory", v->path);
            int rr = vin_bytes(v, c, cs);
            uLongf got = dn;
            int zr = rr < 0 ? Z_DATA_ERROR : uncompress(v->blk, &got, c, cs);
            free(c);
            if (rr < 0)
                return trex_err_set(e, -EINVAL, "%s: compressed block %llu ends early%s",
                                    v->path, (unsigned long long)v->block,
                                    v->enc == V_B64 ? " or is not valid base64" : "");
            if (zr != Z_OK || got != dn)
                return trex_err_set(e, -EINVAL, "%s: compressed block %llu is corrupted (%s)",
                                    v->path, (unsigned long long)v->block,
                                    zr != Z_OK ? zError(zr) : "wrong size");
            v->blk_n = dn;
            v->blk_i = 0;
            v->block++;
        }
        size_t m = v->blk_n - v->blk_i < n - k ? v->blk_n - v->blk_i : n - k;
        memcpy(out + k, v->blk + v->blk_i, m);
        v->blk_i += m;
        k += m;
    }
    return 0;
}

/* The next n values of ascii data into out (type v->type). */
static int vin_ascii(struct vin *v, unsigned char *out, size_t n, struct trex_err *e)
{
    size_t tsz = trex_dtype_size(v->type);
    for (size_t i = 0; i < n; i++) {
        char num[64];
        size_t len = 0;
        for (;;) {
            int f = vin_fill(v);
            if (f < 0)
                return trex_err_set(e, -EIO, "%s: read failed", v->path);
            int c = f ? v->in[v->in_i] : ' ';
            int ws = c == ' ' || c == '\n' || c == '\r' || c == '\t';
            if (ws && len)
                break;
            if (!f)
                return trex_err_set(e, -EINVAL,
                                    "%s: the ascii data array ends after %llu of %llu values",
                                    v->path,
                                    (unsigned long long)(v->dpos / tsz + i),
                                    (unsigned long long)(v->total / tsz));
            v->in_i++;
            if (ws)
                continue;
            if (len + 1 >= sizeof num)
                return trex_err_set(e, -EINVAL, "%s: a number in the ascii data is too long",
                                    v->path);
            num[len++] = (char)c;
        }
        num[len] = 0;
        char *end;
        double d = strtod(num, &end);
        if (*end)
            return trex_err_set(e, -EINVAL, "%s: '%s' in the ascii data is not a number",
                                v->path, num);
        unsigned char *o = out + i * tsz;
        static const double lo[] = {[TREX_DT_U8] = 0, [TREX_DT_I8] = -128, [TREX_DT_U16] = 0,
                                    [TREX_DT_I16] = -32768, [TREX_DT_U32] = 0,
                                    [TREX_DT_I32] = -2147483648.0},
                            hi[] = {[TREX_DT_U8] = 255, [TREX_DT_I8] = 127,
                                    [TREX_DT_U16] = 65535, [TREX_DT_I16] = 32767,
                                    [TREX_DT_U32] = 4294967295.0, [TREX_DT_I32] = 2147483647.0};
        if (v->type != TREX_DT_F32 && v->type != TREX_DT_F64 &&
            !(d >= lo[v->type] && d <= hi[v->type] && d == floor(d)))
            return trex_err_set(e, -EINVAL, "%s: '%s' in the ascii data is not a %s value",
                                v->path, num, trex_dtype_name(v->type));
        switch (v->type) {
        case TREX_DT_U8: *o = (uint8_t)d; break;
        case TREX_DT_I8: { int8_t x = (int8_t)d; memcpy(o, &x, 1); break; }
        case TREX_DT_U16: { uint16_t x = (uint16_t)d; memcpy(o, &x, 2); break; }
        case TREX_DT_I16: { int16_t x = (int16_t)d; memcpy(o, &x, 2); break; }
        case TREX_DT_U32: { uint32_t x = (uint32_t)d; memcpy(o, &x, 4); break; }
        case TREX_DT_I32: { int32_t x = (int32_t)d; memcpy(o, &x, 4); break; }
        case TREX_DT_F32: { float x = (float)d; memcpy(o, &x, 4); break; }
        default: memcpy(o, &d, 8); break;
        }
    }
    return 0;
}

static int vin_read(void *ctx, uint32_t step, uint32_t z, uint32_t nz, void *buf,
                    struct trex_err *e, const char *path)
{
    struct vin *v = ctx;
    (void)step;
    (void)path;
    size_t tsz = trex_dtype_size(v->type);
    uint64_t from = (uint64_t)z * v->plane, n = (uint64_t)nz * v->plane;
    int r = 0;
    if (from < v->dpos || v->dpos == 0)
        if ((r = vin_begin(v, e)) < 0)
            return r;
    /* skip to the first plane asked for */
    while (v->dpos < from && r == 0) {
        uint64_t k = from - v->dpos;
        size_t m = k < v->plane ? (size_t)k : (size_t)v->plane;
        m -= m % tsz;
        r = v->enc == V_ASCII ? vin_ascii(v, buf, m / tsz, e) : vin_data(v, buf, m, e);
        v->dpos += m;
    }
    if (r == 0)
        r = v->enc == V_ASCII ? vin_ascii(v, buf, (size_t)(n / tsz), e)
                              : vin_data(v, buf, (size_t)n, e);
    if (r == 0)
        v->dpos += n;
    else
        v->dpos = 0; /* start again next time */
    return r;
}

static void vin_close(void *ctx)
{
    struct vin *v = ctx;
    if (!v)
        return;
    if (v->fd >= 0)
        close(v->fd);
    free(v->csize);
    free(v->blk);
    free(v->cblk);
    free(v);
}

static int vtk_type(const char *t, enum trex_dtype *out)
{
    static const struct {
        const char *name;
        enum trex_dtype t;
    } m[] = {{"Int8", TREX_DT_I8},     {"UInt8", TREX_DT_U8},     {"Int16", TREX_DT_I16},
             {"UInt16", TREX_DT_U16},  {"Int32", TREX_DT_I32},    {"UInt32", TREX_DT_U32},
             {"Float32", TREX_DT_F32}, {"Float64", TREX_DT_F64}, {"Char", TREX_DT_I8},
             {"UnsignedChar", TREX_DT_U8}};
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++)
        if (!strcmp(t, m[i].name)) {
            *out = m[i].t;
            return 0;
        }
    return -1;
}

/* Where the appended data starts: the byte after the '_' that follows the
 * <AppendedData ...> tag. */
static int appended_base(const char *path, uint64_t tag, uint64_t *base, struct trex_err *e)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return trex_err_set(e, -errno, "%s: cannot open: %s", path, strerror(errno));
    char b[4096];
    ssize_t n = pread(fd, b, sizeof b, (off_t)tag);
    close(fd);
    int in_tag = 1;
    for (ssize_t i = 0; i < n; i++) {
        if (in_tag) {
            in_tag = b[i] != '>';
            continue;
        }
        if (b[i] == '_') {
            *base = tag + (uint64_t)i + 1;
            return 0;
        }
        if (b[i] != ' ' && b[i] != '\n' && b[i] != '\r' && b[i] != '\t')
            break;
    }
    return trex_err_set(e, -EINVAL, "%s: <AppendedData> is not followed by '_'", path);
}

int trex_vti_header(const char *path, const char *var, struct trex_hdr_info *h,
                    struct trex_err *e)
{
    memset(h, 0, sizeof *h);
    h->missing.lo = -INFINITY;
    h->missing.hi = INFINITY;
    h->scale = 1;
    struct vxml *x = calloc(1, sizeof *x);
    if (!x)
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    x->path = path;
    x->e = e;
    x->cur = -1;
    for (int a = 0; a < 3; a++)
        x->spacing[a] = 1;
    trex_direction_identity(x->dir);
    struct vin *v = NULL;
    int r = run_expat(path, x, on_start, on_end, &x->p, &x->err, e);
    if (x->p)
        XML_ParserFree(x->p);
    x->p = NULL;
    if (r < 0)
        goto out;
    if (!x->depth_ok || !x->have_whole) {
        r = trex_err_set(e, -EINVAL, "%s: no <VTKFile type=\"ImageData\"> with a WholeExtent",
                         path);
        goto out;
    }
    if (x->npieces != 1 || memcmp(x->piece, x->whole, sizeof x->whole)) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: the data must be one Piece with the WholeExtent (found %d)", path,
                         x->npieces);
        goto out;
    }
    /* the array: --var, else Scalars, else the only scalar one */
    struct array *arr = NULL;
    int nscalar = 0;
    char names[256] = "";
    for (int i = 0; i < x->narr; i++) {
        size_t k = strlen(names);
        snprintf(names + k, sizeof names - k, "%s%s", i ? ", " : "", x->arr[i].name);
        if (var ? !strcmp(x->arr[i].name, var)
                : x->scalars[0] ? !strcmp(x->arr[i].name, x->scalars) : x->arr[i].ncomp == 1) {
            arr = &x->arr[i];
            nscalar++;
        }
    }
    if (!arr || (!var && !x->scalars[0] && nscalar > 1)) {
        if (var)
            r = trex_err_set(e, -EINVAL, "%s: no point-data array '%s'%s%s", path, var,
                             x->narr ? "; arrays in the file: " : "", names);
        else if (nscalar > 1)
            r = trex_err_set(e, -EINVAL, "%s: %d arrays could be the volume (%s): pick one with "
                             "--var", path, nscalar, names);
        else
            r = trex_err_set(e, -EINVAL, "%s: no scalar point-data array%s", path,
                             x->ncell ? " (cell data is not supported)" : "");
        goto out;
    }
    if (arr->ncomp != 1) {
        r = trex_err_set(e, -ENOTSUP, "%s: array '%s' has %u components (only scalars)", path,
                         arr->name, arr->ncomp);
        goto out;
    }
    if (vtk_type(arr->type, &h->type) < 0) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: array '%s' has type %s (only 8-, 16-, 32-bit integers and "
                         "Float32/Float64)",
                         path, arr->name, arr->type);
        goto out;
    }
    uint64_t vox = 1;
    for (int a = 0; a < 3; a++) {
        int64_t n = x->whole[2 * a + 1] - x->whole[2 * a] + 1;
        if (n < 1 || n > TREX_MAX_DIM) {
            r = trex_err_set(e, -EINVAL, "%s: WholeExtent gives %lld voxels on axis %d (1..%u)",
                             path, (long long)n, a, TREX_MAX_DIM);
            goto out;
        }
        h->dims[a] = (uint32_t)n;
        vox *= (uint64_t)n;
    }
    h->nsteps = 1;
    struct trex_err why;
    for (int a = 0; a < 3; a++)
        if (!(x->spacing[a] > 0)) {
            r = trex_err_set(e, -EINVAL, "%s: Spacing %g on axis %d is not positive", path,
                             x->spacing[a], a);
            goto out;
        }
    if (trex_direction_check(x->dir, &why) < 0) {
        r = trex_err_set(e, -EINVAL, "%s: Direction: %s", path, why.msg);
        goto out;
    }
    memcpy(h->spacing, x->spacing, sizeof h->spacing);
    memcpy(h->direction, x->dir, sizeof h->direction);
    /* the extent's first index is not voxel 0: move the origin there */
    double ijk[3] = {(double)x->whole[0], (double)x->whole[2], (double)x->whole[4]};
    trex_index_to_world(x->spacing, x->origin, x->dir, ijk, h->origin);
    int big = !strcmp(x->byte_order, "BigEndian");
    unsigned hsize = !strcmp(x->header_type, "UInt64") ? 8 : 4;
    int zl = x->compressor[0] != 0;
    if (zl && strcmp(x->compressor, "vtkZLibDataCompressor")) {
        r = trex_err_set(e, -ENOTSUP, "%s: compressor %s (only vtkZLibDataCompressor)", path,
                         x->compressor);
        goto out;
    }
    if (!(v = calloc(1, sizeof *v))) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", path);
        goto out;
    }
    v->fd = -1;
    v->path = path;
    v->type = h->type;
    v->hsize = hsize;
    v->swap = big; /* headers; the voxels are swapped by the source */
    v->zlib = zl;
    v->total = vox * trex_dtype_size(h->type);
    v->plane = (uint64_t)h->dims[0] * h->dims[1] * trex_dtype_size(h->type);
    h->big_endian = big;
    if (!strcmp(arr->format, "appended")) {
        uint64_t base = 0;
        if (!x->appended || !arr->have_offset) {
            r = trex_err_set(e, -EINVAL, "%s: array '%s' is appended but there is no "
                             "<AppendedData> or offset", path, arr->name);
            goto out;
        }
        if ((r = appended_base(path, x->app_tag, &base, e)) < 0)
            goto out;
        v->start = base + arr->offset;
        v->end = UINT64_MAX;
        if (!strcmp(x->app_encoding, "raw") && !zl) {
            /* one contiguous array: read as raw input, after its header */
            h->data_path = strdup(path);
            h->offset = v->start + hsize;
            h->more_after = 1;
            r = h->data_path ? 0 : trex_err_set(e, -ENOMEM, "%s: out of memory", path);
            /* the header must say the array's size */
            int fd = open(path, O_RDONLY | O_CLOEXEC);
            unsigned char hb[8];
            if (r == 0 && (fd < 0 || pread(fd, hb, hsize, (off_t)v->start) != (ssize_t)hsize ||
                           get_word(hb, hsize, big) != v->total))
                r = trex_err_set(e, -EINVAL,
                                 "%s: the appended array '%s' is not the %llu bytes its extent "
                                 "and type say (truncated?)",
                                 path, arr->name, (unsigned long long)v->total);
            if (fd >= 0)
                close(fd);
            vin_close(v);
            v = NULL;
            goto out;
        }
        v->enc = !strcmp(x->app_encoding, "base64") ? V_B64 : V_RAW;
    } else if (!strcmp(arr->format, "binary")) {
        v->enc = V_B64;
        v->start = arr->start;
        v->end = arr->end;
    } else if (!strcmp(arr->format, "ascii")) {
        v->enc = V_ASCII;
        v->start = arr->start;
        v->end = arr->end;
        h->big_endian = 0; /* parsed into host order */
    } else {
        r = trex_err_set(e, -ENOTSUP, "%s: array format '%s' (ascii, binary or appended)", path,
                         arr->format);
        goto out;
    }
    if ((v->fd = open(path, O_RDONLY | O_CLOEXEC)) < 0) {
        r = trex_err_set(e, -errno, "%s: cannot open: %s", path, strerror(errno));
        goto out;
    }
    if (v->end == UINT64_MAX) {
        struct stat st;
        fstat(v->fd, &st);
        v->end = (uint64_t)st.st_size;
    }
    /* check the header now, so a bad file fails at open */
    if ((r = vin_begin(v, e)) < 0)
        goto out;
    v->dpos = 0;
    snprintf(h->name, sizeof h->name, "%s", arr->name);
    h->lib.ctx = v;
    h->lib.read = vin_read;
    h->lib.close = vin_close;
    v = NULL;
out:
    vin_close(v);
    free(x);
    if (r < 0) {
        free(h->data_path);
        h->data_path = NULL;
    }
    return r;
}

/* ---- ParaView collections ------------------------------------------------ */

struct pvd {
    const char *path;
    struct trex_err *e;
    int err, ok;
    XML_Parser p;
    char **files;
    double *times;
    size_t n, cap;
};

static void pvd_fail(struct pvd *d, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void pvd_fail(struct pvd *d, int code, const char *fmt, ...)
{
    char m[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m, sizeof m, fmt, ap);
    va_end(ap);
    d->err = trex_err_set(d->e, code, "%s: %s", d->path, m);
    XML_StopParser(d->p, XML_FALSE);
}

static void pvd_start(void *ud, const XML_Char *el, const XML_Char **a)
{
    struct pvd *d = ud;
    if (d->err)
        return;
    if (!strcmp(el, "VTKFile")) {
        const char *t = attr(a, "type");
        if (!t || strcmp(t, "Collection"))
            pvd_fail(d, -EINVAL, "a VTK file of type '%s', not Collection", t ? t : "?");
        d->ok = 1;
        return;
    }
    if (strcmp(el, "DataSet"))
        return;
    const char *f = attr(a, "file"), *ts = attr(a, "timestep"), *part = attr(a, "part");
    if (part && strcmp(part, "0")) {
        pvd_fail(d, -ENOTSUP, "DataSet part %s (only one part per step)", part);
        return;
    }
    if (!f || !*f) {
        pvd_fail(d, -EINVAL, "a DataSet without a file");
        return;
    }
    if (d->n == d->cap) {
        size_t c = d->cap ? 2 * d->cap : 16;
        char **nf = realloc(d->files, c * sizeof *nf);
        if (nf)
            d->files = nf;
        double *nt = realloc(d->times, c * sizeof *nt);
        if (nt)
            d->times = nt;
        if (!nf || !nt || d->n >= TREX_MAX_STEPS) {
            pvd_fail(d, -ENOMEM, "too many DataSets");
            return;
        }
        d->cap = c;
    }
    char *full = trex_path_beside(d->path, f);
    if (!full) {
        pvd_fail(d, -ENOMEM, "out of memory");
        return;
    }
    d->files[d->n] = full;
    d->times[d->n] = ts ? strtod(ts, NULL) : (double)d->n;
    d->n++;
}

int trex_pvd_list(const char *path, char ***files, double **times, size_t *n,
                  struct trex_err *e)
{
    struct pvd d = {.path = path, .e = e};
    int r = run_expat(path, &d, pvd_start, NULL, &d.p, &d.err, e);
    if (d.p)
        XML_ParserFree(d.p);
    if (r == 0 && !d.ok)
        r = trex_err_set(e, -EINVAL, "%s: not a ParaView collection (.pvd)", path);
    if (r == 0 && d.n == 0)
        r = trex_err_set(e, -EINVAL, "%s: the collection lists no DataSet", path);
    if (r < 0) {
        for (size_t i = 0; i < d.n; i++)
            free(d.files[i]);
        free(d.files);
        free(d.times);
        return r;
    }
    /* in the order of their times (stable: equal times keep file order) */
    for (size_t i = 1; i < d.n; i++)
        for (size_t j = i; j > 0 && d.times[j - 1] > d.times[j]; j--) {
            double t = d.times[j];
            d.times[j] = d.times[j - 1];
            d.times[j - 1] = t;
            char *f = d.files[j];
            d.files[j] = d.files[j - 1];
            d.files[j - 1] = f;
        }
    *times = d.times;
    *files = d.files;
    *n = d.n;
    return 0;
}
