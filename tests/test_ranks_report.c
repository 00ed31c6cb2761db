/* The report over ranks (issue 15): from each rank's stage report,
 * trex_pipe_report_ranks gives every stage's min / median / max over the
 * ranks and names the rank and stage that limit playback -- an imbalance
 * when that stage's median over the ranks is far below it, plain advice
 * when the ranks are alike, rank 0's verdict when --fps paced playback --
 * and bytes per frame without dividing by a rank's zero frames.  Exit 0:
 * all passed. */
#include "harness.h"
#include "trex_pipeline.h"

#include <math.h>
#include <string.h>

static int starts(const char *s, const char *prefix)
{
    return !strncmp(s, prefix, strlen(prefix));
}

/* n ranks' reports, render busy b[r], network 0.2, read 0.1 */
static void reports(struct trex_pipe_report *rep, unsigned n, const double *b)
{
    memset(rep, 0, n * sizeof *rep);
    for (unsigned r = 0; r < n; r++) {
        rep[r].st[TREX_STAGE_READ].threads = 1;
        rep[r].st[TREX_STAGE_RENDER].threads = 2;
        rep[r].st[TREX_STAGE_NETWORK].threads = 1;
        rep[r].busy_frac[TREX_STAGE_READ] = 0.1;
        rep[r].busy_frac[TREX_STAGE_RENDER] = b[r];
        rep[r].busy_frac[TREX_STAGE_NETWORK] = 0.2;
        rep[r].st[TREX_STAGE_RENDER].ms_median = 100 * b[r];
        rep[r].bytes_read = 1000 * (r + 1);
        rep[r].bricks_read = r + 1;
        rep[r].frames_done = 10;
        rep[r].net_sent = 500 * (r + 1);
        rep[r].net_received = 250;
        rep[r].bottleneck = TREX_STAGE_RENDER;
        snprintf(rep[r].verdict, sizeof rep[r].verdict, "rank %u's own", r);
    }
}

int main(void)
{
    struct trex_pipe_report rep[5];
    struct trex_ranks_report rr;

    /* one slow rank: named, with the imbalance */
    double slow[4] = {0.40, 0.42, 0.35, 0.95};
    reports(rep, 4, slow);
    trex_pipe_report_ranks(rep, 4, &rr);
    CHECK(rr.n == 4 && rr.limit_stage == TREX_STAGE_RENDER && rr.limit_rank == 3 && rr.imbalance,
          "slow rank 3: limit %s on rank %d, imbalance %d", trex_stage_name(rr.limit_stage),
          rr.limit_rank, rr.imbalance);
    CHECK(starts(rr.verdict, "render on rank 3: 95% busy, ranks' median 41%: imbalance"),
          "verdict: %s", rr.verdict);
    const struct trex_ranks_stat *b = &rr.busy[TREX_STAGE_RENDER];
    CHECK(b->min == 0.35 && b->max == 0.95 && b->max_rank == 3 && fabs(b->median - 0.41) < 1e-12,
          "render busy %g / %g / %g (rank %d)", b->min, b->median, b->max, b->max_rank);
    CHECK(rr.ms[TREX_STAGE_RENDER].max_rank == 3 && rr.bytes_read.min == 1000 &&
              rr.bytes_read.max == 4000 && rr.bytes_read.median == 2500 &&
              rr.bricks_read.max_rank == 3,
          "bytes read %g / %g / %g", rr.bytes_read.min, rr.bytes_read.median, rr.bytes_read.max);
    CHECK(rr.sent_per_frame.min == 50 && rr.sent_per_frame.max == 200 &&
              rr.received_per_frame.median == 25,
          "bytes per frame: sent %g..%g, received %g", rr.sent_per_frame.min,
          rr.sent_per_frame.max, rr.received_per_frame.median);

    /* alike: the busiest named, no imbalance, the stage's advice */
    double alike[3] = {0.90, 0.93, 0.88};
    reports(rep, 3, alike);
    trex_pipe_report_ranks(rep, 3, &rr);
    CHECK(rr.limit_rank == 1 && !rr.imbalance &&
              starts(rr.verdict, "render on rank 1: 93% busy (ranks' median 90%, min 88%) -- compute bound"),
          "alike: %s", rr.verdict);

    /* the limit is another stage when it is busier on some rank */
    double idle[3] = {0.1, 0.1, 0.1};
    reports(rep, 3, idle);
    rep[2].busy_frac[TREX_STAGE_NETWORK] = 0.7;
    trex_pipe_report_ranks(rep, 3, &rr);
    CHECK(rr.limit_stage == TREX_STAGE_NETWORK && rr.limit_rank == 2 && rr.imbalance &&
              strstr(rr.verdict, "network on rank 2: 70% busy, ranks' median 20%: imbalance"),
          "network: %s", rr.verdict);

    /* just below either threshold: no imbalance */
    double near[3] = {0.20, 0.20, 0.49};
    reports(rep, 3, near);
    trex_pipe_report_ranks(rep, 3, &rr);
    CHECK(!rr.imbalance, "49%% busy is no imbalance: %s", rr.verdict);
    double near2[3] = {0.60, 0.60, 0.89};
    reports(rep, 3, near2);
    trex_pipe_report_ranks(rep, 3, &rr);
    CHECK(!rr.imbalance, "1.48x the median is no imbalance: %s", rr.verdict);
    double at[3] = {0.60, 0.60, 0.91};
    reports(rep, 3, at);
    trex_pipe_report_ranks(rep, 3, &rr);
    CHECK(rr.imbalance, "1.52x the median is: %s", rr.verdict);

    /* paced: rank 0's verdict (no stage limits playback) */
    reports(rep, 4, slow);
    rep[0].paced = 1;
    trex_pipe_report_ranks(rep, 4, &rr);
    CHECK(!strcmp(rr.verdict, "rank 0's own"), "paced: %s", rr.verdict);

    /* a rank with no frames (it failed at once): no division by zero */
    reports(rep, 2, slow);
    rep[1].frames_done = 0;
    trex_pipe_report_ranks(rep, 2, &rr);
    CHECK(rr.sent_per_frame.min == 0 && rr.sent_per_frame.max == 50 &&
              rr.received_per_frame.min == 0,
          "no frames: sent per frame %g..%g", rr.sent_per_frame.min, rr.sent_per_frame.max);

    /* one rank: never an imbalance; its own busiest stage */
    reports(rep, 1, slow + 3);
    trex_pipe_report_ranks(rep, 1, &rr);
    CHECK(rr.n == 1 && !rr.imbalance && rr.limit_rank == 0 &&
              starts(rr.verdict, "render on rank 0: 95% busy"),
          "one rank: %s", rr.verdict);
    return t_done();
}
