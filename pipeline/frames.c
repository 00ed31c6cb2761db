/* The frame list of a playback: steps in order, looped or reversed, seen
 * through a fixed, orbiting or key-framed camera, with progressive
 * refinement where the camera stops. */
#include "pipeline_priv.h"

/* Rotates v about the unit axis u by angle a (radians). */
static void rotate(double v[3], const double u[3], double a)
{
    double c = cos(a), s = sin(a), d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    double x[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                   u[0] * v[1] - u[1] * v[0]};
    for (int i = 0; i < 3; i++)
        v[i] = v[i] * c + x[i] * s + u[i] * d * (1 - c);
}

static int same_view(const struct trex_camera *a, const struct trex_camera *b)
{
    return !memcmp(a->eye, b->eye, sizeof a->eye) && !memcmp(a->at, b->at, sizeof a->at) &&
           !memcmp(a->up, b->up, sizeof a->up);
}

/* Frame i's camera: the base view, orbited or on the path. */
static int camera_of(const struct trex_frames_spec *sp, uint64_t i, uint64_t n, const double up[3],
                     struct trex_camera *cam, struct trex_err *e)
{
    *cam = sp->cam;
    if (sp->orbit != 0) {
        double v[3];
        for (int j = 0; j < 3; j++)
            v[j] = cam->eye[j] - cam->at[j];
        rotate(v, up, (double)i * sp->orbit * M_PI / 180);
        for (int j = 0; j < 3; j++)
            cam->eye[j] = cam->at[j] + v[j];
    } else if (sp->keys && sp->nkeys) {
        const struct trex_camera_key *k = sp->keys;
        double t = n > 1 ? (double)i * (double)(sp->nkeys - 1) / (double)(n - 1) : 0;
        size_t k0 = (size_t)t, k1 = k0 + 1 < sp->nkeys ? k0 + 1 : k0;
        double u = t - (double)k0;
        for (int j = 0; j < 3; j++) {
            cam->eye[j] = k[k0].eye[j] + u * (k[k1].eye[j] - k[k0].eye[j]);
            cam->at[j] = k[k0].at[j] + u * (k[k1].at[j] - k[k0].at[j]);
            cam->up[j] = k[k0].up[j] + u * (k[k1].up[j] - k[k0].up[j]);
        }
    }
    struct trex_err why;
    if (trex_camera_init(cam, &why) < 0) {
        trex_err_set(e, 0, "frame %llu: %s", (unsigned long long)i, why.msg);
        return -EINVAL;
    }
    return 0;
}

/* Progressive refinement: moving frames at the interactive distance, and
 * after the last frame of a motion the same view at full quality. */
static int refine(struct trex_pipe_frame **frames, uint64_t *n, double interactive)
{
    struct trex_pipe_frame *f = *frames, *g = calloc(2 * *n, sizeof *g);
    if (!g)
        return -ENOMEM;
    uint64_t m = 0;
    for (uint64_t i = 0; i < *n; i++) {
        int moved_in = i > 0 && !same_view(&f[i].cam, &f[i - 1].cam);
        int moves_on = i + 1 < *n && !same_view(&f[i].cam, &f[i + 1].cam);
        g[m] = f[i];
        if (moved_in || moves_on) {
            g[m++].sample = interactive;
            if (!moves_on) {
                g[m] = f[i];
                g[m++].refined = 1;
            }
        } else
            m++;
    }
    free(f);
    *frames = g;
    *n = m;
    return 0;
}

int trex_frames_build(const struct trex_frames_spec *sp, struct trex_pipe_frame **out,
                      uint64_t *nout, struct trex_err *e)
{
    *out = NULL;
    *nout = 0;
    uint64_t loop = sp->loop ? sp->loop : 1, n = sp->nsteps * loop;
    if (!sp->nsteps) {
        trex_err_set(e, 0, "no steps to play");
        return -EINVAL;
    }
    if (n > TREX_MAX_FRAMES || n / loop != sp->nsteps) {
        trex_err_set(e, 0, "%llu frames is too many (at most 1 000 000)",
                     (unsigned long long)n);
        return -E2BIG;
    }
    struct trex_pipe_frame *frames = calloc(n, sizeof *frames);
    if (!frames) {
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    /* the orbit's axis: the view's up, made unit */
    double up[3], ul = 0;
    memcpy(up, sp->cam.up, sizeof up);
    for (int i = 0; i < 3; i++)
        ul += up[i] * up[i];
    ul = sqrt(ul);
    for (int i = 0; i < 3; i++)
        up[i] /= ul > 0 ? ul : 1;
    for (uint64_t i = 0; i < n; i++) {
        uint64_t k = i % sp->nsteps;
        frames[i].step = sp->steps[sp->reverse ? sp->nsteps - 1 - k : k];
        frames[i].sample = sp->sample;
        int rc = camera_of(sp, i, n, up, &frames[i].cam, e);
        if (rc < 0) {
            free(frames);
            return rc;
        }
    }
    if (sp->interactive > 0 && refine(&frames, &n, sp->interactive) < 0) {
        free(frames);
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    *out = frames;
    *nout = n;
    return 0;
}
