/* Transfer functions: parsing (trex text, ParaView JSON), evaluation and
 * classification tables with opacity correction. */
#include "trex_render.h"

#include <cjson/cJSON.h>
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

double trex_opacity_correct(double alpha, double ratio)
{
    if (!(alpha > 0) || !(ratio > 0))
        return 0; /* also NaN */
    if (alpha >= 1)
        return 1;
    if (isinf(ratio))
        return 1;
    double r = -expm1(ratio * log1p(-alpha));
    return r < 0 ? 0 : r > 1 ? 1 : r;
}

void trex_tf_free(struct trex_tf *tf)
{
    if (!tf)
        return;
    free(tf->color);
    free(tf->alpha);
    memset(tf, 0, sizeof *tf);
}

int trex_tf_default(struct trex_tf *tf, double lo, double hi, double amax)
{
    memset(tf, 0, sizeof *tf);
    tf->color = malloc(2 * sizeof *tf->color);
    tf->alpha = malloc(2 * sizeof *tf->alpha);
    if (!tf->color || !tf->alpha) {
        trex_tf_free(tf);
        return -ENOMEM;
    }
    if (!(hi > lo))
        hi = lo + 1;
    tf->ncolor = tf->nalpha = 2;
    tf->color[0] = (struct trex_tf_color){lo, 0.1, 0.1, 0.1};
    tf->color[1] = (struct trex_tf_color){hi, 1, 1, 1};
    tf->alpha[0] = (struct trex_tf_alpha){lo, 0};
    tf->alpha[1] = (struct trex_tf_alpha){hi, amax};
    return 0;
}

static int cmp_color(const void *a, const void *b)
{
    double x = ((const struct trex_tf_color *)a)->x, y = ((const struct trex_tf_color *)b)->x;
    return x < y ? -1 : x > y;
}

static int cmp_alpha(const void *a, const void *b)
{
    double x = ((const struct trex_tf_alpha *)a)->x, y = ((const struct trex_tf_alpha *)b)->x;
    return x < y ? -1 : x > y;
}

static int push_color(struct trex_tf *tf, size_t *cap, double x, double r, double g, double b)
{
    if (tf->ncolor == *cap) {
        size_t nc = *cap ? 2 * *cap : 16;
        void *p = realloc(tf->color, nc * sizeof *tf->color);
        if (!p)
            return -ENOMEM;
        tf->color = p;
        *cap = nc;
    }
    tf->color[tf->ncolor++] = (struct trex_tf_color){x, r, g, b};
    return 0;
}

static int push_alpha(struct trex_tf *tf, size_t *cap, double x, double a)
{
    if (tf->nalpha == *cap) {
        size_t nc = *cap ? 2 * *cap : 16;
        void *p = realloc(tf->alpha, nc * sizeof *tf->alpha);
        if (!p)
            return -ENOMEM;
        tf->alpha = p;
        *cap = nc;
    }
    tf->alpha[tf->nalpha++] = (struct trex_tf_alpha){x, a};
    return 0;
}

/* Both lists non-empty, finite, in range, sorted (stable for equal x,
 * which makes a step). */
static int finish(struct trex_tf *tf, const char *name, struct trex_err *e)
{
    if (!tf->ncolor && !tf->nalpha)
        return trex_err_set(e, -EINVAL, "%s: no colour or opacity points", name);
    for (size_t i = 0; i < tf->ncolor; i++) {
        const struct trex_tf_color *c = &tf->color[i];
        if (!isfinite(c->x) || !(c->r >= 0 && c->r <= 1 && c->g >= 0 && c->g <= 1 && c->b >= 0 &&
                                 c->b <= 1))
            return trex_err_set(e, -EINVAL,
                                "%s: colour point %zu (%g: %g %g %g) is not finite or not in [0, 1]", name,
                                i, c->x, c->r, c->g, c->b);
    }
    for (size_t i = 0; i < tf->nalpha; i++)
        if (!isfinite(tf->alpha[i].x) || !(tf->alpha[i].a >= 0 && tf->alpha[i].a <= 1))
            return trex_err_set(e, -EINVAL, "%s: opacity point %zu (%g: %g) is not in [0, 1]", name,
                                i, tf->alpha[i].x, tf->alpha[i].a);
    /* insertion sort keeps equal x in file order (a step) */
    for (size_t i = 1; i < tf->ncolor; i++)
        for (size_t j = i; j > 0 && cmp_color(&tf->color[j - 1], &tf->color[j]) > 0; j--) {
            struct trex_tf_color t = tf->color[j];
            tf->color[j] = tf->color[j - 1];
            tf->color[j - 1] = t;
        }
    for (size_t i = 1; i < tf->nalpha; i++)
        for (size_t j = i; j > 0 && cmp_alpha(&tf->alpha[j - 1], &tf->alpha[j]) > 0; j--) {
            struct trex_tf_alpha t = tf->alpha[j];
            tf->alpha[j] = tf->alpha[j - 1];
            tf->alpha[j - 1] = t;
        }
    tf->gave = (tf->ncolor ? TREX_TF_GAVE_COLOR : 0) | (tf->nalpha ? TREX_TF_GAVE_ALPHA : 0);
    if (!tf->ncolor && push_color(tf, &(size_t){0}, 0, 1, 1, 1) < 0)
        return -ENOMEM;
    if (!tf->nalpha && push_alpha(tf, &(size_t){0}, 0, 1) < 0)
        return -ENOMEM;
    return 0;
}

/* ---- ParaView JSON, through libcjson ------------------------------------
 * A file holds one colour map: an object, or an array of exactly one
 * object, as ParaView's "Export" writes it.  Within it "RGBPoints"
 * (x,r,g,b quadruples) and/or "Points" (x,alpha,midpoint,sharpness) are
 * arrays of finite numbers.  Defined outcomes: a key of those two given
 * twice, a wrong type, a non-finite number or several colour maps in one
 * file are errors that say which. */

/* The array under `key` into a malloc'd buffer; 0 absent, 1 read, <0 error. */
static int json_numbers(const cJSON *obj, const char *key, const char *name, double **out,
                        size_t *n, struct trex_err *e)
{
    const cJSON *arr = NULL;
    for (const cJSON *it = obj->child; it; it = it->next)
        if (it->string && !strcmp(it->string, key)) {
            if (arr)
                return trex_err_set(e, -EINVAL, "%s: \"%s\" is given twice", name, key);
            arr = it;
        }
    if (!arr)
        return 0;
    if (!cJSON_IsArray(arr))
        return trex_err_set(e, -EINVAL, "%s: \"%s\" must be an array of numbers", name, key);
    size_t cnt = (size_t)cJSON_GetArraySize(arr);
    *out = malloc((cnt ? cnt : 1) * sizeof **out);
    if (!*out)
        return -ENOMEM;
    size_t i = 0;
    for (const cJSON *v = arr->child; v; v = v->next, i++) {
        if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble)) {
            free(*out);
            *out = NULL;
            return trex_err_set(e, -EINVAL, "%s: \"%s\" element %zu is not a finite number",
                                name, key, i);
        }
        (*out)[i] = v->valuedouble;
    }
    *n = i;
    return 1;
}

/* The "Name" of a map object, or NULL. */
static const char *map_name(const cJSON *obj)
{
    const cJSON *n = cJSON_GetObjectItemCaseSensitive(obj, "Name");
    return cJSON_IsString(n) ? n->valuestring : NULL;
}

static int parse_json(const char *buf, size_t len, const char *name, const char *pick,
                      struct trex_tf *tf, struct trex_err *e)
{
    cJSON *root = cJSON_ParseWithLength(buf, len);
    if (!root) {
        const char *at = cJSON_GetErrorPtr();
        size_t off = at && at >= buf && at <= buf + len ? (size_t)(at - buf) : 0;
        return trex_err_set(e, -EINVAL, "%s: malformed JSON near byte %zu", name, off);
    }
    const cJSON *obj = root;
    int rc = 0;
    double *rgb = NULL, *pts = NULL;
    size_t nrgb = 0, npts = 0;
    if (cJSON_IsArray(root)) {
        int n = cJSON_GetArraySize(root);
        if (n == 0) {
            rc = trex_err_set(e, -EINVAL, "%s: an empty array, no colour map", name);
            goto out;
        }
        obj = n == 1 && !pick ? root->child : NULL;
        for (const cJSON *it = root->child; pick && it && !obj; it = it->next)
            if (map_name(it) && !strcasecmp(map_name(it), pick))
                obj = it;
        if (!obj) { /* the names, for the message */
            char list[400] = "";
            size_t k = 0;
            int shown = 0;
            for (const cJSON *it = root->child; it && k + 8 < sizeof list; it = it->next) {
                const char *nm = map_name(it);
                int w = snprintf(list + k, sizeof list - k, "%s%s", shown++ ? ", " : "",
                                 nm ? nm : "(unnamed)");
                k += w > 0 ? (size_t)w : 0;
            }
            if (k >= sizeof list - 8)
                snprintf(list + sizeof list - 8, 8, ", ...");
            rc = pick ? trex_err_set(e, -EINVAL, "%s: no colour map named '%s' (it has: %s)", name,
                                     pick, list)
                      : trex_err_set(e, -EINVAL,
                                     "%s: holds %d colour maps (%s): pick one with --tf %s:NAME",
                                     name, n, list, name);
            goto out;
        }
    } else if (pick && (!cJSON_IsObject(obj) || !map_name(obj) ||
                        strcasecmp(map_name(obj), pick))) {
        rc = trex_err_set(e, -EINVAL, "%s: no colour map named '%s'", name, pick);
        goto out;
    }
    if (!cJSON_IsObject(obj)) {
        rc = trex_err_set(e, -EINVAL, "%s: not a ParaView transfer function (no object)", name);
        goto out;
    }
    int hr = json_numbers(obj, "RGBPoints", name, &rgb, &nrgb, e);
    int hp = hr < 0 ? 0 : json_numbers(obj, "Points", name, &pts, &npts, e);
    if (hr < 0 || hp < 0) {
        rc = hr < 0 ? hr : hp;
        goto out;
    }
    if (!nrgb && !npts) {
        rc = trex_err_set(e, -EINVAL, "%s: no \"RGBPoints\" or \"Points\"", name);
        goto out;
    }
    if (nrgb % 4 || npts % 4) {
        rc = trex_err_set(e, -EINVAL,
                          "%s: \"RGBPoints\" needs x,r,g,b quadruples and \"Points\" x,a,mid,sharp ones",
                          name);
        goto out;
    }
    size_t cc = 0, ca = 0;
    for (size_t i = 0; i < nrgb && rc == 0; i += 4)
        rc = push_color(tf, &cc, rgb[i], rgb[i + 1], rgb[i + 2], rgb[i + 3]) < 0 ? -ENOMEM : 0;
    for (size_t i = 0; i < npts && rc == 0; i += 4)
        rc = push_alpha(tf, &ca, pts[i], pts[i + 1]) < 0 ? -ENOMEM : 0;
out:
    free(rgb);
    free(pts);
    cJSON_Delete(root);
    return rc;
}

static int parse_text(const char *buf, size_t len, const char *name, struct trex_tf *tf, struct trex_err *e)
{
    size_t cc = 0, ca = 0;
    const char *p = buf, *end = buf + len;
    int line = 0;
    while (p < end) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        size_t n = nl ? (size_t)(nl - p) : (size_t)(end - p);
        char l[512];
        line++;
        if (n >= sizeof l)
            return trex_err_set(e, -EINVAL, "%s: line %d is too long", name, line);
        memcpy(l, p, n);
        l[n] = 0;
        p += n + (nl != NULL);
        char *h = strchr(l, '#');
        if (h)
            *h = 0;
        char kw[16];
        double v[4];
        int got = sscanf(l, "%15s %lf %lf %lf %lf", kw, &v[0], &v[1], &v[2], &v[3]);
        if (got <= 0)
            continue;
        char extra[2];
        if (!strcmp(kw, "trex-tf"))
            continue;
        if (!strcmp(kw, "color") && got == 5 &&
            sscanf(l, "%*s %*f %*f %*f %*f %1s", extra) != 1) {
            if (push_color(tf, &cc, v[0], v[1], v[2], v[3]) < 0)
                return -ENOMEM;
        } else if (!strcmp(kw, "opacity") && got == 3 &&
                   sscanf(l, "%*s %*f %*f %1s", extra) != 1) {
            if (push_alpha(tf, &ca, v[0], v[1]) < 0)
                return -ENOMEM;
        } else
            return trex_err_set(e, -EINVAL,
                                "%s: line %d: expected 'color VALUE R G B' or 'opacity VALUE A'", name,
                                line);
    }
    return 0;
}

int trex_tf_parse(const char *buf, size_t len, const char *name, struct trex_tf *tf, struct trex_err *e)
{
    return trex_tf_parse_pick(buf, len, name, NULL, tf, e);
}

int trex_tf_parse_pick(const char *buf, size_t len, const char *name, const char *pick,
                       struct trex_tf *tf, struct trex_err *e)
{
    memset(tf, 0, sizeof *tf);
    size_t i = 0;
    while (i < len && isspace((unsigned char)buf[i]))
        i++;
    int json = i < len && (buf[i] == '{' || buf[i] == '[');
    if (pick && !json)
        return trex_err_set(e, -EINVAL, "%s: ':%s' picks a map from a JSON file of several; this "
                                        "is a trex text file",
                            name, pick);
    int rc = json ? parse_json(buf, len, name, pick, tf, e) : parse_text(buf, len, name, tf, e);
    if (rc == 0)
        rc = finish(tf, name, e);
    if (rc < 0)
        trex_tf_free(tf);
    if (rc == -ENOMEM)
        trex_err_set(e, rc, "%s: out of memory", name);
    return rc;
}

void trex_tf_eval(const struct trex_tf *tf, double x, double rgba[4])
{
    if (isnan(x)) { /* a missing value (no data) is transparent */
        rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
        return;
    }
    /* colour */
    const struct trex_tf_color *c = tf->color;
    size_t n = tf->ncolor;
    if (x <= c[0].x) {
        rgba[0] = c[0].r, rgba[1] = c[0].g, rgba[2] = c[0].b;
    } else if (x >= c[n - 1].x) {
        rgba[0] = c[n - 1].r, rgba[1] = c[n - 1].g, rgba[2] = c[n - 1].b;
    } else {
        size_t i = 1;
        while (c[i].x < x)
            i++;
        double d = c[i].x - c[i - 1].x, t = d > 0 ? (x - c[i - 1].x) / d : 1;
        rgba[0] = c[i - 1].r + t * (c[i].r - c[i - 1].r);
        rgba[1] = c[i - 1].g + t * (c[i].g - c[i - 1].g);
        rgba[2] = c[i - 1].b + t * (c[i].b - c[i - 1].b);
    }
    const struct trex_tf_alpha *a = tf->alpha;
    n = tf->nalpha;
    if (x <= a[0].x)
        rgba[3] = a[0].a;
    else if (x >= a[n - 1].x)
        rgba[3] = a[n - 1].a;
    else {
        size_t i = 1;
        while (a[i].x < x)
            i++;
        double d = a[i].x - a[i - 1].x, t = d > 0 ? (x - a[i - 1].x) / d : 1;
        rgba[3] = a[i - 1].a + t * (a[i].a - a[i - 1].a);
    }
}

void trex_tf_table_free(struct trex_tf_table *t)
{
    if (!t)
        return;
    free(t->rgba);
    free(t->nonzero);
    free(t->frgba);
    free(t->fent);
    memset(t, 0, sizeof *t);
}

/* A colour fraction in [0, 1] (NaN: 0) as a code of `bits` bits, rounded
 * to nearest. */
static uint32_t unorm(double c, int bits)
{
    double m = (double)((1u << bits) - 1);
    c = c > 0 ? (c < 1 ? c : 1) : 0;
    return (uint32_t)(c * m + 0.5);
}

/* t->frgba and t->fent from t->rgba (trex_tf_table.frgba); 0 or -ENOMEM. */
static int refine(struct trex_tf_table *t)
{
    uint32_t f = t->n <= 257 ? 16 : t->n <= 4097 ? 2 : 1;
    size_t ent = t->n > 1 ? (size_t)(t->n - 1) * f + 1 : 1;
    float *fr = malloc(sizeof(float) * 4 * ent);
    struct trex_tf_entry *fe = malloc(sizeof *fe * ent);
    if (!fr || !fe) {
        free(fr);
        free(fe);
        return -ENOMEM;
    }
    for (size_t i = 0; i < ent; i++) {
        size_t q = i / f;
        float fq = (float)(i % f) / (float)f;
        const float *t0 = t->rgba + 4 * q;
        for (int c = 0; c < 4; c++) /* as the march's classify_in interpolates */
            fr[4 * i + c] = fq > 0 ? t0[c] + fq * (t0[4 + c] - t0[c]) : t0[c];
        /* the colour from the premultiplied entry (opacity 0: none) */
        double a = fr[4 * i + 3];
        fe[i].a = fr[4 * i + 3];
        fe[i].rgb = a > 0 ? unorm(fr[4 * i] / a, TREX_TF_RBITS) |
                                unorm(fr[4 * i + 1] / a, TREX_TF_GBITS) << TREX_TF_RBITS |
                                unorm(fr[4 * i + 2] / a, TREX_TF_BBITS)
                                    << (TREX_TF_RBITS + TREX_TF_GBITS)
                          : 0;
    }
    t->frgba = fr;
    t->fent = fe;
    t->fine = f;
    return 0;
}

int trex_tf_table_build(struct trex_tf_table *t, const struct trex_tf *tf, const double *value,
                        uint32_t n, double ratio)
{
    memset(t, 0, sizeof *t);
    if (n == 0 || n > (1u << 16))
        return -EINVAL;
    t->rgba = malloc(sizeof(float) * 4 * (n + 1)); /* + a copy of the last entry */
    t->nonzero = malloc(sizeof(uint32_t) * (n + 1));
    if (!t->rgba || !t->nonzero) {
        trex_tf_table_free(t);
        return -ENOMEM;
    }
    t->n = n;
    t->ratio = ratio;
    t->first = n;
    t->last = 0;
    t->nonzero[0] = 0;
    for (uint32_t q = 0; q < n; q++) {
        double c[4];
        trex_tf_eval(tf, value[q], c);
        double a = trex_opacity_correct(c[3], ratio);
        t->rgba[4 * q + 0] = (float)(c[0] * a);
        t->rgba[4 * q + 1] = (float)(c[1] * a);
        t->rgba[4 * q + 2] = (float)(c[2] * a);
        t->rgba[4 * q + 3] = (float)a;
        int nz = t->rgba[4 * q + 3] > 0;
        t->nonzero[q + 1] = t->nonzero[q] + (uint32_t)nz;
        if (nz) {
            if (q < t->first)
                t->first = q;
            t->last = q;
        }
    }
    /* Interpolation at the last code reads entry n with weight 0: a copy
     * of entry n - 1, so the ray caster needs no clamp below the top. */
    memcpy(&t->rgba[4 * n], &t->rgba[4 * (n - 1)], 4 * sizeof(float));
    if (refine(t) < 0) {
        trex_tf_table_free(t);
        return -ENOMEM;
    }
    return 0;
}

int trex_tf_table_visible(const struct trex_tf_table *t, uint32_t qmin, uint32_t qmax)
{
    if (qmin > qmax || !t->n)
        return 0;
    /* codes past the table saturate to its last entry */
    qmin = qmin < t->n ? qmin : t->n - 1;
    qmax = qmax < t->n ? qmax : t->n - 1;
    return t->nonzero[qmax + 1] - t->nonzero[qmin] > 0;
}

/* ---- presets ------------------------------------------------------------ */
struct colormap {
    const char *name;
    const char *alias[5];
    const unsigned char (*rgb)[3];
};
#include "colormaps.inc"

static const struct colormap *colormap_find(const char *name)
{
    for (size_t i = 0; i < sizeof colormaps / sizeof colormaps[0]; i++) {
        if (!strcasecmp(name, colormaps[i].name))
            return &colormaps[i];
        for (size_t k = 0; colormaps[i].alias[k]; k++)
            if (!strcasecmp(name, colormaps[i].alias[k]))
                return &colormaps[i];
    }
    return NULL;
}

int trex_colormap_known(const char *name) { return colormap_find(name) != NULL; }

const char *trex_colormap_names(char *buf, size_t cap)
{
    size_t k = 0;
    buf[0] = 0;
    for (size_t i = 0; i < sizeof colormaps / sizeof colormaps[0] && k < cap; i++) {
        int w = snprintf(buf + k, cap - k, "%s%s", i ? ", " : "", colormaps[i].name);
        k += w > 0 ? (size_t)w : 0;
    }
    return buf;
}

int trex_tf_colormap(struct trex_tf *tf, const char *name, double lo, double hi)
{
    const struct colormap *cm = colormap_find(name);
    if (!cm)
        return -EINVAL;
    struct trex_tf_color *c = malloc(256 * sizeof *c);
    if (!c)
        return -ENOMEM;
    if (!(hi > lo))
        hi = lo + 1;
    for (int i = 0; i < 256; i++)
        c[i] = (struct trex_tf_color){lo + (hi - lo) * i / 255.0, cm->rgb[i][0] / 255.0,
                                      cm->rgb[i][1] / 255.0, cm->rgb[i][2] / 255.0};
    free(tf->color);
    tf->color = c;
    tf->ncolor = 256;
    tf->gave |= TREX_TF_GAVE_COLOR;
    return 0;
}

int trex_tf_opacity(struct trex_tf *tf, const char *spec, double lo, double hi, double amax,
                    struct trex_err *e)
{
    struct trex_tf_alpha pts[3];
    size_t n = 0;
    double c, w;
    char extra;
    if (!(hi > lo))
        hi = lo + 1;
    if (!(amax >= 0 && amax <= 1))
        return trex_err_set(e, -EINVAL, "opacity %g is not in [0, 1]", amax);
    if (!strcmp(spec, "ramp")) {
        pts[n++] = (struct trex_tf_alpha){lo, 0};
        pts[n++] = (struct trex_tf_alpha){hi, amax};
    } else if (!strcmp(spec, "flat")) {
        pts[n++] = (struct trex_tf_alpha){lo, amax};
    } else if (sscanf(spec, "tent:%lf,%lf%c", &c, &w, &extra) == 2 && c >= 0 && c <= 1 &&
               w > 0 && w <= 2) {
        double mid = lo + c * (hi - lo), half = w * (hi - lo) / 2;
        pts[n++] = (struct trex_tf_alpha){mid - half, 0};
        pts[n++] = (struct trex_tf_alpha){mid, amax};
        pts[n++] = (struct trex_tf_alpha){mid + half, 0};
    } else
        return trex_err_set(e, -EINVAL,
                            "opacity '%s': expected ramp, flat or tent:C,W (C in [0, 1], W in "
                            "(0, 2], fractions of the range)",
                            spec);
    struct trex_tf_alpha *a = malloc(n * sizeof *a);
    if (!a)
        return trex_err_set(e, -ENOMEM, "out of memory");
    memcpy(a, pts, n * sizeof *a);
    free(tf->alpha);
    tf->alpha = a;
    tf->nalpha = n;
    tf->gave |= TREX_TF_GAVE_ALPHA;
    return 0;
}

void trex_tf_rescale(struct trex_tf *tf, double lo, double hi)
{
    if (tf->ncolor) {
        double a = tf->color[0].x, b = tf->color[tf->ncolor - 1].x;
        for (size_t i = 0; i < tf->ncolor; i++)
            tf->color[i].x = b > a ? lo + (tf->color[i].x - a) / (b - a) * (hi - lo)
                                   : 0.5 * (lo + hi);
    }
    if (tf->nalpha) {
        double a = tf->alpha[0].x, b = tf->alpha[tf->nalpha - 1].x;
        for (size_t i = 0; i < tf->nalpha; i++)
            tf->alpha[i].x = b > a ? lo + (tf->alpha[i].x - a) / (b - a) * (hi - lo)
                                   : 0.5 * (lo + hi);
    }
}

int trex_tf_opacity_auto(struct trex_tf *tf, const double *x, const uint64_t *h, size_t n,
                         double length, double *amax_out)
{
    struct trex_tf_alpha *a = malloc((n ? n : 1) * sizeof *a);
    double *w = malloc((n ? n : 1) * sizeof *w);
    if (!a || !w) {
        free(a);
        free(w);
        return -ENOMEM;
    }
    double hmax = 0, total = 0;
    for (size_t i = 0; i < n; i++) {
        /* smoothed: the mean of the bin and its neighbours */
        double s = (double)h[i], k = 1;
        if (i > 0)
            s += (double)h[i - 1], k++;
        if (i + 1 < n)
            s += (double)h[i + 1], k++;
        w[i] = s / k;
        hmax = fmax(hmax, w[i]);
        total += (double)h[i];
    }
    /* the weights tell something when some value the data has gets at
     * least half the peak; the mean weight over the data scales it */
    double mean = 0, top = 0;
    for (size_t i = 0; i < n; i++) {
        w[i] = hmax > 0 ? 1 - w[i] / hmax : 0;
        mean += total > 0 ? (double)h[i] * w[i] / total : 0;
        top = h[i] ? fmax(top, w[i]) : top;
    }
    if (!(top >= 0.5)) { /* a flat histogram (or none): a ramp */
        mean = top = 0;
        for (size_t i = 0; i < n; i++) {
            w[i] = n > 1 ? (double)i / (double)(n - 1) : 1;
            mean += total > 0 ? (double)h[i] * w[i] / total : w[i] / (double)n;
            top = h[i] || !total ? fmax(top, w[i]) : top;
        }
    }
    if (!(top >= 0.5) || !(mean > 0)) { /* all at the ramp's foot (a constant field): flat */
        for (size_t i = 0; i < n; i++)
            w[i] = 1;
        mean = 1;
    }
    double amax = length > 0 ? log(2.0) / (length * mean) : 1;
    amax = amax > 1 ? 1 : amax;
    for (size_t i = 0; i < n; i++)
        a[i] = (struct trex_tf_alpha){x[i], amax * w[i]};
    free(w);
    free(tf->alpha);
    tf->alpha = a;
    tf->nalpha = n;
    tf->gave |= TREX_TF_GAVE_ALPHA;
    if (amax_out)
        *amax_out = amax;
    return 0;
}
