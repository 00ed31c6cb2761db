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
    o->up[1] = 1;
    o->threads = cli_default_threads();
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
    case SO_ERT:
        if (parse_double(arg, &o->ert) < 0 || !(o->ert > 0 && o->ert <= 1)) {
            cli_error("--ert: expected an opacity in (0, 1], got '%s'", arg);
            return -1;
        }
        return 1;
    case SO_SHADE:
        o->shade = 1;
        return 1;
    case SO_PREINT:
        o->preint = 1;
        return 1;
    case SO_NOSKIP:
        o->no_skip = 1;
        return 1;
    case SO_NOSIMD:
        o->simd = TREX_SIMD_SCALAR;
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
    if (!sc->g) {
        trex_tf_free(&sc->tf);
        return;
    }
    for (uint32_t b = 0; b < sc->g->nbricks; b++) {
        if (sc->payload)
            free(sc->payload[b]);
        if (sc->tile_mem)
            free(sc->tile_mem[b]);
        if (sc->cellmm)
            free(sc->cellmm[b]);
        if (sc->empty)
            free(sc->empty[b]);
    }
    free(sc->cellmm);
    free(sc->empty);
    free(sc->empty_gen);
    free(sc->payload);
    free(sc->pl_step);
    free(sc->tile_mem);
    free(sc->tile_cap);
    free(sc->tiles);
    free(sc->order);
    for (int a = 0; a < 3; a++)
        free(sc->planes[a]);
    free(sc->values);
    free(sc->alpha);
    trex_tf_free(&sc->tf);
    trex_tf_table_free(&sc->table);
    trex_preint_free(&sc->preint);
    trex_frame_free(&sc->frame);
    memset(sc, 0, sizeof *sc);
}
/* A transfer-function file (64 MiB at most), read as any input is. */
static int tf_load(const char *path, struct trex_tf *tf, char *msg, size_t msglen)
{
    char *buf = NULL;
    size_t len = 0;
    struct trex_err e;
    int r = trex_read_file(path, 64u << 20, &buf, &len, &e);
    if (r < 0) {
        snprintf(msg, msglen, "%s", e.msg);
        return r;
    }
    r = trex_tf_parse(buf, len, path, tf, msg, msglen);
    free(buf);
    return r;
}


int scene_init(struct scene *sc, struct trex_store *s, const struct scene_opts *o, char *msg,
               size_t msglen)
{
    memset(sc, 0, sizeof *sc);
    sc->s = s;
    sc->m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    for (int a = 0; a < 3; a++) {
        sc->vol.dims[a] = g->dims[a];
        sc->vol.spacing[a] = sc->m->spacing[a];
        sc->vol.origin[a] = sc->m->origin[a];
    }
    if (g->ghost < 1) {
        snprintf(msg, msglen, "%s: bricks have no ghost voxels; rendering needs --ghost 1 or more",
                 trex_store_brick_path(s, 0));
        return -EINVAL;
    }
    double smin = fmin(sc->vol.spacing[0], fmin(sc->vol.spacing[1], sc->vol.spacing[2]));
    sc->step = o->step > 0 ? o->step : smin / 2;
    sc->unit = o->unit > 0 ? o->unit : smin;
    if (trex_step_check(&sc->vol, sc->step, "--step", msg, msglen) < 0)
        return -EINVAL;
    /* camera: frame the whole volume by default */
    double c[3], r2 = 0;
    for (int a = 0; a < 3; a++) {
        double ext = (g->dims[a] - 1) * sc->vol.spacing[a];
        c[a] = sc->vol.origin[a] + ext / 2;
        r2 += ext * ext / 4;
    }
    double R = sqrt(r2) > 0 ? sqrt(r2) : 1;
    struct trex_camera *cam = &sc->cam;
    memcpy(cam->at, o->have_at ? o->at : c, sizeof cam->at);
    memcpy(cam->up, o->up, sizeof cam->up);
    cam->fov = o->fov;
    cam->ortho = o->ortho;
    cam->width = o->width;
    cam->height = o->height;
    if (o->have_eye)
        memcpy(cam->eye, o->eye, sizeof cam->eye);
    else {
        double dist = o->ortho > 0 ? 2 * R : R / sin(o->fov * M_PI / 360) * 1.05;
        memcpy(cam->eye, cam->at, sizeof cam->eye);
        cam->eye[2] += dist;
    }
    if (trex_camera_init(cam, msg, msglen) < 0)
        return -EINVAL;
    /* transfer function */
    int r = o->tf_path ? tf_load(o->tf_path, &sc->tf, msg, msglen)
                       : trex_tf_default(&sc->tf, sc->m->map.lo, sc->m->map.hi, 0.2);
    if (r < 0) {
        if (!o->tf_path)
            snprintf(msg, msglen, "out of memory");
        return r;
    }
    sc->g = g;
    sc->ncodes = sc->m->map.qmax + 1;
    sc->values = malloc(sizeof(double) * sc->ncodes);
    sc->payload = calloc(g->nbricks, sizeof *sc->payload);
    sc->pl_step = malloc(g->nbricks * sizeof *sc->pl_step);
    for (uint32_t b = 0; sc->pl_step && b < g->nbricks; b++)
        sc->pl_step[b] = -1;
    sc->tile_mem = calloc(g->nbricks, sizeof *sc->tile_mem);
    sc->tile_cap = calloc(g->nbricks, sizeof *sc->tile_cap);
    sc->tiles = calloc(g->nbricks, sizeof *sc->tiles);
    sc->cellmm = calloc(g->nbricks, sizeof *sc->cellmm);
    sc->empty = calloc(g->nbricks, sizeof *sc->empty);
    sc->empty_gen = calloc(g->nbricks, sizeof *sc->empty_gen);
    sc->ncells = trex_cells_count(g->sdims, g->ghost, sc->ncell);
    sc->order = calloc(g->nbricks, sizeof *sc->order);
    int ok = sc->values && sc->payload && sc->pl_step && sc->cellmm && sc->empty && sc->empty_gen && sc->tile_mem && sc->tile_cap && sc->tiles && sc->order;
    for (int a = 0; ok && a < 3; a++) {
        ok = (sc->planes[a] = malloc(sizeof(double) * (g->nb[a] + 1))) != NULL;
        for (uint32_t i = 0; ok && i <= g->nb[a]; i++) {
            double v = i < g->nb[a] ? (double)i * g->brick[a] : g->dims[a] - 1.0;
            sc->planes[a][i] = sc->vol.origin[a] + v * sc->vol.spacing[a];
        }
    }
    sc->alpha = ok ? malloc(sizeof(float) * cam->width * cam->height) : NULL;
    ok = ok && sc->alpha;
    if (!ok || trex_frame_init(&sc->frame, cam->width, cam->height) < 0) {
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    for (uint32_t q = 0; q < sc->ncodes; q++)
        sc->values[q] = trex_qmap_value(&sc->m->map, q);
    if (trex_tf_table_build(&sc->table, &sc->tf, sc->values, sc->ncodes, sc->step / sc->unit) < 0) {
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    sc->threads = o->threads ? o->threads : 1;
    sc->compositors = o->compositors ? o->compositors : sc->threads;
    sc->rp = (struct trex_render_params){.cam = &sc->cam, .vol = &sc->vol, .tf = &sc->table,
                                         .step = sc->step,
                                         .ert = o->ert > 0 ? (float)o->ert : 0.99f,
                                         .ka = 0.3f, .kd = 0.7f, .ks = 0.3f, .shininess = 24};
    if (sc->rp.ert >= 1)
        sc->rp.ert = 2; /* never reached */
    sc->rp.shade = o->shade;
    sc->rp.cancel = &cli_interrupted;
    sc->no_skip = o->no_skip;
    sc->rp.simd = o->simd;
    if (o->preint) {
        if (trex_preint_build(&sc->preint, &sc->tf, sc->values, sc->ncodes, sc->step / sc->unit) <
            0) {
            snprintf(msg, msglen, "out of memory");
            return -ENOMEM;
        }
        sc->rp.preint = &sc->preint;
    }
    return 0;
}

struct job {
    struct scene *sc;
    uint32_t t;
    struct scene_stats st[64];
    char msg[64][1024];
    int32_t (*fp)[4];
    uint8_t *todo;
    /* work items: rows [y0, y1) of brick b's footprint */
    struct item {
        uint32_t b;
        int32_t y0, y1;
    } *items;
    size_t nitems;
    size_t *first_item, *items_of; /* per brick: its first item, how many */
    size_t item0;            /* render_rows_from: offset of the current brick */
};

/* Phase 1: the payloads of the bricks to render, read once per step. */
static int load_one(void *p, size_t i, unsigned worker)
{
    struct job *j = p;
    struct scene *sc = j->sc;
    uint32_t b = (uint32_t)i;
    if (!j->todo[b])
        return 0;
    if (sc->pl_step[b] == (int64_t)j->t) {
        if (!sc->reprepare)
            return 0;
        /* the payload is here: only its preparation is done again */
        trex_cells_minmax(sc->payload[b], sc->g->sdims, sc->g->ghost,
                          sc->requant8 ? 1 : sc->g->vbytes, sc->cellmm[b]);
        sc->empty_gen[b] = -1;
        return 0;
    }
    if (cli_interrupted)
        return -EINTR;
    /* + 64: the vector loop's gathers read a word at the last voxel */
    if (!sc->payload[b] && !(sc->payload[b] = malloc(sc->g->payload_bytes + 64)))
        return -ENOMEM;
    struct trex_err e;
    sc->pl_step[b] = -1;
    if (trex_store_read(sc->s, j->t, b, sc->payload[b], 1, &e) < 0) {
        snprintf(j->msg[worker], sizeof j->msg[worker], "%s", e.msg);
        return -EIO;
    }
    j->st[worker].bytes_read += sc->g->payload_bytes;
    if (sc->requant8) {
        /* in place: u16 codes -> u8 codes of the 8-bit map, same range */
        size_t n = sc->g->payload_bytes / 2;
        const uint16_t *src = sc->payload[b];
        uint8_t *dst = sc->payload[b];
        double f = 255.0 / sc->m->map.qmax;
        for (size_t k = 0; k < n; k++)
            dst[k] = (uint8_t)lrint(src[k] * f);
    }
    if (!sc->cellmm[b] && !(sc->cellmm[b] = malloc(sizeof(uint16_t) * 2 * sc->ncells)))
        return -ENOMEM;
    trex_cells_minmax(sc->payload[b], sc->g->sdims, sc->g->ghost, sc->requant8 ? 1 : sc->g->vbytes,
                      sc->cellmm[b]);
    sc->empty_gen[b] = -1;
    sc->pl_step[b] = j->t;
    return 0;
}

/* Phase 1b: which macro-cells of each brick are empty under the current
 * classification (redone only when the brick or the classification
 * changed). */
static int classify_cells(void *p, size_t i, unsigned worker)
{
    (void)worker;
    struct job *j = p;
    struct scene *sc = j->sc;
    uint32_t b = (uint32_t)i;
    if (!j->todo[b] || sc->empty_gen[b] == sc->class_gen)
        return 0;
    if (!sc->empty[b] && !(sc->empty[b] = calloc(sc->ncells + 4, 1)))
        return -ENOMEM;
    trex_cells_classify(sc->cellmm[b], sc->ncell, &sc->table, sc->rp.preint, sc->empty[b]);
    sc->empty_gen[b] = sc->class_gen;
    return 0;
}

/* Phase 2: a band of rows of one brick's footprint.  Items are fixed by
 * the footprints alone, so any thread count gives the same image. */
static int render_rows(void *p, size_t i, unsigned worker)
{
    struct job *j = p;
    struct scene *sc = j->sc;
    const struct trex_geom *g = sc->g;
    if (cli_interrupted)
        return -EINTR;
    const struct item *it = &j->items[i];
    uint32_t b = it->b;
    const int32_t *fp = j->fp[b];
    int32_t sub[4] = {fp[0], it->y0, fp[2], it->y1};
    uint32_t lo[3], hi[3];
    trex_geom_brick_box(g, b, lo, hi);
    uint32_t vb = sc->requant8 ? 1 : g->vbytes;
    struct trex_brick_data bd = {.data = sc->payload[b], .ghost = g->ghost, .vbytes = vb,
                                 .empty = sc->no_skip ? NULL : sc->empty[b]};
    memcpy(bd.ncell, sc->ncell, sizeof bd.ncell);
    for (int a = 0; a < 3; a++) {
        bd.sdims[a] = g->sdims[a];
        bd.lo[a] = lo[a];
        bd.hi[a] = hi[a];
    }
    bd.stride[0] = vb;
    bd.stride[1] = (size_t)vb * g->sdims[0];
    bd.stride[2] = bd.stride[1] * g->sdims[1];
    float *out = sc->tile_mem[b] + 4 * (size_t)(it->y0 - fp[1]) * (size_t)(fp[2] - fp[0]);
    j->st[worker].samples += trex_render_brick(&sc->rp, &bd, sub, out);
    return 0;
}

static int render_rows_from(void *p, size_t i, unsigned worker)
{
    struct job *j = p;
    return render_rows(p, j->item0 + i, worker);
}

static void job_free(struct job *j)
{
    if (!j)
        return;
    free(j->first_item);
    free(j->items_of);
    free(j->fp);
    free(j->todo);
    free(j->items);
    free(j);
}

#define ROWS_PER_ITEM 8

int scene_render(struct scene *sc, uint32_t t, struct scene_stats *st, char *msg, size_t msglen)
{
    const struct trex_geom *g = sc->g;
    memset(st, 0, sizeof *st);
    st->bricks = g->nbricks;
    struct job *j = calloc(1, sizeof *j);
    if (j) {
        j->fp = malloc(sizeof *j->fp * g->nbricks);
        j->todo = calloc(g->nbricks, 1);
    }
    if (!j || !j->fp || !j->todo) {
        job_free(j);
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    j->sc = sc;
    j->t = t;
    /* Leave out what the scene does not need: transparent and off-screen
     * bricks are neither read nor rendered. */
    size_t nitems = 0;
    for (uint32_t b = 0; b < g->nbricks; b++) {
        const struct trex_brick_rec *rec = trex_store_rec(sc->s, t, b);
        uint32_t lo[3], hi[3];
        trex_geom_brick_box(g, b, lo, hi);
        sc->tiles[b].rgba = NULL;
        uint32_t qlo = rec->qmin, qhi = rec->qmax;
        if (sc->requant8) {
            qlo = (uint32_t)lrint(qlo * 255.0 / sc->m->map.qmax);
            qhi = (uint32_t)lrint(qhi * 255.0 / sc->m->map.qmax);
        }
        int vis = trex_brick_classify(&sc->rp, qlo, qhi, lo, hi, j->fp[b]);
        if (vis == TREX_BRICK_TRANSPARENT)
            st->transparent++;
        else if (vis == TREX_BRICK_OFFSCREEN)
            st->offscreen++;
        else {
            j->todo[b] = 1;
            st->rendered++;
            nitems += (size_t)(j->fp[b][3] - j->fp[b][1] + ROWS_PER_ITEM - 1) / ROWS_PER_ITEM;
        }
    }
    j->items = malloc((nitems ? nitems : 1) * sizeof *j->items);
    j->first_item = calloc(g->nbricks, sizeof *j->first_item);
    j->items_of = calloc(g->nbricks, sizeof *j->items_of);
    int r = j->items && j->first_item && j->items_of ? 0 : -ENOMEM;
    for (uint32_t b = 0; r == 0 && b < g->nbricks; b++) {
        if (!j->todo[b])
            continue;
        const int32_t *fp = j->fp[b];
        size_t need = (size_t)(fp[2] - fp[0]) * (size_t)(fp[3] - fp[1]) * 4;
        if (need > sc->tile_cap[b]) {
            free(sc->tile_mem[b]);
            sc->tile_cap[b] = 0;
            if (!(sc->tile_mem[b] = malloc(need * sizeof(float)))) {
                r = -ENOMEM;
                break;
            }
            sc->tile_cap[b] = need;
        }
        sc->tiles[b] = (struct trex_tile){fp[0], fp[1], fp[2], fp[3], sc->tile_mem[b]};
        j->first_item[b] = j->nitems;
        for (int32_t y = fp[1]; y < fp[3]; y += ROWS_PER_ITEM)
            j->items[j->nitems++] =
                (struct item){b, y, y + ROWS_PER_ITEM < fp[3] ? y + ROWS_PER_ITEM : fp[3]};
        j->items_of[b] = j->nitems - j->first_item[b];
    }
    double t0 = trex_now();
    unsigned nt = sc->threads > 64 ? 64 : sc->threads;
    if (r == 0)
        r = par_for(nt, g->nbricks, load_one, j);
    if (r == 0)
        r = par_for(nt, g->nbricks, classify_cells, j);
    double t1 = trex_now();
    const double *planes[3] = {sc->planes[0], sc->planes[1], sc->planes[2]};
    trex_visibility_order(g->nb, planes, sc->cam.eye, sc->cam.ortho > 0, sc->cam.fwd, sc->order);
    if (r == 0 && sc->rp.ert < 1 && sc->alpha) {
        /* Occlusion: bricks front to back, each told the opacity already in
         * front of it, so rays hidden by nearer bricks are not cast.  Items
         * are grouped by brick (j->first_item). */
        memset(sc->alpha, 0, sizeof(float) * sc->cam.width * sc->cam.height);
        sc->rp.alpha_in = sc->alpha;
        sc->rp.alpha_stride = sc->cam.width;
        for (uint32_t n = g->nbricks; n-- > 0 && r == 0;) {
            uint32_t b = sc->order[n];
            if (!j->todo[b])
                continue;
            j->item0 = j->first_item[b];
            r = par_for(nt, j->items_of[b], render_rows_from, j);
            const struct trex_tile *tl = &sc->tiles[b];
            trex_tile_accumulate_alpha(tl, sc->alpha, sc->cam.width, tl->y0, tl->y1);
        }
        sc->rp.alpha_in = NULL;
    } else if (r == 0)
        r = par_for(nt, j->nitems, render_rows, j);
    double t2 = trex_now();
    for (unsigned i = 0; i < 64; i++) {
        st->samples += j->st[i].samples;
        st->bytes_read += j->st[i].bytes_read;
    }
    if (r < 0) {
        const char *m = "out of memory";
        for (unsigned i = 0; i < 64; i++)
            if (j->msg[i][0]) {
                m = j->msg[i];
                break;
            }
        snprintf(msg, msglen, "%s", r == -EINTR ? "interrupted" : m);
        job_free(j);
        return r;
    }
    trex_frame_clear(&sc->frame);
    trex_composite(&sc->frame, sc->tiles, sc->order, g->nbricks, sc->compositors);
    double t3 = trex_now();
    st->read_ms = (t1 - t0) * 1e3;
    st->render_ms = (t2 - t1) * 1e3;
    st->composite_ms = (t3 - t2) * 1e3;
    job_free(j);
    return 0;
}

int scene_reclassify(struct scene *sc, int preint, char *msg, size_t msglen)
{
    const struct trex_qmap *map = sc->requant8 ? &sc->map8 : &sc->m->map;
    uint32_t n = map->qmax + 1;
    if (n != sc->ncodes) {
        double *v = realloc(sc->values, sizeof(double) * n);
        if (!v) {
            snprintf(msg, msglen, "out of memory");
            return -ENOMEM;
        }
        sc->values = v;
        sc->ncodes = n;
    }
    for (uint32_t q = 0; q < n; q++)
        sc->values[q] = trex_qmap_value(map, q);
    trex_tf_table_free(&sc->table);
    trex_preint_free(&sc->preint);
    sc->rp.preint = NULL;
    sc->rp.step = sc->step;
    if (trex_tf_table_build(&sc->table, &sc->tf, sc->values, n, sc->step / sc->unit) < 0 ||
        (preint && trex_preint_build(&sc->preint, &sc->tf, sc->values, n, sc->step / sc->unit) < 0)) {
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    if (preint)
        sc->rp.preint = &sc->preint;
    sc->class_gen++;
    return 0;
}

int scene_set_requant8(struct scene *sc, int on, int preint, char *msg, size_t msglen)
{
    if (on && sc->g->vbytes != 2) {
        snprintf(msg, msglen, "the store already has 8-bit codes");
        return -EINVAL;
    }
    if (on)
        trex_qmap_init(&sc->map8, sc->m->map.kind, 8, sc->m->map.lo, sc->m->map.hi);
    if (sc->requant8 != on)
        for (uint32_t b = 0; b < sc->g->nbricks; b++)
            sc->pl_step[b] = -1;
    sc->requant8 = on;
    return scene_reclassify(sc, preint, msg, msglen);
}

struct refjob {
    struct trex_reference_params p;
    const double *codes;
    double *out;
};

static int ref_row(void *p, size_t y, unsigned worker)
{
    (void)worker;
    struct refjob *j = p;
    if (cli_interrupted)
        return -EINTR;
    struct trex_reference_params rp = j->p;
    rp.y0 = (uint32_t)y;
    rp.y1 = (uint32_t)y + 1;
    return trex_render_reference(&rp, j->codes, j->out);
}

int scene_reference(struct scene *sc, uint32_t t, unsigned substeps, double *out, char *msg,
                    size_t msglen)
{
    const struct trex_geom *g = sc->g;
    size_t nvox = (size_t)g->dims[0] * g->dims[1] * g->dims[2];
    double *codes = malloc(nvox * sizeof(double));
    void *pl = malloc(g->payload_bytes);
    if (!codes || !pl) {
        free(codes);
        free(pl);
        snprintf(msg, msglen, "out of memory for the reference (%zu voxels)", nvox);
        return -ENOMEM;
    }
    for (uint32_t b = 0; b < g->nbricks; b++) {
        struct trex_err e;
        if (trex_store_read(sc->s, t, b, pl, 1, &e) < 0) {
            snprintf(msg, msglen, "%s", e.msg);
            free(codes);
            free(pl);
            return -EIO;
        }
        uint32_t lo[3], hi[3];
        trex_geom_brick_box(g, b, lo, hi);
        for (uint32_t z = lo[2]; z < hi[2]; z++)
            for (uint32_t y = lo[1]; y < hi[1]; y++)
                for (uint32_t x = lo[0]; x < hi[0]; x++) {
                    size_t si = (((size_t)(z - lo[2] + g->ghost) * g->sdims[1]) +
                                 (y - lo[1] + g->ghost)) * g->sdims[0] + (x - lo[0] + g->ghost);
                    codes[((size_t)z * g->dims[1] + y) * g->dims[0] + x] =
                        g->vbytes == 1 ? ((uint8_t *)pl)[si] : ((uint16_t *)pl)[si];
                }
    }
    free(pl);
    /* the store's own codes and map, whatever the scene renders */
    uint32_t n = sc->m->map.qmax + 1;
    double *values = malloc(sizeof(double) * n);
    if (!values) {
        free(codes);
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    for (uint32_t q = 0; q < n; q++)
        values[q] = trex_qmap_value(&sc->m->map, q);
    struct refjob rj = {{&sc->cam, &sc->vol, &sc->tf, values, n, sc->step, sc->unit, substeps,
                         0, 0, &cli_interrupted},
                        codes, out};
    int r = -EINVAL;
    if (!substeps) {
        snprintf(msg, msglen, "reference renderer: invalid parameters");
    } else if ((r = trex_step_check(&sc->vol, sc->step / substeps, "the reference step", msg,
                                    msglen)) == 0) {
        r = par_for(sc->threads, sc->cam.height, ref_row, &rj);
        if (r < 0)
            snprintf(msg, msglen, "%s",
                     r == -EINTR ? "interrupted" : "reference renderer: invalid parameters");
    }
    free(values);
    free(codes);
    return r;
}

int scene_write_png(const struct scene *sc, const double *img, const char *path, int depth16,
                    char *msg, size_t msglen)
{
    struct trex_frame f = sc->frame;
    float *tmp = NULL;
    size_t n = (size_t)f.width * f.height;
    if (img) {
        tmp = malloc(n * 4 * sizeof(float));
        if (!tmp) {
            snprintf(msg, msglen, "out of memory");
            return -ENOMEM;
        }
        for (size_t i = 0; i < 4 * n; i++)
            tmp[i] = (float)img[i];
        f.rgba = tmp;
    }
    void *rgb = malloc(n * 3 * (depth16 ? 2 : 1));
    if (!rgb) {
        free(tmp);
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    const float bg[3] = {0, 0, 0};
    trex_frame_to_rgb(&f, bg, depth16, rgb);
    int r = png_write_rgb(path, f.width, f.height, depth16, rgb, msg, msglen);
    free(rgb);
    free(tmp);
    return r;
}
