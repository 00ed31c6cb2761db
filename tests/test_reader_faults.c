/* Reader faults: an engine that injects short reads, -EAGAIN, -EINTR,
 * -EIO and flipped bits (the first three are absorbed, -EIO is reported
 * with its step and brick, flipped bits are caught by the checksum); the
 * fallback when io_uring (and libaio) are made unavailable with a seccomp
 * filter; and resident memory bounded by the ring during a long read. */
#include "harness.h"
#include "reader_priv.h"

#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <stddef.h>
#include <linux/capability.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <xxhash.h>

static const char *trex;

/* ---- the fault engine: wraps the pread engine -------------------------- */
enum fault_mode { F_ABSORB, F_EIO, F_FLIP, F_BREAK };
static enum fault_mode mode;
static uint64_t target_off;      /* F_EIO / F_FLIP: requests starting here */
static unsigned target_file;
static unsigned long submits, injected;

struct fctx {
    void *inner;
    const int *fds;
    unsigned nfds, depth, head, count;
    struct trex_io_cqe *q;
};

static int f_init(void **out, const struct trex_io_params *p, const char **why)
{
    struct fctx *c = calloc(1, sizeof *c);
    c->fds = p->fds;
    c->nfds = p->nfds;
    c->depth = p->depth;
    c->q = calloc(p->depth, sizeof *c->q);
    (void)why;
    *out = c;
    return 0;
}

static void f_exit(void *p)
{
    struct fctx *c = p;
    free(c->q);
    free(c);
}

static void push(struct fctx *c, uint64_t tag, int32_t res)
{
    struct trex_io_cqe *q = &c->q[(c->head + c->count++) % c->depth];
    q->tag = tag;
    q->res = res;
}

static int f_submit(void *p, const struct trex_io_req *r, unsigned n)
{
    struct fctx *c = p;
    for (unsigned i = 0; i < n; i++) {
        if (c->count == c->depth)
            return i ? (int)i : -EINVAL;
        unsigned long k = __atomic_add_fetch(&submits, 1, __ATOMIC_RELAXED);
        int fd = c->fds[r[i].file];
        if (mode == F_ABSORB && k % 5 == 1) {
            push(c, r[i].tag, -EAGAIN);
            injected++;
            continue;
        }
        if (mode == F_ABSORB && k % 5 == 2) {
            push(c, r[i].tag, -EINTR);
            injected++;
            continue;
        }
        uint32_t len = r[i].len;
        if (mode == F_ABSORB && k % 5 == 3 && len > 1) {
            len /= 2; /* a short read: the reader asks for the rest */
            injected++;
        }
        if (mode == F_EIO && r[i].file == target_file && r[i].off == target_off) {
            push(c, r[i].tag, -EIO);
            injected++;
            continue;
        }
        ssize_t got = pread(fd, r[i].buf, len, (off_t)r[i].off);
        if (mode == F_FLIP && got > 100 && r[i].file == target_file && r[i].off == target_off) {
            ((unsigned char *)r[i].buf)[100] ^= 0x20;
            injected++;
        }
        push(c, r[i].tag, got < 0 ? -errno : (int32_t)got);
    }
    return (int)n;
}

static unsigned long reaps;

static int f_reap(void *p, struct trex_io_cqe *out, unsigned min, unsigned max)
{
    struct fctx *c = p;
    (void)min;
    /* F_BREAK: the engine itself fails (as io_uring_wait_cqe might), with
     * requests in flight */
    if (mode == F_BREAK && ++reaps > 20 && c->count) {
        injected++;
        return -EBADFD;
    }
    unsigned n = 0;
    while (n < max && c->count) {
        out[n++] = c->q[c->head];
        c->head = (c->head + 1) % c->depth;
        c->count--;
    }
    return (int)n;
}

static const struct trex_io_ops fault_ops = {
    .name = "fault", .init = f_init, .exit = f_exit, .submit = f_submit, .reap = f_reap};

static void faults(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_err e;
    for (int m = F_ABSORB; m <= F_FLIP; m++) {
        mode = (enum fault_mode)m;
        target_file = 3; /* brick 3 of a one-stripe store */
        target_off = trex_store_payload_offset(s, 1);
        injected = 0;
        struct trex_reader_opts o = {.engine_ops = &fault_ops, .buffered = 1, .queue_depth = 4,
                                     .request_bytes = 8192};
        struct trex_reader *r;
        REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
        uint64_t p0;
        REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, steps - 1, &p0) == 0, "schedule");
        for (uint32_t t = 0; t < steps; t++) {
            for (uint32_t b = 0; b < g->nbricks; b++) {
                struct trex_brick_view v;
                int rc = trex_reader_acquire(r, p0 + t, b, 0, &v, &e);
                int hit = m != F_ABSORB && t == 1 && b == 3;
                if (!hit) {
                    CHECK(rc == 0, "mode %d step %u brick %u: %s", m, t, b, e.msg);
                    if (rc == 0) {
                        CHECK(XXH3_64bits(v.data, g->payload_bytes) ==
                                  trex_store_rec(s, t, b)->checksum,
                              "mode %d: step %u brick %u data", m, t, b);
                        trex_reader_release(r, &v);
                    }
                    continue;
                }
                if (m == F_EIO) {
                    CHECK(rc == -EIO, "EIO reported as %d", rc);
                    CHECK(strstr(e.msg, "step 1 brick 3") && strstr(e.msg, "Input/output error") &&
                              strstr(e.msg, trex_store_brick_path(s, 3)),
                          "EIO message: %s", e.msg);
                } else {
                    CHECK(rc == -EBADMSG, "flip reported as %d", rc);
                    CHECK(strstr(e.msg, "step 1 brick 3") && strstr(e.msg, "checksum mismatch"),
                          "flip message: %s", e.msg);
                }
                if (rc == 0)
                    trex_reader_release(r, &v);
            }
            trex_reader_done(r, p0 + t);
        }
        struct trex_reader_stats st;
        trex_reader_stats(r, &st);
        CHECK(injected > 0, "mode %d injected nothing", m);
        if (m == F_ABSORB)
            CHECK(st.resubmits >= injected && st.errors == 0, "absorbed: %llu resubmits for %lu faults",
                  (unsigned long long)st.resubmits, injected);
        else
            CHECK(st.errors == 1, "mode %d: %llu errors", m, (unsigned long long)st.errors);
        trex_reader_destroy(r);
    }
}

/* A broken engine (reap fails) stops the whole reader: no buffer is read
 * into again while the kernel might still own it, every acquire from then
 * on reports the failure at once (no hang), destroy returns. */
static void broken_engine(struct trex_store *s)
{
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    struct trex_err e;
    mode = F_BREAK;
    reaps = 0;
    injected = 0;
    struct trex_reader_opts o = {.engine_ops = &fault_ops, .buffered = 1, .queue_depth = 4,
                                 .request_bytes = 8192};
    struct trex_reader *r;
    REQUIRE(trex_reader_create(s, &o, &r, &e) == 0, "%s", e.msg);
    uint64_t p0;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, steps - 1, &p0) == 0, "schedule");
    unsigned ok = 0, failed = 0, other = 0;
    for (uint32_t t = 0; t < steps; t++) {
        for (uint32_t b = 0; b < g->nbricks; b++) {
            struct trex_brick_view v;
            int rc = trex_reader_acquire(r, p0 + t, b, 0, &v, &e);
            if (rc == 0) {
                CHECK(failed == 0, "step %u brick %u delivered after the engine failed", t, b);
                CHECK(XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, t, b)->checksum,
                      "step %u brick %u data", t, b);
                trex_reader_release(r, &v);
                ok++;
            } else if (rc == -EBADFD && strstr(e.msg, "engine failed") &&
                       strstr(e.msg, "fault")) {
                failed++;
            } else if (rc == -EBADFD) {
                /* the brick in flight when it broke: failed with the engine's error */
                other++;
            } else {
                CHECK(0, "step %u brick %u: %d %s", t, b, rc, e.msg);
            }
        }
        trex_reader_done(r, p0 + t);
    }
    /* how many bricks the consumer got before the failure depends on
     * timing; that none came after it, and that it was reported, does not */
    CHECK(injected > 0 && failed > 0, "broken engine: %u delivered, %u failed (%u other)", ok,
          failed, other);
    trex_reader_destroy(r);
    mode = F_ABSORB;
}

/* ---- io_uring and libaio made unavailable by seccomp -------------------- */

static int deny(const int *nrs, int n, int err)
{
    struct sock_filter f[16];
    int k = 0;
    f[k++] = (struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS,
                                          offsetof(struct seccomp_data, arch));
    f[k++] = (struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, AUDIT_ARCH_X86_64, 1, 0);
    f[k++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
    f[k++] = (struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS,
                                          offsetof(struct seccomp_data, nr));
    for (int i = 0; i < n; i++) {
        f[k++] = (struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, (unsigned)nrs[i], 0, 1);
        f[k++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K,
                                              SECCOMP_RET_ERRNO | ((unsigned)err & SECCOMP_RET_DATA));
    }
    f[k++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
    struct sock_fprog prog = {.len = (unsigned short)k, .filter = f};
    if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) < 0)
        return -1;
    return prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, &prog);
}

/* Read every brick of step 0 through r (and, when `hash`, compare each
 * view with the index's checksum); 1 if all were fine. */
static int read_step0(struct trex_reader *r, struct trex_store *s, int hash)
{
    const struct trex_geom *g = trex_store_geom(s);
    struct trex_err e;
    int ok = 1;
    uint64_t p0;
    REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, 0, &p0) == 0, "schedule");
    for (uint32_t b = 0; b < g->nbricks && ok; b++) {
        struct trex_brick_view v;
        ok = trex_reader_acquire(r, p0, b, 0, &v, &e) == 0 &&
             (!hash || XXH3_64bits(v.data, g->payload_bytes) == trex_store_rec(s, 0, b)->checksum);
        if (ok)
            trex_reader_release(r, &v);
    }
    return ok;
}

static int wait_child(pid_t pid)
{
    int st;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

/* In a child: deny the syscalls, open a reader, read step 0 fully and
 * exit 0 if the engine is `want` and the note names what fell back. */
static int fallback_child(const char *store, const int *nrs, int n, int err,
                          enum trex_engine want, const char *note)
{
    pid_t pid = fork();
    if (pid == 0) {
        if (deny(nrs, n, err) < 0)
            _exit(SKIP_CODE);
        struct trex_store *s;
        struct trex_err e;
        if (trex_store_open(store, &s, &e) < 0)
            _exit(3);
        struct trex_reader *r;
        if (trex_reader_create(s, NULL, &r, &e) < 0) {
            fprintf(stderr, "create: %s\n", e.msg);
            _exit(4);
        }
        int ok = trex_reader_engine(r) == want && strstr(trex_reader_notes(r), note);
        if (!ok)
            fprintf(stderr, "engine %s, notes '%s'\n", trex_engine_name(trex_reader_engine(r)),
                    trex_reader_notes(r));
        ok = ok && read_step0(r, s, 0);
        trex_reader_destroy(r);
        trex_store_close(s);
        _exit(ok ? 0 : 5);
    }
    return wait_child(pid);
}

/* In a child: a small memlock limit and no CAP_IPC_LOCK, as for an
 * ordinary user: registering the slot memory fails, the reader says so
 * and reads without fixed buffers. */
/* A small locked-memory limit, without CAP_IPC_LOCK: io_uring's buffer
 * registration is refused (said once) and the reads go on into plain
 * buffers; where even its rings do not fit (limit 0, on kernels that
 * charge them: 6.13 on), the reader falls back to libaio with a note
 * naming the limit, and reads.  Either way the step reads back. */
static int memlock_child(const char *store, rlim_t limit)
{
    pid_t pid = fork();
    if (pid == 0) {
        struct rlimit rl = {limit, limit};
        if (setrlimit(RLIMIT_MEMLOCK, &rl) < 0)
            _exit(SKIP_CODE);
        struct __user_cap_header_struct h = {_LINUX_CAPABILITY_VERSION_3, 0};
        struct __user_cap_data_struct d[2];
        if (syscall(SYS_capget, &h, d) < 0)
            _exit(SKIP_CODE);
        d[CAP_IPC_LOCK / 32].effective &= ~(1u << (CAP_IPC_LOCK % 32));
        if (syscall(SYS_capset, &h, d) < 0)
            _exit(SKIP_CODE);
        struct trex_store *s;
        struct trex_err e;
        struct trex_reader *r;
        if (trex_store_open(store, &s, &e) < 0 || trex_reader_create(s, NULL, &r, &e) < 0) {
            fprintf(stderr, "%s\n", e.msg);
            _exit(3);
        }
        int ok;
        if (trex_reader_engine(r) == TREX_ENGINE_URING) {
            trex_reader_settle(r); /* (registration comes once the ring is faulted in) */
            ok = !trex_reader_fixed(r) && strstr(trex_reader_notes(r), "registering buffers");
        } else { /* the rings did not fit, or no io_uring here at all */
            const char *n = trex_reader_notes(r);
            if (!strstr(n, "io_uring is unavailable"))
                _exit(SKIP_CODE);
            ok = trex_reader_engine(r) == TREX_ENGINE_AIO && strstr(n, "ulimit -l");
        }
        if (!ok)
            fprintf(stderr, "limit %llu: engine %s, fixed %d, notes '%s'\n",
                    (unsigned long long)limit, trex_engine_name(trex_reader_engine(r)),
                    trex_reader_fixed(r), trex_reader_notes(r));
        ok = ok && read_step0(r, s, 1);
        trex_reader_destroy(r);
        trex_store_close(s);
        _exit(ok ? 0 : 5);
    }
    return wait_child(pid);
}

static long vm_hwm_kb(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmHWM:", 6))
            kb = strtol(line + 6, NULL, 10);
    if (f)
        fclose(f);
    return kb;
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_reader_faults TREX");
    trex = argv[1];
    const char *dir = t_tmpdir("rfaults");
    REQUIRE(t_run("%s gen shell -o %s/s --dims 40x33x20 --steps 4 --bits 16 --brick 16", trex,
                  dir) == 0,
            "gen: %s", t_last_err);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/s", dir), &s, &e) == 0, "%s", e.msg);
    faults(s);
    broken_engine(s);
    trex_store_close(s);

    int uring[] = {__NR_io_uring_setup};
    int both[] = {__NR_io_uring_setup, __NR_io_setup};
    int rc = fallback_child(t_tmp("%s/s", dir), uring, 1, ENOSYS, TREX_ENGINE_AIO,
                            "io_uring is unavailable");
    if (rc == SKIP_CODE)
        fprintf(stderr, "note: seccomp unavailable; fallback cases skipped\n");
    else {
        CHECK(rc == 0, "io_uring denied (ENOSYS): child exit %d", rc);
        rc = fallback_child(t_tmp("%s/s", dir), uring, 1, EPERM, TREX_ENGINE_AIO,
                            "Operation not permitted");
        CHECK(rc == 0, "io_uring denied (EPERM): child exit %d", rc);
        rc = fallback_child(t_tmp("%s/s", dir), both, 2, ENOSYS, TREX_ENGINE_PREAD,
                            "libaio is unavailable");
        CHECK(rc == 0, "io_uring and libaio denied: child exit %d", rc);
    }

    for (rlim_t lim = 0; lim <= 64 << 10; lim += 64 << 10) {
        rc = memlock_child(t_tmp("%s/s", dir), lim);
        if (rc == SKIP_CODE)
            fprintf(stderr, "note: cannot drop CAP_IPC_LOCK or no io_uring; memlock case skipped\n");
        else
            CHECK(rc == 0, "memlock limit %llu: child exit %d", (unsigned long long)lim, rc);
    }
    {
        /* and with the limit as it is, registration works (as root) */
        struct trex_reader *r;
        REQUIRE(trex_store_open(t_tmp("%s/s", dir), &s, &e) == 0, "%s", e.msg);
        REQUIRE(trex_reader_create(s, NULL, &r, &e) == 0, "%s", e.msg);
        struct rlimit rl;
        getrlimit(RLIMIT_MEMLOCK, &rl);
        trex_reader_settle(r);
        if (geteuid() == 0 && trex_reader_engine(r) == TREX_ENGINE_URING)
            CHECK(trex_reader_fixed(r), "root could not register buffers: %s",
                  trex_reader_notes(r));
        trex_reader_destroy(r);
        trex_store_close(s);
    }

    /* Resident memory during a long read stays within the ring. */
    REQUIRE(t_run("%s gen box -o %s/big --dims 256 --steps 16 --bits 8", trex, dir) == 0,
            "gen big: %s", t_last_err);
    REQUIRE(trex_store_open(t_tmp("%s/big", dir), &s, &e) == 0, "%s", e.msg);
    {
        const struct trex_geom *g = trex_store_geom(s);
        uint64_t step_bytes = (uint64_t)g->nbricks * g->slot_bytes;
        struct trex_reader *r;
        REQUIRE(trex_reader_create(s, NULL, &r, &e) == 0, "%s", e.msg);
        uint64_t p0;
        REQUIRE(trex_reader_schedule(r, 0, 1, 0, 0, 15, &p0) == 0, "schedule");
        for (uint32_t t = 0; t < 16; t++) {
            for (uint32_t b = 0; b < g->nbricks; b++) {
                struct trex_brick_view v;
                REQUIRE(trex_reader_acquire(r, p0 + t, b, 0, &v, &e) == 0, "%s", e.msg);
                trex_reader_release(r, &v);
            }
            trex_reader_done(r, p0 + t);
        }
        long hwm = vm_hwm_kb();
        uint64_t limit = 3 * step_bytes + (64ull << 20);
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define SANITIZED 1
#endif
#endif
#ifdef SANITIZED
        /* shadow memory makes RSS meaningless here; the plain build checks it */
        limit = UINT64_MAX / 2;
#endif
        CHECK(hwm > 0 && (uint64_t)hwm * 1024 <= limit,
              "peak RSS %ld KiB > (K+1) x %llu + 64 MiB = %llu KiB after streaming %llu MB", hwm,
              (unsigned long long)step_bytes, (unsigned long long)(limit >> 10),
              (unsigned long long)(16 * step_bytes / 1000000));
        fprintf(stderr, "peak RSS %ld KiB, limit %llu KiB, streamed %llu MB\n", hwm,
                (unsigned long long)(limit >> 10), (unsigned long long)(16 * step_bytes / 1000000));
        trex_reader_destroy(r);
    }
    trex_store_close(s);
    t_cleanup();
    return t_done();
}
