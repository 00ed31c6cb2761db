/* Eight rays at a time with AVX2 (this file is built with -mavx2 and
 * called only where the CPU has it). */
#include "raycast_priv.h"

#include <immintrin.h>

static inline __m256i cells_of(const struct ray *r, __m256i ix, __m256i iy, __m256i iz)
{
    const __m256i g = _mm256_set1_epi32((int)r->ghost), zero = _mm256_setzero_si256();
    __m256i c[3] = {_mm256_srai_epi32(_mm256_sub_epi32(ix, g), 3),
                    _mm256_srai_epi32(_mm256_sub_epi32(iy, g), 3),
                    _mm256_srai_epi32(_mm256_sub_epi32(iz, g), 3)};
    for (int a = 0; a < 3; a++)
        c[a] = _mm256_min_epi32(_mm256_max_epi32(c[a], zero),
                                _mm256_set1_epi32((int)r->ncell[a] - 1));
    return _mm256_add_epi32(
        _mm256_mullo_epi32(_mm256_add_epi32(_mm256_mullo_epi32(c[2], _mm256_set1_epi32((int)r->ncell[1])),
                                            c[1]),
                           _mm256_set1_epi32((int)r->ncell[0])),
        c[0]);
}

uint64_t trex_march8(const struct ray *r, const struct packet *pk, int vbytes, float *out[8])
{
    const __m256d bx = _mm256_set1_pd(r->base[0]), by = _mm256_set1_pd(r->base[1]),
                  bz = _mm256_set1_pd(r->base[2]);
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
    __m256 a0 = zf, a1 = zf, a2 = zf, a3 = zf;
    __m256i alive = _mm256_cmpgt_epi32(_mm256_add_epi32(k1, _mm256_set1_epi32(1)), k0);
    int32_t kend = 0;
    for (int i = 0; i < 8; i++)
        kend = pk->k1[i] > kend ? pk->k1[i] : kend;
    uint64_t ns = 0;
    const int *data = (const int *)r->data;
    for (int32_t kr = 0; kr <= kend; kr++) {
        __m256i kv = _mm256_set1_epi32(kr);
        __m256i act = _mm256_and_si256(alive, _mm256_andnot_si256(_mm256_cmpgt_epi32(k0, kv),
                                                                  _mm256_andnot_si256(_mm256_cmpgt_epi32(kv, k1),
                                                                                      _mm256_set1_epi32(-1))));
        if (_mm256_testz_si256(act, act))
            continue;
        __m256d kd = _mm256_set1_pd((double)(pk->kmin + kr));
        __m256d s[3][2];
        for (int h = 0; h < 2; h++) {
            s[0][h] = _mm256_sub_pd(_mm256_add_pd(ov[0][h], _mm256_mul_pd(kd, sv[0][h])), bx);
            s[1][h] = _mm256_sub_pd(_mm256_add_pd(ov[1][h], _mm256_mul_pd(kd, sv[1][h])), by);
            s[2][h] = _mm256_sub_pd(_mm256_add_pd(ov[2][h], _mm256_mul_pd(kd, sv[2][h])), bz);
        }
        __m256i ii[3];
        __m256 ff[3];
        for (int a = 0; a < 3; a++) {
            __m128i lo = _mm256_cvttpd_epi32(s[a][0]), hi = _mm256_cvttpd_epi32(s[a][1]);
            __m128 flo = _mm256_cvtpd_ps(_mm256_sub_pd(s[a][0], _mm256_cvtepi32_pd(lo)));
            __m128 fhi = _mm256_cvtpd_ps(_mm256_sub_pd(s[a][1], _mm256_cvtepi32_pd(hi)));
            ii[a] = _mm256_set_m128i(hi, lo);
            ff[a] = _mm256_set_m128(fhi, flo);
        }
        if (r->empty) {
            /* inactive lanes point at cell 0: a gather must not need its
             * mask to stay inside memory (qemu's TCG, for one, reads
             * masked-off lanes) */
            __m256i ci = _mm256_and_si256(cells_of(r, ii[0], ii[1], ii[2]), act);
            __m256i e = _mm256_and_si256(
                _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), (const int *)r->empty, ci, act,
                                            1),
                _mm256_set1_epi32(0xff));
            act = _mm256_and_si256(act, _mm256_cmpeq_epi32(e, _mm256_setzero_si256()));
            if (_mm256_testz_si256(act, act))
                continue;
        }
        ns += (uint64_t)__builtin_popcount((unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(act)));
        __m256i off = _mm256_and_si256(
            _mm256_add_epi32(
                _mm256_add_epi32(_mm256_mullo_epi32(ii[0], osx), _mm256_mullo_epi32(ii[1], osy)),
                _mm256_mullo_epi32(ii[2], osz)),
            act); /* inactive lanes at voxel 0, as above */
        const __m256i z = _mm256_setzero_si256();
        /* one 32-bit gather holds a voxel and its x neighbour (sx is the
         * voxel size): four gathers for the eight corners */
#define W(O) _mm256_mask_i32gather_epi32(z, data, _mm256_add_epi32(off, _mm256_set1_epi32(O)), act, 1)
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
        __m256 actf = _mm256_castsi256_ps(act);
        __m256 add = _mm256_and_ps(actf, _mm256_cmp_ps(e[3], zf, _CMP_GT_OQ));
        __m256 w = _mm256_sub_ps(one, a3);
        a0 = _mm256_blendv_ps(a0, _mm256_add_ps(a0, _mm256_mul_ps(w, e[0])), add);
        a1 = _mm256_blendv_ps(a1, _mm256_add_ps(a1, _mm256_mul_ps(w, e[1])), add);
        a2 = _mm256_blendv_ps(a2, _mm256_add_ps(a2, _mm256_mul_ps(w, e[2])), add);
        a3 = _mm256_blendv_ps(a3, _mm256_add_ps(a3, _mm256_mul_ps(w, e[3])), add);
        __m256 done = _mm256_and_ps(add, _mm256_cmp_ps(a3, ert, _CMP_GE_OQ));
        alive = _mm256_andnot_si256(_mm256_castps_si256(done), alive);
        if (_mm256_testz_si256(alive, alive))
            break;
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

