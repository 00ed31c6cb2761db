/* The brick grid split into convex regions along brick boundaries, one
 * per rank, as a tree whose levels follow the compositor's radix-k rounds
 * (trex_composite_mpi.h): each node's box of bricks cut into k slabs along
 * its longest axis, balanced by weight (bytes to read, or the bricks a
 * playback shows); and the visibility order of the regions for a camera,
 * from the tree's recursion (far slabs first at every node), which is the
 * order the compositor needs. */
#include "pipeline_priv.h"

void trex_decomp_free(struct trex_decomp *d)
{
    if (!d)
        return;
    free(d->box);
    free(d->rank_of);
    free(d->node);
    memset(d, 0, sizeof *d);
}

struct build {
    const struct trex_geom *g;
    const uint64_t *weight;
    struct trex_decomp *d;
    size_t nnode;
};

static uint64_t slice_weight(const struct build *b, const uint32_t lo[3], const uint32_t hi[3],
                             int axis, uint32_t i)
{
    uint64_t w = 0;
    uint32_t l[3] = {lo[0], lo[1], lo[2]}, h[3] = {hi[0], hi[1], hi[2]};
    l[axis] = i, h[axis] = i + 1;
    for (uint32_t z = l[2]; z < h[2]; z++)
        for (uint32_t y = l[1]; y < h[1]; y++)
            for (uint32_t x = l[0]; x < h[0]; x++)
                w += b->weight ? b->weight[trex_geom_brick_id(b->g, x, y, z)] : 1;
    return w;
}

/* Node of level `level` (the leaves' parents are level 0) over the bricks
 * [lo, hi), its ranks from `base` on.  Returns the node's index. */
static size_t build_node(struct build *b, int level, uint32_t base, const uint32_t lo[3],
                         const uint32_t hi[3])
{
    struct trex_decomp *d = b->d;
    size_t me = b->nnode++;
    struct trex_decomp_node *n = &d->node[me];
    memcpy(n->lo, lo, sizeof n->lo);
    memcpy(n->hi, hi, sizeof n->hi);
    n->base = base;
    if (level < 0) { /* a leaf: rank base's region */
        n->k = 0;
        uint32_t *bx = d->box[base];
        memcpy(bx, lo, 3 * sizeof *bx);
        memcpy(bx + 3, hi, 3 * sizeof *bx);
        for (uint32_t z = lo[2]; z < hi[2]; z++)
            for (uint32_t y = lo[1]; y < hi[1]; y++)
                for (uint32_t x = lo[0]; x < hi[0]; x++)
                    d->rank_of[trex_geom_brick_id(b->g, x, y, z)] = base;
        return me;
    }
    unsigned k = d->k[level];
    uint32_t sub = 1;
    for (int l = 0; l < level; l++)
        sub *= d->k[l];
    int axis = 0;
    for (int a = 1; a < 3; a++)
        if (hi[a] - lo[a] > hi[axis] - lo[axis])
            axis = a;
    n->k = k;
    n->axis = axis;
    /* cuts where the weight before them comes nearest j / k of the node's,
     * each slab at least one slice thick while there are slices for all */
    uint32_t m = hi[axis] - lo[axis];
    uint64_t *pref = malloc(((size_t)m + 1) * sizeof *pref);
    if (!pref)
        return SIZE_MAX;
    pref[0] = 0;
    for (uint32_t i = 0; i < m; i++)
        pref[i + 1] = pref[i] + slice_weight(b, lo, hi, axis, lo[axis] + i);
    uint32_t thick = m >= k; /* every slab can have a slice */
    n->cut[0] = lo[axis];
    for (unsigned j = 1; j < k; j++) {
        long double want = (long double)pref[m] * j / k;
        uint32_t i = n->cut[j - 1] + thick, top = hi[axis] - (thick ? k - j : 0);
        uint32_t first = i;
        while (i < top && (long double)pref[i - lo[axis]] < want)
            i++;
        /* (the slice before, if that leaves the weight nearer) */
        if (i > first && want - (long double)pref[i - 1 - lo[axis]] <
                             (long double)pref[i - lo[axis]] - want)
            i--;
        n->cut[j] = i;
    }
    n->cut[k] = hi[axis];
    free(pref);
    for (unsigned j = 0; j < k; j++) {
        uint32_t clo[3], chi[3];
        memcpy(clo, lo, sizeof clo);
        memcpy(chi, hi, sizeof chi);
        clo[axis] = n->cut[j];
        chi[axis] = n->cut[j + 1];
        size_t c = build_node(b, level - 1, base + j * sub, clo, chi);
        if (c == SIZE_MAX)
            return SIZE_MAX;
        n->child[j] = (uint32_t)c;
    }
    return me;
}

static int build_in(const struct trex_geom *g, const uint32_t lo[3], const uint32_t hi[3],
                    unsigned nranks, const unsigned *k, unsigned nlevels,
                    const uint64_t *weight, struct trex_decomp *d, struct trex_err *e);

int trex_decomp_build(const struct trex_geom *g, unsigned nranks, const unsigned *k,
                      unsigned nlevels, const uint64_t *weight, struct trex_decomp *d,
                      struct trex_err *e)
{
    const uint32_t lo[3] = {0, 0, 0}, hi[3] = {g->nb[0], g->nb[1], g->nb[2]};
    return build_in(g, lo, hi, nranks, k, nlevels, weight, d, e);
}

int trex_decomp_nodes(const struct trex_geom *g, const uint8_t *mask, const uint64_t *weight,
                      unsigned nnodes, int *node_of, struct trex_err *e)
{
    if (nnodes < 1 || nnodes > TREX_DECOMP_MAX_K)
        return trex_err_set(e, -EINVAL, "%u memory nodes", nnodes);
    uint32_t lo[3] = {UINT32_MAX, UINT32_MAX, UINT32_MAX}, hi[3] = {0, 0, 0};
    for (uint32_t b = 0; b < g->nbricks; b++) {
        node_of[b] = -1;
        if (mask && !mask[b])
            continue;
        uint32_t c[3];
        trex_geom_brick_coord(g, b, c);
        for (int a = 0; a < 3; a++) {
            lo[a] = c[a] < lo[a] ? c[a] : lo[a];
            hi[a] = c[a] + 1 > hi[a] ? c[a] + 1 : hi[a];
        }
    }
    if (lo[0] == UINT32_MAX) /* no bricks */
        return 0;
    if (nnodes == 1) {
        for (uint32_t b = 0; b < g->nbricks; b++)
            node_of[b] = mask && !mask[b] ? -1 : 0;
        return 0;
    }
    /* the box's bricks outside the mask weigh nothing */
    uint64_t *w = malloc(g->nbricks * sizeof *w);
    if (!w)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (uint32_t b = 0; b < g->nbricks; b++)
        w[b] = mask && !mask[b] ? 0 : weight ? weight[b] : 1;
    struct trex_decomp d;
    int r = build_in(g, lo, hi, nnodes, &nnodes, 1, w, &d, e);
    free(w);
    if (r < 0)
        return r;
    for (uint32_t b = 0; b < g->nbricks; b++)
        node_of[b] = (mask && !mask[b]) || d.rank_of[b] >= nnodes ? -1 : (int)d.rank_of[b];
    trex_decomp_free(&d);
    return 0;
}

static int build_in(const struct trex_geom *g, const uint32_t lo[3], const uint32_t hi[3],
                    unsigned nranks, const unsigned *k, unsigned nlevels,
                    const uint64_t *weight, struct trex_decomp *d, struct trex_err *e)
{
    memset(d, 0, sizeof *d);
    uint64_t prod = 1;
    if (nlevels > TREX_DECOMP_MAX_LEVELS)
        return trex_err_set(e, -EINVAL, "a decomposition of more than %d levels",
                            TREX_DECOMP_MAX_LEVELS);
    for (unsigned l = 0; l < nlevels; l++) {
        if (k[l] < 2 || k[l] > TREX_DECOMP_MAX_K)
            return trex_err_set(e, -EINVAL, "a decomposition level of %u parts", k[l]);
        prod *= k[l];
    }
    if (prod != nranks || !nranks)
        return trex_err_set(e, -EINVAL, "%u ranks are not the product of the levels' parts",
                            nranks);
    d->nranks = nranks;
    d->nlevels = nlevels;
    memcpy(d->k, k, nlevels * sizeof *k);
    /* nodes: at most 2 nranks - 1 for binary levels; k-ary ones fewer */
    size_t cap = 2 * (size_t)nranks;
    d->box = calloc(nranks, sizeof *d->box);
    d->rank_of = malloc((g->nbricks ? g->nbricks : 1) * sizeof *d->rank_of);
    d->node = calloc(cap, sizeof *d->node);
    if (!d->box || !d->rank_of || !d->node) {
        trex_decomp_free(d);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    for (uint32_t i = 0; i < g->nbricks; i++)
        d->rank_of[i] = UINT32_MAX; /* (outside the box) */
    struct build b = {g, weight, d, 0};
    if (build_node(&b, (int)nlevels - 1, 0, lo, hi) == SIZE_MAX) {
        trex_decomp_free(d);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    d->nnode = b.nnode;
    return 0;
}

struct order {
    const struct trex_decomp *d;
    const double *planes[3];
    const double *eye, *dir;
    int ortho;
    int *out;
    unsigned n;
};

/* Emits node i's ranks, far to near: along the node's axis, the slabs
 * wholly below the eye from the lowest up, those wholly above from the
 * highest down (a ray meets only one of the two kinds), the slab holding
 * the eye last; orthographic: by the view direction's sign. */
static void order_node(struct order *o, uint32_t i)
{
    const struct trex_decomp_node *n = &o->d->node[i];
    if (!n->k) {
        o->out[o->n++] = (int)n->base;
        return;
    }
    int a = n->axis;
    const double *pl = o->planes[a];
    if (o->ortho) {
        int up = o->dir[a] > 0; /* rays go up: the highest slab is the farthest */
        for (unsigned j = 0; j < n->k; j++)
            order_node(o, n->child[up ? n->k - 1 - j : j]);
        return;
    }
    double e = o->eye[a];
    for (unsigned j = 0; j < n->k; j++) /* below */
        if (pl[n->cut[j + 1]] <= e && n->cut[j + 1] > n->cut[j])
            order_node(o, n->child[j]);
    for (unsigned j = n->k; j-- > 0;) /* above */
        if (pl[n->cut[j]] >= e && n->cut[j + 1] > n->cut[j])
            order_node(o, n->child[j]);
    for (unsigned j = 0; j < n->k; j++) {
        int empty = n->cut[j + 1] == n->cut[j];
        if (empty || (pl[n->cut[j]] < e && pl[n->cut[j + 1]] > e))
            order_node(o, n->child[j]); /* empty slabs draw nothing: anywhere */
    }
}

int trex_decomp_order(const struct trex_decomp *d, struct trex_store *s,
                      const struct trex_camera *cam, int *order, struct trex_err *e)
{
    const struct trex_geom *g = trex_store_geom(s);
    const struct trex_manifest *m = trex_store_manifest(s);
    double *pl[3] = {NULL, NULL, NULL};
    int rc = 0;
    for (int a = 0; a < 3 && rc == 0; a++) {
        if (!(pl[a] = malloc((g->nb[a] + 1) * sizeof(double))))
            rc = trex_err_set(e, -ENOMEM, "out of memory");
        for (uint32_t i = 0; rc == 0 && i <= g->nb[a]; i++) {
            double v = i < g->nb[a] ? (double)i * g->brick[a] : g->dims[a] - 1.0;
            pl[a][i] = m->origin[a] + v * m->spacing[a];
        }
    }
    if (rc == 0) {
        struct trex_camera gc = *cam; /* in the grid's frame, as the pipeline's */
        trex_camera_to_grid(&gc, m->direction, m->origin);
        struct order o = {d, {pl[0], pl[1], pl[2]}, gc.eye, gc.fwd, gc.ortho > 0, order, 0};
        order_node(&o, 0);
        if (o.n != d->nranks)
            rc = trex_err_set(e, -EPROTO, "the decomposition's order has %u of %u ranks", o.n,
                              d->nranks);
    }
    for (int a = 0; a < 3; a++)
        free(pl[a]);
    return rc;
}
