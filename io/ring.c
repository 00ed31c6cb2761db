/* The reader's ring and schedule (under r->mu): which step or list
 * position each of the K+1 slots holds, the order they are given out in,
 * a seek dropping what no longer comes, and when a slot or a brick's
 * buffer is free again. */
#include "reader_priv.h"

#include <errno.h>
#include <string.h>

uint32_t rd_key_step(const struct trex_reader *r, uint64_t key)
{
    return r->list ? r->list[key] : (uint32_t)key;
}

int rd_plan_next(const struct trex_reader *r, uint64_t t, uint64_t *out)
{
    if (r->list) {
        *out = t + 1;
        return t + 1 < r->nlist;
    }
    if (r->dir > 0) {
        if (t < r->hi) {
            *out = t + 1;
            return 1;
        }
    } else if (t > r->lo) {
        *out = t - 1;
        return 1;
    }
    if (!r->loop)
        return 0;
    *out = r->dir > 0 ? r->lo : r->hi;
    return 1;
}

struct rslot *rd_slot_of(struct trex_reader *r, uint64_t key)
{
    for (uint32_t k = 0; k < r->nslots; k++)
        if (r->slot[k].step >= 0 && r->slot[k].key == key)
            return &r->slot[k];
    return NULL;
}

/* A buffer for brick b's next read (under mu).  Never fails: each
 * (slot, brick) holds at most one, and a group has K+1 per brick. */

void rd_try_free(struct trex_reader *r, struct rslot *sl)
{
    if (sl->step >= 0 && sl->done && !sl->refs && !sl->outstanding) {
        sl->step = -1;
        for (uint32_t b = 0; b < r->g->nbricks; b++)
            rd_buf_give(r, sl, b);
    }
}

/* Brick b of sl, given back by the consumer: its buffer goes back once
 * no view and no read holds it; a brick not read yet is not read (under
 * mu). */
void rd_brick_try_free(struct trex_reader *r, struct rslot *sl, uint32_t b)
{
    if (!sl->bdone[b] || sl->brefs[b])
        return;
    if (sl->state[b] == B_PENDING)
        sl->state[b] = B_IDLE;
    else if (sl->state[b] == B_READY || sl->state[b] == B_ERROR) {
        sl->state[b] = B_GONE;
        rd_buf_give(r, sl, b);
    }
}

/* Give free slots to the next steps of the schedule. */
void rd_assign(struct trex_reader *r)
{
    const struct trex_geom *g = r->g;
    while (r->planned && !r->end && !r->stop) {
        uint64_t key = r->cursor;
        uint32_t t = rd_key_step(r, key);
        if (rd_slot_of(r, key))
            break; /* still held from the previous lap */
        struct rslot *sl = NULL;
        for (uint32_t k = 0; k < r->nslots && !sl; k++)
            if (r->slot[k].step < 0)
                sl = &r->slot[k];
        if (!sl)
            break;
        sl->step = t;
        sl->key = key;
        sl->seq = ++r->seqctr;
        sl->gen++;
        sl->done = 0;
        sl->refs = 0;
        sl->outstanding = 0;
        if (r->list && r->o.needed_pos) {
            memset(r->mask, 0, g->nbricks);
            r->o.needed_pos(r->o.needed_ctx, key, t, r->mask);
        } else if (r->o.needed) {
            memset(r->mask, 0, g->nbricks);
            r->o.needed(r->o.needed_ctx, t, r->mask);
        } else {
            memset(r->mask, 1, g->nbricks);
        }
        for (uint32_t b = 0; b < g->nbricks; b++) {
            sl->state[b] = r->mask[b] ? B_PENDING : B_IDLE;
            sl->err[b] = 0;
            sl->brefs[b] = 0;
            sl->bdone[b] = 0;
        }
        memset(sl->cursor, 0, r->nstripes * sizeof *sl->cursor);
        unsigned held = 0;
        for (uint32_t k = 0; k < r->nslots; k++)
            held += r->slot[k].step >= 0;
        if (held > r->stats.max_steps_held)
            r->stats.max_steps_held = held;
        if (!rd_plan_next(r, key, &r->cursor))
            r->end = 1;
    }
    pthread_cond_broadcast(&r->cv);
}

/* Drop a slot (seek): nothing more is started, in-flight reads are
 * cancelled by their stripe threads, completions are ignored. */
void rd_drop(struct trex_reader *r, struct rslot *sl)
{
    if (sl->step < 0 || sl->done)
        return;
    sl->done = 1;
    sl->gen++;
    for (uint32_t b = 0; b < r->g->nbricks; b++)
        if (sl->state[b] == B_PENDING)
            sl->state[b] = B_IDLE;
    rd_try_free(r, sl);
}

int trex_reader_schedule(struct trex_reader *r, uint32_t first, int dir, int loop, uint32_t lo,
                         uint32_t hi)
{
    if (lo > hi || hi >= r->steps || first < lo || first > hi || (dir != 1 && dir != -1))
        return -EINVAL;
    pthread_mutex_lock(&r->mu);
    if (r->list) {
        /* keys were list positions: nothing carries over */
        for (uint32_t k = 0; k < r->nslots; k++)
            rd_drop(r, &r->slot[k]);
        free(r->list);
        r->list = NULL;
    }
    r->planned = 1;
    r->end = 0;
    r->dir = dir;
    r->loop = loop;
    r->lo = lo;
    r->hi = hi;
    /* Keep the slots that hold what comes next, in order. */
    uint8_t keep[256] = {0};
    uint64_t c = first;
    int more = 1;
    for (uint32_t n = 0; more && n < r->nslots; n++) {
        struct rslot *sl = rd_slot_of(r, c);
        if (!sl || sl->done)
            break;
        keep[sl - r->slot] = 1;
        more = rd_plan_next(r, c, &c);
        if (more && c == first)
            more = 0; /* the whole loop is in the ring */
    }
    r->cursor = c;
    r->end = !more;
    for (uint32_t k = 0; k < r->nslots; k++)
        if (!keep[k])
            rd_drop(r, &r->slot[k]);
    rd_assign(r);
    pthread_mutex_unlock(&r->mu);
    return 0;
}

int trex_reader_schedule_list(struct trex_reader *r, const uint32_t *steps, size_t n)
{
    if (!n)
        return -EINVAL;
    for (size_t i = 0; i < n; i++)
        if (steps[i] >= r->steps)
            return -EINVAL;
    uint32_t *l = malloc(n * sizeof *l);
    if (!l)
        return -ENOMEM;
    memcpy(l, steps, n * sizeof *l);
    pthread_mutex_lock(&r->mu);
    for (uint32_t k = 0; k < r->nslots; k++)
        rd_drop(r, &r->slot[k]);
    free(r->list);
    r->list = l;
    r->nlist = n;
    r->planned = 1;
    r->end = 0;
    r->cursor = 0;
    rd_assign(r);
    pthread_mutex_unlock(&r->mu);
    return 0;
}
