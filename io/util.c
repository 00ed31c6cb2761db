/* Small shared helpers of the io module: error text, value types. */
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <time.h>

static const struct {
    const char *name;
    size_t size;
} dtypes[TREX_DT_COUNT] = {
    [TREX_DT_U8] = {"u8", 1},   [TREX_DT_I8] = {"i8", 1},
    [TREX_DT_U16] = {"u16", 2}, [TREX_DT_I16] = {"i16", 2},
    [TREX_DT_U32] = {"u32", 4}, [TREX_DT_I32] = {"i32", 4},
    [TREX_DT_F32] = {"f32", 4}, [TREX_DT_F64] = {"f64", 8},
};

size_t trex_dtype_size(enum trex_dtype t)
{
    return (unsigned)t < TREX_DT_COUNT ? dtypes[t].size : 0;
}

const char *trex_dtype_name(enum trex_dtype t)
{
    return (unsigned)t < TREX_DT_COUNT ? dtypes[t].name : "?";
}

int trex_dtype_put(enum trex_dtype t, double v, void *out)
{
#define PUT(T, LO, HI)                                                                         \
    do {                                                                                       \
        if (!(v == floor(v) && v >= (LO) && v <= (HI)))                                        \
            return -1;                                                                         \
        T w_ = (T)v;                                                                           \
        memcpy(out, &w_, sizeof w_);                                                           \
    } while (0)
    switch (t) {
    case TREX_DT_U8: PUT(uint8_t, 0, UINT8_MAX); break;
    case TREX_DT_I8: PUT(int8_t, INT8_MIN, INT8_MAX); break;
    case TREX_DT_U16: PUT(uint16_t, 0, UINT16_MAX); break;
    case TREX_DT_I16: PUT(int16_t, INT16_MIN, INT16_MAX); break;
    case TREX_DT_U32: PUT(uint32_t, 0, UINT32_MAX); break;
    case TREX_DT_I32: PUT(int32_t, INT32_MIN, INT32_MAX); break;
    case TREX_DT_F32: {
        float f = (float)v;
        memcpy(out, &f, sizeof f);
        break;
    }
    default: memcpy(out, &v, sizeof v); break;
    }
#undef PUT
    return 0;
}

int trex_dtype_parse(const char *s, enum trex_dtype *out)
{
    static const struct {
        const char *alias;
        enum trex_dtype t;
    } aliases[] = {
        {"uint8", TREX_DT_U8},   {"uchar", TREX_DT_U8},    {"int8", TREX_DT_I8},
        {"char", TREX_DT_I8},    {"uint16", TREX_DT_U16},  {"ushort", TREX_DT_U16},
        {"int16", TREX_DT_I16},  {"short", TREX_DT_I16},   {"uint32", TREX_DT_U32},
        {"uint", TREX_DT_U32},   {"int32", TREX_DT_I32},   {"int", TREX_DT_I32},
        {"float32", TREX_DT_F32}, {"float", TREX_DT_F32},  {"float64", TREX_DT_F64},
        {"double", TREX_DT_F64},
    };
    for (int i = 0; i < TREX_DT_COUNT; i++)
        if (!strcasecmp(s, dtypes[i].name)) {
            *out = (enum trex_dtype)i;
            return 0;
        }
    for (size_t i = 0; i < sizeof aliases / sizeof aliases[0]; i++)
        if (!strcasecmp(s, aliases[i].alias)) {
            *out = aliases[i].t;
            return 0;
        }
    return -EINVAL;
}

int trex_mul_u64(uint64_t *out, uint64_t a, uint64_t b)
{
    return __builtin_mul_overflow(a, b, out) ? -EOVERFLOW : 0;
}

#define HUGE_ALIGN (2u << 20)

void *trex_alloc_huge(size_t n)
{
    if (n == 0 || n > SIZE_MAX - HUGE_ALIGN)
        return NULL;
    /* Over-allocate by one huge page and trim, so the start is aligned. */
    size_t len = n + HUGE_ALIGN;
    unsigned char *p = mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED)
        return NULL;
    uintptr_t a = ((uintptr_t)p + HUGE_ALIGN - 1) & ~(uintptr_t)(HUGE_ALIGN - 1);
    size_t head = a - (uintptr_t)p, tail = len - head - n;
    if (head)
        munmap(p, head);
    if (tail)
        munmap((unsigned char *)a + n, tail);
    madvise((void *)a, n, MADV_HUGEPAGE); /* advice only: fine if refused */
    return (void *)a;
}

void trex_free_huge(void *p, size_t n)
{
    if (p)
        munmap(p, n);
}


char *trex_path_beside(const char *file, const char *name)
{
    const char *slash = strrchr(file, '/');
    char *out = NULL;
    if (name[0] == '/' || !slash)
        return strdup(name);
    if (asprintf(&out, "%.*s/%s", (int)(slash - file), file, name) < 0)
        return NULL;
    return out;
}
