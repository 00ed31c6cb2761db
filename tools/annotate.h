/* Annotations drawn into a finished 8-bit frame: the colour legend and the
 * labels (tools/annotate.c). */
#ifndef TREX_ANNOTATE_H
#define TREX_ANNOTATE_H

#include "trex_composite.h"
#include "trex_render.h"

#include <stdint.h>

struct annot {
    int legend;               /* --legend */
    const char *title;        /* --title TEXT, or NULL */
    int label;                /* --label: the step and its time */
    const struct trex_tf *tf; /* the legend's colours and opacity ... */
    double lo, hi;            /* ... over these values */
    const char *variable, *units;
    const double *times;      /* per step, or NULL */
    const char *time_units;
};

/* Draws what a asks for, opaque, into the premultiplied float frame f
 * (row 0 at the top) of `step`, before it goes over the background: every
 * output (8- or 16-bit, RGB or RGBA, PNG or y4m) gets the same.  0. */
int annot_draw(struct trex_frame *f, const struct annot *a, uint32_t step);
/* 1 if a asks for anything. */
static inline int annot_any(const struct annot *a) { return a->legend || a->title || a->label; }
/* Where the legend's bar lies: left, top, right, bottom (exclusive). */
void annot_legend_box(uint32_t W, uint32_t H, long box[4]);

#endif
