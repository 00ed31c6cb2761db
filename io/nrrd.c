/* NRRD header parser; see nrrd.h.
 *
 * The input is untrusted and not NUL-terminated: everything works on
 * (pointer, length) slices bounded by buf + len, and numbers are copied
 * into small local buffers before strtoull/strtod see them.  Note that
 * strtod follows LC_NUMERIC; trex never calls setlocale, so it is "C". */
#include "nrrd.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define QCAP 64       /* quoted excerpt of input in messages */
#define MAX_COMP 8    /* vector components we are willing to parse */

struct sl {
    const char *p;
    size_t n;
};

struct ctx {
    const char *name;
    struct trex_err *e;
};

static int err_at(const struct ctx *c, unsigned line, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static int err_at(const struct ctx *c, unsigned line, int code, const char *fmt, ...)
{
    char m[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m, sizeof m, fmt, ap);
    va_end(ap);
    if (line)
        return trex_err_set(c->e, code, "%s: line %u: %s", c->name, line, m);
    return trex_err_set(c->e, code, "%s: %s", c->name, m);
}

/* ---- character and slice helpers ----------------------------------- */

static int is_ws(char ch)
{
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f';
}

static int is_digit(char ch)
{
    return ch >= '0' && ch <= '9';
}

static char lower(char ch)
{
    return ch >= 'A' && ch <= 'Z' ? (char)(ch - 'A' + 'a') : ch;
}

static struct sl trim(const char *p, size_t n)
{
    while (n && is_ws(*p)) {
        p++;
        n--;
    }
    while (n && is_ws(p[n - 1]))
        n--;
    return (struct sl){p, n};
}

/* Case-insensitive match of s against lit, where a space in lit matches
 * one or more whitespace characters in s (and nothing else does). */
static int eq_words(struct sl s, const char *lit)
{
    size_t i = 0;
    for (; *lit; lit++) {
        if (*lit == ' ') {
            if (i == s.n || !is_ws(s.p[i]))
                return 0;
            while (i < s.n && is_ws(s.p[i]))
                i++;
        } else {
            if (i == s.n || lower(s.p[i]) != lower(*lit))
                return 0;
            i++;
        }
    }
    return i == s.n;
}

/* Printable, bounded copy of untrusted text for messages. */
static const char *quote(char dst[QCAP], struct sl s)
{
    size_t i, k = 0;
    for (i = 0; i < s.n && k < QCAP - 4; i++) {
        unsigned char ch = (unsigned char)s.p[i];
        dst[k++] = ch < 0x20 || ch >= 0x7f ? '?' : (char)ch;
    }
    if (i < s.n) {
        memcpy(dst + k, "...", 3);
        k += 3;
    }
    dst[k] = '\0';
    return dst;
}

/* Next whitespace-separated token in [*s, end); 0 when there is none. */
static int next_tok(const char **s, const char *end, struct sl *t)
{
    const char *p = *s;
    while (p < end && is_ws(*p))
        p++;
    if (p == end) {
        *s = p;
        return 0;
    }
    t->p = p;
    while (p < end && !is_ws(*p))
        p++;
    t->n = (size_t)(p - t->p);
    *s = p;
    return 1;
}

static unsigned count_toks(struct sl v)
{
    const char *s = v.p, *end = v.p + v.n;
    struct sl t;
    unsigned k = 0;
    while (next_tok(&s, end, &t))
        k++;
    return k;
}

/* Decimal digits only (no sign, no space).  -EINVAL garbage, -EOVERFLOW
 * more than 64 bits. */
static int parse_u64(struct sl t, uint64_t *v)
{
    char b[24], *end;
    unsigned long long x;
    int saved = errno, range;

    if (t.n == 0)
        return -EINVAL;
    for (size_t i = 0; i < t.n; i++)
        if (!is_digit(t.p[i]))
            return -EINVAL;
    while (t.n > 1 && t.p[0] == '0') {
        t.p++;
        t.n--;
    }
    if (t.n > 20)
        return -EOVERFLOW;
    memcpy(b, t.p, t.n);
    b[t.n] = '\0';
    errno = 0;
    x = strtoull(b, &end, 10);
    range = errno == ERANGE;
    errno = saved;
    if (end != b + t.n)
        return -EINVAL;
#if ULLONG_MAX > UINT64_MAX
    if (x > UINT64_MAX)
        range = 1;
#endif
    if (range)
        return -EOVERFLOW;
    *v = (uint64_t)x;
    return 0;
}

/* A whole token as a double (strtod syntax, incl. nan/inf).  -EINVAL for
 * garbage, -ERANGE when strtod overflows or underflows. */
static int parse_dbl(struct sl t, double *v)
{
    char b[128], *end;
    double d;
    int saved = errno, range;

    if (t.n == 0 || t.n >= sizeof b || is_ws(t.p[0]))
        return -EINVAL;
    memcpy(b, t.p, t.n);
    b[t.n] = '\0';
    errno = 0;
    d = strtod(b, &end);
    range = errno == ERANGE;
    errno = saved;
    if (end == b || end != b + t.n)
        return -EINVAL;
    if (range)
        return -ERANGE;
    *v = d;
    return 0;
}

/* "(a,b,c)" at *s (which points at '(').  On success *s is past ')'. */
static int parse_vec(const struct ctx *c, unsigned line, const char *what,
                     const char **s, const char *end, double *comp, unsigned *nc)
{
    const char *p = *s + 1;
    char q[QCAP];
    unsigned k = 0;

    for (;;) {
        struct sl t;
        double d;
        int r;
        while (p < end && is_ws(*p))
            p++;
        t.p = p;
        while (p < end && *p != ',' && *p != ')' && *p != '(' && !is_ws(*p))
            p++;
        t.n = (size_t)(p - t.p);
        while (p < end && is_ws(*p))
            p++;
        if (p == end)
            return err_at(c, line, -EINVAL, "%s: vector without ')'", what);
        if (*p == '(')
            return err_at(c, line, -EINVAL, "%s: '(' inside a vector", what);
        if (k == MAX_COMP)
            return err_at(c, line, -EINVAL, "%s: vector with more than %d components",
                          what, MAX_COMP);
        r = parse_dbl(t, &d);
        if (r == -ERANGE)
            return err_at(c, line, -EINVAL, "%s: component '%s' out of range", what,
                          quote(q, t));
        if (r < 0)
            return err_at(c, line, -EINVAL, "%s: bad vector component '%s'", what,
                          quote(q, t));
        if (!isfinite(d))
            return err_at(c, line, -EINVAL, "%s: vector component '%s' is not finite",
                          what, quote(q, t));
        if (*p != ',' && *p != ')')
            return err_at(c, line, -EINVAL, "%s: expected ',' or ')' after '%s'", what,
                          quote(q, t));
        comp[k++] = d;
        if (*p++ == ')')
            break;
    }
    *s = p;
    *nc = k;
    return 0;
}

/* ---- value tables --------------------------------------------------- */

enum fid {
    F_TYPE,
    F_DIMENSION,
    F_SIZES,
    F_ENCODING,
    F_ENDIAN,
    F_SPACINGS,
    F_DIRS,
    F_ORIGIN,
    F_SPACE,
    F_SPACEDIM,
    F_DATAFILE,
    F_LINESKIP,
    F_BYTESKIP,
    F_KINDS,
    F_COUNT,
    F_IGNORED = F_COUNT
};

static const char *const field_name[F_COUNT] = {
    [F_TYPE] = "type",
    [F_DIMENSION] = "dimension",
    [F_SIZES] = "sizes",
    [F_ENCODING] = "encoding",
    [F_ENDIAN] = "endian",
    [F_SPACINGS] = "spacings",
    [F_DIRS] = "space directions",
    [F_ORIGIN] = "space origin",
    [F_SPACE] = "space",
    [F_SPACEDIM] = "space dimension",
    [F_DATAFILE] = "data file",
    [F_LINESKIP] = "line skip",
    [F_BYTESKIP] = "byte skip",
    [F_KINDS] = "kinds",
};

/* Field identifiers, lower case with white space removed. */
static const struct {
    const char *key;
    enum fid id;
} fields[] = {
    {"type", F_TYPE},
    {"dimension", F_DIMENSION},
    {"sizes", F_SIZES},
    {"encoding", F_ENCODING},
    {"endian", F_ENDIAN},
    {"spacings", F_SPACINGS},
    {"spacedirections", F_DIRS},
    {"spaceorigin", F_ORIGIN},
    {"space", F_SPACE},
    {"spacedimension", F_SPACEDIM},
    {"datafile", F_DATAFILE},
    {"lineskip", F_LINESKIP},
    {"byteskip", F_BYTESKIP},
    {"kinds", F_KINDS},
    /* valid NRRD fields that do not change how trex reads the data */
    {"content", F_IGNORED},
    {"number", F_IGNORED},
    {"blocksize", F_IGNORED},
    {"thicknesses", F_IGNORED},
    {"axismins", F_IGNORED},
    {"axismaxs", F_IGNORED},
    {"centers", F_IGNORED},
    {"centerings", F_IGNORED},
    {"labels", F_IGNORED},
    {"units", F_IGNORED},
    {"min", F_IGNORED},
    {"max", F_IGNORED},
    {"oldmin", F_IGNORED},
    {"oldmax", F_IGNORED},
    {"sampleunits", F_IGNORED},
    {"spaceunits", F_IGNORED},
    {"measurementframe", F_IGNORED},
};

#define T_INT64 (-1)
#define T_BLOCK (-2)

/* All spellings the NRRD specification lists (it does not allow "char"). */
static const struct {
    const char *s;
    int t;
} types[] = {
    {"signed char", TREX_DT_I8},
    {"int8", TREX_DT_I8},
    {"int8_t", TREX_DT_I8},
    {"uchar", TREX_DT_U8},
    {"unsigned char", TREX_DT_U8},
    {"uint8", TREX_DT_U8},
    {"uint8_t", TREX_DT_U8},
    {"short", TREX_DT_I16},
    {"short int", TREX_DT_I16},
    {"signed short", TREX_DT_I16},
    {"signed short int", TREX_DT_I16},
    {"int16", TREX_DT_I16},
    {"int16_t", TREX_DT_I16},
    {"ushort", TREX_DT_U16},
    {"unsigned short", TREX_DT_U16},
    {"unsigned short int", TREX_DT_U16},
    {"uint16", TREX_DT_U16},
    {"uint16_t", TREX_DT_U16},
    {"int", TREX_DT_I32},
    {"signed int", TREX_DT_I32},
    {"int32", TREX_DT_I32},
    {"int32_t", TREX_DT_I32},
    {"uint", TREX_DT_U32},
    {"unsigned int", TREX_DT_U32},
    {"uint32", TREX_DT_U32},
    {"uint32_t", TREX_DT_U32},
    {"float", TREX_DT_F32},
    {"double", TREX_DT_F64},
    {"longlong", T_INT64},
    {"long long", T_INT64},
    {"long long int", T_INT64},
    {"signed long long", T_INT64},
    {"signed long long int", T_INT64},
    {"int64", T_INT64},
    {"int64_t", T_INT64},
    {"ulonglong", T_INT64},
    {"unsigned long long", T_INT64},
    {"unsigned long long int", T_INT64},
    {"uint64", T_INT64},
    {"uint64_t", T_INT64},
    {"block", T_BLOCK},
};

#define E_UNSUP (-1)

static const struct {
    const char *s;
    int enc;
} encodings[] = {
    {"raw", TREX_NRRD_RAW},
    {"gzip", TREX_NRRD_GZIP},
    {"gz", TREX_NRRD_GZIP},
    {"ascii", E_UNSUP},
    {"text", E_UNSUP},
    {"txt", E_UNSUP},
    {"hex", E_UNSUP},
    {"bzip2", E_UNSUP},
    {"bz2", E_UNSUP},
    {"zrl", E_UNSUP},
};

/* Named spaces and their dimension. */
static const struct {
    const char *s;
    unsigned dim;
} spaces[] = {
    {"right-anterior-superior", 3},
    {"ras", 3},
    {"left-anterior-superior", 3},
    {"las", 3},
    {"left-posterior-superior", 3},
    {"lps", 3},
    {"right-anterior-superior-time", 4},
    {"rast", 4},
    {"left-anterior-superior-time", 4},
    {"last", 4},
    {"left-posterior-superior-time", 4},
    {"lpst", 4},
    {"scanner-xyz", 3},
    {"scanner-xyz-time", 4},
    {"3d-right-handed", 3},
    {"3d-left-handed", 3},
    {"3d-right-handed-time", 4},
    {"3d-left-handed-time", 4},
};

#define NELEM(a) (sizeof(a) / sizeof((a)[0]))

/* ---- per-field parsers ---------------------------------------------- */

struct state {
    struct trex_nrrd r;
    struct sl val[F_COUNT];
    unsigned seen[F_COUNT]; /* line of the field, 0 when absent */
    unsigned space_dim;     /* from "space"/"space dimension", 0 if neither */
};

static int parse_type(const struct ctx *c, unsigned line, struct sl v, struct trex_nrrd *r)
{
    char q[QCAP];
    for (size_t i = 0; i < NELEM(types); i++) {
        if (!eq_words(v, types[i].s))
            continue;
        if (types[i].t == T_INT64)
            return err_at(c, line, -ENOTSUP, "type '%s': 64-bit integers are not supported",
                          quote(q, v));
        if (types[i].t == T_BLOCK)
            return err_at(c, line, -ENOTSUP, "type 'block' is not supported");
        r->type = (enum trex_dtype)types[i].t;
        return 0;
    }
    if (eq_words(v, "char"))
        return err_at(c, line, -EINVAL,
                      "unknown type 'char' (NRRD needs 'signed char' or 'uchar')");
    return err_at(c, line, -EINVAL, "unknown type '%s'", quote(q, v));
}

static int parse_datafile(const struct ctx *c, unsigned line, struct sl v, struct trex_nrrd *r)
{
    char q[QCAP];
    struct sl first;
    const char *s = v.p;

    if (!next_tok(&s, v.p + v.n, &first))
        return err_at(c, line, -EINVAL, "empty data file name");
    if (eq_words(first, "LIST"))
        return err_at(c, line, -ENOTSUP,
                      "multi-file data ('data file: LIST') is not supported; "
                      "use a single data file");
    for (size_t i = 0; i < v.n; i++) {
        size_t k = i + 1;
        if (v.p[i] != '%')
            continue;
        while (k < v.n && (is_digit(v.p[k]) || v.p[k] == '-' || v.p[k] == '+' ||
                           v.p[k] == '#'))
            k++;
        if (k < v.n && (v.p[k] == 'd' || v.p[k] == 'i' || v.p[k] == 'u'))
            return err_at(c, line, -ENOTSUP,
                          "multi-file data ('data file: %s') is not supported; "
                          "use a single data file",
                          quote(q, v));
    }
    if (v.n >= sizeof r->data_file)
        return err_at(c, line, -EINVAL, "data file name longer than %zu bytes",
                      sizeof r->data_file - 1);
    memcpy(r->data_file, v.p, v.n);
    r->data_file[v.n] = '\0';
    return 0;
}

static int parse_skip(const struct ctx *c, unsigned line, enum fid f, struct sl v,
                      uint64_t *out)
{
    char q[QCAP];
    int rc;
    if (f == F_BYTESKIP && eq_words(v, "-1"))
        return err_at(c, line, -ENOTSUP,
                      "'byte skip: -1' (data at the end of the file) is not supported");
    rc = parse_u64(v, out);
    if (rc == -EOVERFLOW)
        return err_at(c, line, -EINVAL, "%s '%s' is too large", field_name[f], quote(q, v));
    if (rc < 0)
        return err_at(c, line, -EINVAL, "bad %s '%s' (want a non-negative integer)",
                      field_name[f], quote(q, v));
    return 0;
}

/* Fields that need nothing else to be parsed are handled as they come. */
static int parse_now(const struct ctx *c, unsigned line, enum fid f, struct sl v,
                     struct state *st)
{
    char q[QCAP];
    uint64_t u;
    int rc;

    switch (f) {
    case F_TYPE:
        return parse_type(c, line, v, &st->r);
    case F_DIMENSION:
        rc = parse_u64(v, &u);
        if (rc < 0 || u == 0)
            return err_at(c, line, -EINVAL, "bad dimension '%s'", quote(q, v));
        if (u != 3 && u != 4)
            return err_at(c, line, -ENOTSUP,
                          "dimension %s is not supported (only 3, or 4 with time last)",
                          quote(q, v));
        st->r.dim = (unsigned)u;
        return 0;
    case F_ENCODING:
        for (size_t i = 0; i < NELEM(encodings); i++) {
            if (!eq_words(v, encodings[i].s))
                continue;
            if (encodings[i].enc == E_UNSUP)
                return err_at(c, line, -ENOTSUP,
                              "encoding '%s' is not supported (only raw and gzip)",
                              quote(q, v));
            st->r.encoding = (enum trex_nrrd_encoding)encodings[i].enc;
            return 0;
        }
        return err_at(c, line, -EINVAL, "unknown encoding '%s'", quote(q, v));
    case F_ENDIAN:
        if (eq_words(v, "little"))
            st->r.big_endian = 0;
        else if (eq_words(v, "big"))
            st->r.big_endian = 1;
        else
            return err_at(c, line, -EINVAL, "bad endian '%s' (want little or big)",
                          quote(q, v));
        return 0;
    case F_SPACE:
        for (size_t i = 0; i < NELEM(spaces); i++)
            if (eq_words(v, spaces[i].s)) {
                if (st->space_dim && st->space_dim != spaces[i].dim)
                    return err_at(c, line, -EINVAL,
                                  "space '%s' contradicts space dimension %u",
                                  quote(q, v), st->space_dim);
                st->space_dim = spaces[i].dim;
                return 0;
            }
        return err_at(c, line, -EINVAL, "unknown space '%s'", quote(q, v));
    case F_SPACEDIM:
        rc = parse_u64(v, &u);
        if (rc < 0 || u == 0 || u > 64)
            return err_at(c, line, -EINVAL, "bad space dimension '%s'", quote(q, v));
        if (st->space_dim && st->space_dim != u)
            return err_at(c, line, -EINVAL, "space dimension %u contradicts space (%u)",
                          (unsigned)u, st->space_dim);
        st->space_dim = (unsigned)u;
        return 0;
    case F_DATAFILE:
        return parse_datafile(c, line, v, &st->r);
    case F_LINESKIP:
        return parse_skip(c, line, f, v, &st->r.line_skip);
    case F_BYTESKIP:
        return parse_skip(c, line, f, v, &st->r.byte_skip);
    case F_SIZES: /* per-axis fields: later, once the dimension is known */
    case F_SPACINGS:
    case F_DIRS:
    case F_ORIGIN:
    case F_KINDS:
    case F_COUNT:
        break;
    }
    return 0;
}

static int parse_sizes(const struct ctx *c, struct state *st)
{
    unsigned line = st->seen[F_SIZES], dim = st->r.dim, k = count_toks(st->val[F_SIZES]);
    const char *s = st->val[F_SIZES].p, *end = s + st->val[F_SIZES].n;
    char q[QCAP];
    struct sl t;
    uint64_t total;

    if (k != dim)
        return err_at(c, line, -EINVAL, "sizes: %u value%s for dimension %u", k,
                      k == 1 ? "" : "s", dim);
    for (unsigned a = 0; a < dim; a++) {
        int rc;
        next_tok(&s, end, &t);
        rc = parse_u64(t, &st->r.sizes[a]);
        if (rc == -EOVERFLOW || (rc == 0 && st->r.sizes[a] > TREX_NRRD_MAX_AXIS))
            return err_at(c, line, -EOVERFLOW, "size '%s' of axis %u is too large (max 2^31)",
                          quote(q, t), a);
        if (rc < 0)
            return err_at(c, line, -EINVAL, "bad size '%s' of axis %u", quote(q, t), a);
        if (st->r.sizes[a] == 0)
            return err_at(c, line, -EINVAL, "size of axis %u is 0", a);
    }
    if (dim == 3)
        st->r.sizes[3] = 1;
    total = trex_dtype_size(st->r.type);
    for (unsigned a = 0; a < dim; a++)
        if (__builtin_mul_overflow(total, st->r.sizes[a], &total))
            return err_at(c, line, -EOVERFLOW, "sizes '%s': data size overflows 64 bits",
                          quote(q, st->val[F_SIZES]));
    return 0;
}

static int parse_spacings(const struct ctx *c, struct state *st)
{
    unsigned line = st->seen[F_SPACINGS], dim = st->r.dim, k = count_toks(st->val[F_SPACINGS]);
    const char *s = st->val[F_SPACINGS].p, *end = s + st->val[F_SPACINGS].n;
    char q[QCAP];
    struct sl t;

    if (k != dim)
        return err_at(c, line, -EINVAL, "spacings: %u value%s for dimension %u", k,
                      k == 1 ? "" : "s", dim);
    for (unsigned a = 0; a < dim; a++) {
        double d;
        int rc;
        next_tok(&s, end, &t);
        rc = parse_dbl(t, &d);
        if (rc == -ERANGE)
            return err_at(c, line, -EINVAL, "spacing '%s' of axis %u is out of range",
                          quote(q, t), a);
        if (rc < 0)
            return err_at(c, line, -EINVAL, "bad spacing '%s' of axis %u", quote(q, t), a);
        if (a == 3) /* time: anything, nan included */
            continue;
        if (!isfinite(d) || d <= 0)
            return err_at(c, line, -EINVAL,
                          "spacing '%s' of axis %u must be finite and positive",
                          quote(q, t), a);
        st->r.spacing[a] = d;
    }
    return 0;
}

/* The dimension of the space vectors, from "space"/"space dimension" or
 * else from the first vector seen (*sd == 0 until then). */
static int check_sd(const struct ctx *c, unsigned line, const char *what, unsigned nc,
                    unsigned *sd)
{
    if (*sd == 0)
        *sd = nc;
    if (nc != *sd)
        return err_at(c, line, -EINVAL, "%s: vector with %u components in a %u-D space",
                      what, nc, *sd);
    if (nc != 3 && nc != 4)
        return err_at(c, line, -ENOTSUP, "%s: %u-D space is not supported (only 3-D)",
                      what, nc);
    return 0;
}

static int parse_dirs(const struct ctx *c, struct state *st, unsigned *sd)
{
    unsigned line = st->seen[F_DIRS], dim = st->r.dim, a = 0;
    const char *s = st->val[F_DIRS].p, *end = s + st->val[F_DIRS].n;
    const char *what = "space directions";
    char q[QCAP];

    for (;; a++) {
        double comp[MAX_COMP];
        unsigned nc;
        struct sl t;
        int rc;

        while (s < end && is_ws(*s))
            s++;
        if (s == end)
            break;
        if (a == dim)
            return err_at(c, line, -EINVAL, "%s: more than %u entries", what, dim);
        if (*s != '(') {
            const char *b = s;
            while (s < end && !is_ws(*s) && *s != '(')
                s++;
            t = (struct sl){b, (size_t)(s - b)};
            if (!eq_words(t, "none"))
                return err_at(c, line, -EINVAL, "%s: expected '(' or 'none', got '%s'",
                              what, quote(q, t));
            if (a < 3)
                return err_at(c, line, -ENOTSUP,
                              "%s: axis %u is not spatial ('none'); only 3-D volumes, "
                              "or 4-D with time as the last axis, are supported",
                              what, a);
            continue;
        }
        rc = parse_vec(c, line, what, &s, end, comp, &nc);
        if (rc < 0)
            return rc;
        rc = check_sd(c, line, what, nc, sd);
        if (rc < 0)
            return rc;
        if (a < 3) {
            /* the first three components are the spatial ones; a 4-D
             * (…-time) space adds time as the last */
            double norm = hypot(hypot(comp[0], comp[1]), comp[2]);
            if (!isfinite(norm) || norm <= 0)
                return err_at(c, line, -EINVAL,
                              "%s: vector of axis %u has length %g (must be finite "
                              "and positive)",
                              what, a, norm);
            for (unsigned j = 0; j < 3; j++)
                st->r.direction[3 * j + a] = comp[j] / norm;
            st->r.spacing[a] = norm;
        }
    }
    if (a != dim)
        return err_at(c, line, -EINVAL, "%s: %u entr%s for dimension %u", what, a,
                      a == 1 ? "y" : "ies", dim);
    return 0;
}

static int parse_origin(const struct ctx *c, struct state *st, unsigned *sd)
{
    unsigned line = st->seen[F_ORIGIN], nc;
    const char *s = st->val[F_ORIGIN].p, *end = s + st->val[F_ORIGIN].n;
    const char *what = "space origin";
    double comp[MAX_COMP];
    int rc;

    if (s == end || *s != '(')
        return err_at(c, line, -EINVAL, "%s: expected '(x,y,z)'", what);
    rc = parse_vec(c, line, what, &s, end, comp, &nc);
    if (rc < 0)
        return rc;
    while (s < end && is_ws(*s))
        s++;
    if (s != end)
        return err_at(c, line, -EINVAL, "%s: junk after the vector", what);
    rc = check_sd(c, line, what, nc, sd);
    if (rc < 0)
        return rc;
    for (unsigned i = 0; i < 3; i++)
        st->r.origin[i] = comp[i];
    return 0;
}

static int parse_kinds(const struct ctx *c, struct state *st)
{
    static const char *const spatial[] = {"domain", "space", "none", "???"};
    unsigned line = st->seen[F_KINDS], dim = st->r.dim, k = count_toks(st->val[F_KINDS]);
    const char *s = st->val[F_KINDS].p, *end = s + st->val[F_KINDS].n;
    char q[QCAP];
    struct sl t;

    if (k != dim)
        return err_at(c, line, -EINVAL, "kinds: %u value%s for dimension %u", k,
                      k == 1 ? "" : "s", dim);
    for (unsigned a = 0; a < dim && a < 3; a++) {
        int ok = 0;
        next_tok(&s, end, &t);
        for (size_t i = 0; i < NELEM(spatial); i++)
            ok |= eq_words(t, spatial[i]);
        if (!ok)
            return err_at(c, line, -ENOTSUP,
                          "kinds: axis %u is '%s', not spatial; only scalar 3-D volumes, "
                          "or 4-D with time as the last axis, are supported",
                          a, quote(q, t));
    }
    return 0;
}

/* ---- the header ------------------------------------------------------ */

/* One "field: value" line (not a comment, not empty, NUL-free). */
static int parse_line(const struct ctx *c, unsigned line, const char *p, size_t n,
                      struct state *st)
{
    const char *colon = memchr(p, ':', n);
    char key[24], q[QCAP];
    size_t kl = 0, kn;
    int toolong = 0;
    enum fid f = F_IGNORED;
    int known = 0;
    struct sl v;

    if (!colon)
        return err_at(c, line, -EINVAL, "no ':' in '%s'", quote(q, (struct sl){p, n}));
    kn = (size_t)(colon - p);
    if (kn + 1 < n && colon[1] == '=')
        return 0; /* "key:=value" */
    for (size_t i = 0; i < kn; i++) {
        if (is_ws(p[i]))
            continue;
        if (kl + 1 < sizeof key)
            key[kl++] = lower(p[i]);
        else
            toolong = 1;
    }
    key[kl] = '\0';
    for (size_t i = 0; !toolong && i < NELEM(fields); i++)
        if (!strcmp(key, fields[i].key)) {
            f = fields[i].id;
            known = 1;
            break;
        }
    if (!known) {
        /* a key/value pair whose key contains ':' */
        for (size_t i = kn + 1; i + 1 < n; i++)
            if (p[i] == ':' && p[i + 1] == '=')
                return 0;
        return err_at(c, line, -EINVAL, "unknown field '%s'",
                      quote(q, trim(p, kn)));
    }
    if (f == F_IGNORED)
        return 0;
    if (st->seen[f])
        return err_at(c, line, -EINVAL, "duplicate field '%s' (first on line %u)",
                      field_name[f], st->seen[f]);
    st->seen[f] = line;
    v = trim(colon + 1, n - kn - 1);
    if (v.n == 0)
        return err_at(c, line, -EINVAL, "field '%s' has no value", field_name[f]);
    st->val[f] = v;
    return parse_now(c, line, f, v, st);
}

static int bad_magic(const struct ctx *c)
{
    return err_at(c, 0, -EINVAL, "not a NRRD file (first line is not NRRD0001..NRRD0005)");
}

int trex_nrrd_parse(const char *buf, size_t len, int at_eof, const char *name,
                    struct trex_nrrd *out, struct trex_err *e)
{
    static const enum fid required[] = {F_TYPE, F_DIMENSION, F_SIZES, F_ENCODING};
    struct ctx c = {name ? name : "(nrrd)", e};
    struct state st;
    size_t off = 0;
    unsigned line = 0, sd;
    int rc;

    memset(&st, 0, sizeof st);
    for (int i = 0; i < 3; i++)
        st.r.spacing[i] = 1;
    trex_direction_identity(st.r.direction);
    st.r.sizes[3] = 1;

    if (!out || (!buf && len))
        return err_at(&c, 0, -EINVAL, "no header to parse");
    if (len == 0)
        return err_at(&c, 0, -EINVAL, "empty file, not a NRRD file");
    /* garbage gets "not NRRD" rather than "not terminated" */
    if (memcmp(buf, "NRRD000", len < 7 ? len : 7) != 0 ||
        (len > 7 && (buf[7] < '1' || buf[7] > '5')))
        return bad_magic(&c);

    for (;;) {
        const char *p = buf + off, *nl;
        size_t n, adv;

        if (off == len) {
            if (!at_eof)
                return err_at(&c, 0, -EINVAL,
                              "header too long or not terminated (no blank line in "
                              "the first %zu bytes)",
                              len);
            break;
        }
        nl = memchr(p, '\n', len - off);
        if (nl) {
            n = (size_t)(nl - p);
            adv = n + 1;
        } else {
            if (!at_eof)
                return err_at(&c, 0, -EINVAL,
                              "header too long or not terminated (no blank line in "
                              "the first %zu bytes)",
                              len);
            n = adv = len - off;
        }
        line++;
        off += adv;
        if (memchr(p, '\0', n))
            return err_at(&c, line, -EINVAL, "NUL byte in the header");
        if (n && p[n - 1] == '\r')
            n--;
        if (line == 1) {
            if (n != 8)
                return bad_magic(&c);
            continue;
        }
        if (n == 0)
            break; /* the blank line */
        if (p[0] == '#')
            continue;
        rc = parse_line(&c, line, p, n, &st);
        if (rc < 0)
            return rc;
    }
    st.r.header_bytes = off;

    for (size_t i = 0; i < NELEM(required); i++)
        if (!st.seen[required[i]])
            return err_at(&c, 0, -EINVAL, "missing required field '%s'",
                          field_name[required[i]]);
    if (trex_dtype_size(st.r.type) > 1 && !st.seen[F_ENDIAN])
        return err_at(&c, 0, -EINVAL, "missing field 'endian' (required for type %s)",
                      trex_dtype_name(st.r.type));
    rc = parse_sizes(&c, &st);
    if (rc < 0)
        return rc;
    if (st.seen[F_SPACINGS] && st.seen[F_DIRS])
        return err_at(&c, st.seen[F_SPACINGS] > st.seen[F_DIRS] ? st.seen[F_SPACINGS]
                                                                  : st.seen[F_DIRS],
                      -EINVAL, "both 'spacings' and 'space directions' given");
    if (st.seen[F_SPACINGS] && (rc = parse_spacings(&c, &st)) < 0)
        return rc;
    sd = st.space_dim;
    if (st.seen[F_DIRS] && (rc = parse_dirs(&c, &st, &sd)) < 0)
        return rc;
    struct trex_err why;
    if (st.seen[F_DIRS] && trex_direction_check(st.r.direction, &why) < 0)
        return err_at(&c, st.seen[F_DIRS], -ENOTSUP, "space directions: %s", why.msg);
    if (st.seen[F_ORIGIN] && (rc = parse_origin(&c, &st, &sd)) < 0)
        return rc;
    if (st.seen[F_KINDS] && (rc = parse_kinds(&c, &st)) < 0)
        return rc;
    *out = st.r;
    return 0;
}
