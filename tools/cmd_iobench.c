/* trex iobench: read bandwidth of the streaming reader.  Streams a whole
 * series (or a range of steps) through trex_reader_* exactly as a player
 * would: schedule forward, acquire every brick of a step (blocking),
 * release it, done with the step; checksums verified.  One reader per run, for
 * every combination of engine, queue depth and request size. */
#include "cli.h"
#include "commands.h"
#include "fields.h"

#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <inttypes.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *const usage_text[] = {
    "usage: trex iobench STORE [--io-engine LIST] [--direct|--buffered] [--qd LIST]\n"
    "                    [--request-size LIST] [--fixed LIST] [--runs N] [--steps A:B]\n"
    "                    [--ring K]\n"
    "                    [--json] [--cached] [--no-verify] [--hold]\n"
    "       trex iobench --scratch SIZE DIR [same options]\n"
    "\n"
    "Measures how fast the streaming reader delivers a store: for every\n"
    "combination of engine, fixed buffers, queue depth and request size it makes\n"
    "N runs; each\n"
    "run creates a reader, schedules steps A..B forward, acquires (blocking),\n"
    "releases and gives back (trex_reader_brick_done) every brick of every step\n"
    "in order and is done with each step (trex_reader_done), with checksums\n"
    "verified (unless --no-verify), then destroys the reader: a consumer done\n"
    "with each brick once it has it.  LIST is comma-separated.\n"
    "\n"
    "  --io-engine LIST     io_uring, libaio, pread (default io_uring); the\n"
    "                       reader falls back down that chain if an engine is\n"
    "                       unavailable: the engine column says what was used\n"
    "  --direct             O_DIRECT reads (default)\n"
    "  --buffered           reads through the page cache\n"
    "  --qd LIST            requests in flight per stripe, 1..4096 (default 16)\n"
    "  --request-size LIST  largest request, bytes with optional k/m/g suffix\n"
    "                       (powers of 1024), a multiple of 4096 (default 1m);\n"
    "                       a payload is read in requests of at most this size\n"
    "  --fixed LIST         yes, no (default yes): the ring's memory registered\n"
    "                       with io_uring (faulted in and registered before each\n"
    "                       timed run), or plain buffers, as `trex play` reads\n"
    "                       into (docs/READER.md)\n"
    "  --runs N             runs per configuration, 1..1000 (default 5)\n"
    "  --steps A:B          the steps to stream, inclusive (default: all; A alone\n"
    "                       is one step)\n"
    "  --ring K             ring of K ready steps + 1 being read, 1..255 (default 2)\n"
    "  --cached             do not drop the page cache; run one unmeasured warm-up\n"
    "                       pass per configuration first, so that buffered runs\n"
    "                       measure memory, on purpose (O_DIRECT runs still read\n"
    "                       the device)\n",
    "  --scratch SIZE DIR   first write a scratch store of about SIZE bytes as\n"
    "                       DIR/iobench-scratch.trex (trex gen box, 8 bits; an\n"
    "                       existing store of that name is replaced), measure it\n"
    "                       and remove it at the end; STORE is then omitted\n"
    "  --no-verify          do not check the payload checksums (to measure what\n"
    "                       verifying costs; playback always verifies)\n"
    "  --hold               keep every brick until its step is done (no\n"
    "                       brick_done), as trex play does: its memory is reused\n"
    "                       only K+1 steps later, no longer in any cache\n"
    "  --json               one JSON object on stdout instead of the table\n"
    "\n"
    "Unless --cached, the page cache of every brick file is dropped before each\n"
    "run (posix_fadvise DONTNEED), so that buffered runs measure the device too.\n",
    "Timing: CLOCK_MONOTONIC from schedule to the last trex_reader_done (reader create\n"
    "and destroy are outside); CPU: user + sys of the whole process\n"
    "(getrusage RUSAGE_SELF, all threads) over the same interval.  MB = 10^6\n"
    "bytes; bytes are the payload bytes the reader delivered (stats.bytes; the\n"
    "device reads each payload's 4096-byte-aligned slot, slightly more).  Without\n"
    "fixed buffers (libaio, pread, or io_uring that could not register them) the\n"
    "reader's first touch of its fresh slot memory falls inside the timed\n"
    "interval; with them it happens at create.\n"
    "\n"
    "Table columns: engine used (* = fell back from the one asked for; the\n"
    "reader's notes go to stderr as 'trex: note: ...'), direct or buffered,\n"
    "fixed (slot memory registered with io_uring), qd, request size, MB/s\n"
    "median/min/max over the runs, CPU seconds per GB delivered (all runs),\n"
    "inflight: mean requests in flight as the reader counts them (stats\n"
    "inflight_sum / inflight_samples, sampled once per reap), dev q: mean reads\n"
    "in the block device's queue during the runs (read ticks of\n"
    "/sys/dev/block/M:m/stat of the device holding brick 0 over wall time; any\n"
    "other reader of that device counts too; - if unknown), per reap:\n"
    "completions taken per reap, req KiB: mean request size (device bytes /\n"
    "completions), resubmits: short reads and -EAGAIN (all runs).\n"
    "\n",
    "--json prints {\"store\", \"scratch\" (bool), \"dims\" [x,y,z], \"steps\" [A,B],\n"
    "\"bricks\", \"stripes\", \"payload_bytes\", \"slot_bytes\", \"ring\", \"runs\",\n"
    "\"verify\" (false with --no-verify), \"hold\" (--hold), \"page_cache\" (\"dropped\"\n"
    "or \"cached\"),\n"
    "\"resident_pct_max\" and\n"
    "\"resident_pct_min\" (share of the brick files' pages in the page cache at the\n"
    "start of a run, by mincore; -1 if unknown), \"configurations\": [...]}, one\n"
    "configuration per line, each {\"engine_requested\", \"engine\", \"fell_back\",\n"
    "\"direct\", \"fixed\", \"qd\", \"request_bytes\", \"bytes\" (payload bytes per\n"
    "run), \"device_bytes\" (slot bytes per run), \"mbps_median\", \"mbps_min\",\n"
    "\"mbps_max\", \"mbps\" [per run], \"seconds\" [per run], \"cpu_seconds\" [per\n"
    "run], \"cpu_s_per_gb\", \"inflight_mean\", \"completions_per_reap\",\n"
    "\"device_queue_mean\" (-1 if unknown), \"device_read_bytes\" and \"device_reads\"\n"
    "(what the block device read during the runs, -1 if unknown), \"requests\",\n"
    "\"resubmits\", \"cancelled\", \"max_steps_held\", \"max_buffers_held\" (slot\n"
    "buffers in use at once, most over the runs)} (counts summed over the runs).\n"
    "\n"
    "Exits 0 when every run streamed the whole range, 1 on an error (bad option\n"
    "value, store, read or checksum error, interruption), 2 on a usage error.\n",
    NULL};

static void usage(FILE *f)
{
    for (int i = 0; usage_text[i]; i++)
        fputs(usage_text[i], f);
}

#define MAX_LIST 32
#define MAX_RUNS 1000

static void fmt_size(char *buf, size_t n, uint64_t v)
{
    if (v && v % (1ull << 30) == 0)
        snprintf(buf, n, "%" PRIu64 "g", v >> 30);
    else if (v && v % (1ull << 20) == 0)
        snprintf(buf, n, "%" PRIu64 "m", v >> 20);
    else if (v && v % 1024 == 0)
        snprintf(buf, n, "%" PRIu64 "k", v >> 10);
    else
        snprintf(buf, n, "%" PRIu64, v);
}

static double median(const double *v, unsigned n)
{
    double tmp[MAX_RUNS];
    memcpy(tmp, v, n * sizeof *v);
    return trex_median(tmp, n);
}

/* ---- the reader's notes, each line once -------------------------------- */

static char *notes_seen;

static void print_notes(const char *notes)
{
    const char *p = notes;
    while (p && *p) {
        const char *nl = strchr(p, '\n');
        size_t len = nl ? (size_t)(nl - p) : strlen(p);
        char line[512];
        snprintf(line, sizeof line, "%.*s", (int)(len < sizeof line - 1 ? len : sizeof line - 1),
                 p);
        size_t have = notes_seen ? strlen(notes_seen) : 0;
        int seen = 0;
        for (const char *q = notes_seen; q && *q;) {
            const char *e = strchr(q, '\n');
            size_t l = e ? (size_t)(e - q) : strlen(q);
            if (l == strlen(line) && !memcmp(q, line, l)) {
                seen = 1;
                break;
            }
            q = e ? e + 1 : q + l;
        }
        if (!seen) {
            fprintf(stderr, "trex: note: %s\n", line);
            char *n = realloc(notes_seen, have + strlen(line) + 2);
            if (n) {
                notes_seen = n;
                memcpy(n + have, line, strlen(line));
                n[have + strlen(line)] = '\n';
                n[have + strlen(line) + 1] = 0;
            }
        }
        p = nl ? nl + 1 : p + len;
    }
}

/* ---- scratch store ---------------------------------------------------------- */

/* Removes the scratch store: exactly the files trex gen wrote for it. */
static void remove_tree(const char *p)
{
    struct trex_err e;
    int r = trex_store_remove(p, &e);
    if (r < 0 && r != -ENOENT)
        cli_warn("cannot remove the scratch store: %s", e.msg);
}

/* Writes DIR/iobench-scratch.trex as `trex gen box` would and returns its
 * path (malloc'd) in *out; 0 or 1 (error printed). */
static int make_scratch(uint64_t size, const char *dir, int quiet, char **out)
{
    struct stat st;
    if (stat(dir, &st) < 0)
        return cli_error("--scratch: %s: %s", dir, strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return cli_error("--scratch: %s: not a directory", dir);
    /* bytes per step of an 8-bit N^3 store with the default brick */
    uint32_t n = 256;
    uint64_t per_step = 0;
    for (int pass = 0; pass < 2; pass++) {
        struct trex_geom g;
        uint32_t dims[3] = {n, n, n}, br = trex_default_brick(8);
        uint32_t brick[3] = {br, br, br};
        if (trex_geom_init(&g, dims, brick, 1, 8, NULL) < 0)
            return cli_error("--scratch: cannot size the store");
        per_step = (uint64_t)g.nbricks * g.slot_bytes;
        if (size >= 2 * per_step || n == 128)
            break;
        n = 128; /* small: one brick per step */
    }
    uint64_t steps = (size + per_step / 2) / per_step;
    if (steps < 1)
        steps = 1;
    if (steps > TREX_MAX_STEPS)
        return cli_error("--scratch: %" PRIu64 " bytes is too large (at most %.1f GB)", size,
                         (double)TREX_MAX_STEPS * (double)per_step / 1e9);
    struct statvfs vs;
    uint64_t need = steps * per_step + (64u << 20);
    if (statvfs(dir, &vs) == 0 && (uint64_t)vs.f_bavail * vs.f_frsize < need)
        return cli_error("--scratch: %s: needs about %.1f GB free, has %.1f GB", dir,
                         (double)need / 1e9, (double)vs.f_bavail * (double)vs.f_frsize / 1e9);
    size_t plen = strlen(dir) + 32;
    char *path = malloc(plen);
    if (!path)
        return cli_error("--scratch: out of memory");
    snprintf(path, plen, "%s/iobench-scratch.trex", dir);
    if (!quiet)
        fprintf(stderr,
                "trex: iobench: writing a scratch store of %.1f MB: trex gen box -o %s --dims %u "
                "--steps %" PRIu64 " --bits 8\n",
                (double)(steps * per_step) / 1e6, path, n, steps);
    /* trex gen box, in this process */
    struct write_opts wo;
    write_opts_init(&wo, 8);
    wo.out = path;
    wo.force = 1;
    wo.quiet = 1;
    uint32_t dims[3] = {n, n, n};
    int r = field_write(FIELD_BOX, dims, (uint32_t)steps, 1, &wo);
    write_opts_free(&wo);
    if (r < 0) {
        free(path);
        return 1; /* said: interrupted, or why it failed */
    }
    *out = path;
    return 0;
}

/* ---- one run ------------------------------------------------------------------ */

struct run {
    double sec, cpu;
    struct trex_devstat d0, d1;
    struct trex_reader_stats st;
    enum trex_engine engine;
    int direct, fixed;
};

static double cpu_seconds(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 +
           (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6;
}

/* 0, -EINTR (interrupted) or another -errno with e filled. */
static int one_run(struct trex_store *s, const struct trex_reader_opts *o, uint32_t a,
                   uint32_t b, int hold, const char *devpath, struct run *out,
                   struct trex_err *e)
{
    const struct trex_geom *g = trex_store_geom(s);
    struct trex_reader *r;
    int rc = trex_reader_create(s, o, &r, e);
    if (rc < 0)
        return rc;
    trex_reader_settle(r); /* the steady state: ring faulted in and registered */
    print_notes(trex_reader_notes(r));
    out->engine = trex_reader_engine(r);
    out->direct = trex_reader_direct(r);
    out->fixed = trex_reader_fixed(r);
    trex_devstat_read(devpath, &out->d0);
    double c0 = cpu_seconds(), t0 = trex_now();
    uint64_t pos0 = 0; /* steps a..b are positions pos0 + (t - a) */
    rc = trex_reader_schedule(r, a, 1, 0, a, b, &pos0);
    if (rc < 0)
        trex_err_set(e, rc, "cannot schedule steps %u..%u: %s", a, b, strerror(-rc));
    for (uint64_t pos = pos0; rc == 0 && pos <= pos0 + (b - a); pos++) {
        for (uint32_t k = 0; k < g->nbricks; k++) {
            struct trex_brick_view v;
            if ((rc = trex_reader_acquire(r, pos, k, 0, &v, e)) < 0)
                break;
            trex_reader_release(r, &v);
            if (!hold)
                trex_reader_brick_done(r, pos, k);
            if (cli_interrupted) {
                rc = -EINTR;
                break;
            }
        }
        if (rc == 0)
            trex_reader_done(r, pos);
    }
    double t1 = trex_now(), c1 = cpu_seconds();
    trex_devstat_read(devpath, &out->d1);
    trex_reader_stats(r, &out->st);
    trex_reader_destroy(r);
    out->sec = t1 - t0;
    out->cpu = c1 - c0;
    if (rc == 0) {
        uint64_t want = (uint64_t)(b - a + 1) * g->nbricks * g->payload_bytes;
        if (out->st.bytes != want)
            rc = trex_err_set(e, -EIO,
                              "the reader delivered %" PRIu64 " bytes, expected %" PRIu64,
                              out->st.bytes, want);
    }
    return rc;
}

/* ---- results ------------------------------------------------------------------- */

struct config {
    enum trex_engine asked, engine;
    int direct, fixed, want_fixed;
    uint32_t qd, req;
    unsigned nruns;
    double *mbps, *sec, *cpu; /* per run; in one allocation for all configurations */
    uint64_t bytes, dev_bytes;
    uint64_t requests, resubmits, cancelled, infl_sum, infl_samples;
    unsigned max_held, max_bufs;
    int dev_ok;                         /* every run had device counters */
    uint64_t dev_ios, dev_sectors, dev_ticks;
    double dev_sec;
};

static double cfg_med(const struct config *c) { return median(c->mbps, c->nruns); }
static double cfg_min(const struct config *c)
{
    double m = c->mbps[0];
    for (unsigned i = 1; i < c->nruns; i++)
        m = c->mbps[i] < m ? c->mbps[i] : m;
    return m;
}
static double cfg_max(const struct config *c)
{
    double m = c->mbps[0];
    for (unsigned i = 1; i < c->nruns; i++)
        m = c->mbps[i] > m ? c->mbps[i] : m;
    return m;
}
static double cfg_cpu_per_gb(const struct config *c)
{
    double cpu = 0;
    for (unsigned i = 0; i < c->nruns; i++)
        cpu += c->cpu[i];
    return c->bytes ? cpu / ((double)c->bytes * c->nruns / 1e9) : 0;
}
static double cfg_inflight(const struct config *c)
{
    return c->infl_samples ? (double)c->infl_sum / (double)c->infl_samples : 0;
}
static double cfg_devq(const struct config *c)
{
    return c->dev_ok && c->dev_sec > 0 ? (double)c->dev_ticks / 1e3 / c->dev_sec : -1;
}
static double cfg_per_reap(const struct config *c)
{
    return c->infl_samples ? (double)c->requests / (double)c->infl_samples : 0;
}
static double cfg_req_kib(const struct config *c)
{
    return c->requests ? (double)c->dev_bytes * c->nruns / (double)c->requests / 1024 : 0;
}

static void print_row(const struct config *c)
{
    char rq[32], eng[24];
    fmt_size(rq, sizeof rq, c->req);
    snprintf(eng, sizeof eng, "%s%s", trex_engine_name(c->engine),
             c->engine != c->asked ? "*" : "");
    char dq[16] = "-";
    if (cfg_devq(c) >= 0)
        snprintf(dq, sizeof dq, "%.1f", cfg_devq(c));
    printf("%-9s %-8s %-5s %5u %7s %9.1f %8.1f %8.1f %9.3f %8.1f %6s %8.1f %8.0f %9" PRIu64 "\n",
           eng, c->direct ? "direct" : "buffered", c->fixed ? "yes" : "no", c->qd, rq,
           cfg_med(c), cfg_min(c), cfg_max(c), cfg_cpu_per_gb(c), cfg_inflight(c), dq,
           cfg_per_reap(c), cfg_req_kib(c), c->resubmits);
    fflush(stdout);
}

static void json_array(const double *v, unsigned n, const char *fmt)
{
    putchar('[');
    for (unsigned i = 0; i < n; i++) {
        if (i)
            fputs(", ", stdout);
        printf(fmt, v[i]);
    }
    putchar(']');
}

static void print_json_config(const struct config *c, int last)
{
    printf("  {\"engine_requested\": \"%s\", \"engine\": \"%s\", \"fell_back\": %s, "
           "\"direct\": %s, \"fixed\": %s, \"qd\": %u, \"request_bytes\": %u, "
           "\"bytes\": %" PRIu64 ", \"device_bytes\": %" PRIu64 ", "
           "\"mbps_median\": %.3f, \"mbps_min\": %.3f, \"mbps_max\": %.3f, \"mbps\": ",
           trex_engine_name(c->asked), trex_engine_name(c->engine),
           c->engine != c->asked ? "true" : "false", c->direct ? "true" : "false",
           c->fixed ? "true" : "false", c->qd, c->req, c->bytes, c->dev_bytes, cfg_med(c),
           cfg_min(c), cfg_max(c));
    json_array(c->mbps, c->nruns, "%.3f");
    fputs(", \"seconds\": ", stdout);
    json_array(c->sec, c->nruns, "%.6f");
    fputs(", \"cpu_seconds\": ", stdout);
    json_array(c->cpu, c->nruns, "%.6f");
    printf(", \"cpu_s_per_gb\": %.6f, \"inflight_mean\": %.3f, \"completions_per_reap\": %.3f, "
           "\"device_queue_mean\": %.3f, \"device_read_bytes\": %" PRId64
           ", \"device_reads\": %" PRId64 ", \"requests\": %" PRIu64 ", \"resubmits\": %" PRIu64
           ", \"cancelled\": %" PRIu64 ", \"max_steps_held\": %u, \"max_buffers_held\": %u}%s\n",
           cfg_cpu_per_gb(c), cfg_inflight(c), cfg_per_reap(c), cfg_devq(c),
           c->dev_ok ? (int64_t)(c->dev_sectors * 512) : (int64_t)-1,
           c->dev_ok ? (int64_t)c->dev_ios : (int64_t)-1, c->requests, c->resubmits,
           c->cancelled, c->max_held, c->max_bufs, last ? "" : ",");
}

/* ---- the command --------------------------------------------------------------- */

enum { IB_ENGINE = 1100, IB_DIRECT, IB_BUFFERED, IB_QD, IB_REQ, IB_RUNS, IB_STEPS, IB_RING, IB_JSON,
       IB_CACHED, IB_SCRATCH, IB_NO_VERIFY, IB_HOLD, IB_FIXED };

/* What the command line asks for. */
struct ib_args {
    enum trex_engine engines[MAX_LIST];
    uint32_t qds[MAX_LIST], reqs[MAX_LIST];
    int fixed[2];
    int neng, nqd, nreq, nfixed;
    uint32_t runs, ring, sa, sb;
    int buffered, json, cached, have_steps, no_verify, hold;
    const char *scratch_dir, *steps_arg, *store;
    uint64_t scratch_size;
};

/* -1: go on; else the exit status (after --help, or a message). */
static int ib_parse(int argc, char **argv, struct ib_args *ib)
{
    static const struct option opts[] = {{"io-engine", required_argument, NULL, IB_ENGINE},
                                         {"direct", no_argument, NULL, IB_DIRECT},
                                         {"buffered", no_argument, NULL, IB_BUFFERED},
                                         {"qd", required_argument, NULL, IB_QD},
                                         {"request-size", required_argument, NULL, IB_REQ},
                                         {"runs", required_argument, NULL, IB_RUNS},
                                         {"steps", required_argument, NULL, IB_STEPS},
                                         {"ring", required_argument, NULL, IB_RING},
                                         {"json", no_argument, NULL, IB_JSON},
                                         {"cached", no_argument, NULL, IB_CACHED},
                                         {"scratch", required_argument, NULL, IB_SCRATCH},
                                         {"no-verify", no_argument, NULL, IB_NO_VERIFY},
                                         {"hold", no_argument, NULL, IB_HOLD},
                                         {"fixed", required_argument, NULL, IB_FIXED},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    *ib = (struct ib_args){.engines = {TREX_ENGINE_URING}, .qds = {16}, .reqs = {1u << 20},
                           .fixed = {1}, .nfixed = 1,
                           .neng = 1, .nqd = 1, .nreq = 1, .runs = 5, .ring = 2,
                           .sb = UINT32_MAX};
    char *list[MAX_LIST];
    int c, n;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case IB_ENGINE:
            if ((n = split_list(optarg, list, MAX_LIST)) <= 0)
                return cli_error("--io-engine: expected a list of io_uring, libaio, pread; "
                                 "got '%s'",
                                 optarg);
            for (int i = 0; i < n; i++) {
                int bad = trex_engine_parse(list[i], &ib->engines[i]) < 0;
                if (bad)
                    cli_error("--io-engine: '%s' is not io_uring, libaio or pread", list[i]);
                for (int k = i; bad && k < n; k++)
                    free(list[k]);
                if (bad)
                    return 1;
                free(list[i]);
            }
            ib->neng = n;
            break;
        case IB_DIRECT:
            ib->buffered = 0;
            break;
        case IB_BUFFERED:
            ib->buffered = 1;
            break;
        case IB_QD:
            if ((n = split_list(optarg, list, MAX_LIST)) <= 0)
                return cli_error("--qd: expected a list of 1..4096 (at most %d), got '%s'",
                                 MAX_LIST, optarg);
            for (int i = 0; i < n; i++) {
                int bad = parse_u32(list[i], 1, 4096, &ib->qds[i]) < 0;
                if (bad)
                    cli_error("--qd: expected 1..4096, got '%s'", list[i]);
                for (int k = i; bad && k < n; k++)
                    free(list[k]);
                if (bad)
                    return 1;
                free(list[i]);
            }
            ib->nqd = n;
            break;
        case IB_REQ:
            if ((n = split_list(optarg, list, MAX_LIST)) <= 0)
                return cli_error("--request-size: expected a list of sizes (at most %d), "
                                 "got '%s'",
                                 MAX_LIST, optarg);
            for (int i = 0; i < n; i++) {
                uint64_t v = 0;
                int bad = parse_size(list[i], 0, &v) < 0 || v == 0 || v % TREX_ALIGN ||
                          v > (1ull << 30);
                if (bad)
                    cli_error("--request-size: expected a multiple of 4096 up to 1g "
                              "(e.g. 256k, 1m), got '%s'",
                              list[i]);
                for (int k = i; bad && k < n; k++)
                    free(list[k]);
                if (bad)
                    return 1;
                ib->reqs[i] = (uint32_t)v;
                free(list[i]);
            }
            ib->nreq = n;
            break;
        case IB_RUNS:
            if (parse_u32(optarg, 1, MAX_RUNS, &ib->runs) < 0)
                return cli_error("--runs: expected 1..%d, got '%s'", MAX_RUNS, optarg);
            break;
        case IB_STEPS: {
            const char *colon = strchr(optarg, ':');
            char a[32];
            size_t l = colon ? (size_t)(colon - optarg) : strlen(optarg);
            if (l == 0 || l >= sizeof a)
                return cli_error("--steps: expected A:B, got '%s'", optarg);
            memcpy(a, optarg, l);
            a[l] = 0;
            if (parse_u32(a, 0, UINT32_MAX, &ib->sa) < 0 ||
                parse_u32(colon ? colon + 1 : a, 0, UINT32_MAX, &ib->sb) < 0 || ib->sa > ib->sb)
                return cli_error("--steps: expected A:B with A <= B, got '%s'", optarg);
            ib->have_steps = 1;
            ib->steps_arg = optarg;
            break;
        }
        case IB_RING:
            if (parse_u32(optarg, 1, 255, &ib->ring) < 0)
                return cli_error("--ring: expected 1..255, got '%s'", optarg);
            break;
        case IB_JSON:
            ib->json = 1;
            break;
        case IB_CACHED:
            ib->cached = 1;
            break;
        case IB_NO_VERIFY:
            ib->no_verify = 1;
            break;
        case IB_HOLD:
            ib->hold = 1;
            break;
        case IB_FIXED:
            if ((n = split_list(optarg, list, MAX_LIST)) <= 0 || n > 2) {
                for (int k = 0; k < n; k++)
                    free(list[k]);
                return cli_error("--fixed: expected yes, no or both, got '%s'", optarg);
            }
            for (int i = 0; i < n; i++) {
                int yes = !strcmp(list[i], "yes"), bad = !yes && strcmp(list[i], "no");
                if (bad)
                    cli_error("--fixed: '%s' is not yes or no", list[i]);
                ib->fixed[i] = yes;
                for (int k = i; bad && k < n; k++)
                    free(list[k]);
                if (bad)
                    return 1;
                free(list[i]);
            }
            ib->nfixed = n;
            break;
        case IB_SCRATCH:
            if (optind >= argc || argv[optind][0] == '-') {
                fputs("trex: --scratch needs SIZE and DIR\n", stderr);
                usage(stderr);
                return 2;
            }
            if (parse_size(optarg, 1, &ib->scratch_size) < 0 || ib->scratch_size == 0)
                return cli_error("--scratch: expected a size such as 500m or 2g, got '%s'",
                                 optarg);
            ib->scratch_dir = argv[optind++];
            break;
        case 'h':
            usage(stdout);
            return 0;
        default:
            usage(stderr);
            return 2;
        }
    }
    if (optind + (ib->scratch_dir ? 0 : 1) != argc) {
        if (ib->scratch_dir && optind < argc)
            fputs("trex: iobench: STORE and --scratch exclude each other\n", stderr);
        usage(stderr);
        return 2;
    }
    ib->store = ib->scratch_dir ? NULL : argv[optind];
    return -1;
}

/* The text header: the store, what a run reads, the page cache. */
static void ib_header(const struct ib_args *ib, struct trex_store *s, const char *dir,
                      int scratch, uint64_t bytes, uint64_t dev_bytes)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    printf("store       %s%s: %u x %u x %u, steps %u:%u of %u, %u brick%s of %" PRIu64
           " bytes (slot %" PRIu64 "), %u stripe%s\n",
           dir, scratch ? " (scratch, removed at the end)" : "", g->dims[0], g->dims[1],
           g->dims[2], ib->sa, ib->sb, m->steps, g->nbricks, g->nbricks == 1 ? "" : "s",
           g->payload_bytes, g->slot_bytes, m->nstripes, m->nstripes == 1 ? "" : "s");
    printf("per run     %.1f MB of payload (%.1f MB read from the files incl. slot "
           "padding); ring %u; %u run%s per configuration\n",
           (double)bytes / 1e6, (double)dev_bytes / 1e6, ib->ring, ib->runs,
           ib->runs == 1 ? "" : "s");
    if (ib->cached)
        printf("page cache  NOT dropped (--cached): one warm-up pass per configuration; "
               "buffered runs measure memory\n");
    else
        printf("page cache  dropped before every run (posix_fadvise DONTNEED on each brick "
               "file): runs measure the device\n");
    if (ib->no_verify)
        printf("checksums   NOT verified (--no-verify)\n");
    printf("consumer    %s\n", ib->hold ? "holds every brick until its step is done (--hold)"
                                        : "gives each brick back once it has it (brick_done)");
    printf("units       MB = 10^6 bytes; CPU = user+sys of the process from schedule to "
           "the last trex_reader_done\n\n");
    printf("%-9s %-8s %-5s %5s %7s %9s %8s %8s %9s %8s %6s %8s %8s %9s\n", "engine", "I/O",
           "fixed", "qd", "request", "MB/s med", "min", "max", "CPU s/GB", "inflight", "dev q",
           "per reap", "req KiB", "resubmits");
    fflush(stdout);
}

/* The page cache's residency at the start of the runs (mincore). */
struct residency {
    double min, max;
    int unknown;
};

/* The runs of one configuration into cf.  0, or -errno with e filled. */
static int ib_config(const struct ib_args *ib, struct trex_store *s, const char *devpath,
                     struct config *cf, struct residency *res, struct trex_err *e)
{
    struct trex_reader_opts o = {.engine = cf->asked, .buffered = ib->buffered,
                                 .ring_steps = ib->ring, .queue_depth = cf->qd,
                                 .request_bytes = cf->req, .no_verify = ib->no_verify,
                                 .no_fixed = !cf->want_fixed};
    int rc = 0;
    for (unsigned k = ib->cached ? 0 : 1; k <= ib->runs && !rc; k++) {
        struct run r = {0};
        if (!ib->cached && (rc = trex_store_drop_cache(s, e)) < 0)
            break;
        if (k > 0) {
            double p = trex_store_resident(s);
            if (p < 0)
                res->unknown = 1;
            else {
                res->min = p < res->min ? p : res->min;
                res->max = p > res->max ? p : res->max;
            }
        }
        if ((rc = one_run(s, &o, ib->sa, ib->sb, ib->hold, devpath, &r, e)) < 0)
            break;
        cf->engine = r.engine;
        cf->direct = r.direct;
        cf->fixed = r.fixed;
        if (k == 0)
            continue; /* the warm-up pass of --cached */
        cf->sec[cf->nruns] = r.sec;
        cf->cpu[cf->nruns] = r.cpu;
        cf->mbps[cf->nruns] = r.sec > 0 ? (double)r.st.bytes / 1e6 / r.sec : 0;
        cf->nruns++;
        if (cf->nruns == 1)
            cf->dev_ok = 1;
        if (r.d0.ok && r.d1.ok) {
            cf->dev_ios += r.d1.ios - r.d0.ios;
            cf->dev_sectors += r.d1.sectors - r.d0.sectors;
            cf->dev_ticks += r.d1.ticks - r.d0.ticks;
            cf->dev_sec += r.sec;
        } else {
            cf->dev_ok = 0;
        }
        cf->requests += r.st.requests;
        cf->resubmits += r.st.resubmits;
        cf->cancelled += r.st.cancelled;
        cf->infl_sum += r.st.inflight_sum;
        cf->infl_samples += r.st.inflight_samples;
        if (r.st.max_steps_held > cf->max_held)
            cf->max_held = r.st.max_steps_held;
        if (r.st.max_bufs_held > cf->max_bufs)
            cf->max_bufs = r.st.max_bufs_held;
    }
    return rc;
}

/* The closing lines: JSON, or the text notes. */
static void ib_summary(const struct ib_args *ib, struct trex_store *s, const char *dir,
                       int scratch, const struct config *cfg, unsigned ncfg,
                       const struct residency *res)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    if (ib->json) {
        printf("{\"store\": ");
        cli_json_str(stdout, dir);
        printf(", \"scratch\": %s, \"dims\": [%u, %u, %u], \"steps\": [%u, %u], \"bricks\": %u, "
               "\"stripes\": %u, \"payload_bytes\": %" PRIu64 ", \"slot_bytes\": %" PRIu64
               ", \"ring\": %u, \"runs\": %u, \"verify\": %s, \"hold\": %s, \"page_cache\": "
               "\"%s\", \"resident_pct_min\": %.3f, \"resident_pct_max\": %.3f,\n"
               " \"configurations\": [\n",
               scratch ? "true" : "false", g->dims[0], g->dims[1], g->dims[2], ib->sa, ib->sb,
               g->nbricks, m->nstripes, g->payload_bytes, g->slot_bytes, ib->ring, ib->runs,
               ib->no_verify ? "false" : "true", ib->hold ? "true" : "false",
               ib->cached ? "cached" : "dropped", res->unknown ? -1.0 : res->min,
               res->unknown ? -1.0 : res->max);
        for (unsigned i = 0; i < ncfg; i++)
            print_json_config(&cfg[i], i + 1 == ncfg);
        printf(" ]}\n");
        return;
    }
    int fell = 0;
    for (unsigned i = 0; i < ncfg; i++)
        fell |= cfg[i].engine != cfg[i].asked;
    printf("\n");
    if (fell)
        printf("* the reader fell back from the engine asked for (see the notes on stderr)\n");
    if (res->unknown)
        printf("page cache  residency at the start of a run: unknown (mincore needs files "
               "this user owns or may write)\n");
    else
        printf("page cache  %.1f%% .. %.1f%% of the brick files' pages were resident at the "
               "start of a run (mincore)\n",
               res->min, res->max);
}

/* Every configuration (engine x queue depth x request size) of the store
 * at dir.  The exit status. */
static int ib_measure(const struct ib_args *ib, const char *dir, int scratch)
{
    struct trex_err e;
    struct trex_store *s = NULL;
    if (trex_store_open(dir, &s, &e) < 0)
        return cli_error("%s", e.msg);
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t sa = ib->have_steps ? ib->sa : 0, sb = ib->have_steps ? ib->sb : m->steps - 1;
    if (sb >= m->steps) {
        trex_store_close(s);
        return cli_error("--steps %s: %s has %u steps (0:%u)", ib->steps_arg, dir, m->steps,
                         m->steps - 1);
    }
    struct ib_args a = *ib;
    a.sa = sa;
    a.sb = sb;
    uint64_t bytes = (uint64_t)(sb - sa + 1) * g->nbricks * g->payload_bytes;
    uint64_t dev_bytes = (uint64_t)(sb - sa + 1) * g->nbricks * g->slot_bytes;
    unsigned ncfg = (unsigned)(a.neng * a.nfixed * a.nqd * a.nreq);
    char *devpath = trex_store_devstat_path(s);
    struct config *cfg = calloc(ncfg, sizeof *cfg);
    double *results = calloc((size_t)ncfg * a.runs * 3, sizeof *results);
    int rc = 0;
    if (!cfg || !results)
        rc = cli_error("out of memory");
    if (!rc && a.cached && !a.buffered)
        cli_warn("--cached with O_DIRECT reads: they bypass the page cache and still measure "
                 "the device");
    if (!rc && !a.json)
        ib_header(&a, s, dir, scratch, bytes, dev_bytes);
    struct residency res = {101, -1, 0};
    for (unsigned ci = 0; !rc && ci < ncfg; ci++) {
        struct config *cf = &cfg[ci];
        cf->mbps = results + (size_t)ci * a.runs * 3;
        cf->sec = cf->mbps + a.runs;
        cf->cpu = cf->sec + a.runs;
        cf->asked = a.engines[ci / (unsigned)(a.nfixed * a.nqd * a.nreq)];
        cf->want_fixed = a.fixed[ci / (unsigned)(a.nqd * a.nreq) % (unsigned)a.nfixed];
        cf->qd = a.qds[ci / (unsigned)a.nreq % (unsigned)a.nqd];
        cf->req = a.reqs[ci % (unsigned)a.nreq];
        cf->bytes = bytes;
        cf->dev_bytes = dev_bytes;
        int r = ib_config(&a, s, devpath, cf, &res, &e);
        if (r == -EINTR || (r < 0 && cli_interrupted))
            rc = cli_error("%s: interrupted", dir);
        else if (r < 0)
            rc = cli_error("%s", e.msg);
        else if (!a.json)
            print_row(cf);
    }
    if (!rc)
        ib_summary(&a, s, dir, scratch, cfg, ncfg, &res);
    trex_store_close(s);
    free(cfg);
    free(results);
    free(devpath);
    return rc;
}

int cmd_iobench(int argc, char **argv)
{
    struct ib_args ib;
    int rc = ib_parse(argc, argv, &ib);
    if (rc >= 0)
        return rc;
    cli_catch_signals();
    char *scratch = NULL;
    if (ib.scratch_dir && make_scratch(ib.scratch_size, ib.scratch_dir, 0, &scratch))
        return 1;
    rc = ib_measure(&ib, scratch ? scratch : ib.store, scratch != NULL);
    if (scratch) {
        remove_tree(scratch);
        free(scratch);
    }
    free(notes_seen);
    notes_seen = NULL;
    return rc;
}
