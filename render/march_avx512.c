/* Sixteen rays at a time with AVX-512 mask registers (this file is built
 * with -mavx512f and called only where the CPU has it). */
#include "raycast_priv.h"

#include <immintrin.h>

/* The same with sixteen rays and AVX-512 mask registers. */
uint64_t trex_march16(const struct ray *r, const struct packet *pk, int vbytes, float *out[16])
{
    __m512d ov[3][2], sv[3][2], base[3];
    for (int a = 0; a < 3; a++) {
        base[a] = _mm512_set1_pd(r->base[a]);
        for (int h = 0; h < 2; h++) {
            ov[a][h] = _mm512_loadu_pd(&pk->ov[a][8 * h]);
            sv[a][h] = _mm512_loadu_pd(&pk->sv[a][8 * h]);
        }
    }
    const __m512i k0 = _mm512_loadu_si512(pk->k0), k1 = _mm512_loadu_si512(pk->k1);
    const __m512 ert = _mm512_loadu_ps(pk->ert), one = _mm512_set1_ps(1), zf = _mm512_setzero_ps();
    const __m512i vmask = _mm512_set1_epi32(vbytes == 1 ? 0xff : 0xffff);
    const __m512i zi = _mm512_setzero_si512();
    const __m512 qtop = _mm512_set1_ps(r->qtop), fine = _mm512_set1_ps(r->fine),
                 half = _mm512_set1_ps(0.5f);
    const long long *ftab = (const long long *)r->ftab; /* 8-byte entries */
    const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30),
                  odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
    const __m512i osx = _mm512_set1_epi32((int)r->sx), osy = _mm512_set1_epi32((int)r->sy),
                  osz = _mm512_set1_epi32((int)r->sz);
    const int sx = (int)r->sx, sy = (int)r->sy, sz = (int)r->sz;
    __m512 a0 = zf, a1 = zf, a2 = zf, a3 = zf;
    __mmask16 alive = _mm512_cmple_epi32_mask(k0, k1);
    uint64_t ns = 0;
    const int *data = (const int *)r->data;
    const __m512 jinv = _mm512_loadu_ps(pk->jinv);
    __m512 invv[3], upv[3];
    for (int a = 0; a < 3; a++) {
        invv[a] = _mm512_loadu_ps(pk->inv[a]);
        upv[a] = _mm512_loadu_ps(pk->up[a]);
    }
    const __m512d kmin = _mm512_set1_pd((double)pk->kmin);
    /* Every lane has its own sample index: a lane in an empty cell jumps
     * as far as the cell's distance to the nearest visible cell allows,
     * while the others take their samples.
     *
     * The samples' gathers wait neither for this iteration's cell lookups
     * nor for the last iteration's termination test.  A sample in an
     * empty cell adds exactly nothing (every table entry its codes can
     * reach has opacity 0, and only opacity > 0 is added), so the lanes
     * whose cells are looked up are sampled all the same, and those found
     * empty are neither added nor counted; a lane that reached the
     * termination opacity is sampled once more (alag: the lanes alive an
     * iteration ago) and not added (alive).  The samples added, and so the
     * images, are the scalar loop's.  (Measured with the packed table in
     * bench/results/2026-12-18-packed-table.md; deferring the lookups'
     * jumps by an iteration too was slower.) */
    __m512i kv = k0, known = _mm512_set1_epi32(-1);
    __mmask16 alag = alive;
    for (;;) {
        __mmask16 act = alag & _mm512_cmple_epi32_mask(kv, k1);
        alag = alive;
        if (!act)
            break;
        __mmask16 emp = 0;
        __m512d kd[2] = {_mm512_add_pd(_mm512_cvtepi32_pd(_mm512_castsi512_si256(kv)), kmin),
                         _mm512_add_pd(_mm512_cvtepi32_pd(_mm512_extracti64x4_epi64(kv, 1)), kmin)};
        __m512i ii[3];
        __m512 ff[3];
        for (int a = 0; a < 3; a++) {
            __m512d s0 = _mm512_sub_pd(_mm512_add_pd(ov[a][0], _mm512_mul_pd(kd[0], sv[a][0])), base[a]);
            __m512d s1 = _mm512_sub_pd(_mm512_add_pd(ov[a][1], _mm512_mul_pd(kd[1], sv[a][1])), base[a]);
            __m256i lo = _mm512_cvttpd_epi32(s0), hi = _mm512_cvttpd_epi32(s1);
            __m256 flo = _mm512_cvtpd_ps(_mm512_sub_pd(s0, _mm512_cvtepi32_pd(lo)));
            __m256 fhi = _mm512_cvtpd_ps(_mm512_sub_pd(s1, _mm512_cvtepi32_pd(hi)));
            ii[a] = _mm512_inserti64x4(_mm512_castsi256_si512(lo), hi, 1);
            ff[a] = _mm512_castpd_ps(_mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_castps_pd(flo)),
                                                        _mm256_castps_pd(fhi), 1));
        }
        __m512i step = _mm512_set1_epi32(1);
        /* a lane whose last check found a visible cell knows how many of
         * its next samples stay in it (known: the last of them); only
         * past it is its cell looked up again */
        __mmask16 need = act & _mm512_cmpgt_epi32_mask(kv, known);
        if (r->empty && need) {
            const __m512i g = _mm512_set1_epi32((int)r->ghost);
            __m512i c[3];
            for (int a = 0; a < 3; a++)
                c[a] = _mm512_min_epi32(_mm512_max_epi32(_mm512_srai_epi32(_mm512_sub_epi32(ii[a], g), 3), zi),
                                        _mm512_set1_epi32((int)r->ncell[a] - 1));
            __m512i ci = _mm512_add_epi32(
                _mm512_mullo_epi32(_mm512_add_epi32(_mm512_mullo_epi32(c[2], _mm512_set1_epi32((int)r->ncell[1])),
                                                    c[1]),
                                   _mm512_set1_epi32((int)r->ncell[0])),
                c[0]);
            __m512i e = _mm512_and_si512(_mm512_mask_i32gather_epi32(zi, need, ci, r->empty, 1),
                                         _mm512_set1_epi32(0xff));
            emp = need & _mm512_cmpneq_epi32_mask(e, zi);
            /* distance d: d - 1 cells on every axis are safe, less a margin
             * for rounding; at least one sample */
            __m512 reach = _mm512_sub_ps(_mm512_cvtepi32_ps(_mm512_slli_epi32(_mm512_sub_epi32(e, step), 3)),
                                         _mm512_set1_ps(0.125f));
            __m512i jump = _mm512_cvttps_epi32(_mm512_mul_ps(reach, jinv));
            /* or to where the ray leaves this cell, if that is farther:
             * the samples strictly before the exit are in it (the exit is
             * shortened a little against rounding) */
            __m512 kexit = _mm512_set1_ps(1e30f);
            for (int a = 0; a < 3; a++) {
                __m512 face = _mm512_add_ps(
                    _mm512_set1_ps((float)r->ghost),
                    _mm512_mul_ps(_mm512_set1_ps(TREX_CELL),
                                  _mm512_add_ps(_mm512_cvtepi32_ps(c[a]), upv[a])));
                __m512 sa = _mm512_add_ps(_mm512_cvtepi32_ps(ii[a]), ff[a]);
                kexit = _mm512_min_ps(kexit, _mm512_mul_ps(_mm512_sub_ps(face, sa), invv[a]));
            }
            __m512i jexit = _mm512_cvttps_epi32(
                _mm512_min_ps(_mm512_mul_ps(kexit, _mm512_set1_ps(0.999f)), _mm512_set1_ps(1e9f)));
            known = _mm512_mask_add_epi32(known, need & (__mmask16)~emp, kv, jexit);
            jump = _mm512_max_epi32(jump, jexit);
            jump = _mm512_min_epi32(_mm512_max_epi32(jump, step), _mm512_set1_epi32(1 << 29));
            step = _mm512_mask_mov_epi32(step, emp, jump);
            if (!(act & alive & (__mmask16)~emp)) {
                kv = _mm512_add_epi32(kv, step);
                continue;
            }
        }
        kv = _mm512_add_epi32(kv, step);
        ns += (uint64_t)__builtin_popcount((unsigned)(act & alive & (__mmask16)~emp));
        /* inactive lanes at voxel 0 (see march8), for free: a masked add */
        __m512i off = _mm512_maskz_add_epi32(act,
                                             _mm512_add_epi32(_mm512_mullo_epi32(ii[0], osx),
                                                              _mm512_mullo_epi32(ii[1], osy)),
                                             _mm512_mullo_epi32(ii[2], osz));
#define W(O) _mm512_mask_i32gather_epi32(zi, act, _mm512_add_epi32(off, _mm512_set1_epi32(O)), data, 1)
#define LO(w) _mm512_cvtepi32_ps(_mm512_and_si512((w), vmask))
#define HI(w) _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32((w), 8 * sx), vmask))
        __m512i w00 = W(0), w10 = W(sy), w01 = W(sz), w11 = W(sy + sz);
        __m512 v000 = LO(w00), v100 = HI(w00), v010 = LO(w10), v110 = HI(w10);
        __m512 v001 = LO(w01), v101 = HI(w01), v011 = LO(w11), v111 = HI(w11);
#undef W
#undef LO
#undef HI
        __m512 fx = ff[0], fy = ff[1], fz = ff[2];
        __m512 a00 = _mm512_add_ps(v000, _mm512_mul_ps(fx, _mm512_sub_ps(v100, v000)));
        __m512 a10 = _mm512_add_ps(v010, _mm512_mul_ps(fx, _mm512_sub_ps(v110, v010)));
        __m512 a01 = _mm512_add_ps(v001, _mm512_mul_ps(fx, _mm512_sub_ps(v101, v001)));
        __m512 a11 = _mm512_add_ps(v011, _mm512_mul_ps(fx, _mm512_sub_ps(v111, v011)));
        __m512 b0 = _mm512_add_ps(a00, _mm512_mul_ps(fy, _mm512_sub_ps(a10, a00)));
        __m512 b1 = _mm512_add_ps(a01, _mm512_mul_ps(fy, _mm512_sub_ps(a11, a01)));
        __m512 q = _mm512_add_ps(b0, _mm512_mul_ps(fz, _mm512_sub_ps(b1, b0)));
        q = _mm512_min_ps(q, qtop); /* see classify() */
        /* the fine table's nearest entry: one 64-bit gather per 8 lanes
         * (inactive lanes: entry 0), split into opacity and colour words,
         * decoded as trex_tf_entry_rgba does */
        __m512i fi = _mm512_maskz_cvttps_epi32(act, _mm512_add_ps(_mm512_mul_ps(q, fine), half));
        __m512i g0 = _mm512_i32gather_epi64(_mm512_castsi512_si256(fi), ftab, 8);
        __m512i g1 = _mm512_i32gather_epi64(_mm512_extracti64x4_epi64(fi, 1), ftab, 8);
        __m512 e[4];
        e[3] = _mm512_castsi512_ps(_mm512_permutex2var_epi32(g0, even, g1));
        __m512i cw = _mm512_permutex2var_epi32(g0, odd, g1);
        e[0] = _mm512_mul_ps(
            _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_and_si512(cw, _mm512_set1_epi32((1 << TREX_TF_RBITS) - 1))),
                          _mm512_set1_ps(TREX_TF_RSCALE)),
            e[3]);
        e[1] = _mm512_mul_ps(
            _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32(cw, TREX_TF_RBITS),
                                                              _mm512_set1_epi32((1 << TREX_TF_GBITS) - 1))),
                          _mm512_set1_ps(TREX_TF_GSCALE)),
            e[3]);
        e[2] = _mm512_mul_ps(_mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_srli_epi32(cw, TREX_TF_RBITS + TREX_TF_GBITS)),
                                           _mm512_set1_ps(TREX_TF_BSCALE)),
                             e[3]);
        __mmask16 add = act & alive & _mm512_cmp_ps_mask(e[3], zf, _CMP_GT_OQ);
        __m512 w = _mm512_sub_ps(one, a3);
        a0 = _mm512_mask_add_ps(a0, add, a0, _mm512_mul_ps(w, e[0]));
        a1 = _mm512_mask_add_ps(a1, add, a1, _mm512_mul_ps(w, e[1]));
        a2 = _mm512_mask_add_ps(a2, add, a2, _mm512_mul_ps(w, e[2]));
        a3 = _mm512_mask_add_ps(a3, add, a3, _mm512_mul_ps(w, e[3]));
        alive &= (__mmask16)~(add & _mm512_cmp_ps_mask(a3, ert, _CMP_GE_OQ));
    }
    float l[4][16];
    _mm512_storeu_ps(l[0], a0);
    _mm512_storeu_ps(l[1], a1);
    _mm512_storeu_ps(l[2], a2);
    _mm512_storeu_ps(l[3], a3);
    for (int i = 0; i < 16; i++)
        if (out[i])
            for (int c = 0; c < 4; c++)
                out[i][c] = l[c][i];
    return ns;
}
