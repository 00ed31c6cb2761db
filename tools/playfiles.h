/* The input files of `trex play` besides the store: camera paths and the
 * accuracy sweep that --target-ms reads.  Each has a parser over a buffer
 * (no printing: an error is one line in msg, naming the file, and the
 * parsers are fuzzed) and a loader that reads the file as every input is
 * read and prints the error. */
#ifndef TREX_PLAYFILES_H
#define TREX_PLAYFILES_H

#include <stddef.h>

#include "trex_pipeline.h"

/* Lines "eye X,Y,Z [at X,Y,Z] [up X,Y,Z]", '#' comments; at and up default
 * to the previous keyframe's (the first one's to base's).  At least one
 * keyframe, every coordinate finite.  0, or -EINVAL / -ENOMEM. */
int cli_camera_path_parse(const char *buf, size_t len, const char *name,
                          const struct trex_camera *base, struct trex_camera_key **out, size_t *n,
                          struct trex_err *e);
int cli_camera_path_load(const char *path, const struct trex_camera *base,
                         struct trex_camera_key **out, size_t *n);

/* A row of `trex accuracy --json`. */
struct cli_acc_row {
    double vox, ert, rmse;
    int pre, bits;
    char renderer[32]; /* "" when the row does not say */
};
/* {"results": [{"step_voxels": V, "ert": E, "preintegrate": B, "bits": N,
 * "rmse": R, "renderer": NAME (optional), ...}, ...]} in any key order
 * (libcjson); a missing, repeated or mistyped key of a row is an error
 * naming the row. */
int cli_accuracy_parse(const char *buf, size_t len, const char *name,
                       struct cli_acc_row **rows, size_t *n, struct trex_err *e);
int cli_accuracy_load(const char *path, struct cli_acc_row **rows, size_t *n);

/* The inputs an @LIST names (buf, len bytes; `name` the list's path): one
 * per line, blank lines and lines starting with '#' skipped, each line's
 * ends trimmed, relative names made relative to the list's directory.
 * *out gets n malloc'd names in a malloc'd array; or -EINVAL / -ENOMEM
 * with one line in e naming the file (and line): a line naming another
 * list, a NUL byte, no names at all. */
int cli_input_list_parse(const char *buf, size_t len, const char *name, char ***out, size_t *n,
                         struct trex_err *e);
/* Reads and parses the list at path; 0, or -1 after printing the error. */
int cli_input_list_load(const char *path, char ***out, size_t *n);

#endif
