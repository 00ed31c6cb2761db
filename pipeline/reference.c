/* The float64 reference of one step: its bricks gathered into one
 * unbricked array of codes, then render/'s reference ray caster, a band
 * of rows per task.  Slow and obviously correct: what `trex accuracy` and
 * `trex render --reference` measure the frame path against. */
#include "pipeline_priv.h"

struct refjob {
    struct trex_reference_params p;
    const double *codes;
    double *out;
};

static int ref_row(void *ctx, size_t y, unsigned worker)
{
    (void)worker;
    struct refjob *j = ctx;
    if (j->p.cancel && atomic_load(j->p.cancel))
        return -EINTR;
    struct trex_reference_params rp = j->p;
    rp.y0 = (uint32_t)y;
    rp.y1 = (uint32_t)y + 1;
    return trex_render_reference(&rp, j->codes, j->out);
}

/* Step t's codes, x fastest, as doubles (the store's own codes). */
static int gather(struct trex_store *s, uint32_t t, double *codes, const atomic_int *cancel,
                  struct trex_err *e)
{
    const struct trex_geom *g = trex_store_geom(s);
    size_t nvox = (size_t)g->dims[0] * g->dims[1] * g->dims[2];
    uint16_t *q = malloc(nvox * sizeof *q);
    if (!q)
        return trex_err_set(e, -ENOMEM, "out of memory for the reference (%zu voxels)", nvox);
    const uint32_t lo[3] = {0, 0, 0};
    int rc = trex_store_read_box(s, t, lo, g->dims, q, cancel, e);
    for (size_t i = 0; rc == 0 && i < nvox; i++)
        codes[i] = q[i];
    free(q);
    return rc;
}

int trex_pipe_reference(struct trex_store *s, uint32_t step, const struct trex_camera *cam,
                        const struct trex_pipe_opts *o, double sample, unsigned substeps,
                        const atomic_int *cancel, double *out, struct trex_err *e)
{
    const struct trex_geom *g = trex_store_geom(s);
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_volume vol;
    for (int a = 0; a < 3; a++) {
        vol.dims[a] = g->dims[a];
        vol.spacing[a] = m->spacing[a];
        vol.origin[a] = m->origin[a];
    }
    struct trex_clip vclip = {0};
    trex_clip_to_voxel(&o->clip, m->direction, &vol, &vclip);
    const struct trex_camera *wcam = cam; /* the world's: the meshes are drawn with it */
    struct trex_camera gcam = *cam; /* in the grid's frame, as the pipeline's */
    trex_camera_to_grid(&gcam, m->direction, m->origin);
    cam = &gcam;
    if (!substeps) {
        trex_err_set(e, 0, "reference renderer: invalid parameters");
        return -EINVAL;
    }
    int r = trex_step_check(&vol, sample / substeps, "the reference step", e);
    if (r < 0)
        return r;
    size_t nvox = (size_t)g->dims[0] * g->dims[1] * g->dims[2];
    uint32_t n = m->map.qmax + 1;
    double *codes = malloc(nvox * sizeof(double));
    double *values = malloc(sizeof(double) * n);
    if (!codes || !values) {
        free(codes);
        free(values);
        trex_err_set(e, 0, "out of memory for the reference (%zu voxels)", nvox);
        return -ENOMEM;
    }
    for (uint32_t q = 0; q < n; q++)
        values[q] = trex_qmap_value(&m->map, q);
    /* embedded geometry: its depths stop the reference's rays, its colour
     * goes under the result (as the pipeline does) */
    size_t npx = (size_t)cam->width * cam->height;
    float *gdepth = NULL, *grgba = NULL;
    if (o->nmeshes) {
        gdepth = malloc(npx * sizeof *gdepth);
        grgba = malloc(npx * 4 * sizeof *grgba);
        if (!gdepth || !grgba) {
            free(gdepth), free(grgba), free(codes), free(values);
            return trex_err_set(e, -ENOMEM, "out of memory");
        }
        trex_meshes_draw(o->meshes, o->nmeshes, wcam, gdepth, grgba);
    }
    if ((r = gather(s, step, codes, cancel, e)) == 0) {
        struct refjob rj = {{.cam = cam, .vol = &vol, .tf = o->tf, .value = values, .ncodes = n,
                             .step = sample, .unit = o->unit, .substeps = substeps,
                             .cancel = cancel, .first = m->map.first, .blend = o->q.blend,
                             .clip = vclip.n ? &vclip : NULL, .clip_tf = o->clip_tf,
                             .geom_depth = gdepth},
                            codes, out};
        r = trex_par_for(o->threads ? o->threads : 1, cam->height, ref_row, &rj);
        for (size_t k = 0; r == 0 && grgba && k < npx; k++) {
            double t = 1 - out[4 * k + 3];
            for (int ch = 0; ch < 4; ch++)
                out[4 * k + ch] += t * grgba[4 * k + ch];
        }
        if (r < 0)
            trex_err_set(e, 0, "%s",
                         r == -EINTR ? "interrupted" : "reference renderer: invalid parameters");
    }
    free(values);
    free(codes);
    free(gdepth);
    free(grgba);
    return r;
}
