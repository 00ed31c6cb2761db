/* The float64 reference: unbricked, no early termination, no skipping,
 * a step a fraction of the one asked for, the transfer function
 * evaluated in double at each sample.  Slow and obviously correct; the
 * tests and `trex accuracy` measure the fast renderer against it. */
#include "trex_render.h"

#include <errno.h>
#include <math.h>

static double code_value(const struct trex_reference_params *p, double q)
{
    if (q <= 0)
        return p->value[0];
    if (q >= p->ncodes - 1)
        return p->value[p->ncodes - 1];
    uint32_t i = (uint32_t)q;
    double f = q - i;
    return p->value[i] + f * (p->value[i + 1] - p->value[i]);
}

/* The code at s; with missing codes (below `first`), the valid corners'
 * weighted mean, or NaN when their weights sum below one half -- the rule
 * of every renderer (docs/RENDER.md, "Missing values"). */
static double trilinear(const struct trex_volume *v, const double *codes, const double s[3],
                        uint32_t first)
{
    int64_t i[3];
    double f[3];
    for (int a = 0; a < 3; a++) {
        double fl = floor(s[a]);
        i[a] = (int64_t)fl;
        f[a] = s[a] - fl;
        if (i[a] >= (int64_t)v->dims[a] - 1) { /* on the last voxel centre */
            i[a] = (int64_t)v->dims[a] - 1;
            f[a] = 0;
        }
    }
    double acc = 0, wsum = 0;
    for (int c = 0; c < 8; c++) {
        int64_t j[3];
        double w = 1;
        for (int a = 0; a < 3; a++) {
            int hi = (c >> a) & 1;
            j[a] = i[a] + hi;
            w *= hi ? f[a] : 1 - f[a];
            if (j[a] >= (int64_t)v->dims[a])
                j[a] = (int64_t)v->dims[a] - 1;
        }
        if (w == 0)
            continue;
        double q = codes[((size_t)j[2] * v->dims[1] + (size_t)j[1]) * v->dims[0] + (size_t)j[0]];
        if (q < first)
            continue;
        acc += w * q;
        wsum += w;
    }
    if (!first)
        return acc;
    return wsum >= 0.5 ? acc / wsum : NAN;
}

int trex_render_reference(const struct trex_reference_params *p, const double *codes,
                          double *out)
{
    const struct trex_camera *c = p->cam;
    const struct trex_volume *v = p->vol;
    if (!p->substeps || !(p->step > 0) || !(p->unit > 0) || p->ncodes < 1)
        return -EINVAL;
    double h = p->step / p->substeps, ratio = h / p->unit;
    double hi[3];
    for (int a = 0; a < 3; a++)
        hi[a] = v->dims[a] - 1.0;
    uint32_t ylo = p->y1 ? p->y0 : 0, yhi = p->y1 ? p->y1 : c->height;
    int clip = p->clip && p->clip->n;
    for (uint32_t y = ylo; y < yhi; y++)
        for (uint32_t x = 0; x < c->width; x++) {
            if (p->cancel && atomic_load_explicit(p->cancel, memory_order_relaxed))
                return -EINTR;
            double *acc = out + 4 * ((size_t)y * c->width + x);
            acc[0] = acc[1] = acc[2] = acc[3] = 0;
            /* samples strictly in front of an embedded surface */
            double tg = p->geom_depth ? p->geom_depth[(size_t)y * c->width + x] : INFINITY;
            double o[3], d[3], ov[3], sv[3];
            trex_camera_ray(c, x, y, o, d);
            double kmin = 0, kmax = INFINITY;
            int miss = 0;
            for (int a = 0; a < 3; a++) {
                ov[a] = (o[a] - v->origin[a]) / v->spacing[a];
                sv[a] = h * d[a] / v->spacing[a];
                if (sv[a] == 0) {
                    miss |= ov[a] < 0 || ov[a] > hi[a];
                    continue;
                }
                double t0 = (0 - ov[a]) / sv[a], t1 = (hi[a] - ov[a]) / sv[a];
                if (t0 > t1) {
                    double t = t0;
                    t0 = t1;
                    t1 = t;
                }
                kmin = fmax(kmin, t0);
                kmax = fmin(kmax, t1);
            }
            if (miss || !(kmax >= kmin))
                continue;
            double clo, chi;
            int entry = -1;
            if (clip && !trex_clip_ray(p->clip, ov, sv, &clo, &chi, &entry))
                continue; /* the planes remove the whole ray */
            int proj = p->blend != TREX_BLEND_COMPOSITE;
            double ext = p->blend == TREX_BLEND_MINIP ? INFINITY : -INFINITY, sum = 0;
            uint64_t cnt = 0;
            if (clip && entry >= 0 && p->clip_tf && clo >= 0 && clo * h < tg && !proj) {
                /* the cut face: where the ray enters the kept region, if
                 * that is inside the volume */
                double s[3], rgba[4];
                int in = 1;
                for (int a = 0; a < 3; a++) {
                    s[a] = ov[a] + clo * sv[a];
                    in &= s[a] >= 0 && s[a] < hi[a];
                }
                double q = in ? trilinear(v, codes, s, p->first) : NAN;
                if (!isnan(q)) {
                    trex_tf_eval(p->clip_tf, code_value(p, q), rgba);
                    for (int ch = 0; ch < 3; ch++)
                        acc[ch] = rgba[3] * rgba[ch];
                    acc[3] = rgba[3];
                }
            }
            for (int64_t k = (int64_t)ceil(kmin); (double)k <= kmax; k++) {
                double s[3];
                int in = 1;
                for (int a = 0; a < 3; a++) {
                    s[a] = ov[a] + (double)k * sv[a];
                    in &= s[a] >= 0 && s[a] < hi[a]; /* half-open, like the bricks */
                }
                if (!(k * h < tg))
                    break;
                if (!in || (clip && trex_clip_removed(p->clip, s)))
                    continue;
                double rgba[4], q = trilinear(v, codes, s, p->first);
                if (isnan(q))
                    continue; /* missing: no data, no opacity */
                if (proj) {
                    cnt++;
                    ext = p->blend == TREX_BLEND_MIP ? fmax(ext, q) : fmin(ext, q);
                    sum += q;
                    continue;
                }
                trex_tf_eval(p->tf, code_value(p, q), rgba);
                double a = trex_opacity_correct(rgba[3], ratio), w = 1 - acc[3];
                acc[0] += w * a * rgba[0];
                acc[1] += w * a * rgba[1];
                acc[2] += w * a * rgba[2];
                acc[3] += w * a;
            }
            if (proj && cnt) { /* the value's colour and opacity, as given */
                double rgba[4], q = p->blend == TREX_BLEND_AVERAGE ? sum / (double)cnt : ext;
                trex_tf_eval(p->tf, code_value(p, q), rgba);
                for (int ch = 0; ch < 3; ch++)
                    acc[ch] = rgba[3] * rgba[ch];
                acc[3] = rgba[3];
            }
        }
    return 0;
}
