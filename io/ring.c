/* The reader's ring and schedule (under r->mu): which position of the
 * schedule (and so which step) each of the K+1 slots holds, the order
 * they are given out in, a seek keeping what still comes and dropping the
 * rest, and when a slot or a brick's buffer is free again. */
#include "reader_priv.h"

#include <errno.h>
#include <string.h>

uint32_t rd_pos_step(const struct trex_reader *r, uint64_t pos)
{
    uint64_t i = pos - r->base;
    if (r->list)
        return r->list[i];
    uint64_t span = (uint64_t)r->hi - r->lo + 1;
    if (r->dir > 0)
        return r->lo + (uint32_t)((r->first - r->lo + i % span) % span);
    return r->hi - (uint32_t)((r->hi - r->first + i % span) % span);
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

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* sl's reading order from r->rank: each stripe's bricks by (rank, brick)
 * in its part of sl->order.  (under mu) */
static void order_bricks(struct trex_reader *r, struct rslot *sl)
{
    uint32_t n = r->g->nbricks, sorted = 1;
    for (uint32_t b = 0; b < n; b++) {
        r->keys[b] = (uint64_t)r->rank[b] << 32 | b;
        sorted &= !b || r->keys[b] > r->keys[b - 1];
    }
    if (!sorted)
        qsort(r->keys, n, sizeof *r->keys, cmp_u64);
    memset(sl->cursor, 0, r->nstripes * sizeof *sl->cursor); /* (as fill counts) */
    for (uint32_t k = 0; k < n; k++) {
        uint32_t b = (uint32_t)r->keys[k], s = b % r->nstripes;
        sl->order[r->st[s].ooff + sl->cursor[s]++] = b;
    }
}

/* Give free slots to the next positions of the schedule. */
void rd_assign(struct trex_reader *r)
{
    const struct trex_geom *g = r->g;
    while (rd_more(r) && !r->stop && (r->ahead || r->cursor == r->base)) {
        struct rslot *sl = NULL;
        for (uint32_t k = 0; k < r->nslots && !sl; k++)
            if (r->slot[k].step < 0)
                sl = &r->slot[k];
        if (!sl)
            break;
        uint64_t pos = r->cursor++;
        uint32_t t = rd_pos_step(r, pos);
        sl->step = t;
        sl->key = pos;
        sl->seq = sl->id = ++r->seqctr;
        sl->gen++;
        sl->done = 0;
        sl->refs = 0;
        sl->outstanding = 0;
        memset(r->rank, 0, g->nbricks * sizeof *r->rank);
        if (r->o.needed) {
            memset(r->mask, 0, g->nbricks);
            r->o.needed(r->o.needed_ctx, pos, t, r->mask, r->rank);
        } else {
            memset(r->mask, 1, g->nbricks);
        }
        order_bricks(r, sl);
        for (uint32_t b = 0; b < g->nbricks; b++) {
            sl->state[b] = r->mask[b] ? B_PENDING : B_IDLE;
            r->stats.skipped += !r->mask[b];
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

/* The slot holding the next occurrence of step t from before the
 * schedule that starts at r->base, if it is still live and not kept
 * already (under mu). */
static struct rslot *held_step(struct trex_reader *r, uint32_t t, const uint8_t *keep)
{
    struct rslot *best = NULL;
    for (uint32_t k = 0; k < r->nslots; k++) {
        struct rslot *sl = &r->slot[k];
        if (sl->step == (int64_t)t && !sl->done && !keep[k] && sl->key < r->base &&
            (!best || sl->key < best->key))
            best = sl;
    }
    return best;
}

/* Start a schedule of `count` positions from the next unused one.  The
 * live slots that hold its first positions' steps, in order, are kept and
 * given those positions (and read first); the others are dropped. */
static void start(struct trex_reader *r, uint64_t count, uint64_t *pos)
{
    /* each schedule has positions of its own: a consumer may name any
     * position of the old one, given a slot yet or not */
    r->base = r->planned ? ((r->base >> RD_EPOCH_BITS) + 1) << RD_EPOCH_BITS : 0;
    r->planned = 1;
    r->count = count;
    if (pos)
        *pos = r->base; /* before any needed() of the new schedule runs */
    uint8_t keep[256] = {0};
    uint64_t n = 0;
    for (; n < r->nslots && n < count; n++) {
        struct rslot *sl = held_step(r, rd_pos_step(r, r->base + n), keep);
        if (!sl)
            break;
        keep[sl - r->slot] = 1;
        sl->key = r->base + n;
        sl->seq = ++r->seqctr;
    }
    r->cursor = r->base + n;
    r->ahead = !r->o.first_alone;
    for (uint32_t k = 0; k < r->nslots; k++)
        if (!keep[k])
            rd_drop(r, &r->slot[k]);
    rd_assign(r);
}

int trex_reader_schedule(struct trex_reader *r, uint32_t first, int dir, int loop, uint32_t lo,
                         uint32_t hi, uint64_t *pos)
{
    if (lo > hi || hi >= r->steps || first < lo || first > hi || (dir != 1 && dir != -1))
        return -EINVAL;
    pthread_mutex_lock(&r->mu);
    free(r->list);
    r->list = NULL;
    r->first = first;
    r->dir = dir;
    r->lo = lo;
    r->hi = hi;
    start(r, loop ? RD_EPOCH : dir > 0 ? (uint64_t)hi - first + 1 : (uint64_t)first - lo + 1,
          pos);
    pthread_mutex_unlock(&r->mu);
    return 0;
}

int trex_reader_schedule_list(struct trex_reader *r, const uint32_t *steps, size_t n,
                              uint64_t *pos)
{
    if (!n || n > RD_EPOCH)
        return -EINVAL;
    for (size_t i = 0; i < n; i++)
        if (steps[i] >= r->steps)
            return -EINVAL;
    uint32_t *l = malloc(n * sizeof *l);
    if (!l)
        return -ENOMEM;
    memcpy(l, steps, n * sizeof *l);
    pthread_mutex_lock(&r->mu);
    free(r->list);
    r->list = l;
    start(r, n, pos);
    pthread_mutex_unlock(&r->mu);
    return 0;
}
