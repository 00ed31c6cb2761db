/* Pre-integrated classification by integral functions. */
#include "trex_render.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TAU_MAX 27.631021115928547 /* -ln(1e-12): alpha is capped at 1 - 1e-12 */

static void tau_color(const struct trex_tf *tf, double x, double *tau, double c[3])
{
    double rgba[4];
    trex_tf_eval(tf, x, rgba);
    double a = rgba[3] < 0 ? 0 : rgba[3];
    *tau = a >= 1 - 1e-12 ? TAU_MAX : -log1p(-a);
    c[0] = rgba[0], c[1] = rgba[1], c[2] = rgba[2];
}

void trex_preint_free(struct trex_preint *p)
{
    if (!p)
        return;
    free(p->T);
    free(p->K);
    free(p->cell);
    memset(p, 0, sizeof *p);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Cells per code: 512 cells or more in all (an 8-bit table places the
 * extinction within 1/2 of a code), one per code from 513 codes up.
 * Chosen on the accuracy sweep of docs/ACCURACY.md, by changing this
 * function: more cells gain little at the finest steps, fewer lose
 * there, and each cell a segment crosses costs an exponential. */
static uint32_t cells_per_code(uint32_t n)
{
    uint32_t f = 512 / (n - 1);
    return f < 1 ? 1 : f > 64 ? 64 : f;
}

int trex_preint_build(struct trex_preint *p, const struct trex_tf *tf, const double *value,
                      uint32_t n, double ratio)
{
    memset(p, 0, sizeof *p);
    if (n < 2 || n > (1u << 16))
        return -EINVAL;
    uint32_t F = cells_per_code(n);
    size_t ncell = (size_t)(n - 1) * F;
    p->T = malloc(sizeof(double) * (ncell + 1));
    p->K = malloc(sizeof(double) * 3 * (ncell + 1));
    p->cell = malloc(sizeof(double) * 4 * ncell);
    size_t nbp = tf->ncolor + tf->nalpha;
    double *bp = malloc(sizeof(double) * (nbp + 2));
    if (!p->T || !p->K || !p->cell || !bp) {
        free(bp);
        trex_preint_free(p);
        return -ENOMEM;
    }
    p->n = n;
    p->fine = F;
    p->ncell = (uint32_t)ncell;
    p->ratio = ratio;
    p->T[0] = 0;
    p->K[0] = p->K[1] = p->K[2] = 0;
    double T = 0, K[3] = {0, 0, 0};
    for (size_t j = 0; j < ncell; j++) {
        /* cell j is [j / F, (j + 1) / F] of code interval q = j / F, which
         * maps linearly to [x0, x1]; split it at the transfer function's
         * points, Simpson on each piece */
        size_t q = j / F;
        double x0 = value[q], x1 = value[q + 1];
        double c0 = (double)(j % F) / F, c1 = (double)(j % F + 1) / F;
        double dT = 0, dK[3] = {0, 0, 0};
        size_t m = 0;
        if (isnan(x0) || isnan(x1)) /* the missing code: no data, no opacity */
            goto next;
        bp[m++] = c0;
        for (size_t i = 0; i < tf->ncolor; i++) {
            double u = (tf->color[i].x - x0) / (x1 - x0);
            if (u > c0 && u < c1)
                bp[m++] = u;
        }
        for (size_t i = 0; i < tf->nalpha; i++) {
            double u = (tf->alpha[i].x - x0) / (x1 - x0);
            if (u > c0 && u < c1)
                bp[m++] = u;
        }
        bp[m++] = c1;
        qsort(bp, m, sizeof *bp, cmp_d);
        for (size_t i = 0; i + 1 < m; i++) {
            double u0 = bp[i], u1 = bp[i + 1], h = u1 - u0;
            if (!(h > 0))
                continue;
            enum { S = 4 }; /* Simpson with 2S intervals */
            double st = 0, sc[3] = {0, 0, 0};
            for (int k = 0; k <= 2 * S; k++) {
                double w = (k == 0 || k == 2 * S) ? 1 : (k % 2 ? 4 : 2);
                double u = u0 + h * k / (2 * S), tau, c[3];
                /* inside a piece the function is smooth: evaluate just off
                 * the break points so a step is taken on the right side */
                double ue = k == 0 ? u + 1e-12 * h : k == 2 * S ? u - 1e-12 * h : u;
                tau_color(tf, x0 + ue * (x1 - x0), &tau, c);
                st += w * tau;
                for (int ch = 0; ch < 3; ch++)
                    sc[ch] += w * tau * c[ch];
            }
            double f = h / (6.0 * S);
            dT += st * f;
            for (int ch = 0; ch < 3; ch++)
                dK[ch] += sc[ch] * f;
        }
    next:
        T += dT;
        double *cl = p->cell + 4 * j;
        cl[0] = dT * F; /* the cell's mean extinction per unit */
        for (int ch = 0; ch < 3; ch++) {
            K[ch] += dK[ch];
            double c = dT > 0 ? dK[ch] / dT : 0;
            cl[1 + ch] = c < 0 ? 0 : c > 1 ? 1 : c;
        }
        p->T[j + 1] = T;
        for (int ch = 0; ch < 3; ch++)
            p->K[3 * (j + 1) + ch] = K[ch];
    }
    free(bp);
    return 0;
}

/* T and K at fine position u (cells), linear inside a cell. */
static inline void lookup(const struct trex_preint *p, double u, double *T, double K[3])
{
    size_t i = u <= 0 ? 0 : u >= p->ncell ? p->ncell - 1 : (size_t)u;
    double f = u - (double)i;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    *T = p->T[i] + f * (p->T[i + 1] - p->T[i]);
    for (int c = 0; c < 3; c++)
        K[c] = p->K[3 * i + c] + f * (p->K[3 * (i + 1) + c] - p->K[3 * i + c]);
}

/* How many pieces a segment of optical depth D crossing many cells is cut
 * into: each at most TREX_PREINT_DEPTH deep (the error of neglecting a
 * piece's own attenuation is about its depth squared times its change of
 * colour / 12), at most TREX_PREINT_PIECES. */
static inline int pieces(double D)
{
    double n = ceil(D / TREX_PREINT_DEPTH);
    return n < 1 ? 1 : n > TREX_PREINT_PIECES ? TREX_PREINT_PIECES : (int)n;
}

/* Where between ua and ub (cells; from ua towards ub) T first reaches t:
 * T is non-decreasing, so going up the least u with T(u) >= t, going down
 * the greatest u with T(u) <= t. */
static double invert(const struct trex_preint *p, double t, double ua, double ub, int up)
{
    size_t lo = (size_t)(ua < ub ? ua : ub), hi = (size_t)ceil(ua < ub ? ub : ua);
    hi = hi > p->ncell ? p->ncell : hi;
    double u;
    if (up) { /* the first node i with T[i] >= t, then back into cell i - 1 */
        while (lo < hi) {
            size_t m = lo + (hi - lo) / 2;
            if (p->T[m] >= t)
                hi = m;
            else
                lo = m + 1;
        }
        size_t i = lo > 0 ? lo - 1 : 0;
        double dT = p->T[i + 1] - p->T[i];
        u = (double)i + (dT > 0 ? (t - p->T[i]) / dT : 1);
    } else { /* the last node i with T[i] <= t, then on into cell i */
        while (lo < hi) {
            size_t m = lo + (hi - lo + 1) / 2;
            if (p->T[m] <= t)
                lo = m;
            else
                hi = m - 1;
        }
        size_t i = lo < p->ncell ? lo : p->ncell - 1;
        double dT = p->T[i + 1] - p->T[i];
        u = (double)i + (dT > 0 ? (t - p->T[i]) / dT : 0);
    }
    double a = ua < ub ? ua : ub, b = ua < ub ? ub : ua;
    return u < a ? a : u > b ? b : u;
}

void trex_preint_segment_r(const struct trex_preint *p, double sf, double sb, double ratio,
                           float rgba[4])
{
    double top = p->n - 1, F = p->fine;
    sf = sf > 0 ? (sf < top ? sf : top) : 0; /* NaN too: to 0 */
    sb = sb > 0 ? (sb < top ? sb : top) : 0;
    double uf = sf * F, ub = sb * F, len = fabs(ub - uf);
    double C[3] = {0, 0, 0}, trans = 1, depth = 0;
    size_t last = p->ncell - 1;
    const double *flat = NULL; /* a flat segment's cell: its colour times the opacity */
    if (len < 1e-9) {
        /* a flat segment: the cell it lies in, over the whole length */
        flat = p->cell + 4 * (uf >= last ? last : (size_t)uf);
        depth = ratio * flat[0];
    } else if (fabs(floor(ub) - floor(uf)) < TREX_PREINT_PIECES) {
        /* cell by cell from the front: each cell's part of the segment has
         * its extinction and colour, attenuated by the cells before it */
        int up = ub > uf;
        double lo = up ? uf : ub, hi = up ? ub : uf;
        size_t j0 = lo >= last ? last : (size_t)lo;
        size_t j1 = hi >= last + 1 ? last : (size_t)ceil(hi) - 1;
        j1 = j1 < j0 ? j0 : j1;
        double rl = ratio / len; /* optical depth per unit of tau and cell */
        for (size_t k = 0; k <= j1 - j0; k++) {
            size_t j = up ? j0 + k : j1 - k;
            const double *cl = p->cell + 4 * j;
            double a0 = (double)j > lo ? (double)j : lo;
            double a1 = (double)(j + 1) < hi ? (double)(j + 1) : hi;
            double d = rl * cl[0] * (a1 - a0);
            if (!(d > 0)) /* transparent */
                continue;
            double t = exp(-d), a = d < 1e-5 ? d * (1 - 0.5 * d) : 1 - t;
            for (int c = 0; c < 3; c++)
                C[c] += trans * a * cl[1 + c];
            trans *= t;
            depth += d;
        }
    } else {
        /* many cells: pieces of equal optical depth (up to a depth of 40,
         * past which nothing shows; see pieces()), each by the integral
         * functions, attenuated in turn; a piece inside one cell has that
         * cell's colour, so where the depth gathers in a few cells (an
         * opaque or a very long segment) they come out as exactly as in
         * the loop above */
        int up = ub > uf;
        double Tf, Kf[3], Tb, Kb[3];
        lookup(p, uf, &Tf, Kf);
        lookup(p, ub, &Tb, Kb);
        double scale = ratio * F / len; /* optical depth per unit of T */
        depth = fabs(Tb - Tf) * scale;
        double D = depth < 40 ? depth : 40;
        int np = pieces(D);
        double dd = D / np;
        double ua = uf, Ta = Tf, Ka[3] = {Kf[0], Kf[1], Kf[2]};
        for (int k = 1; k <= np && dd > 0; k++) {
            double un, Tn, Kn[3];
            if (k == np && D == depth)
                un = ub;
            else
                un = invert(p, up ? Tf + k * dd / scale : Tf - k * dd / scale, ua, ub, up);
            lookup(p, un, &Tn, Kn);
            size_t ja = ua >= last ? last : (size_t)ua, jn = un >= last ? last : (size_t)un;
            double a = -expm1(-dd);
            for (int c = 0; c < 3; c++) {
                double col;
                if (ja == jn || (up && un == (double)jn && jn == ja + 1) ||
                    (!up && ua == (double)ja && ja == jn + 1))
                    col = p->cell[4 * (up ? ja : jn) + 1 + c]; /* within one cell */
                else
                    col = fabs(Tn - Ta) > 0 ? fabs(Kn[c] - Ka[c]) / fabs(Tn - Ta) : 0;
                C[c] += trans * a * (col > 1 ? 1 : col);
                Ka[c] = Kn[c];
            }
            trans *= 1 - a;
            ua = un;
            Ta = Tn;
        }
    }
    double a = -expm1(-depth);
    if (!(a > 0)) {
        rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
        return;
    }
    a = a > 1 ? 1 : a;
    for (int c = 0; flat && c < 3; c++)
        C[c] = a * flat[1 + c];
    for (int c = 0; c < 3; c++)
        rgba[c] = (float)(C[c] < 0 ? 0 : C[c] > a ? a : C[c]);
    rgba[3] = (float)a;
}

void trex_preint_segment(const struct trex_preint *p, double sf, double sb, float rgba[4])
{
    trex_preint_segment_r(p, sf, sb, p->ratio, rgba);
}

/* T at code q (a node). */
static inline double T_code(const struct trex_preint *p, uint32_t q)
{
    return p->T[(size_t)q * p->fine];
}

int trex_preint_visible(const struct trex_preint *p, uint32_t qmin, uint32_t qmax)
{
    if (qmin > qmax || !p->n)
        return 0;
    /* codes past the table saturate to its last entry */
    qmin = qmin < p->n ? qmin : p->n - 1;
    qmax = qmax < p->n ? qmax : p->n - 1;
    if (qmin == qmax) /* a flat brick: the cells around its one code */
        return T_code(p, qmin + (qmin + 1 < p->n)) >
               T_code(p, qmin - (qmin > 0 && qmin + 1 >= p->n));
    return T_code(p, qmax) > T_code(p, qmin);
}
