/* Shared pieces of the trex command line: messages, option parsing,
 * progress bar, interruption and a small parallel-for. */
#ifndef TREX_CLI_H
#define TREX_CLI_H

#include <signal.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "trex_io.h"

#define TREX_VERSION_STRING "0.1.0"

/* "trex: <what>" on stderr; returns 1 (the exit status for errors). */
/* Non-zero on an MPI rank other than 0 (tools/ranks.c): cli_error and
 * cli_warn say nothing there; the commands that run across ranks hand
 * their errors to rank 0 (ranks_agree). */
extern int cli_quiet_rank;
extern char cli_last_error[512]; /* there: the last error it did not print */
int cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* A command's usage: head, mid(f) (NULL: none), tail; nothing on a rank
 * other than 0 (rank 0 says it once). */
void cli_usage(FILE *f, const char *head, void (*mid)(FILE *), const char *tail);
/* "trex: warning: <what>" */
void cli_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Parsers; each returns 0 or -EINVAL. */
int parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out);
int parse_u64(const char *s, uint64_t *out);
int parse_double(const char *s, double *out);
/* Bytes: "4096", "256k", "1m", "1.5g" (k/m/g/t are powers of 1024; "kib"
 * and "kb" spellings too); fractions only when frac_ok. */
int parse_size(const char *s, int frac_ok, uint64_t *out);
/* "N" or "NxNxN" or "N,N,N". */
int parse_dims(const char *s, uint32_t dims[3]);
/* "a,b,c" doubles. */
int parse_vec3(const char *s, double v[3]);
/* exactly `count` comma-separated numbers */
int parse_doubles(const char *s, double *v, int count);
/* An output or input path given to option `opt`: -1 after printing an
 * error when it is empty (refused before any work is done), else 0. */
int cli_path_arg(const char *opt, const char *arg);
/* "MIN:MAX" */
int parse_range(const char *s, double *lo, double *hi);
/* Splits "a,b,c" into at most max malloc'd strings; returns count or <0. */
int split_list(const char *s, char **out, int max);

/* SIGINT/SIGTERM set this; long loops (on any thread) poll it and unwind
 * cleanly.  An atomic, not a volatile sig_atomic_t, because worker
 * threads read it; lock-free atomics are async-signal-safe. */
extern atomic_int cli_interrupted; /* the signal's number, 0 before one */
void cli_catch_signals(void);
/* Non-zero once a signal was caught (the pipeline's should_stop). */
int cli_should_stop(void *ctx);
/* Flushes and closes standard output; -1 after printing
 * "trex: standard output: write failed: WHY" when anything written to it
 * was lost (a full disk, a closed descriptor, a broken pipe). */
int cli_stdout_close(void);

/* Progress on stderr when it is a terminal; silent otherwise. */
struct progress {
    int tty;
    double t0, last;
    const char *what;
};
void progress_init(struct progress *p, const char *what);
void progress_update(struct progress *p, uint64_t done, uint64_t total, uint64_t bytes);
void progress_done(struct progress *p);
/* progress_update as a callback of the libraries (ctx: a struct progress). */
void progress_cb(void *ctx, uint64_t done, uint64_t total, uint64_t bytes);

/* Runs fn(ctx, i, worker) for i in [0, n) on `threads` threads (the caller
 * is one of them; threads <= 1 runs inline).  Stops handing out work once
 * any call returns non-zero and returns the first non-zero result (by the
 * order of failure). */
/* The CPUs this process may run on (its affinity: taskset, a cpuset,
 * mpirun's binding), at least 1. */
unsigned cli_allowed_cpus(void);
/* Default thread count: those CPUs (at most 64). */
unsigned cli_default_threads(void);

/* A JSON string literal of s, quoted and escaped. */
void cli_json_str(FILE *f, const char *s);

/* Outputs that appear whole or not at all: cli_out_open opens PATH.tmp-PID
 * for writing (NULL after printing an error); cli_out_commit closes it and
 * renames it to PATH if `ok` and every write succeeded, else removes it
 * and prints an error; 0 or -1. */
FILE *cli_out_open(const char *path, char **tmp);
int cli_out_commit(FILE *f, char *tmp, const char *path, int ok);

/* Raise the open-file limit to its hard limit (stores keep a file per
 * brick open). */
void cli_raise_nofile(void);

#endif
