#include "scene.h"
#include "pngout.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
    memset(sc, 0, sizeof *sc);
}

/* A transfer-function file (64 MiB at most), read as any input is. */
static int tf_load(const char *path, struct trex_tf *tf, struct trex_err *e)
{
    char *buf = NULL;
    size_t len = 0;
    int r = trex_read_file(path, 64u << 20, &buf, &len, e);
    if (r < 0)
        return r;
    r = trex_tf_parse(buf, len, path, tf, e);
    free(buf);
    return r;
}


int scene_init(struct scene *sc, struct trex_store *s, const struct scene_opts *o,
               const uint32_t *steps, size_t nsteps, struct trex_err *e)
{
    memset(sc, 0, sizeof *sc);
    sc->s = s;
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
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
    /* transfer function (the default camera frames what it shows) */
    int r = o->tf_path ? tf_load(o->tf_path, &sc->tf, e)
                       : trex_tf_default(&sc->tf, m->map.lo, m->map.hi, 0.2);
    if (r < 0) {
        if (!o->tf_path)
            trex_err_set(e, 0, "out of memory");
        return r;
    }
    /* camera: frame the visible bricks from the view's direction, then the
     * absolute and the relative options on top */
    double lo[3], hi[3], dir[3], vup[3];
    if ((r = trex_pipe_visible_box(s, &sc->tf, steps, nsteps, lo, hi, &sc->nvisible, e)) < 0)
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
}

struct trex_pipe_frame scene_frame(const struct scene *sc, uint32_t t)
{
    return (struct trex_pipe_frame){.step = t, .cam = sc->cam, .sample = sc->step};
}

int scene_write_png(const struct trex_frame *frame, const double *img, const char *path,
                    int depth16, struct trex_err *e)
{
    struct trex_frame f = *frame;
    float *tmp = NULL;
    size_t n = (size_t)f.width * f.height;
    if (img) {
        tmp = malloc(n * 4 * sizeof(float));
        if (!tmp) {
            trex_err_set(e, 0, "out of memory");
            return -ENOMEM;
        }
        for (size_t i = 0; i < 4 * n; i++)
            tmp[i] = (float)img[i];
        f.rgba = tmp;
    }
    void *rgb = malloc(n * 3 * (depth16 ? 2 : 1));
    if (!rgb) {
        free(tmp);
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    const float bg[3] = {0, 0, 0};
    trex_frame_to_rgb(&f, bg, depth16, rgb);
    int r = png_write_rgb(path, f.width, f.height, depth16, rgb, e);
    free(rgb);
    free(tmp);
    return r;
}
