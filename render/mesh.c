/* Embedded opaque geometry (TRex's "embedded geometry"): triangle meshes
 * from PLY (ASCII and binary, either byte order) and Wavefront OBJ, parsed
 * from a buffer (render/ opens no files), and drawn on the CPU into a
 * frame's depth and colour: the depth of a pixel is where its own camera
 * ray (trex_camera_ray) meets the nearest triangle, so the renderers stop
 * exactly there on every brick.  Parsers take any bytes: a bad file is one
 * message naming it, never a crash (tests/fuzz_mesh.c). */
#include "trex_render.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MESH_MAX_VERTS (1u << 28)
#define MESH_MAX_TRIS (1u << 28)
#define POLY_MAX 4096 /* vertices of one face */

void trex_mesh_free(struct trex_mesh *m)
{
    if (!m)
        return;
    free(m->v);
    free(m->c);
    free(m->t);
    memset(m, 0, sizeof *m);
}

/* Room for n more triangles. */
static int tris_grow(struct trex_mesh *m, size_t *cap, size_t n)
{
    if (m->nt + n <= *cap)
        return 0;
    if (m->nt + n > MESH_MAX_TRIS)
        return -E2BIG;
    size_t c = *cap ? *cap : 1024;
    while (c < m->nt + n)
        c *= 2;
    uint32_t *t = realloc(m->t, c * 3 * sizeof *t);
    if (!t)
        return -ENOMEM;
    m->t = t;
    *cap = c;
    return 0;
}

/* A polygon of k vertex indices as a fan of k - 2 triangles. */
static int add_polygon(struct trex_mesh *m, size_t *cap, const uint32_t *idx, size_t k)
{
    if (k < 3)
        return 0; /* a point or an edge: nothing to draw */
    int r = tris_grow(m, cap, k - 2);
    if (r < 0)
        return r;
    for (size_t i = 1; i + 1 < k; i++) {
        uint32_t *t = m->t + 3 * m->nt++;
        t[0] = idx[0], t[1] = idx[i], t[2] = idx[i + 1];
    }
    return 0;
}

static void bounds(struct trex_mesh *m)
{
    for (int a = 0; a < 3; a++)
        m->lo[a] = INFINITY, m->hi[a] = -INFINITY;
    for (size_t i = 0; i < m->nv; i++)
        for (int a = 0; a < 3; a++) {
            double x = m->v[3 * i + a];
            m->lo[a] = x < m->lo[a] ? x : m->lo[a];
            m->hi[a] = x > m->hi[a] ? x : m->hi[a];
        }
}

/* ---- OBJ ------------------------------------------------------------------ */

/* The next line of buf as [*s, *e), past it in *pos; 0 at the end. */
static int next_line(const char *buf, size_t len, size_t *pos, const char **s, const char **e)
{
    if (*pos >= len)
        return 0;
    const char *p = buf + *pos, *end = buf + len;
    const char *nl = memchr(p, '\n', (size_t)(end - p));
    *s = p;
    *e = nl ? nl : end;
    *pos = (size_t)((nl ? nl + 1 : end) - buf);
    return 1;
}

/* A double at *p (skipping blanks), before e; advances *p.  0 or -1. */
static int num(const char **p, const char *e, double *out)
{
    const char *q = *p;
    while (q < e && (*q == ' ' || *q == '\t' || *q == '\r'))
        q++;
    char tmp[64];
    size_t n = 0;
    while (q + n < e && n < sizeof tmp - 1 && !isspace((unsigned char)q[n]))
        n++;
    if (!n || n == sizeof tmp - 1)
        return -1;
    memcpy(tmp, q, n);
    tmp[n] = 0;
    char *end;
    *out = strtod(tmp, &end);
    if (*end && *end != '/')
        return -1;
    /* a face's "i/t/n": the index is the part before '/' */
    *p = q + n;
    return 0;
}

static int parse_obj(const char *buf, size_t len, const char *name, struct trex_mesh *m,
                     struct trex_err *e)
{
    size_t pos = 0, vcap = 0, tcap = 0, lineno = 0;
    const char *s, *end;
    uint32_t *poly = malloc(POLY_MAX * sizeof *poly);
    int colours = -1; /* unknown; then 0 or 1 for every vertex */
    int r = 0;
    if (!poly)
        return trex_err_set(e, -ENOMEM, "out of memory");
    while (r == 0 && next_line(buf, len, &pos, &s, &end)) {
        lineno++;
        while (s < end && (*s == ' ' || *s == '\t'))
            s++;
        if (end - s >= 2 && s[0] == 'v' && (s[1] == ' ' || s[1] == '\t')) {
            const char *p = s + 1;
            double x[7];
            int n = 0;
            while (n < 7 && num(&p, end, &x[n]) == 0)
                n++;
            while (p < end && isspace((unsigned char)*p))
                p++;
            if (n < 3 || n == 5 || p < end) {
                r = trex_err_set(e, -EINVAL, "%s: line %zu: a vertex needs x y z [w] or x y z r g b",
                                 name, lineno);
                break;
            }
            int col = n >= 6;
            if (colours < 0)
                colours = col;
            if (m->nv >= MESH_MAX_VERTS) {
                r = trex_err_set(e, -E2BIG, "%s: more than %u vertices", name, MESH_MAX_VERTS);
                break;
            }
            if (m->nv == vcap) {
                size_t c = vcap ? vcap * 2 : 1024;
                float *v = realloc(m->v, c * 3 * sizeof *v);
                if (v)
                    m->v = v;
                float *cc = v ? realloc(m->c, c * 3 * sizeof *cc) : NULL;
                if (cc)
                    m->c = cc;
                if (!v || !cc) {
                    r = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
                    break;
                }
                vcap = c;
            }
            for (int a = 0; a < 3; a++) {
                if (!isfinite(x[a]) || fabs(x[a]) > 1e30) {
                    r = trex_err_set(e, -EINVAL, "%s: line %zu: a coordinate is not a finite number",
                                     name, lineno);
                    break;
                }
                m->v[3 * m->nv + a] = (float)x[a];
                double cv = col ? x[3 + a] : 0.8;
                m->c[3 * m->nv + a] = (float)(cv > 0 ? (cv < 1 ? cv : 1) : 0);
            }
            colours &= col;
            m->nv++;
        } else if (end - s >= 2 && s[0] == 'f' && (s[1] == ' ' || s[1] == '\t')) {
            const char *p = s + 1;
            size_t k = 0;
            double x;
            while (num(&p, end, &x) == 0) {
                /* 1-based, or negative: relative to the vertices so far */
                double i = x < 0 ? (double)m->nv + x : x - 1;
                if (x != floor(x) || x == 0 || !(i >= 0 && i < (double)m->nv)) {
                    r = trex_err_set(e, -EINVAL, "%s: line %zu: face index %g is not one of the "
                                                 "%zu vertices before it",
                                     name, lineno, x, m->nv);
                    break;
                }
                if (k == POLY_MAX) {
                    r = trex_err_set(e, -EINVAL, "%s: line %zu: a face of more than %d vertices",
                                     name, lineno, POLY_MAX);
                    break;
                }
                poly[k++] = (uint32_t)i;
            }
            while (r == 0 && p < end && isspace((unsigned char)*p))
                p++;
            if (r == 0 && p < end)
                r = trex_err_set(e, -EINVAL, "%s: line %zu: a face is vertex indices", name, lineno);
            if (r == 0 && (r = add_polygon(m, &tcap, poly, k)) < 0)
                trex_err_set(e, r, "%s: %s", name, r == -E2BIG ? "too many triangles" : "out of memory");
        }
        /* vn, vt, o, g, s, usemtl, mtllib, comments: not needed */
    }
    free(poly);
    if (r == 0 && colours != 1) { /* no colours, or not for every vertex: the default */
        free(m->c);
        m->c = NULL;
    }
    return r;
}

/* ---- PLY ------------------------------------------------------------------ */

enum ply_type { P_NONE, P_I8, P_U8, P_I16, P_U16, P_I32, P_U32, P_F32, P_F64 };

static enum ply_type ply_type(const char *s)
{
    static const struct {
        const char *n;
        enum ply_type t;
    } names[] = {{"char", P_I8},    {"int8", P_I8},     {"uchar", P_U8},    {"uint8", P_U8},
                 {"short", P_I16},  {"int16", P_I16},   {"ushort", P_U16},  {"uint16", P_U16},
                 {"int", P_I32},    {"int32", P_I32},   {"uint", P_U32},    {"uint32", P_U32},
                 {"float", P_F32},  {"float32", P_F32}, {"double", P_F64},  {"float64", P_F64}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!strcmp(s, names[i].n))
            return names[i].t;
    return P_NONE;
}

static size_t ply_size(enum ply_type t)
{
    static const size_t sz[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
    return sz[t];
}

#define PLY_MAX_PROPS 64
#define PLY_MAX_ELEMS 16
struct ply_prop {
    char name[64];
    enum ply_type type, count; /* count != P_NONE: a list */
};
struct ply_elem {
    char name[64];
    uint64_t n;
    struct ply_prop prop[PLY_MAX_PROPS];
    int nprop;
};

/* A reader over the body: binary (either byte order) or ASCII tokens. */
struct ply_in {
    const unsigned char *p, *end;
    int ascii, big;
};

static int ply_read(struct ply_in *in, enum ply_type t, double *out)
{
    if (in->ascii) {
        while (in->p < in->end && isspace(*in->p))
            in->p++;
        char tmp[64];
        size_t n = 0;
        while (in->p + n < in->end && n < sizeof tmp - 1 && !isspace(in->p[n]))
            n++;
        if (!n || n == sizeof tmp - 1)
            return -1;
        memcpy(tmp, in->p, n);
        tmp[n] = 0;
        char *e;
        *out = strtod(tmp, &e);
        if (*e)
            return -1;
        in->p += n;
        return 0;
    }
    size_t sz = ply_size(t);
    if ((size_t)(in->end - in->p) < sz)
        return -1;
    unsigned char b[8];
    for (size_t i = 0; i < sz; i++)
        b[i] = in->p[in->big ? sz - 1 - i : i];
    in->p += sz;
    switch (t) {
    case P_I8: *out = (int8_t)b[0]; break;
    case P_U8: *out = b[0]; break;
    case P_I16: { int16_t v; memcpy(&v, b, 2); *out = v; break; }
    case P_U16: { uint16_t v; memcpy(&v, b, 2); *out = v; break; }
    case P_I32: { int32_t v; memcpy(&v, b, 4); *out = v; break; }
    case P_U32: { uint32_t v; memcpy(&v, b, 4); *out = v; break; }
    case P_F32: { float v; memcpy(&v, b, 4); *out = v; break; }
    case P_F64: { double v; memcpy(&v, b, 8); *out = v; break; }
    default: return -1;
    }
    return 0;
}

static int parse_ply(const char *buf, size_t len, const char *name, struct trex_mesh *m,
                     struct trex_err *e)
{
    struct ply_elem el[PLY_MAX_ELEMS];
    int nel = 0, ascii = 0, big = 0, have_format = 0;
    size_t pos = 0;
    const char *s, *end;
    next_line(buf, len, &pos, &s, &end); /* "ply" */
    for (;;) {
        if (!next_line(buf, len, &pos, &s, &end))
            return trex_err_set(e, -EINVAL, "%s: the PLY header has no end_header", name);
        char line[256];
        size_t n = (size_t)(end - s) < sizeof line - 1 ? (size_t)(end - s) : sizeof line - 1;
        memcpy(line, s, n);
        line[n] = 0;
        line[strcspn(line, "\r")] = 0;
        char w[4][64] = {{0}};
        int nw = sscanf(line, "%63s %63s %63s %63s", w[0], w[1], w[2], w[3]);
        if (nw <= 0 || !strcmp(w[0], "comment") || !strcmp(w[0], "obj_info"))
            continue;
        if (!strcmp(w[0], "end_header"))
            break;
        if (!strcmp(w[0], "format") && nw >= 2) {
            ascii = !strcmp(w[1], "ascii");
            big = !strcmp(w[1], "binary_big_endian");
            if (!ascii && !big && strcmp(w[1], "binary_little_endian"))
                return trex_err_set(e, -EINVAL, "%s: unknown PLY format '%s'", name, w[1]);
            have_format = 1;
        } else if (!strcmp(w[0], "element") && nw == 3) {
            char *x;
            unsigned long long c = strtoull(w[2], &x, 10);
            if (nel == PLY_MAX_ELEMS || *x || w[2][0] == '-')
                return trex_err_set(e, -EINVAL, "%s: bad PLY element line '%s'", name, line);
            el[nel] = (struct ply_elem){.n = c};
            snprintf(el[nel].name, sizeof el[nel].name, "%s", w[1]);
            nel++;
        } else if (!strcmp(w[0], "property") && nel > 0) {
            struct ply_elem *E = &el[nel - 1];
            if (E->nprop == PLY_MAX_PROPS)
                return trex_err_set(e, -EINVAL, "%s: too many PLY properties", name);
            struct ply_prop *P = &E->prop[E->nprop];
            *P = (struct ply_prop){0};
            if (!strcmp(w[1], "list") && nw == 4) {
                char w5[64] = "";
                if (sscanf(line, "%*s %*s %*s %*s %63s", w5) != 1)
                    return trex_err_set(e, -EINVAL, "%s: bad PLY list property '%s'", name, line);
                P->count = ply_type(w[2]);
                P->type = ply_type(w[3]);
                snprintf(P->name, sizeof P->name, "%s", w5);
                if (P->count == P_NONE || P->count == P_F32 || P->count == P_F64)
                    return trex_err_set(e, -EINVAL, "%s: bad PLY list count type '%s'", name, w[2]);
            } else if (nw == 3) {
                P->type = ply_type(w[1]);
                snprintf(P->name, sizeof P->name, "%s", w[2]);
            }
            if (P->type == P_NONE)
                return trex_err_set(e, -EINVAL, "%s: bad PLY property '%s'", name, line);
            E->nprop++;
        } else
            return trex_err_set(e, -EINVAL, "%s: unexpected PLY header line '%s'", name, line);
    }
    if (!have_format)
        return trex_err_set(e, -EINVAL, "%s: the PLY header has no format line", name);
    struct ply_in in = {(const unsigned char *)buf + pos, (const unsigned char *)buf + len, ascii,
                        big};
    size_t tcap = 0;
    uint32_t *poly = malloc(POLY_MAX * sizeof *poly);
    if (!poly)
        return trex_err_set(e, -ENOMEM, "out of memory");
    int r = 0, have_vertices = 0;
    for (int k = 0; r == 0 && k < nel; k++) {
        struct ply_elem *E = &el[k];
        int vert = !strcmp(E->name, "vertex"), face = !strcmp(E->name, "face");
        int ix[3] = {-1, -1, -1}, ic[3] = {-1, -1, -1}, il = -1;
        for (int j = 0; j < E->nprop; j++) {
            const char *pn = E->prop[j].name;
            for (int a = 0; a < 3; a++) {
                static const char *const xyz[] = {"x", "y", "z"}, *const rgb[] = {"red", "green", "blue"};
                if (!strcmp(pn, xyz[a]) && E->prop[j].count == P_NONE)
                    ix[a] = j;
                if (!strcmp(pn, rgb[a]) && E->prop[j].count == P_NONE)
                    ic[a] = j;
            }
            if ((!strcmp(pn, "vertex_indices") || !strcmp(pn, "vertex_index")) &&
                E->prop[j].count != P_NONE)
                il = j;
        }
        /* every row takes at least a byte (binary) or two (ASCII): a count
         * the rest of the file cannot hold is a lie, refused before
         * anything is allocated for it */
        if (E->n > (uint64_t)(in.end - in.p) / (ascii ? 2 : 1) + 1 && E->nprop > 0) {
            r = trex_err_set(e, -EINVAL, "%s: PLY element '%s' claims %llu rows, more than the "
                                         "file holds",
                             name, E->name, (unsigned long long)E->n);
            break;
        }
        if (vert) {
            if (ix[0] < 0 || ix[1] < 0 || ix[2] < 0) {
                r = trex_err_set(e, -EINVAL, "%s: PLY vertices have no x, y and z", name);
                break;
            }
            if (E->n > MESH_MAX_VERTS || have_vertices) {
                r = trex_err_set(e, -E2BIG, "%s: bad PLY vertex element", name);
                break;
            }
            have_vertices = 1;
            m->nv = (size_t)E->n;
            m->v = malloc((m->nv ? m->nv : 1) * 3 * sizeof *m->v);
            int col = ic[0] >= 0 && ic[1] >= 0 && ic[2] >= 0;
            if (col)
                m->c = malloc((m->nv ? m->nv : 1) * 3 * sizeof *m->c);
            if (!m->v || (col && !m->c)) {
                r = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
                break;
            }
        }
        /* (an element without properties has rows of nothing: none to read,
         * however many it claims -- fuzz_mesh found it looping for ever) */
        for (uint64_t row = 0; r == 0 && E->nprop > 0 && row < E->n; row++)
            for (int j = 0; r == 0 && j < E->nprop; j++) {
                const struct ply_prop *P = &E->prop[j];
                double x;
                if (P->count == P_NONE) {
                    if (ply_read(&in, P->type, &x) < 0) {
                        r = -1;
                        break;
                    }
                    if (vert) {
                        for (int a = 0; a < 3; a++) {
                            if (j == ix[a]) {
                                if (!isfinite(x) || fabs(x) > 1e30) {
                                    r = trex_err_set(e, -EINVAL, "%s: vertex %llu: a coordinate is "
                                                                 "not a finite number",
                                                     name, (unsigned long long)row);
                                    break;
                                }
                                m->v[3 * row + a] = (float)x;
                            }
                            if (j == ic[a] && m->c) {
                                double c = P->type == P_F32 || P->type == P_F64 ? x : x / 255;
                                m->c[3 * row + a] = (float)(c > 0 ? (c < 1 ? c : 1) : 0);
                            }
                        }
                    }
                    continue;
                }
                double cnt;
                if (ply_read(&in, P->count, &cnt) < 0 || !(cnt >= 0) || cnt != floor(cnt) ||
                    cnt > 1e9) {
                    r = -1;
                    break;
                }
                size_t kk = (size_t)cnt;
                if (face && j == il && kk > POLY_MAX) {
                    r = trex_err_set(e, -EINVAL, "%s: face %llu has more than %d vertices", name,
                                     (unsigned long long)row, POLY_MAX);
                    break;
                }
                for (size_t q = 0; q < kk; q++) {
                    if (ply_read(&in, P->type, &x) < 0) {
                        r = -1;
                        break;
                    }
                    if (face && j == il) {
                        if (!(x >= 0 && x < (double)m->nv) || x != floor(x)) {
                            r = trex_err_set(e, -EINVAL, "%s: face %llu: index %g is not one of "
                                                         "the %zu vertices",
                                             name, (unsigned long long)row, x, m->nv);
                            break;
                        }
                        poly[q] = (uint32_t)x;
                    }
                }
                if (r == 0 && face && j == il && (r = add_polygon(m, &tcap, poly, kk)) < 0)
                    trex_err_set(e, r, "%s: %s", name,
                                 r == -E2BIG ? "too many triangles" : "out of memory");
            }
        if (r == -1)
            r = trex_err_set(e, -EINVAL, "%s: the PLY data ends early or holds a bad value (element "
                                         "'%s')",
                             name, E->name);
        if (r == 0 && face && il < 0)
            r = trex_err_set(e, -EINVAL, "%s: PLY faces have no vertex_indices", name);
        if (r == 0 && face && !have_vertices && E->n)
            r = trex_err_set(e, -EINVAL, "%s: PLY faces come before the vertices", name);
    }
    free(poly);
    return r;
}

int trex_mesh_parse(const char *buf, size_t len, const char *name, struct trex_mesh *m,
                    struct trex_err *e)
{
    memset(m, 0, sizeof *m);
    int r = len >= 4 && !memcmp(buf, "ply", 3) && (buf[3] == '\n' || buf[3] == '\r')
                ? parse_ply(buf, len, name, m, e)
                : parse_obj(buf, len, name, m, e);
    if (r == 0 && !m->nt)
        r = trex_err_set(e, -EINVAL, "%s: no triangles (a PLY or OBJ mesh with faces)", name);
    if (r < 0) {
        trex_mesh_free(m);
        return r;
    }
    bounds(m);
    return 0;
}

/* ---- drawing ---------------------------------------------------------------- */

static inline double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void cross3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* One triangle (world corners p[3], colours c[3]) into the buffers: its
 * screen box from the corners' projections (the whole image when a corner
 * is behind the eye), then for every pixel centre in it the pixel's own
 * ray against the triangle's plane, kept where the hit lies inside the
 * triangle (barycentric, edges included) and is nearer than what is
 * there. */
static void draw_tri(const struct trex_camera *cam, double p[3][3], float c[3][3],
                     float *depth, float *rgba)
{
    double e1[3], e2[3], n[3];
    for (int a = 0; a < 3; a++)
        e1[a] = p[1][a] - p[0][a], e2[a] = p[2][a] - p[0][a];
    cross3(e1, e2, n);
    double nn = dot3(n, n);
    if (!(nn > 0))
        return; /* degenerate */
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    int all = 0;
    for (int i = 0; i < 3; i++) {
        double px, py;
        if (!trex_camera_project(cam, p[i], &px, &py)) {
            all = 1;
            break;
        }
        x0 = fmin(x0, px), x1 = fmax(x1, px), y0 = fmin(y0, py), y1 = fmax(y1, py);
    }
    int32_t W = (int32_t)cam->width, H = (int32_t)cam->height;
    if (!all && (x1 < -1 || y1 < -1 || x0 > W || y0 > H))
        return;
    /* (clamped before the conversion: a corner far off screen projects to
     * billions of pixels, fuzz_mesh's fourth find) */
    int32_t ix0 = all ? 0 : (int32_t)fmin(W - 1, fmax(0, floor(x0)));
    int32_t iy0 = all ? 0 : (int32_t)fmin(H - 1, fmax(0, floor(y0)));
    int32_t ix1 = all ? W - 1 : (int32_t)fmax(0, fmin(W - 1, ceil(x1)));
    int32_t iy1 = all ? H - 1 : (int32_t)fmax(0, fmin(H - 1, ceil(y1)));
    /* barycentrics of a point q in the plane: solve with the Gram matrix */
    double d11 = dot3(e1, e1), d12 = dot3(e1, e2), d22 = dot3(e2, e2);
    double den = d11 * d22 - d12 * d12;
    if (!(den > 0))
        return;
    double rn = 1 / sqrt(nn);
    for (int32_t y = iy0; y <= iy1; y++)
        for (int32_t x = ix0; x <= ix1; x++) {
            double o[3], d[3];
            trex_camera_ray(cam, x, y, o, d);
            double nd = dot3(n, d);
            if (nd == 0)
                continue;
            double w[3] = {p[0][0] - o[0], p[0][1] - o[1], p[0][2] - o[2]};
            double t = dot3(n, w) / nd;
            size_t k = (size_t)y * (size_t)W + (size_t)x;
            if (!((float)t > 0) || !(t < depth[k])) /* (a hit at the eye itself: none) */
                continue;
            double q[3] = {o[0] + t * d[0] - p[0][0], o[1] + t * d[1] - p[0][1],
                           o[2] + t * d[2] - p[0][2]};
            double q1 = dot3(q, e1), q2 = dot3(q, e2);
            double u = (d22 * q1 - d12 * q2) / den, v = (d11 * q2 - d12 * q1) / den;
            const double eps = -1e-9;
            if (!(u >= eps && v >= eps && u + v <= 1 - eps))
                continue;
            depth[k] = (float)t;
            /* two-sided Lambert with the light at the eye */
            double lit = 0.3 + 0.7 * fabs(nd) * rn;
            for (int ch = 0; ch < 3; ch++) {
                /* (the edges' tolerance leaves a weight a hair outside
                 * [0, 1]: the colour is clamped -- fuzz_mesh found one) */
                double col = (1 - u - v) * c[0][ch] + u * c[1][ch] + v * c[2][ch];
                col = col > 0 ? (col < 1 ? col : 1) : 0;
                rgba[4 * k + ch] = (float)(col * (lit < 1 ? lit : 1));
            }
            rgba[4 * k + 3] = 1;
        }
}

void trex_mesh_draw(const struct trex_mesh *m, const float rgb[3], const struct trex_camera *cam,
                    float *depth, float *rgba)
{
    for (size_t i = 0; i < m->nt; i++) {
        double p[3][3];
        float c[3][3];
        for (int k = 0; k < 3; k++) {
            uint32_t v = m->t[3 * i + k];
            for (int a = 0; a < 3; a++) {
                p[k][a] = m->v[3 * v + a];
                c[k][a] = m->c ? m->c[3 * v + a] : rgb[a];
            }
        }
        draw_tri(cam, p, c, depth, rgba);
    }
}

void trex_meshes_draw(const struct trex_mesh *m, unsigned n, const struct trex_camera *cam,
                      float *depth, float *rgba)
{
    size_t np = (size_t)cam->width * cam->height;
    for (size_t k = 0; k < np; k++)
        depth[k] = INFINITY;
    memset(rgba, 0, np * 4 * sizeof *rgba);
    static const float grey[3] = {0.8f, 0.8f, 0.8f};
    for (unsigned i = 0; i < n; i++)
        trex_mesh_draw(&m[i], grey, cam, depth, rgba);
}
