/* Options and reporting shared by the commands that write stores
 * (gen, convert). */
#ifndef TREX_STORE_CLI_H
#define TREX_STORE_CLI_H

#include "cli.h"

struct write_opts {
    const char *out;
    uint32_t brick, ghost;
    unsigned bits, threads;
    int force;
    int quiet;              /* no progress bar, no summary (a store made on the side) */
    int nstripes;
    char *stripe[TREX_MAX_STRIPES];
};
void write_opts_init(struct write_opts *w, unsigned bits);
void write_opts_free(struct write_opts *w);
/* Handles -o/--output, --brick, --ghost, --bits, --stripes, --threads,
 * --force (option codes below).  Returns 1 if handled, 0 if not, or
 * prints an error and returns -1. */
enum { OPT_OUT = 'o', OPT_BRICK = 1000, OPT_GHOST, OPT_BITS, OPT_STRIPES, OPT_THREADS,
       OPT_FORCE, OPT_WRITE_LAST };
int write_opts_parse(struct write_opts *w, int c, const char *arg);
#define WRITE_LONG_OPTS                                                       \
    {"output", required_argument, NULL, OPT_OUT},                             \
        {"brick", required_argument, NULL, OPT_BRICK},                        \
        {"ghost", required_argument, NULL, OPT_GHOST},                        \
        {"bits", required_argument, NULL, OPT_BITS},                          \
        {"stripes", required_argument, NULL, OPT_STRIPES},                    \
        {"threads", required_argument, NULL, OPT_THREADS},                    \
        {"force", no_argument, NULL, OPT_FORCE}
void write_opts_to_params(const struct write_opts *w, struct trex_store_params *p);

/* Says once that payloads go through the page cache because the file
 * system refused O_DIRECT. */
void note_buffered(const struct trex_writer *w, const char *out);

/* The closing summary line(s) of a write. */
void print_write_summary(const char *what, const struct trex_geom *g, uint32_t steps,
                         const struct trex_qstats *st, uint64_t bytes, uint64_t all_nan_steps,
                         double seconds);

/* Bricks every step of src into w (the bricking engine, with a progress
 * bar named `bar`), commits the store and prints the summary; t0 is when
 * the write began; *all_nan_steps (if not NULL) gets the steps that are
 * NaN throughout.  0, or -1 after printing the error ("interrupted;
 * nothing was written" on a signal).  w is not destroyed. */
int write_steps(struct trex_source *src, struct trex_writer *w, const struct trex_qmap *map,
                const struct write_opts *wo, const char *bar, double t0,
                uint64_t *all_nan_steps);

#endif
