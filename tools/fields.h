/* Synthetic fields for `trex gen`: deterministic functions of voxel
 * coordinates, time step and seed, so any brick can be made on its own. */
#ifndef TREX_FIELDS_H
#define TREX_FIELDS_H

#include <stdint.h>

#include "store_cli.h"
#include "trex_io.h"

enum field_kind { FIELD_RT, FIELD_BOX, FIELD_RAMP, FIELD_SHELL, FIELD_EXTREME, FIELD_COUNT };

#define RT_OCTAVES 3
#define RT_NOISE_SCALE 8.0
#define RT_NOISE_GAIN 2.1

/* Value-noise lattice of one octave, tabulated once (fields.c). */
struct lattice_table {
    int64_t lo, n; /* coordinates lo .. lo + n - 1 on each axis */
    double *v;
};

struct field {
    enum field_kind kind;
    uint32_t dims[3], steps;
    uint64_t seed;
    /* per step, for rt: interface height per (x, y), and the layer width */
    uint32_t step;
    double tau;       /* step / (steps - 1), 0 for one step */
    double *height;   /* dims[0] * dims[1], rt only */
    double width;
    struct lattice_table noise[RT_OCTAVES]; /* rt only */
};

int field_parse_kind(const char *s, enum field_kind *k);
const char *field_kind_name(enum field_kind k);
/* Value map that covers the field's whole series. */
void field_map(enum field_kind k, unsigned bits, struct trex_qmap *m);
/* Prepare step t (rt: fills height, using `threads` threads). */
int field_begin_step(struct field *f, uint32_t t, unsigned threads);
void field_free(struct field *f);
/* Value at voxel (i, j, k) of the current step; coordinates in range. */
double field_value(const struct field *f, uint32_t i, uint32_t j, uint32_t k);

/* Writes the field's series as the store wo->out (wo: layout, threads,
 * force, quiet) through the bricking engine; 0, or -1 with the error
 * printed. */
int field_write(enum field_kind kind, const uint32_t dims[3], uint32_t steps, uint64_t seed,
                const struct write_opts *wo);

#endif
