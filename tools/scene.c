#include "scene.h"
#include "pngout.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char usage_view[] = SCENE_USAGE_VIEW;
static const char usage_quality[] = SCENE_USAGE_QUALITY;

void scene_usage(FILE *f)
{
    fputs(usage_view, f);
    fputs(usage_quality, f);
}

void scene_opts_init(struct scene_opts *o)
{
    memset(o, 0, sizeof *o);
    o->width = o->height = 512;
    o->fov = 30;
    o->zoom = o->dolly = 1;
    o->threads = cli_default_threads();
    trex_quality_default(&o->q);
}

int scene_opts_parse(struct scene_opts *o, int c, const char *arg)
{
    uint32_t n;
    switch (c) {
    case SO_SIZE: {
        uint32_t d[3];
        char buf[64];
        snprintf(buf, sizeof buf, "%sx1", arg);
        if (parse_dims(buf, d) < 0 || d[0] > 32768 || d[1] > 32768 || strchr(arg, ',')) {
            cli_error("--size: expected WxH (1..32768 each), got '%s'", arg);
            return -1;
        }
        o->width = d[0];
        o->height = d[1];
        return 1;
    }
    case SO_EYE:
    case SO_AT:
    case SO_UP: {
        double *v = c == SO_EYE ? o->eye : c == SO_AT ? o->at : o->up;
        if (parse_vec3(arg, v) < 0) {
            cli_error("--%s: expected X,Y,Z, got '%s'", c == SO_EYE ? "eye" : c == SO_AT ? "at" : "up",
                      arg);
            return -1;
        }
        *(c == SO_EYE ? &o->have_eye : c == SO_AT ? &o->have_at : &o->have_up) = 1;
        return 1;
    }
    case SO_VIEW: {
        double d[3], u[3];
        if (trex_view_parse(arg, d, u) < 0) {
            cli_error("--view: expected +x, -x, +y, -y, +z, -z or iso, got '%s'", arg);
            return -1;
        }
        o->view = arg;
        return 1;
    }
    case SO_AZIMUTH:
    case SO_ELEVATION:
    case SO_ROLL: {
        double v;
        const char *name = c == SO_AZIMUTH ? "azimuth" : c == SO_ELEVATION ? "elevation" : "roll";
        if (parse_double(arg, &v) < 0 || !(fabs(v) <= 36000)) {
            cli_error("--%s: expected degrees, got '%s'", name, arg);
            return -1;
        }
        *(c == SO_AZIMUTH ? &o->azimuth : c == SO_ELEVATION ? &o->elevation : &o->roll) = v;
        return 1;
    }
    case SO_ZOOM:
    case SO_DOLLY: {
        double v;
        if (parse_double(arg, &v) < 0 || !(v >= 1e-6 && v <= 1e6)) {
            cli_error("--%s: expected a factor in [1e-6, 1e6], got '%s'",
                      c == SO_ZOOM ? "zoom" : "dolly", arg);
            return -1;
        }
        *(c == SO_ZOOM ? &o->zoom : &o->dolly) = v;
        return 1;
    }
    case SO_FOV:
        if (parse_double(arg, &o->fov) < 0 || !(o->fov >= 1e-4 && o->fov < 180)) {
            cli_error("--fov: expected degrees in [0.0001, 180), got '%s'", arg);
            return -1;
        }
        return 1;
    case SO_ORTHO:
        if (parse_double(arg, &o->ortho) < 0 || !(o->ortho > 0)) {
            cli_error("--ortho: expected a positive width, got '%s'", arg);
            return -1;
        }
        return 1;
    case SO_TF:
        o->tf_path = arg;
        return 1;
    case SO_BACKGROUND: {
        double v[3];
        if (!strcmp(arg, "none")) {
            o->bg_none = 1;
            return 1;
        }
        if (parse_vec3(arg, v) < 0 || !(v[0] >= 0 && v[0] <= 1 && v[1] >= 0 && v[1] <= 1 &&
                                        v[2] >= 0 && v[2] <= 1)) {
            cli_error("--background: expected R,G,B in [0, 1] or none, got '%s'", arg);
            return -1;
        }
        o->bg_none = 0;
        for (int k = 0; k < 3; k++)
            o->bg[k] = (float)v[k];
        return 1;
    }
    case SO_LEGEND:
        o->legend = 1;
        return 1;
    case SO_LABEL:
        o->label = 1;
        return 1;
    case SO_TITLE:
        o->title = arg;
        return 1;
    case SO_CLIP: {
        double v[4];
        if (o->clip.n >= TREX_CLIP_MAX) {
            cli_error("--clip: at most %d planes", TREX_CLIP_MAX);
            return -1;
        }
        if (parse_doubles(arg, v, 4) < 0 || !isfinite(v[0]) || !isfinite(v[1]) ||
            !isfinite(v[2]) || !isfinite(v[3]) || !(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] > 0)) {
            cli_error("--clip: expected NX,NY,NZ,D with a non-zero normal, got '%s'", arg);
            return -1;
        }
        memcpy(o->clip.plane[o->clip.n++], v, sizeof v);
        return 1;
    }
    case SO_BLEND: {
        int b = trex_blend_parse(arg);
        if (b < 0) {
            cli_error("--blend: expected composite, mip, minip or average, got '%s'", arg);
            return -1;
        }
        o->q.blend = (enum trex_blend)b;
        return 1;
    }
    case SO_GEOMETRY:
        if (o->ngeometry == SCENE_MAX_MESHES) {
            cli_error("--geometry: at most %d meshes", SCENE_MAX_MESHES);
            return -1;
        }
        o->geometry[o->ngeometry++] = arg;
        return 1;
    case SO_CLIP_TF:
        o->clip_tf = arg;
        return 1;
    case SO_COLORMAP:
        o->colormap = arg;
        return 1;
    case SO_OPACITY:
        o->opacity = arg;
        return 1;
    case SO_RANGE:
        if (!strcmp(arg, "data") || !strcmp(arg, "file")) {
            o->range_mode = !strcmp(arg, "data") ? 0 : 2;
            return 1;
        }
        if (parse_range(arg, &o->range_lo, &o->range_hi) < 0 || !isfinite(o->range_lo) ||
            !isfinite(o->range_hi) || !(o->range_hi > o->range_lo)) {
            cli_error("--range: expected LO:HI with LO < HI, data or file, got '%s'", arg);
            return -1;
        }
        o->range_mode = 1;
        return 1;
    case SO_STEP:
    case SO_UNIT: {
        double v;
        if (parse_double(arg, &v) < 0 || !(v > 0)) {
            cli_error("--%s: expected a positive distance, got '%s'",
                      c == SO_STEP ? "step" : "opacity-unit", arg);
            return -1;
        }
        *(c == SO_STEP ? &o->step : &o->unit) = v;
        return 1;
    }
    case SO_ERT: {
        double a;
        if (parse_double(arg, &a) < 0 || !(a > 0 && a <= 1)) {
            cli_error("--ert: expected an opacity in (0, 1], got '%s'", arg);
            return -1;
        }
        o->q.ert = (float)a;
        return 1;
    }
    case SO_SHADE:
        o->q.shade = 1;
        return 1;
    case SO_PREINT:
        o->q.preint = 1;
        return 1;
    case SO_NOSKIP:
        o->q.skip = 0;
        return 1;
    case SO_NOSIMD:
        o->q.simd = TREX_SIMD_SCALAR;
        return 1;
    case SO_SIMD: {
        static const char *const names[] = {"auto", "avx512", "avx2", "scalar"};
        static const enum trex_simd as[] = {TREX_SIMD_AUTO, TREX_SIMD_AUTO, TREX_SIMD_AVX2,
                                            TREX_SIMD_SCALAR};
        size_t k = 0;
        while (k < 4 && strcmp(arg, names[k]))
            k++;
        if (k == 4) {
            cli_error("--simd: expected auto, avx512, avx2 or scalar, got '%s'", arg);
            return -1;
        }
        o->q.simd = as[k];
        const char *got = trex_simd_loop(as[k]);
        if (k > 0 && strcmp(got, names[k]))
            fprintf(stderr, "trex: note: --simd %s: this CPU or build has no %s loop; using %s\n",
                    arg, arg, got);
        return 1;
    }
    case SO_LIGHT: {
        double v[3];
        if (!strcmp(arg, "headlight")) {
            o->q.light[0] = o->q.light[1] = o->q.light[2] = 0;
        } else if (parse_vec3(arg, v) < 0 || !isfinite(v[0] + v[1] + v[2]) ||
                   !(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] > 0)) {
            cli_error("--light: expected headlight or a non-zero X,Y,Z, got '%s'", arg);
            return -1;
        } else
            memcpy(o->q.light, v, sizeof v);
        o->q.shade = 1;
        return 1;
    }
    case SO_AMBIENT:
    case SO_DIFFUSE:
    case SO_SPECULAR:
    case SO_SHININESS: {
        static const char *const names[] = {"ambient", "diffuse", "specular", "shininess"};
        const char *name = names[c - SO_AMBIENT];
        double v, top = c == SO_SHININESS ? 1000 : 10;
        if (parse_double(arg, &v) < 0 || !(v >= 0 && v <= top)) {
            cli_error("--%s: expected a number in [0, %g], got '%s'", name, top, arg);
            return -1;
        }
        *(c == SO_AMBIENT    ? &o->q.ka
          : c == SO_DIFFUSE  ? &o->q.kd
          : c == SO_SPECULAR ? &o->q.ks
                             : &o->q.shininess) = (float)v;
        o->q.shade = 1;
        return 1;
    }
    case SO_GRADOP: {
        double lo, hi;
        if (parse_range(arg, &lo, &hi) < 0 || !(lo >= 0) || !(hi > lo) || !isfinite(hi)) {
            cli_error("--gradient-opacity: expected LO:HI with 0 <= LO < HI, got '%s'", arg);
            return -1;
        }
        o->q.gmin = (float)lo;
        o->q.gmax = (float)hi;
        return 1;
    }
    case SO_JITTER:
    case SO_NOJITTER:
        o->q.jitter = c == SO_JITTER;
        return 1;
    case SO_RENDERER:
        if (!(o->renderer = trex_renderer_find(arg))) {
            char names[256];
            cli_error("--renderer: expected %s, got '%s'",
                      trex_renderer_names(names, sizeof names), arg);
            return -1;
        }
        return 1;
    case SO_THREADS:
    case SO_COMPOSITORS:
        if (parse_u32(arg, 1, 256, &n) < 0) {
            cli_error("--%s: expected 1..256, got '%s'", c == SO_THREADS ? "threads" : "compositors",
                      arg);
            return -1;
        }
        *(c == SO_THREADS ? &o->threads : &o->compositors) = n;
        return 1;
    default:
        return 0;
    }
}

void scene_free(struct scene *sc)
{
    trex_tf_free(&sc->tf);
    trex_tf_free(&sc->clip_tf);
    for (unsigned i = 0; i < sc->nmeshes; i++)
        trex_mesh_free(&sc->meshes[i]);
    memset(sc, 0, sizeof *sc);
}

/* A transfer-function file (64 MiB at most), read as any input is:
 * "FILE" or "FILE:NAME" (a map of a JSON file of several); *json says
 * which format it was.  1 when there is no such file (spec may be a colour
 * map's name), 0, or <0 with e set. */
static int tf_load(const char *spec, struct trex_tf *tf, int *json, struct trex_err *e)
{
    char path[4096];
    const char *pick = NULL;
    snprintf(path, sizeof path, "%s", spec);
    if (access(path, F_OK) != 0) { /* FILE:NAME, the file before the last ':' */
        char *c = strrchr(path, ':');
        if (!c)
            return 1;
        *c = 0;
        if (access(path, F_OK) != 0)
            return 1;
        pick = spec + (c - path) + 1;
    }
    char *buf = NULL;
    size_t len = 0;
    int r = trex_read_file(path, 64u << 20, &buf, &len, e);
    if (r < 0)
        return r;
    size_t i = 0;
    while (i < len && isspace((unsigned char)buf[i]))
        i++;
    *json = i < len && (buf[i] == '{' || buf[i] == '[');
    r = trex_tf_parse_pick(buf, len, path, pick, tf, e);
    free(buf);
    return r;
}

/* The values the store holds (its present codes), else its map's range. */
static void data_range(struct trex_store *s, double *lo, double *hi)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    uint32_t qlo, qhi;
    trex_store_codes_present(s, &qlo, &qhi);
    if (qlo < m->map.first)
        qlo = m->map.first;
    *lo = m->map.lo;
    *hi = m->map.hi;
    if (qlo <= qhi) {
        *lo = trex_qmap_value(&m->map, qlo);
        *hi = trex_qmap_value(&m->map, qhi);
    }
    if (!(*hi > *lo)) { /* a constant field: its value in the middle of the maps */
        double d = fabs(*lo) > 0 ? fabs(*lo) * 0.5 : 0.5;
        *lo -= d;
        *hi += d;
    }
}

/* The values the presets and maps span: --range LO:HI, else the data's. */
static void value_range(const struct scene *sc, const struct scene_opts *o, double *lo, double *hi)
{
    if (o->range_mode == 1)
        *lo = o->range_lo, *hi = o->range_hi;
    else
        data_range(sc->s, lo, hi);
}

/* The opacity presets peak at this, per opacity unit. */
#define PRESET_AMAX 0.2

/* The default opacity (trex_tf_opacity_auto) from the store's histogram
 * (a flat one when the manifest has none), for rays of the volume's
 * diagonal in opacity units. */
static int auto_opacity(struct scene *sc, struct trex_tf *tf)
{
    const struct trex_manifest *m = trex_store_manifest(sc->s);
    double x[TREX_HIST_BINS], diag = 0;
    uint64_t flat[TREX_HIST_BINS];
    uint32_t n = m->map.qmax + 1;
    for (int b = 0; b < TREX_HIST_BINS; b++) {
        /* the bin's codes [q0, q1]: its value is their middle's */
        uint32_t q0 = (uint32_t)((uint64_t)b * n / TREX_HIST_BINS);
        uint32_t q1 = (uint32_t)((uint64_t)(b + 1) * n / TREX_HIST_BINS) - 1;
        q0 = q0 < m->map.first ? m->map.first : q0;
        q1 = q1 < q0 ? q0 : q1;
        x[b] = 0.5 * (trex_qmap_value(&m->map, q0) + trex_qmap_value(&m->map, q1));
        flat[b] = 1;
    }
    for (int a = 0; a < 3; a++) {
        double ext = (sc->g->dims[a] - 1.0) * m->spacing[a];
        diag += ext * ext;
    }
    double amax;
    return trex_tf_opacity_auto(tf, x, m->has_hist ? m->hist : flat, TREX_HIST_BINS,
                                sqrt(diag) / sc->unit, &amax);
}

/* The opacity when the options give none: from the histogram for
 * compositing; opaque for a projection, whose pixel is one value's colour
 * and opacity (a composite's opacity per unit would leave it faint). */
static int implicit_opacity(struct scene *sc, const struct scene_opts *o, struct trex_tf *tf)
{
    if (o->q.blend == TREX_BLEND_COMPOSITE)
        return auto_opacity(sc, tf);
    double lo, hi;
    struct trex_err why;
    value_range(sc, o, &lo, &hi);
    return trex_tf_opacity(tf, "flat", lo, hi, 1.0, &why);
}

/* A file's points follow the range: a JSON file's unless --range file, a
 * trex text file's only for --range LO:HI. */
static void follow_range(struct trex_tf *tf, int json, const struct scene_opts *o, double lo,
                         double hi)
{
    if ((json && o->range_mode != 2) || (!json && o->range_mode == 1))
        trex_tf_rescale(tf, lo, hi);
}

/* The cut face's transfer function: --clip-tf (a file, its opacity or an
 * opacity ramp from 0 to 1; a map by name with that ramp), else a grey
 * ramp with that ramp. */
static int clip_face_tf(struct scene *sc, const struct scene_opts *o, struct trex_err *e)
{
    double lo, hi;
    value_range(sc, o, &lo, &hi);
    struct trex_tf *tf = &sc->clip_tf;
    int json = 0, r = o->clip_tf ? tf_load(o->clip_tf, tf, &json, e) : 1;
    if (r < 0)
        return r;
    if (r == 1) {
        char names[256];
        if (o->clip_tf && !trex_colormap_known(o->clip_tf))
            return trex_err_set(e, -EINVAL,
                                "--clip-tf: '%s' is neither a file, a colour map (%s) nor none",
                                o->clip_tf, trex_colormap_names(names, sizeof names));
        if (trex_tf_default(tf, lo, hi, 1.0) < 0 ||
            (o->clip_tf && trex_tf_colormap(tf, o->clip_tf, lo, hi) < 0))
            return trex_err_set(e, -ENOMEM, "out of memory");
        return 0;
    }
    follow_range(tf, json, o, lo, hi);
    if (!(tf->gave & TREX_TF_GAVE_ALPHA)) {
        struct trex_err why;
        if (trex_tf_opacity(tf, "ramp", lo, hi, 1.0, &why) < 0)
            return trex_err_set(e, -ENOMEM, "%s", why.msg);
    }
    return 0;
}

/* The transfer function the options make: --tf (a file or a map), then
 * --colormap and --opacity over it. */
static int scene_tf(struct scene *sc, const struct scene_opts *o, struct trex_err *e)
{
    double lo, hi;
    value_range(sc, o, &lo, &hi);
    char names[256];
    int r = 0, json = 0;
    if (!o->tf_path) /* viridis, opacity from the histogram */
        r = trex_tf_default(&sc->tf, lo, hi, PRESET_AMAX) < 0 ||
                    trex_tf_colormap(&sc->tf, "viridis", lo, hi) < 0 ||
                    (!o->opacity && implicit_opacity(sc, o, &sc->tf) < 0)
                ? -ENOMEM
                : 0;
    else if ((r = tf_load(o->tf_path, &sc->tf, &json, e)) == 1) {
        if (!trex_colormap_known(o->tf_path))
            return trex_err_set(e, -EINVAL,
                                "--tf: '%s' is neither a file nor a colour map (%s)", o->tf_path,
                                trex_colormap_names(names, sizeof names));
        r = trex_tf_default(&sc->tf, lo, hi, PRESET_AMAX) < 0 ||
                    trex_tf_colormap(&sc->tf, o->tf_path, lo, hi) < 0 ||
                    (!o->opacity && implicit_opacity(sc, o, &sc->tf) < 0)
                ? -ENOMEM
                : 0;
    } else if (r == 0) {
        /* a ParaView preset is rescaled to the data (or --range), a trex
         * text file's values are the data's own unless --range says */
        follow_range(&sc->tf, json, o, lo, hi);
        if (!(sc->tf.gave & TREX_TF_GAVE_ALPHA) && !o->opacity &&
            implicit_opacity(sc, o, &sc->tf) < 0)
            r = -ENOMEM;
    }
    if (r == -ENOMEM)
        return trex_err_set(e, r, "out of memory");
    if (r < 0)
        return r;
    if (o->colormap) {
        struct trex_tf c;
        int cj = 0;
        r = tf_load(o->colormap, &c, &cj, e);
        if (r == 1 && !trex_colormap_known(o->colormap))
            return trex_err_set(e, -EINVAL, "--colormap: '%s' is neither a file nor a colour map (%s)",
                                o->colormap, trex_colormap_names(names, sizeof names));
        if (r < 0)
            return r;
        if (r == 1 && trex_tf_colormap(&sc->tf, o->colormap, lo, hi) < 0)
            return trex_err_set(e, -ENOMEM, "out of memory");
        if (r == 0) { /* its colour points replace the transfer function's */
            follow_range(&c, cj, o, lo, hi);
            free(sc->tf.color);
            sc->tf.color = c.color;
            sc->tf.ncolor = c.ncolor;
            c.color = NULL;
            c.ncolor = 0;
            trex_tf_free(&c);
        }
    }
    if (o->opacity) {
        struct trex_tf a;
        int aj = 0;
        if (!strcmp(o->opacity, "auto"))
            return auto_opacity(sc, &sc->tf) < 0 ? trex_err_set(e, -ENOMEM, "out of memory") : 0;
        r = strcmp(o->opacity, "ramp") && strcmp(o->opacity, "flat") &&
                    strncmp(o->opacity, "tent:", 5)
                ? tf_load(o->opacity, &a, &aj, e)
                : 1;
        if (r == 1) {
            struct trex_err why;
            if (trex_tf_opacity(&sc->tf, o->opacity, lo, hi, PRESET_AMAX, &why) < 0)
                return trex_err_set(e, -EINVAL, "--%s", why.msg);
            return 0;
        }
        if (r < 0)
            return r;
        follow_range(&a, aj, o, lo, hi);
        free(sc->tf.alpha);
        sc->tf.alpha = a.alpha;
        sc->tf.nalpha = a.nalpha;
        a.alpha = NULL;
        a.nalpha = 0;
        trex_tf_free(&a);
    }
    return 0;
}

int scene_init(struct scene *sc, struct trex_store *s, const struct scene_opts *o,
               const uint32_t *steps, size_t nsteps, struct trex_err *e)
{
    memset(sc, 0, sizeof *sc);
    sc->s = s;
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    sc->g = g;
    for (int a = 0; a < 3; a++) {
        sc->vol.dims[a] = g->dims[a];
        sc->vol.spacing[a] = m->spacing[a];
        sc->vol.origin[a] = m->origin[a];
    }
    if (trex_pipe_check_store(s, e) < 0)
        return -EINVAL;
    double smin = fmin(sc->vol.spacing[0], fmin(sc->vol.spacing[1], sc->vol.spacing[2]));
    sc->step = o->step > 0 ? o->step : smin / 2;
    sc->unit = o->unit > 0 ? o->unit : smin;
    if (trex_step_check(&sc->vol, sc->step, "--step", e) < 0)
        return -EINVAL;
    if (o->q.blend != TREX_BLEND_COMPOSITE && (o->q.shade || o->q.preint || o->q.gmax > 0))
        return trex_err_set(e, -EINVAL, "--%s applies to --blend composite only, not %s",
                            o->q.shade    ? "shade (or a lighting option)"
                            : o->q.preint ? "preintegrate"
                                          : "gradient-opacity",
                            trex_blend_name(o->q.blend));
    if (o->q.gmax > 0 && m->map.kind == TREX_MAP_LOG)
        return trex_err_set(e, -EINVAL,
                            "--gradient-opacity: the store has a logarithmic value map; "
                            "gradients in data units need a linear one");
    /* transfer function (the default camera frames what it shows) */
    int r = scene_tf(sc, o, e);
    if (r < 0)
        return r;
    for (unsigned i = 0; i < o->ngeometry; i++) { /* the meshes, read as any input is */
        char *buf = NULL;
        size_t len = 0;
        if ((r = trex_read_file(o->geometry[i], (size_t)2 << 30, &buf, &len, e)) < 0)
            return r;
        r = trex_mesh_parse(buf, len, o->geometry[i], &sc->meshes[i], e);
        free(buf);
        if (r < 0)
            return r;
        sc->nmeshes++;
    }
    sc->clip = o->clip;
    sc->face = o->clip.n && !(o->clip_tf && !strcmp(o->clip_tf, "none"));
    if (sc->face && (r = clip_face_tf(sc, o, e)) < 0)
        return r;
    /* camera: frame the visible bricks from the view's direction, then the
     * absolute and the relative options on top */
    double lo[3], hi[3], dir[3], vup[3];
    if ((r = trex_pipe_visible_box(s, &sc->tf, &sc->clip, steps, nsteps, lo, hi, &sc->nvisible, e)) < 0)
        return r;
    trex_view_parse(o->view ? o->view : "iso", dir, vup);
    struct trex_camera *cam = &sc->cam;
    cam->fov = o->fov;
    cam->ortho = o->ortho;
    cam->width = o->width;
    cam->height = o->height;
    trex_camera_frame(cam, lo, hi, dir, vup);
    if (o->have_eye) { /* an absolute eye: the view gives only up */
        memcpy(cam->eye, o->eye, sizeof cam->eye);
        if (!o->view)
            cam->up[0] = cam->up[2] = 0, cam->up[1] = 1;
    }
    if (o->have_at) {
        if (!o->have_eye) /* the same view of the data, around this point */
            for (int a = 0; a < 3; a++)
                cam->eye[a] += o->at[a] - cam->at[a];
        memcpy(cam->at, o->at, sizeof cam->at);
    }
    if (o->have_up)
        memcpy(cam->up, o->up, sizeof cam->up);
    if (trex_camera_move(cam, o->azimuth, o->elevation, o->roll, o->dolly, o->zoom, e) < 0)
        return -EINVAL;
    if (trex_camera_init(cam, e) < 0)
        return -EINVAL;
    sc->g = g;
    sc->threads = o->threads ? o->threads : 1;
    sc->compositors = o->compositors ? o->compositors : sc->threads;
    sc->q = o->q;
    if (sc->q.ert >= 1)
        sc->q.ert = 2; /* off: never reached */
    sc->renderer = o->renderer;
    memcpy(sc->bg, o->bg, sizeof sc->bg);
    sc->bg_none = o->bg_none;
    sc->annot = (struct annot){.legend = o->legend, .title = o->title, .label = o->label,
                               .tf = &sc->tf, .variable = m->variable, .units = m->units,
                               .times = m->times, .time_units = m->time_units};
    value_range(sc, o, &sc->annot.lo, &sc->annot.hi);
    return 0;
}

void scene_pipe_opts(const struct scene *sc, struct trex_pipe_opts *po)
{
    po->threads = sc->threads;
    po->compositors = sc->compositors;
    po->tf = &sc->tf;
    po->unit = sc->unit;
    po->q = sc->q;
    po->renderer = sc->renderer;
    po->clip = sc->clip;
    po->meshes = sc->meshes;
    po->nmeshes = sc->nmeshes;
    po->clip_tf = scene_clip_tf(sc);
    memcpy(po->bg, sc->bg, sizeof po->bg); /* none: black under the RGB (y4m) */
}

int scene_reference(const struct scene *sc, uint32_t t, double sample, unsigned substeps,
                    const atomic_int *cancel, double *out, struct trex_err *e)
{
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(sc, &po);
    return trex_pipe_reference(sc->s, t, &sc->cam, &po, sample, substeps, cancel, out, e);
}

struct trex_pipe_frame scene_frame(const struct scene *sc, uint32_t t)
{
    return (struct trex_pipe_frame){.step = t, .cam = sc->cam, .sample = sc->step};
}

int scene_write_png(const struct scene *sc, const struct trex_frame *frame, const double *img,
                    uint32_t step, const char *path, int depth16, struct trex_err *e)
{
    struct trex_frame f = *frame;
    float *tmp = NULL;
    size_t n = (size_t)f.width * f.height;
    if (img || annot_any(&sc->annot)) { /* a float copy: of img, or to draw on */
        tmp = malloc(n * 4 * sizeof(float));
        if (!tmp) {
            trex_err_set(e, 0, "out of memory");
            return -ENOMEM;
        }
        for (size_t i = 0; i < 4 * n; i++)
            tmp[i] = img ? (float)img[i] : frame->rgba[i];
        f.rgba = tmp;
    }
    if (annot_any(&sc->annot))
        annot_draw(&f, &sc->annot, step);
    int ch = sc->bg_none ? 4 : 3;
    void *rgb = malloc(n * ch * (depth16 ? 2 : 1));
    if (!rgb) {
        free(tmp);
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    if (sc->bg_none)
        trex_frame_to_rgba(&f, depth16, rgb);
    else
        trex_frame_to_rgb(&f, sc->bg, depth16, rgb);
    int r = png_write(path, f.width, f.height, depth16, ch, rgb, e);
    free(rgb);
    free(tmp);
    return r;
}
