/* The spike in opacity narrower than one 8-bit code that test_render (the
 * ray caster) and test_slicer both draw on a 256-voxel ramp (value x / 255
 * along x), seen along x: its transfer function, the closed form of a
 * ray's opacity through it, and what each classification must do with it.
 * Post-classification misses it (the code table samples the function at
 * codes, 1/255 apart, and the spike lies between two); pre-integration
 * catches it at every step and converges to the closed form. */
#ifndef TREX_TESTS_SPIKE_H
#define TREX_TESTS_SPIKE_H

#include "harness.h"

#include <math.h>
#include <stdio.h>

#define SPIKE_W 0.0005 /* half-width in value */
#define SPIKE_PEAK 0.9

/* The transfer function's text into buf. */
static inline void spike_tf(char *buf, size_t len)
{
    snprintf(buf, len, "color 0 1 1 1\nopacity 0 0\nopacity %.9f 0\nopacity 0.5 %g\n"
                       "opacity %.9f 0\nopacity 1 0\n", 0.5 - SPIKE_W, SPIKE_PEAK, 0.5 + SPIKE_W);
}

/* 1 - exp(-optical depth): path per unit value (255 voxels per unit)
 * times the integral of tau over the spike. */
static inline double spike_closed_form(void)
{
    double integral = 0;
    enum { M = 200000 };
    for (int i = 0; i < M; i++) {
        double v = 0.5 - SPIKE_W + 2 * SPIKE_W * (i + 0.5) / M;
        double a = SPIKE_PEAK * (1 - fabs(v - 0.5) / SPIKE_W);
        integral += -log1p(-a) * (2 * SPIKE_W / M);
    }
    return 1 - exp(-255.0 * integral);
}

/* The checks on one render's opacity a at `step`, pre-integrated or not;
 * *prev is the previous pre-integrated error (start at -1). */
static inline void spike_check(const char *who, int preint, double step, double a, double expect,
                               double *prev)
{
    fprintf(stderr, "spike, %s, %s, step %g: alpha %.6f, closed form %.6f\n", who,
            preint ? "pre-integrated" : "post-classified", step, a, expect);
    if (preint) {
        CHECK(fabs(a - expect) < 2e-3, "%s: pre-integrated spike, step %g: alpha %.6f vs %.6f",
              who, step, a, expect);
        if (*prev >= 0)
            CHECK(fabs(a - expect) <= *prev + 1e-4,
                  "%s: pre-integration does not converge at step %g", who, step);
        *prev = fabs(a - expect);
    } else {
        CHECK(a < 0.1 * expect, "%s: post-classification should miss the spike (%g vs %g)", who,
              a, expect);
    }
}

#endif
