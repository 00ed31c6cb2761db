/* Bad input, NRRD headers and data: malformed, truncated, corrupt gzip: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 2. NRRD ----------------------------------------------------------- */

static char *n1_path(void)
{
    static char p[4200];
    snprintf(p, sizeof p, "%s/n1", D);
    return p;
}

static void test_nrrd(void)
{
    enum { N = 32 };
    size_t nvox = N * N * N;
    unsigned char *vox = malloc(nvox);
    REQUIRE(vox, "oom");
    uint64_t s = 7;
    for (size_t i = 0; i < nvox; i++)
        vox[i] = (unsigned char)(t_rand(&s) & 0x3f); /* compressible */
    size_t gzlen;
    unsigned char *gz = gzip_bytes(vox, nvox, &gzlen);
    REQUIRE(gzlen > 200, "gzip output too short (%zu)", gzlen);

    static const char hdr_u8[] = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\n"
                                 "encoding: raw\n\n";
    static const char hdr_u8_gz[] = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\n"
                                    "encoding: gzip\n\n";
    struct {
        const char *label, *file, *hdr;
        const void *data;
        size_t n;
        const char *what;
    } cases[] = {
        {"nrrd garbage", "garbage.nrrd", "this is not a volume\nat all\n\n", vox, 100, "NRRD"},
        {"nrrd empty", "empty.nrrd", "", NULL, 0, "empty"},
        {"nrrd bad magic", "magic.nrrd",
         "NRRD0009\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\n\n", vox, nvox,
         "NRRD"},
        {"nrrd no blank line", "noend.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\n", NULL, 0,
         NULL},
        {"nrrd bad field", "field.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\nbogus: 1\n\n",
         vox, nvox, "bogus"},
        {"nrrd missing sizes", "nosizes.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nencoding: raw\n\n", vox, nvox, "sizes"},
        {"nrrd ascii", "ascii.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n\n",
         "1 2 3 4 5 6 7 8\n", 16, "ascii"},
        {"nrrd int64", "int64.nrrd",
         "NRRD0004\ntype: int64\ndimension: 3\nsizes: 2 2 2\nendian: little\n"
         "encoding: raw\n\n",
         vox, 64, "64"},
        {"nrrd dimension 2", "dim2.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 32 32\nencoding: raw\n\n", vox, 1024,
         "dimension"},
        {"nrrd sizes overflow", "ovf.nrrd",
         "NRRD0004\ntype: double\ndimension: 3\nsizes: 2147483648 2147483648 2147483648\n"
         "endian: little\nencoding: raw\n\n",
         vox, 64, "overflow"},
        {"nrrd lies (attached)", "lies.nrrd", hdr_u8, vox, nvox - N * N, "bytes"},
        {"nrrd lies by one byte", "lies1.nrrd", hdr_u8, vox, nvox - 1, "bytes"},
        {"nrrd too much data", "more.nrrd", hdr_u8, vox, 1, "bytes"}, /* patched below */
        {"nrrd gzip truncated", "gztrunc.nrrd", hdr_u8_gz, gz, gzlen / 2, "gzip"},
        {"nrrd gzip lies", "gzlies.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 33\nencoding: gzip\n\n", gz, gzlen,
         "gzip"},
        {"nrrd gzip missing trailer", "gztrail.nrrd", hdr_u8_gz, gz, gzlen - 8, "gzip"},
        {"nrrd gzip is not gzip", "gznot.nrrd", hdr_u8_gz, vox, nvox, "not gzip"},
        {"nrrd gzip longer than the header says", "gzlong.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 31\nencoding: gzip\n\n", gz, gzlen,
         "longer"},
    };
    /* "too much data": whole volume plus a spare plane */
    unsigned char *more = calloc(nvox + N * N, 1);
    REQUIRE(more, "oom");
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        if (!strcmp(cases[i].file, "more.nrrd")) {
            cases[i].data = more;
            cases[i].n = nvox + N * N;
        }

    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *f = P(cases[i].file);
        write_nrrd(f, cases[i].hdr, cases[i].data, cases[i].n);
        uint64_t sig = file_sig(f);
        char *a = F("convert '%s' -o '%s/n1'", f, D);
        EXPECT_FAIL(cases[i].label, run(a), f, cases[i].what);
        EXPECT_CLEAN(cases[i].label, D, "n1");
        /* the same with a given range: the conversion pass meets the problem */
        a = F("convert '%s' --range 0:255 -o '%s/n1'", f, D);
        EXPECT_FAIL(cases[i].label, run(a), f, cases[i].what);
        EXPECT_CLEAN(cases[i].label, D, "n1");
        CHECK(file_sig(f) == sig, "%s: input was modified", cases[i].label);
        t_rm_rf(n1_path());
    }

    /* gzip data corrupted in the middle (bad deflate data or CRC) */
    {
        unsigned char *bad = malloc(gzlen);
        REQUIRE(bad, "oom");
        memcpy(bad, gz, gzlen);
        for (size_t k = gzlen / 2; k < gzlen / 2 + 16; k++)
            bad[k] ^= 0xa5;
        char *f = P("gzcorrupt.nrrd");
        write_nrrd(f, hdr_u8_gz, bad, gzlen);
        char *a = F("convert '%s' -o '%s/n1'", f, D);
        EXPECT_FAIL("nrrd gzip corrupted", run(a), f, "gzip");
        EXPECT_CLEAN("nrrd gzip corrupted", D, "n1");
        free(bad);
    }

    /* detached header: the data file is short, too long, or missing; the
     * error names the data file */
    {
        char *nh = P("det.nhdr"), *dat = P("det.raw");
        write_nrrd(nh,
                   "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\n"
                   "data file: det.raw\n",
                   NULL, 0);
        struct {
            const char *label;
            size_t n;
        } dc[] = {{"nrrd detached short", nvox / 2}, {"nrrd detached long", nvox + 5}};
        for (int k = 0; k < 2; k++) {
            write_nrrd(dat, "", k ? more : vox, dc[k].n);
            char *a = F("convert '%s' -o '%s/n1'", nh, D);
            EXPECT_FAIL(dc[k].label, run(a), dat, "bytes");
            EXPECT_CLEAN(dc[k].label, D, "n1");
        }
        unlink(dat);
        char *a = F("convert '%s' -o '%s/n1'", nh, D);
        EXPECT_FAIL("nrrd detached missing", run(a), dat, NULL);
        EXPECT_CLEAN("nrrd detached missing", D, "n1");
        /* detached gzip, truncated */
        char *nhg = P("detgz.nhdr"), *datg = P("detgz.raw.gz");
        write_nrrd(nhg,
                   "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: gzip\n"
                   "data file: detgz.raw.gz\n\n",
                   NULL, 0);
        write_nrrd(datg, "", gz, gzlen / 3);
        a = F("convert '%s' -o '%s/n1'", nhg, D);
        EXPECT_FAIL("nrrd detached gzip truncated", run(a), datg, "gzip");
        EXPECT_CLEAN("nrrd detached gzip truncated", D, "n1");
    }
    /* sanity: the good gzip file converts (so the failures above are real) */
    {
        char *f = P("good.nrrd");
        write_nrrd(f, hdr_u8_gz, gz, gzlen);
        char *a = F("convert '%s' -o '%s/n1'", f, D);
        CHECK(run(a) == 0, "good gzip NRRD does not convert: %s", t_last_err);
        a = F("verify '%s/n1'", D);
        CHECK(run(a) == 0, "good gzip NRRD store does not verify: %s", t_last_err);
        char *st = P("n1");
        t_rm_rf(st);
    }
    free(more);
    free(gz);
    free(vox);
}

int main(int argc, char **argv)
{
    bad_setup(argc, argv, "bad_nrrd", 0);
    test_nrrd();
    return bad_done("test_bad_nrrd");
}
