/* Eight rays at a time with AVX2, and the packets' set-up for both vector
 * loops (this file is built with -mavx2 and called only where the CPU has
 * it). */
#include "raycast_priv.h"

#include <immintrin.h>
#include <math.h>

/* The macro-cell of each lane's sample (c: per axis, clamped into the
 * brick's cells) and its index. */
static inline __m256i cells_of(const struct ray *r, const __m256i ii[3], __m256i c[3])
{
    const __m256i g = _mm256_set1_epi32((int)r->ghost), zero = _mm256_setzero_si256();
    for (int a = 0; a < 3; a++)
        c[a] = _mm256_min_epi32(_mm256_max_epi32(_mm256_srai_epi32(_mm256_sub_epi32(ii[a], g), 3), zero),
                                _mm256_set1_epi32((int)r->ncell[a] - 1));
    return _mm256_add_epi32(
        _mm256_mullo_epi32(_mm256_add_epi32(_mm256_mullo_epi32(c[2], _mm256_set1_epi32((int)r->ncell[1])),
                                            c[1]),
                           _mm256_set1_epi32((int)r->ncell[0])),
        c[0]);
}

static inline int lanes_of(__m256i m)
{
    return __builtin_popcount((unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(m)));
}

/* march16's loop with eight lanes and vector masks: every lane has its own
 * sample index and jumps over empty cells on its own; a lane is sampled
 * without waiting for its cell's lookup (a sample in an empty cell adds
 * nothing) and once more after it terminates, neither of which is added.
 * See march16 for the why of each step; the operations are the same. */
uint64_t trex_march8(const struct ray *r, const struct packet *pk, int vbytes, float *out[8])
{
    const __m256d base[3] = {_mm256_set1_pd(r->base[0]), _mm256_set1_pd(r->base[1]),
                             _mm256_set1_pd(r->base[2])};
    __m256d ov[3][2], sv[3][2];
    for (int a = 0; a < 3; a++)
        for (int h = 0; h < 2; h++) {
            ov[a][h] = _mm256_loadu_pd(&pk->ov[a][4 * h]);
            sv[a][h] = _mm256_loadu_pd(&pk->sv[a][4 * h]);
        }
    const __m256i k0 = _mm256_loadu_si256((const __m256i *)pk->k0),
                  k1 = _mm256_loadu_si256((const __m256i *)pk->k1);
    const __m256 ert = _mm256_loadu_ps(pk->ert), one = _mm256_set1_ps(1), zf = _mm256_setzero_ps();
    const __m256i vmask = _mm256_set1_epi32(vbytes == 1 ? 0xff : 0xffff);
    const __m256 qtop = _mm256_set1_ps(r->qtop), fine = _mm256_set1_ps(r->fine),
                 half = _mm256_set1_ps(0.5f);
    const __m256i osx = _mm256_set1_epi32((int)r->sx), osy = _mm256_set1_epi32((int)r->sy),
                  osz = _mm256_set1_epi32((int)r->sz);
    const int sx = (int)r->sx, sy = (int)r->sy, sz = (int)r->sz;
    const __m256i zi = _mm256_setzero_si256(), ones = _mm256_set1_epi32(-1), step1 = _mm256_set1_epi32(1);
    const __m256d kmin = _mm256_set1_pd((double)pk->kmin);
    const __m256 jinv = _mm256_loadu_ps(pk->jinv);
    __m256 a0 = zf, a1 = zf, a2 = zf, a3 = zf;
    __m256i alive = _mm256_cmpgt_epi32(_mm256_add_epi32(k1, step1), k0);
    __m256i alag = alive, kv = k0, known = ones;
    uint64_t ns = 0;
    const int *data = (const int *)r->data;
    for (;;) {
        /* act: alive an iteration ago and not past the last sample */
        __m256i act = _mm256_andnot_si256(_mm256_cmpgt_epi32(kv, k1), alag);
        alag = alive;
        if (_mm256_testz_si256(act, act))
            break;
        __m256d kd[2] = {_mm256_add_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(kv)), kmin),
                         _mm256_add_pd(_mm256_cvtepi32_pd(_mm256_extracti128_si256(kv, 1)), kmin)};
        __m256i ii[3];
        __m256 ff[3];
        for (int a = 0; a < 3; a++) {
            __m256d s0 = _mm256_sub_pd(_mm256_add_pd(ov[a][0], _mm256_mul_pd(kd[0], sv[a][0])), base[a]);
            __m256d s1 = _mm256_sub_pd(_mm256_add_pd(ov[a][1], _mm256_mul_pd(kd[1], sv[a][1])), base[a]);
            __m128i lo = _mm256_cvttpd_epi32(s0), hi = _mm256_cvttpd_epi32(s1);
            __m128 flo = _mm256_cvtpd_ps(_mm256_sub_pd(s0, _mm256_cvtepi32_pd(lo)));
            __m128 fhi = _mm256_cvtpd_ps(_mm256_sub_pd(s1, _mm256_cvtepi32_pd(hi)));
            ii[a] = _mm256_set_m128i(hi, lo);
            ff[a] = _mm256_set_m128(fhi, flo);
        }
        __m256i step = step1, emp = zi;
        __m256i need = _mm256_and_si256(act, _mm256_cmpgt_epi32(kv, known));
        if (r->empty && !_mm256_testz_si256(need, need)) {
            /* lanes not looked up point at cell 0: a gather must not need
             * its mask to stay inside memory (qemu's TCG, for one, reads
             * masked-off lanes) */
            __m256i c[3];
            __m256i ci = _mm256_and_si256(cells_of(r, ii, c), need);
            __m256i e = _mm256_and_si256(_mm256_mask_i32gather_epi32(zi, (const int *)r->empty, ci, need, 1),
                                         _mm256_set1_epi32(0xff));
            emp = _mm256_andnot_si256(_mm256_cmpeq_epi32(e, zi), need);
            __m256 reach = _mm256_sub_ps(_mm256_cvtepi32_ps(_mm256_slli_epi32(_mm256_sub_epi32(e, step1), 3)),
                                         _mm256_set1_ps(0.125f));
            __m256i jump = _mm256_cvttps_epi32(_mm256_mul_ps(reach, jinv));
            __m256 kexit = _mm256_set1_ps(1e30f);
            for (int a = 0; a < 3; a++) {
                __m256 face = _mm256_add_ps(
                    _mm256_set1_ps((float)r->ghost),
                    _mm256_mul_ps(_mm256_set1_ps(TREX_CELL),
                                  _mm256_add_ps(_mm256_cvtepi32_ps(c[a]), _mm256_loadu_ps(pk->up[a]))));
                __m256 sa = _mm256_add_ps(_mm256_cvtepi32_ps(ii[a]), ff[a]);
                kexit = _mm256_min_ps(kexit, _mm256_mul_ps(_mm256_sub_ps(face, sa), _mm256_loadu_ps(pk->inv[a])));
            }
            __m256i jexit = _mm256_cvttps_epi32(
                _mm256_min_ps(_mm256_mul_ps(kexit, _mm256_set1_ps(0.999f)), _mm256_set1_ps(1e9f)));
            known = _mm256_blendv_epi8(known, _mm256_add_epi32(kv, jexit), _mm256_andnot_si256(emp, need));
            jump = _mm256_max_epi32(jump, jexit);
            jump = _mm256_min_epi32(_mm256_max_epi32(jump, step1), _mm256_set1_epi32(1 << 29));
            step = _mm256_blendv_epi8(step, jump, emp);
            if (_mm256_testz_si256(_mm256_and_si256(act, alive), _mm256_xor_si256(emp, ones))) {
                kv = _mm256_add_epi32(kv, step);
                continue; /* nothing here to add */
            }
        }
        kv = _mm256_add_epi32(kv, step);
        ns += (uint64_t)lanes_of(_mm256_andnot_si256(emp, _mm256_and_si256(act, alive)));
        __m256i off = _mm256_and_si256(
            _mm256_add_epi32(
                _mm256_add_epi32(_mm256_mullo_epi32(ii[0], osx), _mm256_mullo_epi32(ii[1], osy)),
                _mm256_mullo_epi32(ii[2], osz)),
            act); /* inactive lanes at voxel 0, as above */
        /* one 32-bit gather holds a voxel and its x neighbour (sx is the
         * voxel size): four gathers for the eight corners */
#define W(O) _mm256_mask_i32gather_epi32(zi, data, _mm256_add_epi32(off, _mm256_set1_epi32(O)), act, 1)
#define LO(w) _mm256_cvtepi32_ps(_mm256_and_si256((w), vmask))
#define HI(w) _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32((w), 8 * sx), vmask))
        __m256i w00 = W(0), w10 = W(sy), w01 = W(sz), w11 = W(sy + sz);
        __m256 v000 = LO(w00), v100 = HI(w00), v010 = LO(w10), v110 = HI(w10);
        __m256 v001 = LO(w01), v101 = HI(w01), v011 = LO(w11), v111 = HI(w11);
#undef W
#undef LO
#undef HI
        __m256 fx = ff[0], fy = ff[1], fz = ff[2];
        __m256 a00 = _mm256_add_ps(v000, _mm256_mul_ps(fx, _mm256_sub_ps(v100, v000)));
        __m256 a10 = _mm256_add_ps(v010, _mm256_mul_ps(fx, _mm256_sub_ps(v110, v010)));
        __m256 a01 = _mm256_add_ps(v001, _mm256_mul_ps(fx, _mm256_sub_ps(v101, v001)));
        __m256 a11 = _mm256_add_ps(v011, _mm256_mul_ps(fx, _mm256_sub_ps(v111, v011)));
        __m256 b0 = _mm256_add_ps(a00, _mm256_mul_ps(fy, _mm256_sub_ps(a10, a00)));
        __m256 b1 = _mm256_add_ps(a01, _mm256_mul_ps(fy, _mm256_sub_ps(a11, a01)));
        __m256 q = _mm256_add_ps(b0, _mm256_mul_ps(fz, _mm256_sub_ps(b1, b0)));
        q = _mm256_min_ps(q, qtop); /* see classify() */
        /* the fine table's nearest entry (inactive lanes: entry 0): its
         * opacity and colour words in two 32-bit gathers, decoded as
         * trex_tf_entry_rgba does.  Not 64-bit gathers as in march16:
         * qemu 7.2's TCG (the kernel tests' guest) faults on those */
        __m256i fi = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(q, fine), half)), act);
        fi = _mm256_slli_epi32(fi, 1);
        __m256 e[4];
        e[3] = _mm256_i32gather_ps(&r->ftab->a, fi, 4);
        __m256i cw = _mm256_i32gather_epi32((const int *)&r->ftab->rgb, fi, 4);
        e[0] = _mm256_mul_ps(
            _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(cw, _mm256_set1_epi32((1 << TREX_TF_RBITS) - 1))),
                          _mm256_set1_ps(TREX_TF_RSCALE)),
            e[3]);
        e[1] = _mm256_mul_ps(
            _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(cw, TREX_TF_RBITS),
                                                              _mm256_set1_epi32((1 << TREX_TF_GBITS) - 1))),
                          _mm256_set1_ps(TREX_TF_GSCALE)),
            e[3]);
        e[2] = _mm256_mul_ps(_mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_srli_epi32(cw, TREX_TF_RBITS + TREX_TF_GBITS)),
                                           _mm256_set1_ps(TREX_TF_BSCALE)),
                             e[3]);
        __m256 add = _mm256_and_ps(_mm256_castsi256_ps(_mm256_and_si256(act, alive)),
                                   _mm256_cmp_ps(e[3], zf, _CMP_GT_OQ));
        __m256 w = _mm256_sub_ps(one, a3);
        a0 = _mm256_blendv_ps(a0, _mm256_add_ps(a0, _mm256_mul_ps(w, e[0])), add);
        a1 = _mm256_blendv_ps(a1, _mm256_add_ps(a1, _mm256_mul_ps(w, e[1])), add);
        a2 = _mm256_blendv_ps(a2, _mm256_add_ps(a2, _mm256_mul_ps(w, e[2])), add);
        a3 = _mm256_blendv_ps(a3, _mm256_add_ps(a3, _mm256_mul_ps(w, e[3])), add);
        __m256 done = _mm256_and_ps(add, _mm256_cmp_ps(a3, ert, _CMP_GE_OQ));
        alive = _mm256_andnot_si256(_mm256_castps_si256(done), alive);
    }
    float l0[8], l1[8], l2[8], l3[8];
    _mm256_storeu_ps(l0, a0);
    _mm256_storeu_ps(l1, a1);
    _mm256_storeu_ps(l2, a2);
    _mm256_storeu_ps(l3, a3);
    for (int i = 0; i < 8; i++)
        if (out[i]) {
            out[i][0] = l0[i];
            out[i][1] = l1[i];
            out[i][2] = l2[i];
            out[i][3] = l3[i];
        }
    return ns;
}


/* The lanes (bits) of a 4-lane compare result. */
static inline unsigned bits4(__m256d m)
{
    return (unsigned)_mm256_movemask_pd(m);
}

static inline __m256d lanes4(unsigned b)
{
    const __m256i bit = _mm256_setr_epi64x(1, 2, 4, 8);
    __m256i v = _mm256_and_si256(_mm256_set1_epi64x((long long)b), bit);
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(v, bit));
}

/* The lanes whose o + k * s is inside [lo, hi) on every axis. */
static inline unsigned inside4(const __m256d ov[3], const __m256d sv[3], const __m256d lo[3],
                               const __m256d hi[3], __m256d k)
{
    unsigned m = 15;
    for (int a = 0; a < 3; a++) {
        __m256d p = _mm256_add_pd(ov[a], _mm256_mul_pd(k, sv[a]));
        m &= bits4(_mm256_cmp_pd(p, lo[a], _CMP_GE_OQ)) & bits4(_mm256_cmp_pd(p, hi[a], _CMP_LT_OQ));
    }
    return m;
}

/* Four lanes of trex_setup_tile (h: lanes 4h .. 4h + 3, the tile's row
 * h): raycast.c's scalar set-up, four rays at a time. */
static unsigned setup4(const struct ray_tile *t, unsigned want, int h, struct packet *pk, double k0[4],
                       double k1[4])
{
    const struct trex_camera *c = t->cam;
    __m256d px = _mm256_add_pd(_mm256_set1_pd((double)t->x0), _mm256_setr_pd(0, 1, 2, 3));
    __m256d py = _mm256_set1_pd((double)t->y0 + h);
    const __m256d half = _mm256_set1_pd(0.5), one = _mm256_set1_pd(1), zero = _mm256_setzero_pd();
    __m256d u = _mm256_mul_pd(
        _mm256_sub_pd(_mm256_mul_pd(_mm256_add_pd(px, half), _mm256_set1_pd(c->du)), one),
        _mm256_set1_pd(c->half_w));
    __m256d v = _mm256_mul_pd(
        _mm256_sub_pd(one, _mm256_mul_pd(_mm256_add_pd(py, half), _mm256_set1_pd(c->dv))),
        _mm256_set1_pd(c->half_h));
    __m256d o[3], d[3];
    for (int a = 0; a < 3; a++) {
        __m256d base = _mm256_set1_pd(c->ortho > 0 ? c->eye[a] : c->fwd[a]);
        __m256d w = _mm256_add_pd(_mm256_add_pd(base, _mm256_mul_pd(u, _mm256_set1_pd(c->right[a]))),
                                  _mm256_mul_pd(v, _mm256_set1_pd(c->upv[a])));
        if (c->ortho > 0) {
            o[a] = w;
            d[a] = _mm256_set1_pd(c->fwd[a]);
        } else {
            o[a] = _mm256_set1_pd(c->eye[a]);
            d[a] = w;
        }
    }
    if (!(c->ortho > 0)) {
        __m256d dd = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(d[0], d[0]), _mm256_mul_pd(d[1], d[1])),
                                   _mm256_mul_pd(d[2], d[2]));
        __m256d inv = _mm256_div_pd(one, _mm256_sqrt_pd(dd));
        for (int a = 0; a < 3; a++)
            d[a] = _mm256_mul_pd(d[a], inv);
    }
    __m256d ov[3], sv[3];
    for (int a = 0; a < 3; a++) {
        ov[a] = _mm256_mul_pd(_mm256_sub_pd(o[a], _mm256_set1_pd(t->origin[a])),
                              _mm256_set1_pd(t->vinv[a]));
        sv[a] = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(t->step), d[a]),
                              _mm256_set1_pd(t->vinv[a]));
    }
    unsigned ok = want;
    __m256d kmin = zero, kmax = _mm256_set1_pd(INFINITY);
    __m256d lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
        lo[a] = _mm256_set1_pd(t->lo[a]);
        hi[a] = _mm256_set1_pd(t->hi[a]);
        __m256d zm = _mm256_cmp_pd(sv[a], zero, _CMP_EQ_OQ);
        unsigned in = bits4(_mm256_cmp_pd(ov[a], lo[a], _CMP_GE_OQ)) &
                      bits4(_mm256_cmp_pd(ov[a], hi[a], _CMP_LT_OQ));
        ok &= ~(bits4(zm) & ~in);
        __m256d inv = _mm256_div_pd(one, sv[a]);
        __m256d t0 = _mm256_mul_pd(_mm256_sub_pd(lo[a], ov[a]), inv);
        __m256d t1 = _mm256_mul_pd(_mm256_sub_pd(hi[a], ov[a]), inv);
        __m256d sw = _mm256_cmp_pd(t0, t1, _CMP_GT_OQ);
        __m256d tl = _mm256_blendv_pd(t0, t1, sw), th = _mm256_blendv_pd(t1, t0, sw);
        kmin = _mm256_blendv_pd(kmin, tl, _mm256_andnot_pd(zm, _mm256_cmp_pd(tl, kmin, _CMP_GT_OQ)));
        kmax = _mm256_blendv_pd(kmax, th, _mm256_andnot_pd(zm, _mm256_cmp_pd(th, kmax, _CMP_LT_OQ)));
    }
    ok &= bits4(_mm256_cmp_pd(kmax, _mm256_sub_pd(kmin, _mm256_set1_pd(2)), _CMP_GE_OQ)) &
          bits4(_mm256_cmp_pd(kmax, _mm256_set1_pd(9e15), _CMP_LE_OQ));
    __m256d ka = _mm256_max_pd(_mm256_sub_pd(_mm256_round_pd(kmin, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC),
                                             one),
                               zero);
    __m256d kb = _mm256_add_pd(_mm256_round_pd(kmax, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC), one);
    unsigned todo = ok;
    while (todo) {
        unsigned past = todo & bits4(_mm256_cmp_pd(ka, kb, _CMP_GT_OQ));
        ok &= ~past;
        todo &= ~past;
        todo &= ~inside4(ov, sv, lo, hi, ka);
        ka = _mm256_blendv_pd(ka, _mm256_add_pd(ka, one), lanes4(todo));
    }
    todo = ok;
    while (todo) {
        todo &= ~inside4(ov, sv, lo, hi, kb);
        kb = _mm256_blendv_pd(kb, _mm256_sub_pd(kb, one), lanes4(todo));
    }
    _mm256_storeu_pd(k0, ka);
    _mm256_storeu_pd(k1, kb);
    const __m256d okm = lanes4(ok);
    __m256d m = zero;
    for (int a = 0; a < 3; a++) {
        __m256d s_ = _mm256_andnot_pd(_mm256_set1_pd(-0.0), sv[a]);
        m = _mm256_blendv_pd(m, s_, _mm256_cmp_pd(s_, m, _CMP_GT_OQ));
        _mm256_storeu_pd(&pk->ov[a][4 * h], _mm256_and_pd(ov[a], okm));
        _mm256_storeu_pd(&pk->sv[a][4 * h], _mm256_and_pd(sv[a], okm));
        __m256d nz = _mm256_cmp_pd(sv[a], zero, _CMP_NEQ_OQ);
        __m256d iv = _mm256_blendv_pd(_mm256_set1_pd(1e30), _mm256_div_pd(one, sv[a]), nz);
        _mm_storeu_ps(&pk->inv[a][4 * h], _mm256_cvtpd_ps(_mm256_and_pd(iv, okm)));
        __m256d up = _mm256_and_pd(okm, _mm256_cmp_pd(sv[a], zero, _CMP_GE_OQ));
        _mm_storeu_ps(&pk->up[a][4 * h], _mm256_cvtpd_ps(_mm256_and_pd(up, one)));
    }
    __m256d mpos = _mm256_and_pd(okm, _mm256_cmp_pd(m, zero, _CMP_GT_OQ));
    _mm_storeu_ps(&pk->jinv[4 * h], _mm256_cvtpd_ps(_mm256_and_pd(_mm256_div_pd(one, m), mpos)));
    return ok;
}

uint32_t trex_setup_tile(const struct ray_tile *t, int lanes, uint32_t want, struct packet *pk,
                         int64_t k0[], int64_t k1[])
{
    double a[PACKET_MAX], b[PACKET_MAX];
    uint32_t ok = 0;
    for (int h = 0; h < lanes / 4; h++)
        ok |= setup4(t, want >> 4 * h & 15, h, pk, a + 4 * h, b + 4 * h) << 4 * h;
    for (int l = 0; l < lanes; l++) {
        k0[l] = ok >> l & 1 ? (int64_t)a[l] : 1;
        k1[l] = ok >> l & 1 ? (int64_t)b[l] : 0;
    }
    return ok;
}
