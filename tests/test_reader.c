/* The streaming reader: every engine x {direct, buffered} returns the
 * bytes of a plain synchronous read for every (step, brick); needed
 * bricks only are read; playback forward, backward, looping and seeking;
 * the ring never holds more than K+1 steps. */
#include "harness.h"
#include "trex_io.h"

#include <pthread.h>
#include <stdatomic.h>
#include <xxhash.h>

static const char *trex;

static void needed_even(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask, uint32_t *rank)
{
    const struct trex_geom *g = ctx;
    (void)pos, (void)rank;
    for (uint32_t b = 0; b < g->nbricks; b++)
        mask[b] = (b + step) % 2 == 0;
}

static void play_all(struct trex_store *s, enum trex_engine eng, int buffered, unsigned qd,
                     uint32_t rq, int dir)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_reader_opts o = {.engine = eng, .buffered = buffered, .queue_depth = qd,
                                 .request_bytes = rq};
    struct trex_reader *r;
    struct trex_err e;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "create: %s", e.msg);
    CHECK(trex_reader_engine(r) == eng, "%s: fell back to %s (%s)", trex_engine_name(eng),
          trex_engine_name(trex_reader_engine(r)), trex_reader_notes(r));
    CHECK(trex_reader_direct(r) == !buffered || strstr(trex_reader_notes(r), "O_DIRECT"),
          "direct flag");
    uint64_t p0;
    REQUIRE(trex_reader_schedule(r, dir > 0 ? 0 : steps - 1, dir, 0, 0, steps - 1, &p0) == 0,
            "schedule");
    void *ref = malloc(g->payload_bytes);
    size_t bad = 0;
    for (uint32_t n = 0; n < steps; n++) {
        uint32_t t = dir > 0 ? n : steps - 1 - n;
        for (uint32_t b = 0; b < g->nbricks; b++) {
            struct trex_brick_view v;
            int rc = trex_reader_acquire(r, p0 + n, b, 0, &v, &e);
            CHECK(rc == 0, "acquire %u/%u: %s", t, b, e.msg);
            if (rc)
                continue;
            REQUIRE(trex_store_read(s, t, b, ref, 1, &e) == 0, "%s", e.msg);
            if (memcmp(v.data, ref, g->payload_bytes) && bad++ < 3)
                CHECK(0, "%s %s: step %u brick %u differs", trex_engine_name(eng),
                      buffered ? "buffered" : "direct", t, b);
            CHECK(v.step == t && v.brick == b && v.dims[0] == g->sdims[0] &&
                      v.stride[2] == (size_t)g->vbytes * g->sdims[0] * g->sdims[1],
                  "view fields");
            trex_reader_release(r, &v);
        }
        trex_reader_done(r, p0 + n);
    }
    struct trex_brick_view v;
    CHECK(trex_reader_acquire(r, p0, 0, 0, &v, &e) == -ENOENT &&
              trex_reader_acquire(r, p0 + steps, 0, 0, &v, &e) == -ENOENT,
          "past the end");
    struct trex_reader_stats st;
    trex_reader_stats(r, &st);
    CHECK(st.bytes == (uint64_t)steps * g->nbricks * g->payload_bytes, "bytes %llu",
          (unsigned long long)st.bytes);
    CHECK(st.max_steps_held <= 3, "ring held %u steps", st.max_steps_held);
    CHECK(st.errors == 0, "errors");
    free(ref);
    trex_reader_destroy(r);
}

/* Only the needed bricks are read, and asking for another is -ENODATA. */
static void needed_only(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_reader_opts o = {.needed = needed_even, .needed_ctx = (void *)g};
    struct trex_reader *r;
    struct trex_err e;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
    uint64_t p0;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, steps - 1, &p0) == 0, "schedule");
    uint64_t want = 0;
    for (uint32_t t = 0; t < steps; t++) {
        for (uint32_t b = 0; b < g->nbricks; b++) {
            struct trex_brick_view v;
            int rc = trex_reader_acquire(r, p0 + t, b, 0, &v, &e);
            if ((b + t) % 2 == 0) {
                CHECK(rc == 0, "needed %u/%u: %s", t, b, e.msg);
                if (rc == 0) {
                    CHECK(XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, t, b)->checksum,
                          "data");
                    trex_reader_release(r, &v);
                }
                want += g->payload_bytes;
            } else {
                CHECK(rc == -ENODATA, "unneeded %u/%u gave %d", t, b, rc);
            }
        }
        trex_reader_done(r, p0 + t);
    }
    struct trex_reader_stats st;
    trex_reader_stats(r, &st);
    CHECK(st.bytes == want, "read %llu bytes, wanted %llu", (unsigned long long)st.bytes,
          (unsigned long long)want);
    trex_reader_destroy(r);
}

/* Several consumer threads, random acquire/release, seeks and direction
 * changes: every view holds the right payload, the ring holds <= K+1. */
struct playhead {
    pthread_mutex_t mu;
    uint64_t pos;              /* the reader's position of the head */
    uint32_t step;
    int dir;
};

struct stress {
    struct trex_store *s;
    struct trex_reader *r;
    uint32_t steps, nbricks, ring;
    uint64_t seed;
    int id;
    size_t checked, bad;
    struct playhead *head;
};

static uint32_t wrap(int64_t t, uint32_t n)
{
    return (uint32_t)(((t % n) + n) % n);
}

/* Thread 0 moves a playhead (and now and then seeks and turns around);
 * all threads read random bricks of the positions just ahead of it.  A
 * position taken before a seek is refused or still right, never another
 * step's. */
static void *stress_thread(void *p)
{
    struct stress *c = p;
    const struct trex_geom *g = trex_store_geom(c->s);
    for (int i = 0; i < 600; i++) {
        pthread_mutex_lock(&c->head->mu);
        struct playhead h = *c->head;
        pthread_mutex_unlock(&c->head->mu);
        uint32_t k = (uint32_t)(t_rand(&c->seed) % (c->ring + 1));
        uint32_t t = wrap((int64_t)h.step + h.dir * (int64_t)k, c->steps);
        uint32_t b = (uint32_t)(t_rand(&c->seed) % c->nbricks);
        struct trex_brick_view v;
        struct trex_err e;
        int rc = -EAGAIN;
        for (int n = 0; n < 400 && rc == -EAGAIN; n++) {
            rc = trex_reader_acquire(c->r, h.pos + k, b, TREX_NONBLOCK, &v, &e);
            if (rc == -EAGAIN)
                usleep(50);
        }
        if (rc == 0) {
            if (v.step != t || v.brick != b ||
                XXH3_64bits(v.data, g->payload_bytes) != trex_store_rec(c->s, t, b)->checksum)
                c->bad++;
            c->checked++;
            if (t_rand(&c->seed) % 4 == 0)
                usleep(100);
            trex_reader_release(c->r, &v);
            /* sometimes give it back: other threads may still hold or
             * want it; what they get must still be right */
            if (t_rand(&c->seed) % 8 == 0)
                trex_reader_brick_done(c->r, h.pos + k, b);
        }
        if (c->id != 0)
            continue;
        uint64_t x = t_rand(&c->seed) % 100;
        pthread_mutex_lock(&c->head->mu);
        if (x < 3) {
            c->head->step = (uint32_t)(t_rand(&c->seed) % c->steps);
            c->head->dir = t_rand(&c->seed) % 2 ? 1 : -1;
            trex_reader_schedule(c->r, c->head->step, c->head->dir, 1, 0, c->steps - 1,
                                 &c->head->pos);
        } else if (x < 10) {
            trex_reader_done(c->r, c->head->pos);
            c->head->pos++;
            c->head->step = wrap((int64_t)c->head->step + c->head->dir, c->steps);
        }
        pthread_mutex_unlock(&c->head->mu);
    }
    return NULL;
}

static void stress(struct trex_store *s, unsigned ring)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_reader_opts o = {.ring_steps = ring, .queue_depth = 4, .request_bytes = 8192};
    struct trex_reader *r;
    struct trex_err e;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
    struct playhead head = {.mu = PTHREAD_MUTEX_INITIALIZER, .step = 0, .dir = 1};
    REQUIRE(trex_reader_schedule(r, 0, 1, 1, 0, steps - 1, &head.pos) == 0, "schedule");
    struct stress c[4];
    pthread_t tid[4];
    uint64_t seed = 1000 + ring;
    if (getenv("TREX_SEED"))
        seed = strtoull(getenv("TREX_SEED"), NULL, 10);
    fprintf(stderr, "stress: ring %u seed %llu\n", ring, (unsigned long long)seed);
    for (int i = 0; i < 4; i++) {
        c[i] = (struct stress){.s = s, .r = r, .steps = steps, .nbricks = g->nbricks,
                               .ring = ring, .seed = seed * 7 + (uint64_t)i, .id = i,
                               .head = &head};
        pthread_create(&tid[i], NULL, stress_thread, &c[i]);
    }
    size_t checked = 0;
    for (int i = 0; i < 4; i++) {
        pthread_join(tid[i], NULL);
        CHECK(c[i].bad == 0, "thread %d saw %zu wrong views", i, c[i].bad);
        checked += c[i].checked;
    }
    struct trex_reader_stats st;
    trex_reader_stats(r, &st);
    CHECK(st.max_steps_held <= ring + 1, "ring of %u held %u steps", ring + 1, st.max_steps_held);
    CHECK(checked > 600, "only %zu views were ready", checked);
    fprintf(stderr, "stress: %zu views checked, %llu cancelled\n", checked,
            (unsigned long long)st.cancelled);
    trex_reader_destroy(r);
}

/* Backward, loop and seek in a single-threaded playback. */
static void order(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_reader *r;
    struct trex_err e;
    REQUIRE(trex_reader_create(s, NULL, &r, &e) == 0, "%s", e.msg);
    /* loop over [1, 3] starting at 2, backward: 2 1 3 2 1 3 ... */
    uint64_t p0, p1;
    REQUIRE(trex_reader_schedule(r, 2, -1, 1, 1, 3, &p0) == 0 && p0 == 0, "schedule");
    uint32_t expect[] = {2, 1, 3, 2, 1, 3, 2};
    for (size_t i = 0; i < sizeof expect / sizeof expect[0]; i++) {
        struct trex_brick_view v;
        int rc = trex_reader_acquire(r, p0 + i, 0, 0, &v, &e);
        CHECK(rc == 0 && v.step == expect[i], "loop step %u: %s", expect[i], e.msg);
        if (!rc) {
            CHECK(XXH3_64bits(v.data, g->payload_bytes) ==
                      trex_store_rec(s, expect[i], 0)->checksum,
                  "loop data");
            trex_reader_release(r, &v);
        }
        CHECK(trex_reader_done(r, p0 + i) == 0, "done %zu", i);
    }
    /* a position already done is refused, without blocking */
    struct trex_brick_view v;
    CHECK(trex_reader_acquire(r, p0, 0, 0, &v, &e) == -ENOENT && trex_reader_done(r, p0) == -ENOENT,
          "position 0 again");
    /* seek: forward from the last step, no loop; nothing of the ring is
     * kept (it holds 1 3 2), and the positions do not start over */
    REQUIRE(trex_reader_schedule(r, steps - 1, 1, 0, 0, steps - 1, &p1) == 0, "seek");
    CHECK(p1 >= p0 + 7, "after 7 positions done, the seek starts at %llu",
          (unsigned long long)p1);
    CHECK(trex_reader_acquire(r, p0 + 7, 0, TREX_NONBLOCK, &v, &e) == -ENOENT &&
              trex_reader_done(r, p0 + 7) == -ENOENT && trex_reader_brick_done(r, p0 + 8, 0) == -ENOENT,
          "positions of the schedule before the seek");
    CHECK(trex_reader_acquire(r, p1, 0, 0, &v, &e) == 0 && v.step == steps - 1, "after seek: %s",
          e.msg);
    trex_reader_release(r, &v);
    trex_reader_done(r, p1);
    CHECK(trex_reader_acquire(r, p1 + 1, 0, 0, &v, &e) == -ENOENT, "end of schedule");
    trex_reader_destroy(r);
}

/* A seek keeps the slots that hold what comes next, in the new order:
 * forward 0.. with step 0 done leaves 1 2 3 in the ring; seeking back
 * from 3 keeps all three (as positions p, p+1, p+2) and reads only 0
 * again: five steps read in all. */
static void seek_keeps(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_reader *r;
    struct trex_err e;
    struct trex_brick_view v;
    REQUIRE(steps >= 4, "test store: %u steps", steps);
    REQUIRE(trex_reader_create(s, NULL, &r, &e) == 0, "%s", e.msg);
    uint64_t p0, p1;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, steps - 1, &p0) == 0, "schedule");
    for (uint32_t b = 0; b < g->nbricks; b++) {
        REQUIRE(trex_reader_acquire(r, p0, b, 0, &v, &e) == 0, "0/%u: %s", b, e.msg);
        trex_reader_release(r, &v);
    }
    trex_reader_done(r, p0);
    /* wait until 1 2 3 are all in (held by a view of their last brick) */
    struct trex_brick_view held[3];
    for (uint32_t t = 1; t <= 3; t++)
        REQUIRE(trex_reader_acquire(r, p0 + t, g->nbricks - 1, 0, &held[t - 1], &e) == 0,
                "%u: %s", t, e.msg);
    REQUIRE(trex_reader_schedule(r, 3, -1, 0, 0, steps - 1, &p1) == 0, "seek back");
    CHECK(p1 >= p0 + 4, "the seek starts at %llu", (unsigned long long)p1);
    CHECK(trex_reader_acquire(r, p0 + 1, 0, TREX_NONBLOCK, &v, &e) == -ENOENT,
          "a kept slot under its old position");
    for (int i = 0; i < 3; i++)
        trex_reader_release(r, &held[i]);
    for (uint32_t k = 0; k < 4; k++) {
        for (uint32_t b = 0; b < g->nbricks; b++) {
            int rc = trex_reader_acquire(r, p1 + k, b, 0, &v, &e);
            CHECK(rc == 0 && v.step == 3 - k, "position %u: step %u (want %u): %s", k,
                  rc ? 0 : v.step, 3 - k, rc ? e.msg : "");
            if (rc)
                continue;
            CHECK(XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, 3 - k, b)->checksum,
                  "%u/%u: wrong bytes", 3 - k, b);
            trex_reader_release(r, &v);
        }
        trex_reader_done(r, p1 + k);
    }
    struct trex_reader_stats st;
    trex_reader_stats(r, &st);
    CHECK(st.bytes == 5ull * g->nbricks * g->payload_bytes,
          "read %llu bytes: a kept step was read again", (unsigned long long)st.bytes);
    trex_reader_destroy(r);
}

/* Completion order and a gate for the reader threads (on_read runs in
 * the stripe thread, outside the reader's lock). */
struct gate {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int open, waiting;
    uint32_t last[16]; /* per stripe: the last (step * 1000 + brick) + 1 seen */
    int out_of_order;
};

static void gate_on_read(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                         double t0, double t1, int err)
{
    struct gate *g = ctx;
    (void)pos, (void)t0, (void)t1, (void)err;
    pthread_mutex_lock(&g->mu);
    uint32_t k = step * 1000 + brick + 1;
    if (stripe < 16) {
        if (k < g->last[stripe])
            g->out_of_order++;
        g->last[stripe] = k;
    }
    g->waiting++;
    pthread_cond_broadcast(&g->cv);
    while (!g->open)
        pthread_cond_wait(&g->cv, &g->mu);
    g->waiting--;
    pthread_mutex_unlock(&g->mu);
}

/* Giving bricks back (trex_reader_brick_done): the memory returns at once
 * (bufs_held), the brick cannot be acquired again, a brick given back
 * before it is read is not read, and requests go out oldest payload first
 * (each stripe completes its bricks in the schedule's order at qd 1). */
static void give_back(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t nb = g->nbricks, ns = trex_store_manifest(s)->nstripes;
    struct gate gt = {.mu = PTHREAD_MUTEX_INITIALIZER, .cv = PTHREAD_COND_INITIALIZER};
    struct trex_reader_opts o = {.ring_steps = 1, .queue_depth = 1, .request_bytes = 4096,
                                 .on_read = gate_on_read, .on_read_ctx = &gt};
    struct trex_reader *r;
    struct trex_err e;
    REQUIRE(ns <= 16 && nb > 2 * ns, "test store: %u stripes, %u bricks", ns, nb);
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
    uint64_t p0;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, 2, &p0) == 0, "schedule");
    /* every stripe thread stops in its first completion: step 0's last
     * brick is not taken yet; give it back */
    pthread_mutex_lock(&gt.mu);
    while (gt.waiting < (int)ns)
        pthread_cond_wait(&gt.cv, &gt.mu);
    pthread_mutex_unlock(&gt.mu);
    trex_reader_brick_done(r, p0, nb - 1);
    pthread_mutex_lock(&gt.mu);
    gt.open = 1;
    pthread_cond_broadcast(&gt.cv);
    pthread_mutex_unlock(&gt.mu);
    struct trex_brick_view v;
    CHECK(trex_reader_acquire(r, p0, nb - 1, 0, &v, &e) == -ENODATA,
          "a brick given back before it was read was acquired: %s", e.msg);
    /* steps 0 and 1 fill the ring of 2; wait until all of them is there */
    for (uint32_t t = 0; t < 2; t++)
        for (uint32_t b = 0; b < nb - (t == 0); b++) {
            CHECK(trex_reader_acquire(r, p0 + t, b, 0, &v, &e) == 0, "%u/%u: %s", t, b, e.msg);
            trex_reader_release(r, &v);
        }
    struct trex_reader_stats st;
    trex_reader_stats(r, &st);
    CHECK(st.bufs_held == 2 * nb - 1, "two steps read, %u buffers held (want %u)", st.bufs_held,
          2 * nb - 1);
    /* step 0 given back brick by brick: its memory returns at once */
    for (uint32_t b = 0; b + 1 < nb; b++) {
        CHECK(trex_reader_acquire(r, p0, b, 0, &v, &e) == 0, "0/%u again: %s", b, e.msg);
        CHECK(XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, 0, b)->checksum,
              "0/%u data", b);
        trex_reader_brick_done(r, p0, b); /* while the view is held: waits for the release */
        trex_reader_stats(r, &st);
        CHECK(st.bufs_held == 2 * nb - 1 - b, "brick %u given back while held: %u buffers", b,
              st.bufs_held);
        trex_reader_release(r, &v);
        trex_reader_stats(r, &st);
        CHECK(st.bufs_held == 2 * nb - 2 - b, "brick %u released: %u buffers held", b,
              st.bufs_held);
        int rc = trex_reader_acquire(r, p0, b, 0, &v, &e);
        CHECK(rc == -ENODATA && strstr(e.msg, "given back"), "0/%u after brick_done: %d %s", b,
              rc, e.msg);
    }
    trex_reader_done(r, p0);
    /* step 2 takes step 0's place and its memory; step 1 is held whole */
    for (uint32_t t = 1; t <= 2; t++) {
        for (uint32_t b = 0; b < nb; b++) {
            CHECK(trex_reader_acquire(r, p0 + t, b, 0, &v, &e) == 0, "%u/%u: %s", t, b, e.msg);
            CHECK(XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, t, b)->checksum,
                  "%u/%u data", t, b);
            trex_reader_release(r, &v);
        }
        trex_reader_done(r, p0 + t);
    }
    trex_reader_stats(r, &st);
    CHECK(st.bufs_held == 0, "all steps done, %u buffers held", st.bufs_held);
    CHECK(st.bytes == (3ull * nb - 1) * g->payload_bytes, "bytes %llu: the brick given back early "
          "was read", (unsigned long long)st.bytes);
    CHECK(gt.out_of_order == 0, "%d completions out of the schedule's order", gt.out_of_order);
    trex_reader_destroy(r);
}

/* The consumer's reading order (needed's rank): each stripe reads the
 * bricks of a position by rank, lowest first, ties by brick number, and
 * skips the ones not needed.  Step 0 backwards, step 1 in a scrambled
 * order with ties, step 2 in brick order (rank left 0). */
struct ranked {
    pthread_mutex_t mu;
    uint32_t nb;
    uint32_t seen[3][16][64]; /* per step, stripe: the bricks in arrival order */
    uint32_t nseen[3][16];
    int bad;
};

static uint32_t rank_of(uint32_t step, uint32_t b, uint32_t nb)
{
    return step == 0 ? nb - b : step == 1 ? (b * 7) % 5 : 0;
}

static void ranked_needed(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask, uint32_t *rank)
{
    struct ranked *k = ctx;
    (void)pos;
    for (uint32_t b = 0; b < k->nb; b++) {
        mask[b] = b % 5 != 1;
        if (step < 2)
            rank[b] = rank_of(step, b, k->nb);
    }
}

static void ranked_on_read(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                           double t0, double t1, int err)
{
    struct ranked *k = ctx;
    (void)pos, (void)t0, (void)t1;
    pthread_mutex_lock(&k->mu);
    if (step < 3 && stripe < 16 && k->nseen[step][stripe] < 64 && !err)
        k->seen[step][stripe][k->nseen[step][stripe]++] = brick;
    else
        k->bad++;
    pthread_mutex_unlock(&k->mu);
}

static void ranked_order(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t nb = g->nbricks, ns = trex_store_manifest(s)->nstripes;
    REQUIRE(ns <= 16 && nb <= 64 * ns, "test store: %u stripes, %u bricks", ns, nb);
    struct ranked k = {.mu = PTHREAD_MUTEX_INITIALIZER, .nb = nb};
    struct trex_reader_opts o = {.ring_steps = 1, .queue_depth = 1, .needed = ranked_needed,
                                 .needed_ctx = &k, .on_read = ranked_on_read, .on_read_ctx = &k};
    struct trex_reader *r;
    struct trex_err e;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
    uint64_t p0;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, 2, &p0) == 0, "schedule");
    for (uint32_t t = 0; t < 3; t++) {
        for (uint32_t b = 0; b < nb; b++) {
            struct trex_brick_view v;
            int rc = trex_reader_acquire(r, p0 + t, b, 0, &v, &e);
            CHECK(b % 5 == 1 ? rc == -ENODATA : rc == 0, "%u/%u: %d %s", t, b, rc, e.msg);
            if (rc == 0)
                trex_reader_release(r, &v);
        }
        trex_reader_done(r, p0 + t);
    }
    trex_reader_destroy(r);
    CHECK(k.bad == 0, "%d unexpected reads", k.bad);
    for (uint32_t t = 0; t < 3; t++)
        for (uint32_t sp = 0; sp < ns; sp++) {
            uint32_t want = 0;
            for (uint32_t b = sp; b < nb; b += ns)
                want += b % 5 != 1;
            CHECK(k.nseen[t][sp] == want, "step %u stripe %u: %u bricks read, want %u", t, sp,
                  k.nseen[t][sp], want);
            for (uint32_t i = 1; i < k.nseen[t][sp]; i++) {
                uint32_t a = k.seen[t][sp][i - 1], b = k.seen[t][sp][i];
                uint64_t ka = (uint64_t)rank_of(t, a, nb) << 32 | a;
                uint64_t kb = (uint64_t)rank_of(t, b, nb) << 32 | b;
                CHECK(ka < kb && a % ns == sp, "step %u stripe %u: brick %u read before %u", t, sp,
                      a, b);
            }
        }
}

/* first_alone: only the schedule's first position is read until
 * trex_reader_ahead (or the consumer is done with it); a seek starts
 * over with its own first position. */
static void first_alone(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t nb = g->nbricks;
    struct trex_reader_opts o = {.first_alone = 1};
    struct trex_reader *r;
    struct trex_err e;
    struct trex_reader_stats st;
    struct trex_brick_view v;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
    for (int how = 0; how < 2; how++) { /* ahead, then done */
        uint64_t p0;
        /* 0 1 2 3, then (a seek that keeps nothing) 5 4 */
        REQUIRE(how ? trex_reader_schedule(r, 5, -1, 0, 4, 5, &p0) == 0
                    : trex_reader_schedule(r, 0, 1, 0, 0, 3, &p0) == 0,
                "schedule");
        for (uint32_t b = 0; b < nb; b++) {
            REQUIRE(trex_reader_acquire(r, p0, b, 0, &v, &e) == 0, "%u: %s", b, e.msg);
            trex_reader_release(r, &v);
        }
        usleep(100000); /* (time enough to read ahead, were it allowed) */
        trex_reader_stats(r, &st);
        uint64_t before = st.bricks;
        CHECK(trex_reader_acquire(r, p0 + 1, 0, TREX_NONBLOCK, &v, &e) == -EAGAIN,
              "%d: position 1 read before the consumer said ahead", how);
        if (how == 0)
            trex_reader_ahead(r);
        else
            trex_reader_done(r, p0);
        CHECK(trex_reader_acquire(r, p0 + 1, 0, 0, &v, &e) == 0 && v.step == (how ? 4u : 1u),
              "%d: position 1 after ahead: %s", how, e.msg);
        trex_reader_release(r, &v);
        trex_reader_stats(r, &st);
        CHECK(st.bricks > before && (how == 1 || st.max_steps_held >= 2),
              "%d: %llu bricks read, %u steps held", how, (unsigned long long)st.bricks,
              st.max_steps_held);
        if (how == 0)
            CHECK(before % nb == 0 && before / nb == 1, "%llu bricks read before ahead",
                  (unsigned long long)before);
    }
    trex_reader_destroy(r);
}

/* A list schedule: steps in any order, repeated; each occurrence by its
 * position; the ring still holds at most K+1 steps; the threads' times
 * add up to their lifetime. */
static void list_order(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    struct trex_reader *r;
    struct trex_err e;
    double t_start = t_now();
    REQUIRE(trex_reader_create(s, NULL, &r, &e) == 0, "%s", e.msg);
    static const uint32_t list[] = {4, 1, 1, 5, 0, 4, 2, 2, 2, 3};
    size_t n = sizeof list / sizeof list[0];
    uint64_t p0;
    REQUIRE(trex_reader_schedule_list(r, list, n, &p0) == 0, "schedule_list");
    struct trex_brick_view v;
    /* past the list: refused, without blocking */
    CHECK(trex_reader_acquire(r, p0 + n, 0, 0, &v, &e) == -ENOENT, "position past the list");
    for (size_t i = 0; i < n; i++) {
        for (uint32_t b = 0; b < g->nbricks; b++) {
            int rc = trex_reader_acquire(r, p0 + i, b, 0, &v, &e);
            CHECK(rc == 0, "position %zu brick %u: %s", i, b, e.msg);
            if (rc)
                continue;
            CHECK(v.step == list[i] && v.brick == b, "position %zu: step %u, want %u", i, v.step,
                  list[i]);
            CHECK(XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, list[i], b)->checksum,
                  "position %zu brick %u: wrong bytes", i, b);
            trex_reader_release(r, &v);
        }
        CHECK(trex_reader_done(r, p0 + i) == 0, "done %zu", i);
    }
    CHECK(trex_reader_acquire(r, p0, 0, TREX_NONBLOCK, &v, &e) == -ENOENT, "position 0 again");
    struct trex_reader_stats st;
    trex_reader_stats(r, &st);
    CHECK(st.max_steps_held <= 3, "ring held %u steps", st.max_steps_held);
    CHECK(st.bytes == (uint64_t)n * g->nbricks * g->payload_bytes, "bytes %llu",
          (unsigned long long)st.bytes);
    double life = t_now() - t_start;
    for (unsigned i = 0; i < trex_reader_threads(r); i++) {
        struct trex_reader_times tt;
        trex_reader_thread_times(r, i, 0, &tt);
        double sum = tt.busy + tt.starved + tt.blocked;
        CHECK(sum <= life + 0.01 && sum >= 0 && tt.busy > 0 && tt.starved > 0,
              "thread %u: busy %g + starved %g + blocked %g vs lifetime %g", i, tt.busy,
              tt.starved, tt.blocked, life);
    }
    trex_reader_destroy(r);
}

/* This process's resident memory, bytes (VmRSS). */
static uint64_t rss_bytes(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    uint64_t kb = 0;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmRSS:", 6))
            kb = strtoull(line + 6, NULL, 10);
    if (f)
        fclose(f);
    return kb << 10;
}

/* Reads step 0's brick 0 of a box store: it reads back as written. */
static void read_one(struct trex_reader *r, const char *what)
{
    uint64_t pos0;
    struct trex_err e;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, 1, &pos0) == 0, "schedule");
    struct trex_brick_view v;
    REQUIRE(trex_reader_acquire(r, pos0, 0, 0, &v, &e) == 0, "%s: acquire: %s", what, e.msg);
    const uint8_t *c = v.data; /* box: one constant code everywhere */
    CHECK(c[0] == c[(size_t)v.dims[0] * v.dims[1] * v.dims[2] - 1], "%s: the brick reads back wrong",
          what);
    trex_reader_release(r, &v);
}

/* The ring comes in as the reads need it: a ring of 12 slots of 17 MB
 * is < 1/10 resident after create and < 1/4 after a step is read (no
 * thread faults the rest in behind the reads, as one once did: it kept
 * the first frame waiting); trex_reader_settle faults it all in and
 * registers it (as root, with io_uring), and with no_fixed leaves it. */
static void lazy_ring(const char *dir)
{
    REQUIRE(t_run("%s gen box -o %s/big --dims 256 --steps 12 --brick 256", trex, dir) == 0,
            "gen: %s", t_last_err);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/big", dir), &s, &e) == 0, "%s", e.msg);
    const struct trex_geom *g = trex_store_geom(s);
    struct trex_reader_opts o = {.ring_steps = 11}; /* 12 slots of 17 MB */
    uint64_t ring = 12 * g->slot_bytes, r0 = rss_bytes();
    struct trex_reader *r;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "create: %s", e.msg);
    uint64_t r1 = rss_bytes();
    read_one(r, "as playback reads");
    usleep(200000); /* (a thread faulting the rest in would be at it by now) */
    uint64_t r2 = rss_bytes();
    CHECK(!trex_reader_fixed(r), "registered without settle");
    trex_reader_destroy(r);
    CHECK(r1 - r0 < ring / 10 && r2 - r0 < ring / 4,
          "ring %.0f MB: %.0f MB resident after create, %.0f MB after a step", ring / 1e6,
          (r1 - r0) / 1e6, (r2 - r0) / 1e6);
    o.no_fixed = 1;
    r0 = rss_bytes();
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "create: %s", e.msg);
    trex_reader_settle(r); /* nothing to register: returns at once */
    r2 = rss_bytes();
    CHECK(r2 - r0 < ring / 10 && !trex_reader_fixed(r),
          "ring %.0f MB, no_fixed: %.0f MB resident after settle", ring / 1e6, (r2 - r0) / 1e6);
    read_one(r, "no_fixed");
    trex_reader_destroy(r);
    o.no_fixed = 0;
    r0 = rss_bytes();
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "create: %s", e.msg);
    trex_reader_settle(r);
    r2 = rss_bytes();
    if (trex_reader_engine(r) == TREX_ENGINE_URING) /* (it registers: faulted in first) */
        CHECK(r2 - r0 > ring * 9 / 10, "ring %.0f MB: %.0f MB resident after settle",
              ring / 1e6, (r2 - r0) / 1e6);
    if (geteuid() == 0 && trex_reader_engine(r) == TREX_ENGINE_URING)
        CHECK(trex_reader_fixed(r), "not registered after settle: %s", trex_reader_notes(r));
    read_one(r, "settled");
    trex_reader_destroy(r);
    trex_store_close(s);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_reader TREX");
    trex = argv[1];
    const char *dir = t_tmpdir("reader");
    for (int i = 0; i < 3; i++)
        mkdir(t_tmp("%s/d%d", dir, i), 0777);
    REQUIRE(t_run("%s gen rt -o %s/s --dims 37x29x23 --steps 6 --bits 12 --brick 16 --stripes "
                  "%s/d0,%s/d1,%s/d2",
                  trex, dir, dir, dir, dir) == 0,
            "gen: %s", t_last_err);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/s", dir), &s, &e) == 0, "%s", e.msg);
    for (int eng = 0; eng < TREX_ENGINE_COUNT; eng++)
        for (int buffered = 0; buffered < 2; buffered++) {
            play_all(s, (enum trex_engine)eng, buffered, 8, 1u << 20, 1);
            play_all(s, (enum trex_engine)eng, buffered, 2, 4096, -1); /* many parts */
        }
    needed_only(s);
    order(s);
    seek_keeps(s);
    give_back(s);
    list_order(s);
    ranked_order(s);
    first_alone(s);
    stress(s, 1);
    stress(s, 2);
    trex_store_close(s);
    lazy_ring(dir);
    t_cleanup();
    return t_done();
}
