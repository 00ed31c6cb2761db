/* The value map at its extremes: NaN, +-Inf, constant ranges, ranges that
 * overflow or are denormal, log maps over 60 decades, and the half-step
 * error bound for 8, 12 and 16 bits. */
#include "harness.h"
#include "trex_io.h"
#include "io_priv.h"

#include <float.h>
#include <math.h>
#include <string.h>

static double half_step(const struct trex_qmap *m)
{
    return 0.5 * ((long double)m->hi - m->lo) / m->qmax;
}

static void check_linear_bound(unsigned bits, double lo, double hi, uint64_t seed)
{
    struct trex_qmap m;
    REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, bits, lo, hi) == 0, "init");
    double hs = half_step(&m);
    double worst = 0;
    for (int i = 0; i < 200000; i++) {
        double u = (double)(t_rand(&seed) >> 11) * 0x1p-53;
        double v = lo + u * (hi - lo);
        if (!isfinite(v))
            v = lo * (1 - u) + hi * u;
        if (v < lo)
            v = lo;
        if (v > hi)
            v = hi;
        uint32_t q = trex_qmap_code(&m, v);
        CHECK(q <= m.qmax, "code %u > qmax", q);
        double back = trex_qmap_value(&m, q);
        double err = (double)fabsl((long double)back - v);
        if (err > worst)
            worst = err;
    }
    /* half a step, plus double rounding of the operands */
    double tol = hs * (1 + 1e-9) + 4 * DBL_EPSILON * fmax(fabs(lo), fabs(hi));
    CHECK(worst <= tol, "bits %u [%g,%g]: error %.17g > half step %.17g", bits, lo, hi, worst, hs);
}

int main(void)
{
    struct trex_qmap m;
    /* Invalid maps are refused. */
    CHECK(trex_qmap_init(&m, TREX_MAP_LINEAR, 10, 0, 1) == -EINVAL, "bits 10");
    CHECK(trex_qmap_init(&m, TREX_MAP_LINEAR, 8, 1, 0) == -EINVAL, "lo > hi");
    CHECK(trex_qmap_init(&m, TREX_MAP_LINEAR, 8, NAN, 1) == -EINVAL, "nan lo");
    CHECK(trex_qmap_init(&m, TREX_MAP_LINEAR, 8, 0, INFINITY) == -EINVAL, "inf hi");
    CHECK(trex_qmap_init(&m, TREX_MAP_LOG, 8, 0, 1) == -EDOM, "log lo 0");
    CHECK(trex_qmap_init(&m, TREX_MAP_LOG, 8, -1, 1) == -EDOM, "log lo < 0");

    /* Special values, linear. */
    REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, 12, -1, 1) == 0, "init");
    CHECK(trex_qmap_code(&m, NAN) == 0, "nan -> 0");
    CHECK(trex_qmap_code(&m, INFINITY) == 4095, "+inf -> qmax");
    CHECK(trex_qmap_code(&m, -INFINITY) == 0, "-inf -> 0");
    CHECK(trex_qmap_code(&m, -1) == 0 && trex_qmap_code(&m, 1) == 4095, "ends");
    CHECK(trex_qmap_code(&m, 1e300) == 4095 && trex_qmap_code(&m, -1e300) == 0, "clamp");
    CHECK(trex_qmap_code(&m, 0x1p-1074) == 2048, "denormal -> middle (got %u)",
          trex_qmap_code(&m, 0x1p-1074));
    CHECK(trex_qmap_code(&m, -0.0) == trex_qmap_code(&m, 0.0), "-0 == +0");
    CHECK(trex_qmap_value(&m, 0) == -1 && trex_qmap_value(&m, 4095) == 1, "value ends");
    CHECK(trex_qmap_value(&m, 99999) == 1, "value clamps q");

    /* Counting in trex_quantize matches the classification. */
    {
        double v[] = {NAN, INFINITY, -INFINITY, -2, 2, 0.5, -0.5, 0};
        uint16_t q[8];
        struct trex_qstats st = {0};
        trex_quantize(&m, TREX_DT_F64, 0, v, q, 8, &st);
        CHECK(st.voxels == 8 && st.nan == 1 && st.pinf == 1 && st.ninf == 1 && st.below == 1 &&
                  st.above == 1 && st.nonpos == 0,
              "counts nan %llu pinf %llu ninf %llu below %llu above %llu",
              (unsigned long long)st.nan, (unsigned long long)st.pinf,
              (unsigned long long)st.ninf, (unsigned long long)st.below,
              (unsigned long long)st.above);
        for (int i = 0; i < 8; i++)
            CHECK(q[i] == trex_qmap_code(&m, v[i]), "quantize[%d] %u vs code %u", i, q[i],
                  trex_qmap_code(&m, v[i]));
    }

    /* Constant range: every finite value of the range maps to 0 and back. */
    REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, 16, 42, 42) == 0, "const");
    CHECK(trex_qmap_code(&m, 42) == 0, "const code");
    CHECK(trex_qmap_value(&m, 0) == 42 && trex_qmap_value(&m, 65535) == 42, "const value");
    CHECK(trex_qmap_code(&m, 43) == 65535 && trex_qmap_code(&m, 41) == 0, "const clamp");

    /* A range whose width overflows a double: codes still monotone and
     * exact at the ends and the middle. */
    REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, 16, -DBL_MAX, DBL_MAX) == 0, "huge");
    CHECK(trex_qmap_code(&m, -DBL_MAX) == 0 && trex_qmap_code(&m, DBL_MAX) == 65535, "huge ends");
    CHECK(trex_qmap_code(&m, 0) == 32768 || trex_qmap_code(&m, 0) == 32767, "huge middle %u",
          trex_qmap_code(&m, 0));
    {
        uint32_t prev = 0;
        for (int i = -1000; i <= 1000; i++) {
            uint32_t q = trex_qmap_code(&m, DBL_MAX / 1000 * i);
            CHECK(q >= prev, "huge monotone at %d", i);
            prev = q;
        }
        double v = trex_qmap_value(&m, 65535);
        CHECK(isfinite(v) && v == DBL_MAX, "huge top value %g", v);
    }
    check_linear_bound(16, -DBL_MAX / 2, DBL_MAX / 2, 7);

    /* A denormal-width range: qmax / width overflows in double. */
    REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, 12, 0, 0x1p-1070) == 0, "tiny");
    CHECK(trex_qmap_code(&m, 0x1p-1071) == 2048, "tiny middle %u", trex_qmap_code(&m, 0x1p-1071));
    CHECK(trex_qmap_code(&m, 0x1p-1070) == 4095, "tiny top");
    CHECK(trex_qmap_value(&m, 4095) == 0x1p-1070, "tiny value");

    /* Half a step, for each depth, on ordinary and awkward ranges. */
    unsigned bits[] = {8, 12, 16};
    for (int i = 0; i < 3; i++) {
        check_linear_bound(bits[i], 0, 1, 1 + i);
        check_linear_bound(bits[i], -273.15, 1e4, 11 + i);
        check_linear_bound(bits[i], 1e-300, 2e-300, 21 + i);
        check_linear_bound(bits[i], -1e30, 1e30, 31 + i);
    }

    /* Log map: 60 decades; relative error within half a step of log10. */
    REQUIRE(trex_qmap_init(&m, TREX_MAP_LOG, 16, 1e-30, 1e30) == 0, "log");
    CHECK(trex_qmap_code(&m, 0) == 0 && trex_qmap_code(&m, -5) == 0, "log nonpos");
    CHECK(trex_qmap_code(&m, 1e-31) == 0 && trex_qmap_code(&m, 1e31) == 65535, "log clamp");
    CHECK(trex_qmap_code(&m, 0x1p-1074) == 0, "log denormal");
    CHECK(trex_qmap_code(&m, INFINITY) == 65535, "log inf");
    {
        double hsl = 0.5 * 60.0 / 65535, worst = 0;
        uint64_t seed = 99;
        for (int i = 0; i < 100000; i++) {
            double e10 = -30 + 60 * ((double)(t_rand(&seed) >> 11) * 0x1p-53);
            double v = pow(10, e10);
            if (v < 1e-30 || v > 1e30)
                continue;
            double back = trex_qmap_value(&m, trex_qmap_code(&m, v));
            double err = fabs(log10(back) - log10(v));
            worst = err > worst ? err : worst;
        }
        CHECK(worst <= hsl * (1 + 1e-6), "log error %g > %g decades", worst, hsl);
        struct trex_qstats st = {0};
        double v[] = {0, -1, 1e-40, NAN, 1, 1e40};
        uint16_t q[6];
        trex_quantize(&m, TREX_DT_F64, 0, v, q, 6, &st);
        CHECK(st.nonpos == 2 && st.below == 1 && st.nan == 1 && st.above == 1, "log counts");
    }

    /* Integer types and byte swapping. */
    {
        REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, 16, -32768, 32767) == 0, "i16 map");
        int16_t v[4] = {-32768, -1, 0, 32767};
        uint16_t q[4], sw[4];
        struct trex_qstats st = {0};
        trex_quantize(&m, TREX_DT_I16, 0, v, q, 4, &st);
        for (int i = 0; i < 4; i++)
            CHECK(q[i] == (uint16_t)(v[i] + 32768), "i16 exact %d -> %u", v[i], q[i]);
        for (int i = 0; i < 4; i++)
            sw[i] = __builtin_bswap16((uint16_t)v[i]);
        uint16_t q2[4];
        trex_quantize(&m, TREX_DT_I16, 1, sw, q2, 4, &st);
        CHECK(!memcmp(q, q2, sizeof q), "swap");
    }

    /* Range scanning ignores non-finite values and counts them. */
    {
        struct trex_range r;
        trex_range_init(&r);
        float v[] = {NAN, -INFINITY, 3, -2, INFINITY, 1e-40f, 0};
        trex_range_scan(&r, TREX_DT_F32, 0, v, 7);
        CHECK(r.min == -2 && r.max == 3 && r.nan == 1 && r.pinf == 1 && r.ninf == 1, "range");
        CHECK(r.min_pos == (double)1e-40f, "min_pos %g", r.min_pos);
        struct trex_range none;
        trex_range_init(&none);
        float n[] = {NAN, NAN};
        trex_range_scan(&none, TREX_DT_F32, 0, n, 2);
        CHECK(none.min > none.max, "all-NaN has no range");
    }

    /* The vectorized path (host byte order) gives the same codes and counts
     * as the generic one (taken for byte-swapped input), on every type and
     * on awkward values. */
    {
        static const double specials[] = {NAN, INFINITY, -INFINITY, 0.0, -0.0, 0x1p-1074,
                                          -0x1p-1074, 1e300, -1e300, 0.5, 1.0, -1.0};
        double ranges[][2] = {{-1, 1}, {0, 255}, {-300, 70000}, {1e-3, 2e-3}, {5, 5}};
        enum trex_dtype types[] = {TREX_DT_U8,  TREX_DT_I8,  TREX_DT_U16, TREX_DT_I16,
                                   TREX_DT_U32, TREX_DT_I32, TREX_DT_F32, TREX_DT_F64};
        uint64_t seed = 5;
        enum { N = 4099 };
        static unsigned char src[N * 8], swp[N * 8];
        static uint16_t qa[N], qb[N];
        for (size_t r = 0; r < sizeof ranges / sizeof ranges[0]; r++)
            for (unsigned bi = 0; bi < 3; bi++)
                for (size_t ti = 0; ti < 8; ti++) {
                    unsigned b = (unsigned[]){8, 12, 16}[bi];
                    REQUIRE(trex_qmap_init(&m, TREX_MAP_LINEAR, b, ranges[r][0], ranges[r][1]) == 0,
                            "map");
                    enum trex_dtype t = types[ti];
                    size_t ts = trex_dtype_size(t);
                    for (size_t i = 0; i < N; i++) {
                        double span = ranges[r][1] - ranges[r][0] + 2;
                        double v = i < 12 ? specials[i]
                                          : ranges[r][0] - 1 +
                                                span * ((double)(t_rand(&seed) >> 11) * 0x1p-53);
                        unsigned char tmp[8];
                        switch (t) {
                        case TREX_DT_U8: tmp[0] = (uint8_t)(isfinite(v) && v > 0 && v < 256 ? v : 7); break;
                        case TREX_DT_I8: { int8_t x = (int8_t)(isfinite(v) && fabs(v) < 127 ? v : -3); memcpy(tmp, &x, 1); break; }
                        case TREX_DT_U16: { uint16_t x = (uint16_t)(isfinite(v) && v > 0 && v < 65535 ? v : 9); memcpy(tmp, &x, 2); break; }
                        case TREX_DT_I16: { int16_t x = (int16_t)(isfinite(v) && fabs(v) < 32767 ? v : -9); memcpy(tmp, &x, 2); break; }
                        case TREX_DT_U32: { uint32_t x = (uint32_t)(isfinite(v) && v > 0 && v < 4e9 ? v : 11); memcpy(tmp, &x, 4); break; }
                        case TREX_DT_I32: { int32_t x = (int32_t)(isfinite(v) && fabs(v) < 2e9 ? v : -11); memcpy(tmp, &x, 4); break; }
                        case TREX_DT_F32: { float x = (float)v; memcpy(tmp, &x, 4); break; }
                        default: memcpy(tmp, &v, 8); break;
                        }
                        memcpy(src + i * ts, tmp, ts);
                        for (size_t k = 0; k < ts; k++)
                            swp[i * ts + k] = tmp[ts - 1 - k];
                    }
                    struct trex_qstats sa = {0}, sb = {0};
                    memset(qa, 0, sizeof qa);
                    memset(qb, 0, sizeof qb);
                    trex_quantize(&m, t, 0, src, qa, N, &sa);
                    trex_quantize(&m, t, ts > 1, ts > 1 ? swp : src, qb, N, &sb);
                    if (ts == 1) /* no swapped form: compare with per-value codes */
                        for (size_t i = 0; i < N; i++) {
                            double v = t == TREX_DT_U8 ? src[i] : (int8_t)src[i];
                            uint32_t q = trex_qmap_code(&m, v);
                            if (b == 8 ? ((uint8_t *)qb)[i] != q : qb[i] != q) {
                                CHECK(0, "type %s bits %u: code of %g", trex_dtype_name(t), b, v);
                                break;
                            }
                        }
                    CHECK(!memcmp(qa, qb, b == 8 ? N : 2 * N), "fast vs generic codes differ: %s bits %u range %g:%g",
                          trex_dtype_name(t), b, ranges[r][0], ranges[r][1]);
                    CHECK(!memcmp(&sa, &sb, sizeof sa), "fast vs generic counts differ: %s bits %u range %zu",
                          trex_dtype_name(t), b, r);
                }
    }

    /* The 4-lane range scan against a scalar reference, with specials at
     * every lane position and lengths that leave every tail size. */
    {
        uint64_t seed = 77;
        enum { N = 1003 };
        static double v[N];
        for (int rep = 0; rep < 50; rep++) {
            size_t n = (size_t)(t_rand(&seed) % N) + 1;
            for (size_t i = 0; i < n; i++) {
                uint64_t k = t_rand(&seed) % 16;
                double u = (double)(t_rand(&seed) >> 11) * 0x1p-53;
                v[i] = k == 0 ? NAN : k == 1 ? INFINITY : k == 2 ? -INFINITY
                     : k == 3 ? 0x1p-1074 : k == 4 ? -0.0 : (u - 0.3) * pow(10, (double)(k % 7) * 40 - 120);
            }
            struct trex_range r, ref;
            trex_range_init(&r);
            trex_range_init(&ref);
            trex_range_scan(&r, TREX_DT_F64, 0, v, n);
            for (size_t i = 0; i < n; i++) {
                if (isnan(v[i]))
                    ref.nan++;
                else if (isinf(v[i]))
                    v[i] > 0 ? ref.pinf++ : ref.ninf++;
                else {
                    ref.min = v[i] < ref.min ? v[i] : ref.min;
                    ref.max = v[i] > ref.max ? v[i] : ref.max;
                    if (v[i] > 0 && v[i] < ref.min_pos)
                        ref.min_pos = v[i];
                }
            }
            CHECK(r.min == ref.min && r.max == ref.max && r.min_pos == ref.min_pos &&
                      r.nan == ref.nan && r.pinf == ref.pinf && r.ninf == ref.ninf && r.voxels == n,
                  "range scan rep %d n %zu: [%g %g %g] vs [%g %g %g]", rep, n, r.min, r.max,
                  r.min_pos, ref.min, ref.max, ref.min_pos);
        }
    }

    /* Missing values of float data read as floats (the float fast path)
     * equal the same test in doubles, at the extremes: missing values and
     * range ends no float equals (0.1, 1e300), ends beyond float's range,
     * infinite ends, NaN, +-Inf, -0, denormals, the largest floats. */
    {
        const float pool[] = {NAN, INFINITY, -INFINITY, 0.0f, -0.0f, 0x1p-149f, -0x1p-149f,
                              FLT_MAX, -FLT_MAX, 0.1f, -0.1f, 1.0f, 9.96921e36f, 1e-30f,
                              nextafterf(0.1f, 1), nextafterf(0.1f, -1), 3.0f, -3.0f};
        const size_t np = sizeof pool / sizeof pool[0];
        const double ends[] = {-INFINITY, -1e300, -FLT_MAX, -0.1, 0, 0.1, 1, FLT_MAX, 1e300,
                               INFINITY};
        const double mv[] = {0.1, 1e300, 9.96921e36f, -0.0, 3, INFINITY, 0x1p-149};
        enum { N = 2500 }; /* more than one block, not a multiple of one */
        static float a[N];
        static double b[N];
        int bad = 0;
        for (size_t li = 0; li < sizeof ends / sizeof ends[0]; li++)
            for (size_t hi = li; hi < sizeof ends / sizeof ends[0]; hi++)
                for (unsigned nv = 0; nv <= sizeof mv / sizeof mv[0] && nv <= TREX_MAX_MISSING;
                     nv++) {
                    struct trex_missing mm = {.nvalues = nv, .lo = ends[li], .hi = ends[hi]};
                    for (unsigned k = 0; k < nv; k++)
                        mm.values[k] = mv[(k + li) % (sizeof mv / sizeof mv[0])];
                    for (size_t i = 0; i < N; i++) {
                        a[i] = pool[(i * 7 + li + hi) % np];
                        memcpy((float *)b + i, &a[i], sizeof a[i]); /* floats, packed at the start */
                    }
                    trex_missing_expand(&mm, TREX_DT_F32, 0, a, N, TREX_DT_F32);
                    trex_missing_expand(&mm, TREX_DT_F32, 0, b, N, TREX_DT_F64);
                    for (size_t i = 0; i < N && !bad; i++) {
                        bad = !(isnan(a[i]) ? isnan(b[i])
                                            : (double)a[i] == b[i] && !signbit(a[i]) == !signbit(b[i]));
                        CHECK(!bad, "expand [%g, %g] %u values: voxel %zu %g vs %g", ends[li],
                              ends[hi], nv, i, (double)a[i], b[i]);
                    }
                }
    }

    /* Default brick sizes are a few MiB. */
    CHECK(trex_default_brick(8) == 128 && trex_default_brick(16) == 128, "default brick");
    return t_done();
}
