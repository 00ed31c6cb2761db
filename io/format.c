/* The store's three on-disk formats: manifest (text), index and brick
 * header (binary, little-endian).  docs/FORMAT.md describes them byte by
 * byte; the parsers here are fuzzed (tests/fuzz_store.c). */
#include "io_priv.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <xxhash.h>

/* ---- manifest ------------------------------------------------------ */

/* A cursor over one line's words; the buffer is not NUL-terminated. */
struct words {
    const char *p, *end;
};

static int next_word(struct words *w, char *out, size_t cap)
{
    while (w->p < w->end && (*w->p == ' ' || *w->p == '\t'))
        w->p++;
    size_t n = 0;
    while (w->p < w->end && *w->p != ' ' && *w->p != '\t') {
        if (n + 1 >= cap)
            return -EINVAL;
        out[n++] = *w->p++;
    }
    out[n] = 0;
    return n ? 0 : -ENODATA;
}

static int word_u64(struct words *w, uint64_t max, uint64_t *v)
{
    char buf[32], *end;
    if (next_word(w, buf, sizeof buf) < 0 || buf[0] == '-' || buf[0] == '+')
        return -EINVAL;
    errno = 0;
    unsigned long long x = strtoull(buf, &end, 10);
    if (errno || *end || x > max)
        return -EINVAL;
    *v = x;
    return 0;
}

static int word_u32(struct words *w, uint32_t max, uint32_t *v)
{
    uint64_t x;
    int r = word_u64(w, max, &x);
    if (!r)
        *v = (uint32_t)x;
    return r;
}

static int word_double(struct words *w, double *v)
{
    char buf[64], *end;
    if (next_word(w, buf, sizeof buf) < 0)
        return -EINVAL;
    errno = 0;
    double x = strtod(buf, &end);
    if (*end || !isfinite(x))
        return -EINVAL;
    *v = x;
    return 0;
}

static int line_done(struct words *w)
{
    char buf[2];
    return next_word(w, buf, sizeof buf) == -ENODATA ? 0 : -EINVAL;
}

enum mkey {
    K_DIMS, K_BRICK, K_GHOST, K_BITS, K_STEPS, K_SPACING, K_ORIGIN, K_DIRECTION, K_MAP,
    K_MISSING, K_LEVELS, K_TIMES, K_TIME_UNITS, K_VARIABLE, K_UNITS, K_HISTOGRAM, K_ID, K_STRIPES, K_STRIPE, K_SOURCE, K_COUNTS, K_END, K_COUNT
};
static const char *const mkeys[K_COUNT] = {
    "dims", "brick", "ghost", "bits", "steps", "spacing", "origin", "direction", "map", "missing", "levels", "times", "time-units",
    "variable", "units", "histogram",
    "store-id", "stripes", "stripe", "source", "counts", "end",
};

void trex_manifest_free(struct trex_manifest *m)
{
    if (!m)
        return;
    for (int i = 0; i < TREX_MAX_STRIPES; i++) {
        free(m->stripe[i]);
        m->stripe[i] = NULL;
    }
    free(m->levels);
    m->levels = NULL;
    m->nlevels = 0;
    free(m->times);
    m->times = NULL;
}

int trex_manifest_parse(const char *buf, size_t len, const char *name,
                        struct trex_manifest *m, struct trex_err *e)
{
    memset(m, 0, sizeof *m);
    const char *p = buf, *end = buf + len;
    unsigned seen = 0;
    uint32_t dims[3] = {0}, brick[3] = {0}, ghost = 0, bits = 0, nstripes = 0;
    char kind[16] = "";
    double lo = 0, hi = 0;
    int lineno = 0, r = 0;
    uint32_t times_n = 0;
    if (memchr(buf, 0, len))
        return trex_err_set(e, -EINVAL, "%s: manifest contains a NUL byte", name);
    while (p < end) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        if (!nl) {
            r = trex_err_set(e, -EINVAL, "%s: manifest is truncated (no final newline)", name);
            goto fail;
        }
        struct words w = {p, nl};
        p = nl + 1;
        lineno++;
        char key[32];
        if (lineno == 1) {
            uint32_t ver = 0;
            if (next_word(&w, key, sizeof key) < 0 || strcmp(key, "trex-store"))
                return trex_err_set(e, -EINVAL, "%s: not a trex manifest (bad first line)",
                                    name);
            if (word_u32(&w, 1000000, &ver) < 0 || line_done(&w) < 0)
                return trex_err_set(e, -EINVAL, "%s: line 1: bad format version", name);
            if (ver != TREX_FORMAT_VERSION)
                return trex_err_set(e, -ENOTSUP,
                                    "%s: format version %u is not supported (this trex reads %u)",
                                    name, ver, TREX_FORMAT_VERSION);
            m->version = ver;
            continue;
        }
        if (next_word(&w, key, sizeof key) < 0) {
            if (w.p == w.end)
                continue; /* blank line */
            goto bad;
        }
        if (key[0] == '#')
            continue;
        int k = 0;
        while (k < K_COUNT && strcmp(key, mkeys[k]))
            k++;
        if (k == K_COUNT) {
            r = trex_err_set(e, -EINVAL, "%s: line %d: unknown key '%s'", name, lineno, key);
            goto fail;
        }
        if (seen & (1u << K_END)) {
            r = trex_err_set(e, -EINVAL, "%s: line %d: text after the 'end' line", name, lineno);
            goto fail;
        }
        if (k != K_STRIPE && (seen & (1u << k))) {
            r = trex_err_set(e, -EINVAL, "%s: line %d: duplicate key '%s'", name, lineno,
                             key);
            goto fail;
        }
        seen |= 1u << k;
        switch (k) {
        case K_END:
            break;
        case K_DIMS:
        case K_BRICK:
            for (int a = 0; a < 3; a++)
                if (word_u32(&w, TREX_MAX_DIM, k == K_DIMS ? &dims[a] : &brick[a]) < 0)
                    goto bad;
            break;
        case K_GHOST:
            if (word_u32(&w, 16, &ghost) < 0)
                goto bad;
            break;
        case K_BITS:
            if (word_u32(&w, 16, &bits) < 0)
                goto bad;
            break;
        case K_STEPS:
            if (word_u32(&w, TREX_MAX_STEPS, &m->steps) < 0 || m->steps == 0)
                goto bad;
            break;
        case K_SPACING:
        case K_ORIGIN:
            for (int a = 0; a < 3; a++)
                if (word_double(&w, k == K_SPACING ? &m->spacing[a] : &m->origin[a]) < 0)
                    goto bad;
            if (k == K_SPACING)
                for (int a = 0; a < 3; a++)
                    if (!(m->spacing[a] > 0))
                        goto bad;
            break;
        case K_TIMES: {
            /* steps comes first in the manifest; checked again at the end */
            uint32_t n = 0;
            if (word_u32(&w, TREX_MAX_STEPS, &n) < 0 || n == 0 ||
                !(m->times = malloc(sizeof(double) * n)))
                goto bad;
            times_n = n;
            for (uint32_t i = 0; i < n; i++) {
                char tw[64], *te = tw;
                if (next_word(&w, tw, sizeof tw) < 0)
                    goto bad;
                m->times[i] = !strcmp(tw, "nan") ? NAN : strtod(tw, &te);
                if (strcmp(tw, "nan") && (*te || !isfinite(m->times[i])))
                    goto bad;
            }
            break;
        }
        case K_TIME_UNITS:
        case K_VARIABLE:
        case K_UNITS: { /* free text: the rest of the line */
            char *dst = k == K_TIME_UNITS ? m->time_units : k == K_VARIABLE ? m->variable : m->units;
            const char *v = w.p;
            while (v < w.end && *v == ' ')
                v++;
            size_t tn = (size_t)(w.end - v);
            if (tn >= sizeof m->time_units) /* as large as the others */
                goto bad;
            memcpy(dst, v, tn);
            dst[tn] = 0;
            w.p = w.end;
            break;
        }
        case K_HISTOGRAM: {
            uint32_t n = 0;
            if (word_u32(&w, TREX_HIST_BINS, &n) < 0 || n != TREX_HIST_BINS)
                goto bad;
            for (uint32_t i = 0; i < n; i++)
                if (word_u64(&w, UINT64_MAX, &m->hist[i]) < 0)
                    goto bad;
            m->has_hist = 1;
            break;
        }
        case K_LEVELS: {
            uint32_t n = 0;
            if (word_u32(&w, TREX_MAX_DIM, &n) < 0 || n < 2 ||
                !(m->levels = malloc(sizeof(double) * n)))
                goto bad;
            m->nlevels = n;
            for (uint32_t i = 0; i < n; i++)
                if (word_double(&w, &m->levels[i]) < 0 ||
                    (i > 1 && (m->levels[i] > m->levels[i - 1]) !=
                                  (m->levels[1] > m->levels[0])) ||
                    (i > 0 && m->levels[i] == m->levels[i - 1]))
                    goto bad;
            break;
        }
        case K_MISSING: {
            uint32_t code;
            if (word_u32(&w, 0, &code) < 0) /* the code: 0, the only one defined */
                goto bad;
            break;
        }
        case K_DIRECTION:
            for (int i = 0; i < 9; i++)
                if (word_double(&w, &m->direction[i]) < 0)
                    goto bad;
            if (trex_direction_check(m->direction, NULL) < 0)
                goto bad;
            break;
        case K_MAP:
            if (next_word(&w, kind, sizeof kind) < 0 || word_double(&w, &lo) < 0 ||
                word_double(&w, &hi) < 0)
                goto bad;
            break;
        case K_ID: {
            char hex[32], *ep;
            if (next_word(&w, hex, sizeof hex) < 0 || strlen(hex) != 16)
                goto bad;
            errno = 0;
            m->store_id = strtoull(hex, &ep, 16);
            if (errno || *ep)
                goto bad;
            break;
        }
        case K_STRIPES:
            if (word_u32(&w, TREX_MAX_STRIPES, &nstripes) < 0 || nstripes == 0)
                goto bad;
            break;
        case K_STRIPE: {
            uint32_t i = 0;
            if (!(seen & (1u << K_STRIPES)) || word_u32(&w, nstripes - 1, &i) < 0 ||
                m->stripe[i])
                goto bad;
            while (w.p < w.end && (*w.p == ' ' || *w.p == '\t'))
                w.p++;
            size_t n = (size_t)(w.end - w.p);
            if (n == 0 || n > 4000)
                goto bad;
            m->stripe[i] = malloc(n + 1);
            if (!m->stripe[i]) {
                r = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
                goto fail;
            }
            memcpy(m->stripe[i], w.p, n);
            m->stripe[i][n] = 0;
            w.p = w.end;
            break;
        }
        case K_SOURCE: {
            while (w.p < w.end && (*w.p == ' ' || *w.p == '\t'))
                w.p++;
            size_t n = (size_t)(w.end - w.p);
            if (n >= sizeof m->source)
                n = sizeof m->source - 1;
            memcpy(m->source, w.p, n);
            m->source[n] = 0;
            w.p = w.end;
            break;
        }
        case K_COUNTS: {
            static const char *const names[6] = {"nan", "pinf", "ninf", "below", "above",
                                                 "nonpos"};
            uint64_t *dst[6] = {&m->nan, &m->pinf, &m->ninf, &m->below, &m->above,
                                &m->nonpos};
            for (int i = 0; i < 6; i++) {
                char nm[16];
                if (next_word(&w, nm, sizeof nm) < 0 || strcmp(nm, names[i]) ||
                    word_u64(&w, UINT64_MAX, dst[i]) < 0)
                    goto bad;
            }
            break;
        }
        }
        if (line_done(&w) < 0)
            goto bad;
        continue;
    bad:
        r = trex_err_set(e, -EINVAL, "%s: line %d: malformed '%s' line", name, lineno, key);
        goto fail;
    }
    if (lineno == 0)
        return trex_err_set(e, -EINVAL, "%s: manifest is empty", name);
    unsigned need = (1u << K_COUNT) - 1;
    need &= ~(1u << K_SOURCE);
    need &= ~(1u << K_COUNTS);
    need &= ~(1u << K_DIRECTION);
    need &= ~(1u << K_MISSING);
    need &= ~(1u << K_LEVELS);
    need &= ~(1u << K_TIMES);
    need &= ~(1u << K_TIME_UNITS);
    need &= ~(1u << K_VARIABLE);
    need &= ~(1u << K_UNITS);
    need &= ~(1u << K_HISTOGRAM);
    if (m->times && times_n != m->steps) {
        r = trex_err_set(e, -EINVAL, "%s: %u times for %u steps", name, times_n, m->steps);
        goto fail;
    }
    if (!(seen & (1u << K_DIRECTION)))
        trex_direction_identity(m->direction);
    if (!(seen & (1u << K_END))) {
        r = trex_err_set(e, -EINVAL, "%s: manifest is truncated (no 'end' line)", name);
        goto fail;
    }
    if ((seen & need) != need) {
        int k = 0;
        while ((seen & need & (1u << k)) || !(need & (1u << k)))
            k++;
        r = trex_err_set(e, -EINVAL, "%s: manifest lacks the '%s' line", name, mkeys[k]);
        goto fail;
    }
    for (uint32_t i = 0; i < nstripes; i++)
        if (!m->stripe[i]) {
            r = trex_err_set(e, -EINVAL, "%s: manifest lacks 'stripe %u'", name, i);
            goto fail;
        }
    m->nstripes = nstripes;
    struct trex_err ge;
    r = trex_geom_init(&m->geom, dims, brick, ghost, bits, &ge);
    if (r < 0) {
        trex_err_set(e, r, "%s: %s", name, ge.msg);
        goto fail;
    }
    enum trex_map_kind mk;
    if (!strcmp(kind, "linear"))
        mk = TREX_MAP_LINEAR;
    else if (!strcmp(kind, "log"))
        mk = TREX_MAP_LOG;
    else {
        r = trex_err_set(e, -EINVAL, "%s: unknown map kind '%s'", name, kind);
        goto fail;
    }
    if (trex_qmap_init_first(&m->map, mk, bits, lo, hi, (seen >> K_MISSING) & 1) < 0) {
        r = trex_err_set(e, -EINVAL, "%s: invalid value map %s %g %g", name, kind, lo, hi);
        goto fail;
    }
    uint64_t sz;
    if (trex_mul_u64(&sz, m->geom.slot_bytes, m->steps) < 0 || sz > (1ull << 50)) {
        r = trex_err_set(e, -EOVERFLOW, "%s: %u steps of %llu bytes per brick is absurd",
                         name, m->steps, (unsigned long long)m->geom.slot_bytes);
        goto fail;
    }
    return 0;
fail:
    trex_manifest_free(m);
    return r;
}

int trex_manifest_format(const struct trex_manifest *m, char **out)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return -ENOMEM;
    const struct trex_geom *g = &m->geom;
    fprintf(f, "trex-store %u\n", TREX_FORMAT_VERSION);
    fprintf(f, "dims %u %u %u\n", g->dims[0], g->dims[1], g->dims[2]);
    fprintf(f, "brick %u %u %u\n", g->brick[0], g->brick[1], g->brick[2]);
    fprintf(f, "ghost %u\nbits %u\nsteps %u\n", g->ghost, g->bits, m->steps);
    fprintf(f, "spacing %.17g %.17g %.17g\n", m->spacing[0], m->spacing[1], m->spacing[2]);
    fprintf(f, "origin %.17g %.17g %.17g\n", m->origin[0], m->origin[1], m->origin[2]);
    if (!trex_direction_is_identity(m->direction)) {
        fprintf(f, "direction");
        for (int i = 0; i < 9; i++)
            fprintf(f, " %.17g", m->direction[i]);
        fprintf(f, "\n");
    }
    fprintf(f, "map %s %.17g %.17g\n", m->map.kind == TREX_MAP_LOG ? "log" : "linear",
            m->map.lo, m->map.hi);
    if (m->map.first)
        fprintf(f, "missing 0\n");
    if (m->times) {
        fprintf(f, "times %u", m->steps);
        for (uint32_t i = 0; i < m->steps; i++)
            if (isnan(m->times[i]))
                fprintf(f, " nan");
            else
                fprintf(f, " %.17g", m->times[i]);
        fprintf(f, "\n");
        if (m->time_units[0])
            fprintf(f, "time-units %s\n", m->time_units);
    }
    if (m->has_hist) {
        fprintf(f, "histogram %d", TREX_HIST_BINS);
        for (int i = 0; i < TREX_HIST_BINS; i++)
            fprintf(f, " %" PRIu64, m->hist[i]);
        fprintf(f, "\n");
    }
    if (m->variable[0])
        fprintf(f, "variable %s\n", m->variable);
    if (m->units[0])
        fprintf(f, "units %s\n", m->units);
    if (m->nlevels) {
        fprintf(f, "levels %u", m->nlevels);
        for (uint32_t i = 0; i < m->nlevels; i++)
            fprintf(f, " %.17g", m->levels[i]);
        fprintf(f, "\n");
    }
    fprintf(f, "store-id %016" PRIx64 "\n", m->store_id);
    fprintf(f, "stripes %u\n", m->nstripes);
    for (uint32_t i = 0; i < m->nstripes; i++)
        fprintf(f, "stripe %u %s\n", i, m->stripe[i]);
    if (m->source[0])
        fprintf(f, "source %s\n", m->source);
    fprintf(f,
            "counts nan %" PRIu64 " pinf %" PRIu64 " ninf %" PRIu64 " below %" PRIu64
            " above %" PRIu64 " nonpos %" PRIu64 "\n",
            m->nan, m->pinf, m->ninf, m->below, m->above, m->nonpos);
    fprintf(f, "end\n");
    if (fclose(f) != 0) {
        free(buf);
        return -ENOMEM;
    }
    *out = buf;
    return 0;
}

/* ---- index --------------------------------------------------------- */

size_t trex_index_size(uint32_t steps, uint32_t nbricks)
{
    uint64_t n;
    if (trex_mul_u64(&n, steps, nbricks) < 0 || trex_mul_u64(&n, n, TREX_INDEX_RECORD) < 0 ||
        n > SIZE_MAX - TREX_INDEX_HEADER)
        return 0;
    return (size_t)(n + TREX_INDEX_HEADER);
}

void trex_index_format(void *buf, uint32_t steps, uint32_t nbricks,
                       const struct trex_brick_rec *recs)
{
    unsigned char *p = buf;
    size_t size = trex_index_size(steps, nbricks);
    memset(p, 0, TREX_INDEX_HEADER);
    memcpy(p, TREX_INDEX_MAGIC, 8);
    trex_put_le32(p + 8, TREX_FORMAT_VERSION);
    trex_put_le32(p + 12, TREX_INDEX_RECORD);
    trex_put_le32(p + 16, steps);
    trex_put_le32(p + 20, nbricks);
    uint64_t n = (uint64_t)steps * nbricks;
    for (uint64_t i = 0; i < n; i++) {
        unsigned char *q = p + TREX_INDEX_HEADER + i * TREX_INDEX_RECORD;
        trex_put_le64(q, recs[i].checksum);
        trex_put_le32(q + 8, recs[i].qmin);
        trex_put_le32(q + 12, recs[i].qmax);
        trex_put_le32(q + 16, recs[i].nan);
        trex_put_le32(q + 20, recs[i].inf);
        trex_put_le32(q + 24, recs[i].flags);
        trex_put_le32(q + 28, recs[i].reserved);
    }
    /* The checksum covers everything but itself. */
    XXH64_hash_t h = XXH3_64bits(p, 56);
    h = XXH3_64bits_withSeed(p + TREX_INDEX_HEADER, size - TREX_INDEX_HEADER, h);
    trex_put_le64(p + 56, h);
}

int trex_index_parse(const void *buf, size_t len, const char *name, uint32_t steps,
                     uint32_t nbricks, struct trex_brick_rec *recs, struct trex_err *e)
{
    const unsigned char *p = buf;
    size_t size = trex_index_size(steps, nbricks);
    if (len < TREX_INDEX_HEADER)
        return trex_err_set(e, -EINVAL, "%s: index is truncated (%zu bytes)", name, len);
    if (memcmp(p, TREX_INDEX_MAGIC, 8))
        return trex_err_set(e, -EINVAL, "%s: not a trex index (bad magic)", name);
    if (trex_get_le32(p + 8) != TREX_FORMAT_VERSION)
        return trex_err_set(e, -ENOTSUP, "%s: index version %u is not supported", name,
                            trex_get_le32(p + 8));
    if (trex_get_le32(p + 12) != TREX_INDEX_RECORD || trex_get_le32(p + 16) != steps ||
        trex_get_le32(p + 20) != nbricks)
        return trex_err_set(e, -EINVAL,
                            "%s: index is for %u steps x %u bricks, manifest says %u x %u",
                            name, trex_get_le32(p + 16), trex_get_le32(p + 20), steps,
                            nbricks);
    if (size == 0 || len != size)
        return trex_err_set(e, -EINVAL, "%s: index is %s (%zu bytes, expected %zu)", name,
                            len < size ? "truncated" : "too long", len, size);
    XXH64_hash_t h = XXH3_64bits(p, 56);
    h = XXH3_64bits_withSeed(p + TREX_INDEX_HEADER, size - TREX_INDEX_HEADER, h);
    if (h != trex_get_le64(p + 56))
        return trex_err_set(e, -EBADMSG, "%s: index is corrupted (checksum mismatch)", name);
    uint64_t n = (uint64_t)steps * nbricks;
    for (uint64_t i = 0; i < n; i++) {
        const unsigned char *q = p + TREX_INDEX_HEADER + i * TREX_INDEX_RECORD;
        recs[i].checksum = trex_get_le64(q);
        recs[i].qmin = trex_get_le32(q + 8);
        recs[i].qmax = trex_get_le32(q + 12);
        recs[i].nan = trex_get_le32(q + 16);
        recs[i].inf = trex_get_le32(q + 20);
        recs[i].flags = trex_get_le32(q + 24);
        recs[i].reserved = trex_get_le32(q + 28);
        if (recs[i].qmin > recs[i].qmax || recs[i].qmax > 0xffff ||
            !(recs[i].flags & TREX_REC_WRITTEN))
            return trex_err_set(e, -EINVAL, "%s: record %llu (step %llu, brick %llu) is invalid",
                                name, (unsigned long long)i,
                                (unsigned long long)(i / nbricks),
                                (unsigned long long)(i % nbricks));
    }
    return 0;
}

/* ---- brick header -------------------------------------------------- */

void trex_brick_hdr_format(void *buf4096, const struct trex_brick_hdr *h)
{
    unsigned char *p = buf4096;
    memset(p, 0, TREX_ALIGN);
    memcpy(p, TREX_BRICK_MAGIC, 8);
    trex_put_le32(p + 8, TREX_FORMAT_VERSION);
    trex_put_le32(p + 12, h->brick);
    trex_put_le64(p + 16, h->store_id);
    trex_put_le32(p + 24, h->steps);
    trex_put_le32(p + 28, h->sdims[0]);
    trex_put_le32(p + 32, h->sdims[1]);
    trex_put_le32(p + 36, h->sdims[2]);
    trex_put_le32(p + 40, h->vbytes);
    trex_put_le64(p + 48, h->payload_bytes);
    trex_put_le64(p + 56, h->slot_bytes);
    trex_put_le64(p + TREX_ALIGN - 8, XXH3_64bits(p, TREX_ALIGN - 8));
}

int trex_brick_hdr_parse(const void *buf4096, const char *name, struct trex_brick_hdr *h,
                         struct trex_err *e)
{
    const unsigned char *p = buf4096;
    if (memcmp(p, TREX_BRICK_MAGIC, 8))
        return trex_err_set(e, -EINVAL, "%s: not a trex brick file (bad magic)", name);
    if (XXH3_64bits(p, TREX_ALIGN - 8) != trex_get_le64(p + TREX_ALIGN - 8))
        return trex_err_set(e, -EBADMSG, "%s: brick header is corrupted (checksum mismatch)",
                            name);
    if (trex_get_le32(p + 8) != TREX_FORMAT_VERSION)
        return trex_err_set(e, -ENOTSUP, "%s: brick format version %u is not supported",
                            name, trex_get_le32(p + 8));
    h->brick = trex_get_le32(p + 12);
    h->store_id = trex_get_le64(p + 16);
    h->steps = trex_get_le32(p + 24);
    h->sdims[0] = trex_get_le32(p + 28);
    h->sdims[1] = trex_get_le32(p + 32);
    h->sdims[2] = trex_get_le32(p + 36);
    h->vbytes = trex_get_le32(p + 40);
    h->payload_bytes = trex_get_le64(p + 48);
    h->slot_bytes = trex_get_le64(p + 56);
    return 0;
}
