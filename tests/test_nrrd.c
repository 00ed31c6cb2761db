/* Table test of the NRRD header parser (io/nrrd.c).  Exit 0: all passed. */
#include "nrrd.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* String literal with its exact length (so headers may hold NUL bytes). */
#define H(s) .hdr = (s), .len = sizeof(s) - 1

#define ATTACHED_RAW                                                                     \
    "NRRD0004\n"                                                                         \
    "type: uchar\n"                                                                      \
    "dimension: 3\n"                                                                     \
    "sizes: 4 5 6\n"                                                                     \
    "encoding: raw\n"

struct tcase {
    const char *name;   /* also the file name passed to the parser */
    const char *hdr;
    size_t len;
    int at_eof;
    int rc;
    const char *msg;    /* error: substring the message must contain */
    /* success: expected fields (spacing 0 means the default 1) */
    unsigned dim;
    uint64_t sizes[4];
    enum trex_dtype type;
    int big_endian;
    enum trex_nrrd_encoding encoding;
    double spacing[3], origin[3];
    double direction[9];   /* all zero: the identity */
    const char *data_file;
    size_t data_after;  /* bytes after the header (header_bytes = len - this) */
    uint64_t line_skip, byte_skip;
};

static const struct tcase cases[] = {
    /* ---- valid ---- */
    {.name = "raw.nrrd", H(ATTACHED_RAW "\nDATA"), .dim = 3, .sizes = {4, 5, 6, 1},
     .type = TREX_DT_U8, .data_after = 4},
    {.name = "gzip.nrrd",
     H("NRRD0005\n"
       "# a comment: with a colon\n"
       "type: float\n"
       "dimension: 3\n"
       "sizes: 2 3 4\n"
       "spacings: 0.5 1.5 2e0\n"
       "endian: little\n"
       "encoding: gzip\n"
       "my key:=some: value\n"
       "a:b:=c\n"
       "content: ignored\n"
       "\n"
       "\x1f\x8b\x08\x00"),
     .dim = 3, .sizes = {2, 3, 4, 1}, .type = TREX_DT_F32, .encoding = TREX_NRRD_GZIP,
     .spacing = {0.5, 1.5, 2}, .data_after = 4},
    {.name = "gz.nrrd",
     H("NRRD0004\ntype: int16\ndimension: 3\nsizes: 1 1 1\nendian: little\n"
       "encoding: gz\n\n"),
     .dim = 3, .sizes = {1, 1, 1, 1}, .type = TREX_DT_I16, .encoding = TREX_NRRD_GZIP},
    {.name = "time.nrrd",
     H("NRRD0004\n"
       "type: short\n"
       "dimension: 4\n"
       "sizes: 10 20 30 5\n"
       "spacings: 1 2 3 nan\n"
       "kinds: domain domain domain time\n"
       "centers: cell cell cell ???\n"
       "endian: little\n"
       "encoding: raw\n"
       "\n"),
     .dim = 4, .sizes = {10, 20, 30, 5}, .type = TREX_DT_I16, .spacing = {1, 2, 3}},
    {.name = "detached.nhdr", .at_eof = 1,
     H("NRRD0004\n"
       "type: unsigned short int\n"
       "dimension: 3\n"
       "sizes: 8 8 8\n"
       "endian: big\n"
       "encoding: gz\n"
       "data file: ./vol data.raw.gz  \n"
       "byte skip: 16\n"
       "line skip: 2"), /* no newline at all at the end */
     .dim = 3, .sizes = {8, 8, 8, 1}, .type = TREX_DT_U16, .big_endian = 1,
     .encoding = TREX_NRRD_GZIP, .data_file = "./vol data.raw.gz", .line_skip = 2,
     .byte_skip = 16},
    {.name = "datafile.nhdr", .at_eof = 1,
     H("NRRD0003\ntype: uint8\ndimension: 3\nsizes: 3 2 1\nencoding: raw\n"
       "datafile: /abs/path.raw\n"),
     .dim = 3, .sizes = {3, 2, 1, 1}, .type = TREX_DT_U8, .data_file = "/abs/path.raw"},
    {.name = "dirs.nrrd",
     H("NRRD0005\n"
       "type: double\n"
       "dimension: 3\n"
       "space: left-posterior-superior\n"
       "sizes: 3 3 3\n"
       "space directions: (3,0,1e-12) (0,2,0)  ( 0 , 0 , 0.5 )\n"
       "space origin: (-1.5,2,3e1)\n"
       "space units: \"mm\" \"mm\" \"mm\"\n"
       "measurement frame: (1,0,0) (0,1,0) (0,0,1)\n"
       "endian: little\n"
       "encoding: raw\n"
       "\n"),
     .dim = 3, .sizes = {3, 3, 3, 1}, .type = TREX_DT_F64, .spacing = {3, 2, 0.5},
     .origin = {-1.5, 2, 30}},
    /* orientation: flipped, permuted and rotated axes are kept as unit
     * directions (column a of the matrix is axis a) and their lengths as
     * the spacing; a sheared grid is refused, never reduced to lengths */
    {.name = "oblique.nrrd",
     H("NRRD0005\ntype: uchar\ndimension: 3\nsizes: 3 3 3\n"
       "space directions: (0,3,4) (0,4,-3) (2,0,0)\nencoding: raw\n\n"),
     .dim = 3, .sizes = {3, 3, 3, 1}, .spacing = {5, 5, 2},
     .direction = {0, 0, 1, 0.6, 0.8, 0, 0.8, -0.6, 0}},
    {.name = "flipped.nrrd",
     H("NRRD0005\ntype: uchar\ndimension: 3\nsizes: 3 3 3\n"
       "space directions: (1,0,0) (0,1,0) (0,0,-0.5)\nencoding: raw\n\n"),
     .dim = 3, .sizes = {3, 3, 3, 1}, .spacing = {1, 1, 0.5},
     .direction = {1, 0, 0, 0, 1, 0, 0, 0, -1}},
    {.name = "permuted.nrrd",
     H("NRRD0005\ntype: uchar\ndimension: 3\nsizes: 3 3 3\n"
       "space directions: (0,2,0) (2,0,0) (0,0,1)\nencoding: raw\n\n"),
     .dim = 3, .sizes = {3, 3, 3, 1}, .spacing = {2, 2, 1},
     .direction = {0, 1, 0, 1, 0, 0, 0, 0, 1}},
    {.name = "sheared.nrrd",
     H("NRRD0005\ntype: uchar\ndimension: 3\nsizes: 3 3 3\n"
       "space directions: (0,3,4) (0,2,0) (0,0,1)\nencoding: raw\n\n"),
     .rc = -ENOTSUP, .msg = "line 5: space directions: the directions of axes 0 and 1 are not "
                            "orthogonal (cosine 0.6)"},
    {.name = "dirs4.nrrd",
     H("NRRD0005\n"
       "type: int\n"
       "dimension: 4\n"
       "space dimension: 3\n"
       "sizes: 3 4 5 7\n"
       "space directions: (1,0,0) (0,1,0) (0,0,0.25) none\n"
       "kinds: space space space list\n"
       "endian: little\n"
       "encoding: raw\n"
       "\n"),
     .dim = 4, .sizes = {3, 4, 5, 7}, .type = TREX_DT_I32, .spacing = {1, 1, 0.25}},
    {.name = "spacetime.nrrd",
     H("NRRD0005\n"
       "type: uint\n"
       "dimension: 4\n"
       "space: RAST\n"
       "sizes: 3 4 5 7\n"
       "space directions: (1,0,0,0) (0,2,0,0) (0,0,3,0) (0,0,0,1)\n"
       "space origin: (1,2,3,100)\n"
       "endian: big\n"
       "encoding: raw\n"
       "\n"),
     .dim = 4, .sizes = {3, 4, 5, 7}, .type = TREX_DT_U32, .big_endian = 1,
     .spacing = {1, 2, 3}, .origin = {1, 2, 3}},
    {.name = "crlf.nrrd",
     H("NRRD0004\r\n"
       "type: signed char\r\n"
       "dimension: 3\r\n"
       "sizes: 2 2 2\r\n"
       "spacings: 1 1 4\r\n"
       "data file: x.raw\r\n"
       "encoding: raw\r\n"
       "\r\n"
       "\r\n\r\nxx"),
     .dim = 3, .sizes = {2, 2, 2, 1}, .type = TREX_DT_I8, .spacing = {1, 1, 4},
     .data_file = "x.raw", .data_after = 6},
    {.name = "big.nrrd",
     H("NRRD0004\ntype: int32\ndimension: 3\nsizes: 5 6 7\nendian: big\n"
       "encoding: raw\n\n\x00\x01"),
     .dim = 3, .sizes = {5, 6, 7, 1}, .type = TREX_DT_I32, .big_endian = 1,
     .data_after = 2},
    {.name = "spelling.nrrd",
     H("NRRD0001\nTYPE: Unsigned  Char\nDimension:3\nSizes:\t1 2 3\nEncoding: RAW\n"
       "ENDIAN: Big\nlabels: \"x\" \"y\" \"z\"\nmin: 0\nmax: 1\nold min: 0\n\n"),
     .dim = 3, .sizes = {1, 2, 3, 1}, .type = TREX_DT_U8, .big_endian = 1},
    {.name = "max.nrrd", /* 2^31 * 2^31 * 3 bytes: fits in 64 bits */
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2147483648 02147483648 3\n"
       "encoding: raw\n\n"),
     .dim = 3, .sizes = {UINT64_C(1) << 31, UINT64_C(1) << 31, 3, 1}, .type = TREX_DT_U8},
    {.name = "eofblank.nhdr", .at_eof = 1, /* at_eof with a blank line: stops there */
     H(ATTACHED_RAW "\n\nmore\n"), .dim = 3, .sizes = {4, 5, 6, 1}, .type = TREX_DT_U8,
     .data_after = 6},

    /* ---- malformed / unsupported ---- */
    {.name = "magic1.nrrd", H("NRRD0006\ntype: uchar\n\n"), .rc = -EINVAL,
     .msg = "not a NRRD file"},
    {.name = "magic2.nrrd", H("NRRD004\n\n"), .rc = -EINVAL, .msg = "not a NRRD file"},
    {.name = "magic3.nrrd", H("nrrd0004\n\n"), .rc = -EINVAL, .msg = "not a NRRD file"},
    {.name = "magic4.nrrd", H("NRRD00045\n\n"), .rc = -EINVAL, .msg = "not a NRRD file"},
    {.name = "magic5.raw", H("\x89PNG\r\n\x1a\n"), .rc = -EINVAL, .msg = "not a NRRD file"},
    {.name = "magic6.nrrd", H("NRRD"), .at_eof = 1, .rc = -EINVAL, .msg = "not a NRRD file"},
    {.name = "empty.nrrd", H(""), .at_eof = 1, .rc = -EINVAL, .msg = "empty"},
    {.name = "vol.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\ntype: complex\n\n"), .rc = -EINVAL,
     .msg = "line 4: duplicate field 'type' (first on line 2)"},
    {.name = "type1.nrrd", H("NRRD0004\n# c\n# c\ntype: complex\n\n"), .rc = -EINVAL,
     .msg = "line 4: unknown type 'complex'"},
    {.name = "type2.nrrd", H("NRRD0004\ntype: char\n\n"), .rc = -EINVAL,
     .msg = "unknown type 'char'"},
    {.name = "type3.nrrd", H("NRRD0004\ntype: int64\n\n"), .rc = -ENOTSUP,
     .msg = "64-bit"},
    {.name = "type4.nrrd", H("NRRD0004\ntype: unsigned long long int\n\n"), .rc = -ENOTSUP,
     .msg = "64-bit"},
    {.name = "type5.nrrd", H("NRRD0004\ntype: block\nblock size: 3\n\n"), .rc = -ENOTSUP,
     .msg = "block"},
    {.name = "nosizes.nrrd", H("NRRD0004\ntype: uchar\ndimension: 3\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "missing required field 'sizes'"},
    {.name = "notype.nrrd", H("NRRD0004\nsizes: 1 1 1\ndimension: 3\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "missing required field 'type'"},
    {.name = "noendian.nrrd",
     H("NRRD0004\ntype: float\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "endian"},
    {.name = "count.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 5\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "line 4: sizes: 2 values for dimension 3"},
    {.name = "count4.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 4\nsizes: 4 5 6 7 8\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "sizes: 5 values"},
    {.name = "zero.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 0 6\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "axis 1 is 0"},
    {.name = "neg.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 -5 6\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "bad size '-5'"},
    {.name = "plus.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 +5 6\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "bad size '+5'"},
    {.name = "garbage.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 5x 6\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "bad size '5x'"},
    {.name = "hex.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 0x5 6\nencoding: raw\n\n"),
     .rc = -EINVAL, .msg = "bad size"},
    {.name = "over1.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2147483649 6\nencoding: raw\n\n"),
     .rc = -EOVERFLOW, .msg = "too large"},
    {.name = "over2.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 99999999999999999999999 6\n"
       "encoding: raw\n\n"),
     .rc = -EOVERFLOW, .msg = "too large"},
    {.name = "over3.nrrd",
     H("NRRD0004\ntype: double\ndimension: 4\n"
       "sizes: 2147483648 2147483648 2147483648 2147483648\nendian: little\n"
       "encoding: raw\n\n"),
     .rc = -EOVERFLOW, .msg = "overflows"},
    {.name = "over4.nrrd", /* 2^31 * 2^31 * 4 bytes = 2^64 */
     H("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2147483648 2147483648 4\n"
       "encoding: raw\n\n"),
     .rc = -EOVERFLOW, .msg = "overflows"},
    {.name = "over5.nrrd", /* 2^31 * 2^31 * 2 voxels of 2 bytes */
     H("NRRD0004\ntype: short\ndimension: 3\nsizes: 2147483648 2147483648 2\n"
       "endian: big\nencoding: raw\n\n"),
     .rc = -EOVERFLOW, .msg = "overflows"},
    {.name = "ascii.nrrd", H("NRRD0004\ntype: uchar\nencoding: ascii\n\n"),
     .rc = -ENOTSUP, .msg = "encoding 'ascii' is not supported"},
    {.name = "bz2.nrrd", H("NRRD0004\nencoding: bzip2\n\n"), .rc = -ENOTSUP,
     .msg = "not supported"},
    {.name = "hexenc.nrrd", H("NRRD0004\nencoding: hex\n\n"), .rc = -ENOTSUP,
     .msg = "not supported"},
    {.name = "lzma.nrrd", H("NRRD0004\nencoding: lzma\n\n"), .rc = -EINVAL,
     .msg = "unknown encoding 'lzma'"},
    {.name = "dim2.nrrd", H("NRRD0004\ndimension: 2\n\n"), .rc = -ENOTSUP,
     .msg = "dimension 2 is not supported"},
    {.name = "dim0.nrrd", H("NRRD0004\ndimension: 0\n\n"), .rc = -EINVAL,
     .msg = "bad dimension"},
    {.name = "dimx.nrrd", H("NRRD0004\ndimension: three\n\n"), .rc = -EINVAL,
     .msg = "bad dimension 'three'"},
    {.name = "list.nhdr", .at_eof = 1, H(ATTACHED_RAW "data file: LIST\nslice1.raw\n"),
     .rc = -ENOTSUP, .msg = "LIST"},
    {.name = "list3.nhdr", .at_eof = 1, H(ATTACHED_RAW "data file: LIST 2\n"),
     .rc = -ENOTSUP, .msg = "LIST"},
    {.name = "format.nhdr", .at_eof = 1, H(ATTACHED_RAW "data file: sl%03d.raw 1 6 1 2\n"),
     .rc = -ENOTSUP, .msg = "multi-file"},
    {.name = "nofile.nhdr", .at_eof = 1, H(ATTACHED_RAW "data file:   \n"),
     .rc = -EINVAL, .msg = "no value"},
    {.name = "skip1.nrrd", H(ATTACHED_RAW "byte skip: -1\n\n"), .rc = -ENOTSUP,
     .msg = "byte skip: -1"},
    {.name = "skip2.nrrd", H(ATTACHED_RAW "byte skip: -2\n\n"), .rc = -EINVAL,
     .msg = "bad byte skip '-2'"},
    {.name = "skip3.nrrd", H(ATTACHED_RAW "line skip: 1.5\n\n"), .rc = -EINVAL,
     .msg = "bad line skip"},
    {.name = "unterm.nrrd", H(ATTACHED_RAW), .rc = -EINVAL, .msg = "not terminated"},
    {.name = "unterm2.nrrd", H(ATTACHED_RAW "endian: lit"), .rc = -EINVAL,
     .msg = "not terminated"},
    {.name = "unterm3.nrrd", H("NRRD0004"), .rc = -EINVAL, .msg = "not terminated"},
    {.name = "nul.nrrd", H("NRRD0004\ntype: uc\0har\ndimension: 3\n\n"), .rc = -EINVAL,
     .msg = "line 2: NUL byte"},
    {.name = "nul2.nrrd", H("NRRD0004\n# \0\n\n"), .rc = -EINVAL, .msg = "NUL byte"},
    {.name = "colon.nrrd", H("NRRD0004\ntype uchar\n\n"), .rc = -EINVAL,
     .msg = "line 2: no ':' in 'type uchar'"},
    {.name = "space.nrrd", H("NRRD0004\n  \n\n"), .rc = -EINVAL, .msg = "no ':'"},
    {.name = "unknown.nrrd", H(ATTACHED_RAW "spacing: 1 1 1\n\n"), .rc = -EINVAL,
     .msg = "line 6: unknown field 'spacing'"},
    {.name = "dup.nrrd", H(ATTACHED_RAW "sizes: 4 5 6\n\n"), .rc = -EINVAL,
     .msg = "duplicate field 'sizes'"},
    {.name = "dup2.nrrd", H(ATTACHED_RAW "encoding: raw\n\n"), .rc = -EINVAL,
     .msg = "duplicate field 'encoding'"},
    {.name = "dup3.nrrd", H(ATTACHED_RAW "dimension: 3\n\n"), .rc = -EINVAL,
     .msg = "duplicate field 'dimension'"},
    {.name = "sp0.nrrd", H(ATTACHED_RAW "spacings: 1 0 1\n\n"), .rc = -EINVAL,
     .msg = "finite and positive"},
    {.name = "spnan.nrrd", H(ATTACHED_RAW "spacings: nan 1 1\n\n"), .rc = -EINVAL,
     .msg = "finite and positive"},
    {.name = "spinf.nrrd", H(ATTACHED_RAW "spacings: 1 inf 1\n\n"), .rc = -EINVAL,
     .msg = "finite and positive"},
    {.name = "spneg.nrrd", H(ATTACHED_RAW "spacings: 1 1 -2\n\n"), .rc = -EINVAL,
     .msg = "finite and positive"},
    {.name = "spbad.nrrd", H(ATTACHED_RAW "spacings: 1 1 1.5.5\n\n"), .rc = -EINVAL,
     .msg = "bad spacing"},
    {.name = "sprange.nrrd", H(ATTACHED_RAW "spacings: 1 1 1e999\n\n"), .rc = -EINVAL,
     .msg = "out of range"},
    {.name = "spcount.nrrd", H(ATTACHED_RAW "spacings: 1 1\n\n"), .rc = -EINVAL,
     .msg = "spacings: 2 values"},
    {.name = "both.nrrd",
     H(ATTACHED_RAW "spacings: 1 1 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n\n"),
     .rc = -EINVAL, .msg = "both"},
    {.name = "dir0.nrrd", H(ATTACHED_RAW "space directions: (1,0,0) (0,0,0) (0,0,1)\n\n"),
     .rc = -EINVAL, .msg = "axis 1 has length 0"},
    {.name = "dirnan.nrrd",
     H(ATTACHED_RAW "space directions: (1,0,0) (0,nan,0) (0,0,1)\n\n"), .rc = -EINVAL,
     .msg = "not finite"},
    {.name = "dirhuge.nrrd",
     H(ATTACHED_RAW "space directions: (1.5e308,1.5e308,0) (0,1,0) (0,0,1)\n\n"),
     .rc = -EINVAL, .msg = "finite and positive"},
    {.name = "dirshort.nrrd",
     H(ATTACHED_RAW "space dimension: 3\nspace directions: (1,0) (0,1) (0,0)\n\n"),
     .rc = -EINVAL, .msg = "2 components in a 3-D space"},
    {.name = "dirmix.nrrd", H(ATTACHED_RAW "space directions: (1,0,0) (0,1,0,0) (0,0,1)\n\n"),
     .rc = -EINVAL, .msg = "4 components in a 3-D space"},
    {.name = "dir2d.nrrd", H(ATTACHED_RAW "space directions: (1,0) (0,1) (1,1)\n\n"),
     .rc = -ENOTSUP, .msg = "2-D space"},
    {.name = "dirnone.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 4 5 6\nencoding: raw\n"
       "space directions: none (1,0,0) (0,1,0) (0,0,1)\n\n"),
     .rc = -ENOTSUP, .msg = "axis 0 is not spatial"},
    {.name = "dircount.nrrd", H(ATTACHED_RAW "space directions: (1,0,0) (0,1,0)\n\n"),
     .rc = -EINVAL, .msg = "2 entries for dimension 3"},
    {.name = "dirmany.nrrd",
     H(ATTACHED_RAW "space directions: (1,0,0) (0,1,0) (0,0,1) none\n\n"), .rc = -EINVAL,
     .msg = "more than 3 entries"},
    {.name = "dirjunk.nrrd", H(ATTACHED_RAW "space directions: (1,0,0) (0,1,0) (0 0 1)\n\n"),
     .rc = -EINVAL, .msg = "expected ',' or ')'"},
    {.name = "dirparen.nrrd", H(ATTACHED_RAW "space directions: (1,0,0) (0,1,0) (0,0,1\n\n"),
     .rc = -EINVAL, .msg = "without ')'"},
    {.name = "dirword.nrrd", H(ATTACHED_RAW "space directions: (1,0,0) (0,1,0) x\n\n"),
     .rc = -EINVAL, .msg = "expected '(' or 'none'"},
    {.name = "orig.nrrd", H(ATTACHED_RAW "space origin: 1 2 3\n\n"), .rc = -EINVAL,
     .msg = "space origin"},
    {.name = "orig2.nrrd", H(ATTACHED_RAW "space: RAS\nspace origin: (1,2)\n\n"),
     .rc = -EINVAL, .msg = "2 components in a 3-D space"},
    {.name = "orig3.nrrd", H(ATTACHED_RAW "space origin: (1,2,3) x\n\n"), .rc = -EINVAL,
     .msg = "junk"},
    {.name = "spacebad.nrrd", H(ATTACHED_RAW "space: up-down\n\n"), .rc = -EINVAL,
     .msg = "unknown space"},
    {.name = "spacecontra.nrrd", H(ATTACHED_RAW "space: RAS\nspace dimension: 4\n\n"),
     .rc = -EINVAL, .msg = "contradicts"},
    {.name = "kinds.nrrd",
     H("NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 4 5 6\nencoding: raw\n"
       "kinds: RGB-color domain domain domain\n\n"),
     .rc = -ENOTSUP, .msg = "not spatial"},
    {.name = "dircomp.nrrd",
     H(ATTACHED_RAW "space directions: (1,0,0,0,0,0,0,0,0) (0,1,0) (0,0,1)\n\n"),
     .rc = -EINVAL, .msg = "more than 8 components"},
    {.name = "dirnest.nrrd", H(ATTACHED_RAW "space directions: ((1,0,0) (0,1,0) (0,0,1)\n\n"),
     .rc = -EINVAL, .msg = "'(' inside a vector"},
    {.name = "quote.nrrd",
     H("NRRD0004\ntype: \x01" "234567890123456789012345678901234567890123456789012345678901234567890\n\n"),
     .rc = -EINVAL, .msg = "unknown type '?23456789012345678901234567890123456789012345678901234567890...'"},
    {.name = "endian.nrrd", H(ATTACHED_RAW "endian: middle\n\n"), .rc = -EINVAL,
     .msg = "bad endian 'middle'"},
    {.name = "empty-value.nrrd", H("NRRD0004\ntype:\n\n"), .rc = -EINVAL,
     .msg = "field 'type' has no value"},
};

static int fails;

#define CHECK(cond, ...)                                                                 \
    do {                                                                                 \
        if (!(cond)) {                                                                   \
            fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);                         \
            fprintf(stderr, __VA_ARGS__);                                                \
            fputc('\n', stderr);                                                         \
            fails++;                                                                     \
        }                                                                                \
    } while (0)

static int close_to(double a, double b)
{
    return fabs(a - b) <= 1e-12 * (fabs(b) > 1 ? fabs(b) : 1);
}

/* Parses from an exactly-sized heap copy so a sanitizer catches overreads. */
static int parse_copy(const char *hdr, size_t len, int at_eof, const char *name,
                      struct trex_nrrd *out, struct trex_err *e)
{
    char *b = malloc(len ? len : 1);
    int rc;
    if (!b) {
        perror("malloc");
        exit(1);
    }
    if (len)
        memcpy(b, hdr, len);
    rc = trex_nrrd_parse(b, len, at_eof, name, out, e);
    free(b);
    return rc;
}

static void run_case(const struct tcase *t)
{
    struct trex_nrrd r, untouched;
    struct trex_err e;
    size_t nl = strlen(t->name);
    int rc;

    memset(&r, 0xab, sizeof r);
    untouched = r;
    strcpy(e.msg, "(unset)");
    rc = parse_copy(t->hdr, t->len, t->at_eof, t->name, &r, &e);
    CHECK(rc == t->rc, "%s: rc %d, want %d (%s)", t->name, rc, t->rc, e.msg);
    /* NULL error sink is allowed and gives the same answer */
    CHECK(parse_copy(t->hdr, t->len, t->at_eof, t->name, &untouched, NULL) == rc,
          "%s: different rc without error sink", t->name);
    if (rc != 0 || t->rc != 0) {
        if (t->rc == 0)
            return;
        CHECK(!memcmp(&r, &untouched, sizeof r) || rc == 0, "%s: *out written on error",
              t->name);
        CHECK(!strncmp(e.msg, t->name, nl) && e.msg[nl] == ':' && e.msg[nl + 1] == ' ',
              "%s: message does not start with the name: %s", t->name, e.msg);
        CHECK(!t->msg || strstr(e.msg, t->msg), "%s: message '%s' lacks '%s'", t->name,
              e.msg, t->msg);
        CHECK(!strchr(e.msg, '\n'), "%s: message has a newline", t->name);
        return;
    }
    CHECK(r.dim == t->dim, "%s: dim %u", t->name, r.dim);
    for (int i = 0; i < 4; i++)
        CHECK(r.sizes[i] == t->sizes[i], "%s: sizes[%d] = %llu", t->name, i,
              (unsigned long long)r.sizes[i]);
    CHECK(r.type == t->type, "%s: type %d", t->name, (int)r.type);
    CHECK(r.big_endian == t->big_endian, "%s: big_endian %d", t->name, r.big_endian);
    CHECK(r.encoding == t->encoding, "%s: encoding %d", t->name, (int)r.encoding);
    for (int i = 0; i < 3; i++) {
        double sp = t->spacing[i] != 0 ? t->spacing[i] : 1;
        CHECK(close_to(r.spacing[i], sp), "%s: spacing[%d] = %g", t->name, i, r.spacing[i]);
        CHECK(close_to(r.origin[i], t->origin[i]), "%s: origin[%d] = %g", t->name, i,
              r.origin[i]);
    }
    static const double zero[9], ident[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *dir = memcmp(t->direction, zero, sizeof zero) ? t->direction : ident;
    for (int i = 0; i < 9; i++)
        CHECK(close_to(r.direction[i], dir[i]), "%s: direction[%d] = %g, want %g", t->name, i,
              r.direction[i], dir[i]);
    CHECK(!strcmp(r.data_file, t->data_file ? t->data_file : ""), "%s: data file '%s'",
          t->name, r.data_file);
    CHECK(r.header_bytes == t->len - t->data_after, "%s: header_bytes %llu, want %zu",
          t->name, (unsigned long long)r.header_bytes, t->len - t->data_after);
    CHECK(r.line_skip == t->line_skip, "%s: line_skip %llu", t->name,
          (unsigned long long)r.line_skip);
    CHECK(r.byte_skip == t->byte_skip, "%s: byte_skip %llu", t->name,
          (unsigned long long)r.byte_skip);

    /* Every truncation: before the blank line it must fail unless at_eof
     * says the file ends there; nothing may crash or overread. */
    for (size_t n = 0; n < t->len; n++) {
        struct trex_nrrd p;
        int r0 = parse_copy(t->hdr, n, 0, t->name, &p, &e);
        int r1 = parse_copy(t->hdr, n, 1, t->name, &p, &e);
        (void)r1;
        if (n < r.header_bytes)
            CHECK(r0 < 0, "%s: prefix of %zu bytes accepted with at_eof=0", t->name, n);
        else
            CHECK(r0 == 0 && p.header_bytes == r.header_bytes,
                  "%s: prefix of %zu bytes with the whole header: rc %d", t->name, n, r0);
    }
}

/* Every NRRD spelling of the supported types. */
static void test_types(void)
{
    static const struct {
        const char *s;
        enum trex_dtype t;
    } sp[] = {
        {"signed char", TREX_DT_I8},      {"int8", TREX_DT_I8},
        {"int8_t", TREX_DT_I8},           {"uchar", TREX_DT_U8},
        {"unsigned char", TREX_DT_U8},    {"uint8", TREX_DT_U8},
        {"uint8_t", TREX_DT_U8},          {"short", TREX_DT_I16},
        {"short int", TREX_DT_I16},       {"signed short", TREX_DT_I16},
        {"signed short int", TREX_DT_I16}, {"int16", TREX_DT_I16},
        {"int16_t", TREX_DT_I16},         {"ushort", TREX_DT_U16},
        {"unsigned short", TREX_DT_U16},  {"unsigned short int", TREX_DT_U16},
        {"uint16", TREX_DT_U16},          {"uint16_t", TREX_DT_U16},
        {"int", TREX_DT_I32},             {"signed int", TREX_DT_I32},
        {"int32", TREX_DT_I32},           {"int32_t", TREX_DT_I32},
        {"uint", TREX_DT_U32},            {"unsigned int", TREX_DT_U32},
        {"uint32", TREX_DT_U32},          {"uint32_t", TREX_DT_U32},
        {"float", TREX_DT_F32},           {"double", TREX_DT_F64},
    };
    static const char *const unsup[] = {
        "longlong", "long long", "long long int", "signed long long",
        "signed long long int", "int64", "int64_t", "ulonglong",
        "unsigned long long", "unsigned long long int", "uint64", "uint64_t", "block",
    };
    char h[256];
    struct trex_nrrd r;
    struct trex_err e;
    for (size_t i = 0; i < sizeof sp / sizeof sp[0]; i++) {
        int n = snprintf(h, sizeof h,
                         "NRRD0004\ntype: %s\ndimension: 3\nsizes: 1 2 3\n"
                         "endian: little\nencoding: raw\n\n",
                         sp[i].s);
        int rc = parse_copy(h, (size_t)n, 0, "t.nrrd", &r, &e);
        CHECK(rc == 0 && r.type == sp[i].t, "type '%s': rc %d type %d (%s)", sp[i].s, rc,
              (int)r.type, rc ? e.msg : "");
    }
    for (size_t i = 0; i < sizeof unsup / sizeof unsup[0]; i++) {
        int n = snprintf(h, sizeof h, "NRRD0004\ntype: %s\n\n", unsup[i]);
        int rc = parse_copy(h, (size_t)n, 0, "t.nrrd", &r, &e);
        CHECK(rc == -ENOTSUP, "type '%s': rc %d (%s)", unsup[i], rc, e.msg);
    }
}

/* data file names: the longest that fits, and one byte more. */
static void test_long_name(void)
{
    static const char pre[] = ATTACHED_RAW "data file: ";
    size_t cap = sizeof ((struct trex_nrrd *)0)->data_file;
    size_t plen = sizeof pre - 1, len = plen + cap + 2;
    char *h = malloc(len);
    struct trex_nrrd *r = malloc(sizeof *r);
    struct trex_err e;
    int rc;
    if (!h || !r) {
        perror("malloc");
        exit(1);
    }
    memcpy(h, pre, plen);
    memset(h + plen, 'a', cap - 1);
    h[plen + cap - 1] = '\n';
    rc = parse_copy(h, plen + cap, 1, "long.nhdr", r, &e);
    CHECK(rc == 0 && strlen(r->data_file) == cap - 1, "longest name: rc %d (%s)", rc,
          e.msg);
    memset(h + plen, 'a', cap);
    h[plen + cap] = '\n';
    rc = parse_copy(h, plen + cap + 1, 1, "long.nhdr", r, &e);
    CHECK(rc == -EINVAL && strstr(e.msg, "longer than"), "too long name: rc %d (%s)", rc,
          e.msg);
    free(h);
    free(r);
}

/* Odd calls: NULL name, NULL buffer. */
static void test_odd(void)
{
    struct trex_nrrd r;
    struct trex_err e;
    int rc = trex_nrrd_parse("x", 1, 1, NULL, &r, &e);
    CHECK(rc == -EINVAL && e.msg[0], "NULL name: rc %d", rc);
    rc = trex_nrrd_parse(NULL, 0, 1, "null.nrrd", &r, &e);
    CHECK(rc == -EINVAL && !strncmp(e.msg, "null.nrrd: ", 11), "NULL buf: rc %d %s", rc,
          e.msg);
    rc = trex_nrrd_parse(NULL, 5, 1, "null.nrrd", &r, &e);
    CHECK(rc == -EINVAL, "NULL buf with length: rc %d", rc);
}

int main(void)
{
    size_t n = sizeof cases / sizeof cases[0];
    for (size_t i = 0; i < n; i++)
        run_case(&cases[i]);
    test_types();
    test_long_name();
    test_odd();
    if (fails) {
        fprintf(stderr, "test_nrrd: %d check(s) failed\n", fails);
        return 1;
    }
    printf("test_nrrd: %zu header cases passed\n", n);
    return 0;
}
