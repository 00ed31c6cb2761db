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
    memset(p, 0, sizeof *p);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int trex_preint_build(struct trex_preint *p, const struct trex_tf *tf, const double *value,
                      uint32_t n, double ratio)
{
    memset(p, 0, sizeof *p);
    if (n < 2)
        return -EINVAL;
    p->T = malloc(sizeof(double) * n);
    p->K = malloc(sizeof(double) * 3 * n);
    size_t nbp = tf->ncolor + tf->nalpha;
    double *bp = malloc(sizeof(double) * (nbp + 2));
    if (!p->T || !p->K || !bp) {
        free(bp);
        trex_preint_free(p);
        return -ENOMEM;
    }
    p->n = n;
    p->ratio = ratio;
    p->T[0] = 0;
    p->K[0] = p->K[1] = p->K[2] = 0;
    double T = 0, K[3] = {0, 0, 0};
    for (uint32_t q = 0; q + 1 < n; q++) {
        /* the code interval [q, q+1] maps linearly to [x0, x1]; split it at
         * the transfer function's points, Simpson on each piece */
        double x0 = value[q], x1 = value[q + 1];
        size_t m = 0;
        if (isnan(x0) || isnan(x1)) /* the missing code: no data, no opacity */
            goto next;
        bp[m++] = 0;
        for (size_t i = 0; i < tf->ncolor; i++) {
            double u = (tf->color[i].x - x0) / (x1 - x0);
            if (u > 0 && u < 1)
                bp[m++] = u;
        }
        for (size_t i = 0; i < tf->nalpha; i++) {
            double u = (tf->alpha[i].x - x0) / (x1 - x0);
            if (u > 0 && u < 1)
                bp[m++] = u;
        }
        bp[m++] = 1;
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
            T += st * f;
            for (int ch = 0; ch < 3; ch++)
                K[ch] += sc[ch] * f;
        }
    next:
        p->T[q + 1] = T;
        for (int ch = 0; ch < 3; ch++)
            p->K[3 * (q + 1) + ch] = K[ch];
    }
    free(bp);
    return 0;
}

static inline void lookup(const struct trex_preint *p, double s, double *T, double K[3])
{
    if (s <= 0) {
        *T = p->T[0];
        K[0] = K[1] = K[2] = 0;
        return;
    }
    if (s >= p->n - 1) {
        *T = p->T[p->n - 1];
        memcpy(K, &p->K[3 * (p->n - 1)], 3 * sizeof(double));
        return;
    }
    uint32_t i = (uint32_t)s;
    double f = s - i;
    *T = p->T[i] + f * (p->T[i + 1] - p->T[i]);
    for (int c = 0; c < 3; c++)
        K[c] = p->K[3 * i + c] + f * (p->K[3 * (i + 1) + c] - p->K[3 * i + c]);
}

void trex_preint_segment(const struct trex_preint *p, double sf, double sb, float rgba[4])
{
    double Tf, Tb, Kf[3], Kb[3];
    if (fabs(sb - sf) < 1e-3) {
        /* a flat segment: the local slopes of T and K */
        double s = (sf + sb) / 2;
        uint32_t i = s <= 0 ? 0 : s >= p->n - 1 ? p->n - 2 : (uint32_t)s;
        Tf = p->T[i];
        Tb = p->T[i + 1];
        memcpy(Kf, &p->K[3 * i], sizeof Kf);
        memcpy(Kb, &p->K[3 * (i + 1)], sizeof Kb);
        sf = i;
        sb = i + 1.0;
    } else {
        lookup(p, sf, &Tf, Kf);
        lookup(p, sb, &Tb, Kb);
    }
    double dT = Tb - Tf, tau = dT / (sb - sf);
    double a = -expm1(-tau * p->ratio);
    if (!(a > 0)) {
        rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
        return;
    }
    for (int c = 0; c < 3; c++) {
        double col = dT != 0 ? (Kb[c] - Kf[c]) / dT : 0;
        col = col < 0 ? 0 : col > 1 ? 1 : col;
        rgba[c] = (float)(col * a);
    }
    rgba[3] = (float)(a > 1 ? 1 : a);
}

int trex_preint_visible(const struct trex_preint *p, uint32_t qmin, uint32_t qmax)
{
    if (qmin > qmax || !p->n)
        return 0;
    /* codes past the table saturate to its last entry */
    qmin = qmin < p->n ? qmin : p->n - 1;
    qmax = qmax < p->n ? qmax : p->n - 1;
    if (qmin == qmax) /* a flat brick: the local slope around its one code */
        return p->T[qmin + (qmin + 1 < p->n)] > p->T[qmin - (qmin > 0 && qmin + 1 >= p->n)];
    return p->T[qmax] > p->T[qmin];
}
