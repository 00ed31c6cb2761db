/* The texture slicer behind the renderer table (trex_renderer.h): TRex's
 * own renderer.  Each brick is a 3D texture (R8 or R16, ghost voxels
 * included, so trilinear filtering is seamless across bricks), uploaded
 * once per brick and read position (prepare); a draw cuts the brick's own
 * box (not its ghost margin; with skipping, the boxes of its non-empty
 * macro-cells) with view-aligned planes at the globally fixed depths
 * k * step, so slices line up across bricks, and blends them back to
 * front (ONE, ONE_MINUS_SRC_ALPHA) into a float framebuffer the size of
 * the brick's footprint, read back as its premultiplied partial image.
 * Every brick of a frame uses one transform (the viewport places the
 * footprint), so points on a face two bricks share land on the same
 * pixels and GL's fill rule draws each once.
 *
 * Classification is the ray caster's: its opacity-corrected table as a
 * float texture (8-bit: at every 1/FINE of a code, read nearest; else
 * read with texelFetch and interpolated between codes as classify()
 * does).  Perspective: planar slices cross a ray at angle t to the view
 * direction every step / cos t, not every step; each fragment reads the
 * table corrected for that ratio (1 / cos t = |q| / z for its camera-
 * space point q; corr_build), so the opacity per unit length along every
 * ray is right (docs/SLICER.md gives the choice and its error).  Shading
 * and pre-integration are the ray caster's (value_grad, shade, segment);
 * early termination marks the pixels already opaque in front of a brick
 * in a stencil buffer.
 *
 * Threads: one GL context per render worker, all sharing the textures and
 * the tables of a root context made in create (each has programs of its
 * own: uniforms belong to the shared program object); each hook makes its
 * worker's context current and releases it before it returns. */
#include "gl_priv.h"
#include "trex_renderer.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define TF_W 256 /* the table texture's width: code q at (q % 256, q / 256) */
/* Perspective: the table corrected for step ratios from 1 to the view's
 * largest, CORR_DC apart (fewer where GL's texture height or CORR_NMAX
 * stops it); a fragment takes the nearest (docs/SLICER.md: its error). */
#define CORR_DC 0.002
#define CORR_NMAX 1024
#define CORR_BYTES (16u << 20) /* and at most 16 MiB */
/* 8-bit tables are read at every 1/16 of a code, nearest: one fetch, not
 * two and an interpolation (9 % fewer ms per frame on llvmpipe). */
#define TF_FINE 16

struct sl_corr {
    GLuint tex;              /* 0: none yet */
    double cmax;             /* the step ratio of its last block */
    uint32_t rows;           /* texture rows per ratio: ceil((n + 1) / 256) */
    uint32_t nblocks;        /* ratios */
};

/* The slices' uniforms: X(member, name in GLSL). */
#define SL_UNIFORMS(X)                                                                         \
    X(clip, "clip_from_vox") X(cam, "cam_from_vox") X(st_off, "st_off") X(wscale, "wscale")   \
    X(woff, "woff") X(prev_vox, "prev_vox") X(step, "step") X(vol, "vol") X(tf, "tf")         \
    X(pre, "pre") X(inv_sdims, "inv_sdims") X(gscale, "gscale") X(fwd, "fwd")                \
    X(cmax, "cmax") X(qscale, "qscale") X(qtop, "qtop") X(ratio, "ratio") X(ka, "ka")        \
    X(kd, "kd") X(ks, "ks") X(shin, "shin") X(plast, "plast") X(corr_k, "corr_k")            \
    X(corr_rows, "corr_rows") X(clipv, "clipv") X(nclip, "nclip") X(self, "self")          \
    X(fp0, "fp0") X(light, "light") X(headlight, "headlight") X(gmin, "gmin")                \
    X(ginv, "ginv") X(dvalue, "dvalue") X(gdepth, "gdepth") X(vhi, "vhi") X(pfine, "pfine")   \
    X(pcells, "pcells") X(pcbase, "pcbase")

/* A slice program, for one projection, and its uniforms. */
struct sl_prog {
    GLuint id;
#define SL_U_MEMBER(member, name) GLint u_##member;
    SL_UNIFORMS(SL_U_MEMBER)
#undef SL_U_MEMBER
};

struct sl_worker {
    void *ctx;
    /* programs of its own (uniforms are a program's state, and programs
     * are shared between the contexts): [0] orthographic, [1] perspective */
    struct sl_prog prog[2][2]; /* [bricks with missing voxels][perspective] */
    struct sl_prog face[2][2]; /* the cut faces' (clip planes), the same variants */
    GLuint fbo, color, vao, vbo, query;
    GLuint gtex;             /* embedded geometry: the footprint's depths */
    int32_t w, h;            /* the color texture's size */
    /* early termination: pixels already opaque in front of the brick are
     * marked in the stencil buffer from a mask texture, and no slice
     * fragment is shaded there */
    GLuint mask_prog, stencil, mask;
    GLint u_mask;
    int32_t mw, mh;          /* the mask texture's size */
    uint8_t *maskbuf;
    size_t maskcap;
    float *verts;            /* 3 floats (voxel coordinates) per vertex */
    GLint *first;
    GLsizei *count;
    size_t pcap;
    /* the boxes a draw slices: the brick's extent, or the runs of its
     * non-empty macro-cells (6 doubles each: lo, hi) and their slices */
    double *box;
    int64_t *bk;             /* first and last slice index per box */
    uint8_t *used;           /* per cell, while the boxes are made */
    size_t bcap;
};

struct slicer {
    struct trex_renderer_setup su;
    const struct trex_tf_table **tf;
    const struct trex_preint **pre; /* per table, when pre-integrating */
    struct trex_gl gl;
    const struct trex_glctx_ops *cops;
    void *root;
    pthread_mutex_t root_mu; /* the root context is current in one thread at a time */
    GLuint *tftex;           /* per table */
    struct trex_clip clip;   /* voxel coordinates (n 0: none) */
    float clipv[4 * TREX_CLIP_MAX];
    GLuint facetex;          /* the cut face's table (0: no face) */
    GLuint *pretex;          /* per table: T and K (pre-integration) */
    struct sl_corr *corr;    /* per table (under root_mu) */
    GLuint *retired;         /* corrected tables replaced, deleted at destroy */
    size_t nretired;
    int r16;                 /* upload 8-bit bricks as R16 (faster on llvmpipe) */
    unsigned fine;           /* entries per code of the tables read (table_image) */
    GLint maxdim;            /* largest image side */
    struct sl_worker *w;
    uint32_t ncells, ncell[3];
    char device[160];        /* where it draws: back end, GL renderer and version */
    atomic_ullong uploads, upload_bytes, slices;
};

struct sl_brick {
    GLuint tex;
    /* empty-space skipping: the macro-cells, as the ray caster keeps them */
    struct trex_cell_maps cells;
};

/* The shaders.  Positions are voxel coordinates (world = origin + p *
 * spacing); sc is the stored coordinate of the brick's payload (p - lo +
 * ghost), scp the stored coordinate of the sample before it on the same
 * ray (pre-integration: one step nearer the eye), cam the camera-space
 * point, wrel the world point minus the eye (shading's view direction). */
static const char *vs_src =
    "layout(location = 0) in vec3 vox;\n"
    "uniform mat4 clip_from_vox, cam_from_vox;\n"
    "uniform vec3 st_off, wscale, woff, prev_vox;\n"
    "uniform float step;\n"
    "uniform vec3 inv_sdims;\n"
    "out vec3 sc, scp, cam, wrel, tc;\n"
    "void main() {\n"
    "    gl_Position = clip_from_vox * vec4(vox, 1.0);\n"
    "    cam = (cam_from_vox * vec4(vox, 1.0)).xyz;\n"
    "    sc = vox + st_off;\n"
    "    tc = (sc + 0.5) * inv_sdims;\n"
    "    /* perspective: prev_vox is the eye, the point before is on the\n"
    "     * plane one step nearer; orthographic: one step along the view */\n"
    "#if PERSP\n"
    "    vec3 pv = vox - (vox - prev_vox) * (step / cam.z);\n"
    "#else\n"
    "    vec3 pv = vox - prev_vox;\n"
    "#endif\n"
    "    scp = pv + st_off;\n"
    "    wrel = vox * wscale + woff;\n"
    "}\n";

/* SHADE and PREINT are defined (0 or 1) before this text. */
static const char *fs_src =
    "uniform sampler3D vol;\n"
    "uniform sampler2D tf, pre;\n"
    "uniform vec3 inv_sdims, gscale, fwd;\n"
    "uniform ivec3 cmax;\n"
    "uniform float qscale, qtop, ratio, ka, kd, ks, shin;\n"
    "uniform int plast, corr_rows;\n"
    "uniform float corr_k;\n"
    "in vec3 sc, scp, cam, wrel, tc;\n"
    "out vec4 color;\n"
    "float value(vec3 s) { return texture(vol, (s + 0.5) * inv_sdims).r * qscale; }\n"
    "#if SHADE\n"
    "/* the value and gradient (per voxel) of the trilinear field at s, as the\n"
    " * ray caster's SAMPLE computes them, from the eight codes around s */\n"
    "float value_grad(vec3 s, out vec3 g) {\n"
    "    ivec3 i = min(ivec3(s), cmax);\n"
    "    vec3 f = s - vec3(i);\n"
    "#define V(x, y, z) (texelFetch(vol, i + ivec3(x, y, z), 0).r * qscale)\n"
    "    float v000 = V(0, 0, 0), v100 = V(1, 0, 0), v010 = V(0, 1, 0), v110 = V(1, 1, 0);\n"
    "    float v001 = V(0, 0, 1), v101 = V(1, 0, 1), v011 = V(0, 1, 1), v111 = V(1, 1, 1);\n"
    "    float a00 = v000 + f.x * (v100 - v000), a10 = v010 + f.x * (v110 - v010);\n"
    "    float a01 = v001 + f.x * (v101 - v001), a11 = v011 + f.x * (v111 - v011);\n"
    "    float b0 = a00 + f.y * (a10 - a00), b1 = a01 + f.y * (a11 - a01);\n"
    "    float dx0 = (v100 - v000) + f.y * ((v110 - v010) - (v100 - v000));\n"
    "    float dx1 = (v101 - v001) + f.y * ((v111 - v011) - (v101 - v001));\n"
    "    g = vec3(dx0 + f.z * (dx1 - dx0), (a10 - a00) + f.z * ((a11 - a01) - (a10 - a00)),\n"
    "             b1 - b0);\n"
    "    return b0 + f.z * (b1 - b0);\n"
    "}\n"
    "/* gradient opacity, then Blinn-Phong (a headlight, or the directional\n"
    " * light `light`), as the ray caster's shade() */\n"
    "uniform vec3 light;\n"
    "uniform int headlight;\n"
    "uniform float gmin, ginv, dvalue;\n"
    "vec4 shade(vec4 e, vec3 g) {\n"
    "    vec3 n = g * gscale;\n"
    "    float len2 = dot(n, n);\n"
    "    if (ginv > 0.0)\n"
    "        e *= clamp((sqrt(len2) * dvalue - gmin) * ginv, 0.0, 1.0);\n"
    "#if !LIT\n"
    "    return e;\n"
    "#else\n"
    "#if PERSP\n"
    "    vec3 d = normalize(wrel);\n"
    "#else\n"
    "    vec3 d = fwd;\n"
    "#endif\n"
    "    vec3 l = headlight != 0 ? d : light;\n"
    "    float ndl = len2 > 1e-12 ? abs(dot(n, l)) / sqrt(len2) : 1.0;\n"
    "    float ndh = headlight != 0 || !(len2 > 1e-12) ? ndl\n"
    "                                                 : abs(dot(n, normalize(light - d))) / sqrt(len2);\n"
    "    float lit = ka + kd * ndl, spec = ks * pow(ndh, shin) * e.a;\n"
    "    return vec4(e.rgb * lit + spec, e.a);\n"
    "#endif\n"
    "}\n"
    "#endif\n"
    "#if MISSING\n"
    "/* the ray caster's SAMPLE_MISSING: code 0 is missing; the valid corners'\n"
    " * weighted mean, missing (ok false) when their weights sum below one\n"
    " * half; the gradient with each missing corner at the sample's value */\n"
    "float value_m(vec3 s, out bool ok, out vec3 g) {\n"
    "    ivec3 i = min(ivec3(s), cmax);\n"
    "    vec3 f = s - vec3(i);\n"
    "    float v[8];\n"
    "    float wsum = 0.0, vsum = 0.0;\n"
    "    for (int c = 0; c < 8; c++) {\n"
    "        ivec3 o = ivec3(c & 1, (c >> 1) & 1, c >> 2);\n"
    "        v[c] = texelFetch(vol, i + o, 0).r * qscale;\n"
    "        vec3 w3 = mix(vec3(1.0) - f, f, vec3(o));\n"
    "        float w = w3.x * w3.y * w3.z;\n"
    "        if (v[c] != 0.0) { wsum += w; vsum += w * v[c]; }\n"
    "    }\n"
    "    ok = wsum >= 0.5;\n"
    "    float q = ok ? vsum / wsum : 0.0;\n"
    "    for (int c = 0; c < 8; c++)\n"
    "        v[c] = v[c] != 0.0 ? v[c] : q;\n"
    "    float a00 = v[0] + f.x * (v[1] - v[0]), a10 = v[2] + f.x * (v[3] - v[2]);\n"
    "    float a01 = v[4] + f.x * (v[5] - v[4]), a11 = v[6] + f.x * (v[7] - v[6]);\n"
    "    float b0 = a00 + f.y * (a10 - a00), b1 = a01 + f.y * (a11 - a01);\n"
    "    float dx0 = (v[1] - v[0]) + f.y * ((v[3] - v[2]) - (v[1] - v[0]));\n"
    "    float dx1 = (v[5] - v[4]) + f.y * ((v[7] - v[6]) - (v[5] - v[4]));\n"
    "    g = vec3(dx0 + f.z * (dx1 - dx0), (a10 - a00) + f.z * ((a11 - a01) - (a10 - a00)),\n"
    "             b1 - b0);\n"
    "    return q;\n"
    "}\n"
    "#endif\n"
    ;
/* The clip planes' and the embedded geometry's tests (a text of its own:
 * C99 strings stop at 4095). */
static const char *fs_test_src =
    "#if CLIP\n"
    "uniform vec4 clipv[6];\n"
    "uniform int nclip;\n"
    "uniform vec3 st_off;\n"
    "/* the stored coordinate s removed by a clip plane other than `self` */\n"
    "bool clipped(vec3 s, int self) {\n"
    "    vec3 vox = s - st_off;\n"
    "    for (int i = 0; i < nclip; i++)\n"
    "        if (i != self && dot(clipv[i].xyz, vox) > clipv[i].w)\n"
    "            return true;\n"
    "    return false;\n"
    "}\n"
    "#endif\n"
    "#if GEOM\n"
    "/* embedded geometry: is the sample (moved jit of a step along its ray)\n"
    " * at or behind the surface its pixel's ray meets (its distance along\n"
    " * the ray; the ray caster keeps the samples strictly in front) */\n"
    "uniform sampler2D gdepth;\n"
    "uniform float step;\n"
    "bool hidden(float jit) {\n"
    "#if PERSP\n"
    "    float t = length(cam) * (1.0 + jit * step / cam.z);\n"
    "#else\n"
    "    float t = cam.z + jit * step;\n"
    "#endif\n"
    "    return t >= texelFetch(gdepth, ivec2(gl_FragCoord.xy), 0).r;\n"
    "}\n"
    "#endif\n"
    ;
/* ... pre-integration, as trex_preint_segment_r (a text of its own) */
static const char *fs_pre_src =
    "#if PREINT\n"
    "uniform vec3 st_off, vhi; /* the volume's [0, dims - 1], stored coordinates */\n"
    "uniform float pfine;\n"
    "uniform int pcells, pcbase;\n"
    "/* The integral functions T and K (trex_preint) at fine node i: three\n"
    " * texels per node, j = 0 the float nearest (T, K), 1 what it leaves over,\n"
    " * 2 the increment to node i + 1, so that a difference keeps double's\n"
    " * digits; then from texel pcbase one per cell: tau, colour */\n"
    "vec4 P(int i, int j) { int x = 3 * i + j; return texelFetch(pre, ivec2(x % 768, x / 768), 0); }\n"
    "vec4 cell(int j) { int x = pcbase + j; return texelFetch(pre, ivec2(x % 768, x / 768), 0); }\n"
    "float alpha_of(float d) { return d < 1e-3 ? d * (1.0 - d * (0.5 - d / 6.0)) : 1.0 - exp(-d); }\n"
    "/* T and K at fine position u less those at u0 */\n"
    "vec4 rel(float u0, float u) {\n"
    "    int f = min(int(u0), pcells), b = min(int(u), pcells);\n"
    "    return (P(b, 0) - P(f, 0)) + (P(b, 1) - P(f, 1)) +\n"
    "           ((u - float(b)) * P(b, 2) - (u0 - float(f)) * P(f, 2));\n"
    "}\n"
    "/* where between ua and ub T - T(uf) first reaches t, as trex_preint's invert */\n"
    "float invert(float t, float uf, float ua, float ub, bool up) {\n"
    "    int lo = int(min(ua, ub)), hi = min(int(ceil(max(ua, ub))), pcells);\n"
    "    float u;\n"
    "    if (up) {\n"
    "        while (lo < hi) {\n"
    "            int m = (lo + hi) / 2;\n"
    "            if (rel(uf, float(m)).x >= t) hi = m; else lo = m + 1;\n"
    "        }\n"
    "        int i = max(lo - 1, 0);\n"
    "        float dT = P(i, 2).x;\n"
    "        u = float(i) + (dT > 0.0 ? (t - rel(uf, float(i)).x) / dT : 1.0);\n"
    "    } else {\n"
    "        while (lo < hi) {\n"
    "            int m = (lo + hi + 1) / 2;\n"
    "            if (rel(uf, float(m)).x <= t) lo = m; else hi = m - 1;\n"
    "        }\n"
    "        int i = min(lo, pcells - 1);\n"
    "        float dT = P(i, 2).x;\n"
    "        u = float(i) + (dT > 0.0 ? (t - rel(uf, float(i)).x) / dT : 0.0);\n"
    "    }\n"
    "    return clamp(u, min(ua, ub), max(ua, ub));\n"
    "}\n"
    "#endif\n";
static const char *fs_seg_src =
    "#if PREINT\n"
    "/* the premultiplied segment from code sf (front) to sb (back), r units long */\n"
    "vec4 segment(float sf, float sb, float r) {\n"
    "    float top = float(plast);\n"
    "    float uf = clamp(sf, 0.0, top) * pfine, ub = clamp(sb, 0.0, top) * pfine;\n"
    "    float len = abs(ub - uf), trans = 1.0, depth = 0.0;\n"
    "    vec3 C = vec3(0.0);\n"
    "    int last = pcells - 1;\n"
    "    if (len < 1e-6) {\n"
    "        vec4 c = cell(min(int(uf), last));\n"
    "        depth = r * c.x;\n"
    "        C = alpha_of(depth) * c.yzw;\n"
    "    } else if (abs(floor(ub) - floor(uf)) < float(PIECES)) {\n"
    "        bool up = ub > uf;\n"
    "        float lo = min(uf, ub), hi = max(uf, ub);\n"
    "        int j0 = min(int(lo), last), j1 = max(min(int(ceil(hi)) - 1, last), j0);\n"
    "        for (int k = 0; k <= j1 - j0; k++) {\n"
    "            int j = up ? j0 + k : j1 - k;\n"
    "            float w = (min(float(j + 1), hi) - max(float(j), lo)) / len;\n"
    "            if (!(w > 0.0))\n"
    "                continue;\n"
    "            vec4 c = cell(j);\n"
    "            float d = r * c.x * w, a = alpha_of(d);\n"
    "            C += trans * a * c.yzw;\n"
    "            trans *= 1.0 - a;\n"
    "            depth += d;\n"
    "        }\n"
    "    } else {\n"
    "        bool up = ub > uf;\n"
    "        float scale = r * pfine / len;\n"
    "        depth = abs(rel(uf, ub).x) * scale;\n"
    "        float D = min(depth, 40.0), ua = uf;\n"
    "        int np = clamp(int(ceil(D / PDEPTH)), 1, PIECES); /* trex_preint's pieces() */\n"
    "        float dd = D / float(np);\n"
    "        vec4 Ra = vec4(0.0);\n"
    "        for (int k = 1; k <= np && dd > 0.0; k++) {\n"
    "            float un = k == np && D == depth ? ub\n"
    "                : invert((up ? 1.0 : -1.0) * float(k) * dd / scale, uf, ua, ub, up);\n"
    "            vec4 Rn = rel(uf, un);\n"
    "            int ja = min(int(ua), last), jn = min(int(un), last);\n"
    "            vec3 col;\n"
    "            if (ja == jn || (up && un == float(jn) && jn == ja + 1) ||\n"
    "                (!up && ua == float(ja) && ja == jn + 1))\n"
    "                col = cell(up ? ja : jn).yzw;\n"
    "            else {\n"
    "                vec4 d4 = abs(Rn - Ra);\n"
    "                col = d4.x > 0.0 ? min(d4.yzw / d4.x, vec3(1.0)) : vec3(0.0);\n"
    "            }\n"
    "            float a = alpha_of(dd);\n"
    "            C += trans * a * col;\n"
    "            trans *= 1.0 - a;\n"
    "            ua = un;\n"
    "            Ra = Rn;\n"
    "        }\n"
    "    }\n"
    "    float a = alpha_of(depth);\n"
    "    if (!(a > 0.0))\n"
    "        return vec4(0.0);\n"
    "    a = min(a, 1.0);\n"
    "    return vec4(clamp(C, 0.0, a), a);\n"
    "}\n"
    "/* the fraction of the step D from S (inside) that stays in the volume */\n"
    "float inside(vec3 S, vec3 D) {\n"
    "    float t = 1.0;\n"
    "    for (int a = 0; a < 3; a++)\n"
    "        if (D[a] > 0.0)\n"
    "            t = min(t, (vhi[a] - S[a]) / D[a]);\n"
    "        else if (D[a] < 0.0)\n"
    "            t = min(t, (st_off[a] - S[a]) / D[a]);\n"
    "    return max(t, 0.0);\n"
    "}\n"
    "#endif\n";

/* ... the classification and main (a second text: C99 strings stop at 4095) */
static const char *fs_cls_src =
    "#if !PREINT\n"
    "/* the ray caster's classify(): the two codes around q, interpolated (8-bit:\n"
    " * the table at every 1 / FINE of a code, the nearest) */\n"
    "vec4 classify(float q, int row) {\n"
    "#if FINE > 1\n"
    "    int qf = int(clamp(q, 0.0, qtop) * float(FINE) + 0.5);\n"
    "    return texelFetch(tf, ivec2(qf & 255, (qf >> 8) + row), 0);\n"
    "#endif\n"
    "    q = clamp(q, 0.0, qtop);\n"
    "    int qi = int(q);\n"
    "    float fq = q - float(qi);\n"
    "    vec4 a = texelFetch(tf, ivec2(qi & 255, (qi >> 8) + row), 0);\n"
    "    vec4 b = texelFetch(tf, ivec2((qi + 1) & 255, ((qi + 1) >> 8) + row), 0);\n"
    "    return a + fq * (b - a);\n"
    "}\n"
    "#endif\n"
    "#if !FACE\n"
    "#if JITTER\n"
    "uniform ivec2 fp0;\n"
    "#endif\n"
    "void main() {\n"
    "#if JITTER\n"
    "    /* trex_jitter of the image pixel: the sample (and the one before)\n"
    "     * that much of a step further along the ray, as the ray caster's */\n"
    "    vec2 px = floor(gl_FragCoord.xy) + vec2(fp0);\n"
    "    float jit = fract(52.9829189 * fract(0.06711056 * px.x + 0.00583715 * px.y));\n"
    "    vec3 S = sc + (sc - scp) * jit, SP = scp + (sc - scp) * jit;\n"
    "    vec3 TC = (S + 0.5) * inv_sdims;\n"
    "#else\n"
    "    vec3 S = sc, SP = scp, TC = tc;\n"
    "#endif\n"
    "#if CLIP\n"
    "    if (clipped(S, -1))\n"
    "        discard;\n"
    "#endif\n"
    "#if GEOM\n"
    "#if JITTER\n"
    "    if (hidden(jit))\n"
    "#else\n"
    "    if (hidden(0.0))\n"
    "#endif\n"
    "        discard;\n"
    "#endif\n"
    "#if BLEND\n"
    "    /* a projection: the value, for the blend equation to keep (mip: max;\n"
    "     * minip: max of its negative; average: the sum and the count) */\n"
    "#if MISSING\n"
    "    vec3 g;\n"
    "    bool ok;\n"
    "    float q = value_m(S, ok, g);\n"
    "    if (!ok)\n"
    "        discard;\n"
    "#else\n"
    "    float q = texture(vol, TC).r * qscale;\n"
    "#endif\n"
    "    color = BLEND == 2 ? vec4(-q, 0.0, 0.0, 1.0) : vec4(q, BLEND == 3 ? 1.0 : 0.0, 0.0, 1.0);\n"
    "#else\n"
    "    /* planar slices: a step of |cam| / cam.z steps along this ray */\n"
    "#if PERSP\n"
    "    float corr = length(cam) / cam.z;\n"
    "#else\n"
    "    float corr = 1.0;\n"
    "#endif\n"
    "#if MISSING\n"
    "    vec3 g;\n"
    "    bool ok;\n"
    "    float q = value_m(S, ok, g);\n"
    "    if (!ok) {\n"
    "        color = vec4(0.0);\n"
    "        return;\n"
    "    }\n"
    "#elif SHADE\n"
    "    vec3 g;\n"
    "    float q = value_grad(S, g);\n"
    "#else\n"
    "    float q = texture(vol, TC).r * qscale;\n"
    "#endif\n"
    "#if PREINT\n"
    "    /* the segment from the sample before; the ray's first in the volume\n"
    "     * from where it enters, its last on to where it leaves (or meets a\n"
    "     * surface), as the ray caster's */\n"
    "    vec3 D = S - SP;\n"
    "    float fin = inside(S, -D), fout = inside(S, D);\n"
    "#if GEOM && PERSP\n"
    "    fout = min(fout, max((texelFetch(gdepth, ivec2(gl_FragCoord.xy), 0).r / length(cam) - 1.0) *\n"
    "                         cam.z / step - JIT, 0.0));\n"
    "#elif GEOM\n"
    "    fout = min(fout, max((texelFetch(gdepth, ivec2(gl_FragCoord.xy), 0).r - cam.z) / step - JIT, 0.0));\n"
    "#endif\n"
    "#if MISSING\n"
    "    vec3 gp;\n"
    "    bool okp, okt = true;\n"
    "    float qp = value_m(S - D * fin, okp, gp), qt = fout < 1.0 ? value_m(S + D * fout, okt, gp) : q;\n"
    "#else\n"
    "    bool okp = true, okt = true;\n"
    "    float qp = value(S - D * fin), qt = fout < 1.0 ? value(S + D * fout) : q;\n"
    "#endif\n"
    "    vec4 e = okp ? segment(qp, q, ratio * corr * fin) : vec4(0.0);\n"
    "    if (fout < 1.0 && okt)\n"
    "        e += (1.0 - e.a) * segment(q, qt, ratio * corr * fout);\n"
    "#else\n"
    "    /* perspective: the table corrected for the nearest of its step\n"
    "     * ratios to corr (orthographic: the table, row 0) */\n"
    "    vec4 e = classify(q, int((corr - 1.0) * corr_k + 0.5) * corr_rows);\n"
    "#endif\n"
    "#if SHADE\n"
    "    if (e.a > 0.0)\n"
    "        e = shade(e, g);\n"
    "#endif\n"
    "    color = e;\n"
    "#endif\n"
    "}\n"
    "#endif\n";

/* The cut face of clip plane `self`: the data's trilinear value on it
 * (from the eight codes, as the ray caster's SAMPLE, not the texture
 * unit's filter) through the face's table, opacity as given. */
static const char *fs_face_src =
    "#if FACE\n"
    "uniform int self;\n"
    "void main() {\n"
    "    if (clipped(sc, self))\n"
    "        discard;\n"
    "#if GEOM\n"
    "    if (hidden(0.0))\n"
    "        discard;\n"
    "#endif\n"
    "#if MISSING\n"
    "    vec3 g;\n"
    "    bool ok;\n"
    "    float q = value_m(sc, ok, g);\n"
    "    if (!ok)\n"
    "        discard;\n"
    "#else\n"
    "    ivec3 i = min(ivec3(sc), cmax);\n"
    "    vec3 f = sc - vec3(i);\n"
    "#define W(x, y, z) (texelFetch(vol, i + ivec3(x, y, z), 0).r * qscale)\n"
    "    float a00 = mix(W(0, 0, 0), W(1, 0, 0), f.x), a10 = mix(W(0, 1, 0), W(1, 1, 0), f.x);\n"
    "    float a01 = mix(W(0, 0, 1), W(1, 0, 1), f.x), a11 = mix(W(0, 1, 1), W(1, 1, 1), f.x);\n"
    "    float q = mix(mix(a00, a10, f.y), mix(a01, a11, f.y), f.z);\n"
    "#endif\n"
    "    color = classify(q, 0);\n"
    "}\n"
    "#endif\n";

/* The occlusion mask: one triangle over the whole viewport that keeps
 * the fragments whose pixel the mask marks (each then sets the stencil). */
static const char *mask_vs_src =
    "void main() {\n"
    "    gl_Position = vec4(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID >> 1) * 4 - 1),\n"
    "                       0.0, 1.0);\n"
    "}\n";
static const char *mask_fs_src =
    "uniform sampler2D mask;\n"
    "out vec4 color;\n"
    "void main() {\n"
    "    if (texelFetch(mask, ivec2(gl_FragCoord.xy), 0).r < 0.5)\n"
    "        discard;\n"
    "    color = vec4(0.0);\n"
    "}\n";

/* ---- contexts ------------------------------------------------------------ */

static int bind(struct slicer *s, void *ctx, struct trex_err *e)
{
    if (s->cops->make_current(ctx) < 0)
        return trex_err_set(e, -EIO, "slicer: cannot make the %s context current",
                            s->cops->name);
    return 0;
}

static void unbind(struct slicer *s) { s->cops->make_current(NULL); }

static int gl_check(struct slicer *s, const char *what, struct trex_err *e)
{
    GLenum err = s->gl.GetError();
    if (err == GL_NO_ERROR)
        return 0;
    while (s->gl.GetError() != GL_NO_ERROR)
        ;
    return trex_err_set(e, err == GL_OUT_OF_MEMORY ? -ENOMEM : -EIO,
                        "slicer: %s: GL error 0x%04x", what, err);
}

/* A shader of the texts head, src[0], src[1], ... (NULL-terminated, at
 * most 6). */
static GLuint shader(struct slicer *s, GLenum kind, const char *head, const char *const *src,
                     struct trex_err *e)
{
    const struct trex_gl *gl = &s->gl;
    GLuint sh = gl->CreateShader(kind);
    const char *parts[8] = {head};
    GLsizei n = 1;
    while (n < 8 && src[n - 1])
        parts[n] = src[n - 1], n++;
    gl->ShaderSource(sh, n, parts, NULL);
    gl->CompileShader(sh);
    GLint ok = 0;
    gl->GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[512] = "";
        gl->GetShaderInfoLog(sh, sizeof log, NULL, log);
        log[strcspn(log, "\n")] = 0;
        trex_err_set(e, -EIO, "slicer: compiling its %s shader: %s",
                     kind == GL_VERTEX_SHADER ? "vertex" : "fragment", log);
        gl->DeleteShader(sh);
        return 0;
    }
    return sh;
}

/* A program of the vertex and fragment texts (each after its head), in
 * the current context; 0 with e set on failure. */
static GLuint link(struct slicer *s, const char *vhead, const char *vsrc, const char *fhead,
                   const char *const *fsrc, struct trex_err *e)
{
    const struct trex_gl *gl = &s->gl;
    const char *vparts[] = {vsrc, NULL};
    GLuint vs = shader(s, GL_VERTEX_SHADER, vhead, vparts, e),
           fs = vs ? shader(s, GL_FRAGMENT_SHADER, fhead, fsrc, e) : 0;
    if (!vs || !fs) {
        if (vs)
            gl->DeleteShader(vs);
        return 0;
    }
    GLuint prog = gl->CreateProgram();
    gl->AttachShader(prog, vs);
    gl->AttachShader(prog, fs);
    gl->LinkProgram(prog);
    gl->DeleteShader(vs);
    gl->DeleteShader(fs);
    GLint ok = 0;
    gl->GetProgramiv(prog, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[512] = "";
        gl->GetProgramInfoLog(prog, sizeof log, NULL, log);
        log[strcspn(log, "\n")] = 0;
        trex_err_set(e, -EIO, "slicer: linking its program: %s", log);
        gl->DeleteProgram(prog);
        return 0;
    }
    return prog;
}

/* A worker's programs (its context current): the slices', built for the
 * run's shading, classification and clip planes, one per projection (and
 * for bricks with missing voxels, where the store has them); the cut
 * faces', where the planes have one; and the occlusion mask's. */
static int program(struct slicer *s, struct sl_worker *w, struct trex_err *e)
{
    const struct trex_gl *gl = &s->gl;
    const char *v330 = "#version 330 core\n";
    int proj = s->su.quality->blend != TREX_BLEND_COMPOSITE;
    for (int k = 0; k < 8; k++) {
        int persp = k & 1, miss = (k >> 1) & 1, face = k >> 2;
        if ((miss && !s->su.missing) || (face && !s->facetex))
            continue;
        struct sl_prog *pr = face ? &w->face[miss][persp] : &w->prog[miss][persp];
        char head[320];
        snprintf(head, sizeof head,
                 "%s#define SHADE %d\n#define PREINT %d\n#define PERSP %d\n#define FINE %u\n"
                 "#define PIECES %d\n#define PDEPTH %.17g\n#define JIT %s\n"
                 "#define MISSING %d\n#define CLIP %d\n#define FACE %d\n#define BLEND %d\n"
                 "#define JITTER %d\n#define LIT %d\n#define GEOM %d\n",
                 v330, !face && !proj && (s->su.quality->shade || s->su.quality->gmax > 0),
                 !face && !proj && s->su.quality->preint != 0, persp, s->fine,
                 TREX_PREINT_PIECES, TREX_PREINT_DEPTH, s->su.quality->jitter ? "jit" : "0.0", miss,
                 s->clip.n > 0, face, face ? 0 : (int)s->su.quality->blend,
                 !face && s->su.quality->jitter != 0, s->su.quality->shade != 0,
                 s->su.geometry != 0);
        const char *fparts[] = {fs_src,     fs_test_src, fs_pre_src, fs_seg_src,
                                fs_cls_src, fs_face_src, NULL};
        if (!(pr->id = link(s, head, vs_src, head, fparts, e)))
            return -EIO;
#define SL_U_LOOKUP(member, name) pr->u_##member = gl->GetUniformLocation(pr->id, name);
        SL_UNIFORMS(SL_U_LOOKUP)
#undef SL_U_LOOKUP
    }
    const char *mparts[] = {mask_fs_src, NULL};
    if (!(w->mask_prog = link(s, v330, mask_vs_src, v330, mparts, e)))
        return -EIO;
    w->u_mask = gl->GetUniformLocation(w->mask_prog, "mask");
    return 0;
}

/* The table a fragment reads (premultiplied RGBA, 256 entries per
 * texture row) for table tab: nb blocks of *rows rows, block r corrected
 * for the step ratio 1 + r (cmax - 1) / (nb - 1) (nb 1: uncorrected).
 * With fine > 1 a block holds the table at every 1 / fine of a code,
 * (n - 1) fine + 1 entries (trex_tf_table.frgba, the ray caster's), read
 * nearest (one fetch); else its n + 1 entries, interpolated.
 * NULL when out of memory. */
static float *table_image(const struct trex_tf_table *tab, unsigned fine, double cmax, uint32_t nb,
                          uint32_t *rows)
{
    uint32_t ent = fine > 1 ? (tab->n - 1) * fine + 1 : tab->n + 1;
    *rows = (ent + TF_W - 1) / TF_W;
    float *img = calloc((size_t)*rows * nb * TF_W * 4, sizeof *img);
    for (uint32_t r = 0; img && r < nb; r++) {
        double c = nb > 1 ? 1 + r * (cmax - 1) / (nb - 1) : 1;
        for (uint32_t i = 0; i < ent; i++) {
            /* fine: the ray caster's fine table (trex_tf_table.frgba) */
            const float *in = (fine > 1 ? tab->frgba : tab->rgba) + 4 * (size_t)i;
            float *o = img + 4 * ((size_t)r * *rows * TF_W + i);
            double a = in[3], f = c > 1 && a > 0 && a < 1 ? trex_opacity_correct(a, c) / a : 1;
            for (int ch = 0; ch < 4; ch++)
                o[ch] = (float)(in[ch] * f);
        }
    }
    return img;
}

/* The tables, in the root context (current). */
static int root_objects(struct slicer *s, struct trex_err *e)
{
    const struct trex_gl *gl = &s->gl;
    /* the largest image: a framebuffer side and a viewport side */
    GLint vp[2] = {0, 0};
    gl->GetIntegerv(GL_MAX_TEXTURE_SIZE, &s->maxdim);
    gl->GetIntegerv(GL_MAX_VIEWPORT_DIMS, vp);
    s->maxdim = vp[0] < s->maxdim ? vp[0] : s->maxdim;
    s->maxdim = vp[1] < s->maxdim ? vp[1] : s->maxdim;
    /* the classification tables: n + 1 premultiplied RGBA entries each */
    s->tftex = calloc(s->su.ntables ? s->su.ntables : 1, sizeof *s->tftex);
    s->pretex = calloc(s->su.ntables ? s->su.ntables : 1, sizeof *s->pretex);
    s->corr = calloc(s->su.ntables ? s->su.ntables : 1, sizeof *s->corr);
    if (!s->tftex || !s->pretex || !s->corr)
        return trex_err_set(e, -ENOMEM, "out of memory");
    gl->GenTextures((GLsizei)s->su.ntables, s->tftex);
    if (s->pre)
        gl->GenTextures((GLsizei)s->su.ntables, s->pretex);
    for (unsigned t = 0; t < s->su.ntables; t++) {
        uint32_t rows;
        float *img = table_image(s->tf[t], s->fine, 1, 1, &rows);
        if (!img)
            return trex_err_set(e, -ENOMEM, "out of memory");
        gl->BindTexture(GL_TEXTURE_2D, s->tftex[t]);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        gl->TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, TF_W, (GLsizei)rows, 0, GL_RGBA, GL_FLOAT,
                       img);
        free(img);
    }
    /* the cut face's table, uncorrected (a surface) */
    if (s->clip.n && s->su.clip_face) {
        uint32_t rows;
        float *img = table_image(s->su.clip_face, s->fine, 1, 1, &rows);
        if (!img)
            return trex_err_set(e, -ENOMEM, "out of memory");
        gl->GenTextures(1, &s->facetex);
        gl->BindTexture(GL_TEXTURE_2D, s->facetex);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        gl->TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, TF_W, (GLsizei)rows, 0, GL_RGBA, GL_FLOAT,
                       img);
        free(img);
    }
    /* pre-integration: T and K of each fine node as three RGBA texels (the
     * float nearest, the rest, the increment to the next node), then each
     * cell's tau and colour, 768 texels per row */
    for (unsigned t = 0; s->pre && t < s->su.ntables; t++) {
        const struct trex_preint *pr = s->pre[t];
        size_t nodes = (size_t)pr->ncell + 1, texels = 3 * nodes + pr->ncell;
        size_t rows = (texels + 767) / 768;
        float *img = calloc(rows * 768 * 4, sizeof *img);
        if (!img)
            return trex_err_set(e, -ENOMEM, "out of memory");
        for (size_t q = 0; q < nodes; q++) {
            float *px = img + 12 * q;
            for (int c = 0; c < 4; c++) {
                double v = c ? pr->K[3 * q + c - 1] : pr->T[q];
                double next = q + 1 < nodes ? (c ? pr->K[3 * (q + 1) + c - 1] : pr->T[q + 1]) : v;
                px[c] = (float)v;
                px[4 + c] = (float)(v - (double)px[c]);
                px[8 + c] = (float)(next - v);
            }
        }
        for (size_t j = 0; j < pr->ncell; j++)
            for (int c = 0; c < 4; c++)
                img[4 * (3 * nodes + j) + c] = (float)pr->cell[4 * j + c];
        gl->BindTexture(GL_TEXTURE_2D, s->pretex[t]);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        gl->TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, 768, (GLsizei)rows, 0, GL_RGBA, GL_FLOAT, img);
        free(img);
    }
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->Finish();
    return gl_check(s, "making the tables", e);
}

/* A worker's framebuffer, vertex array and query, in its context
 * (current). */
static int worker_objects(struct slicer *s, struct sl_worker *w, struct trex_err *e)
{
    const struct trex_gl *gl = &s->gl;
    int rc = program(s, w, e);
    if (rc < 0)
        return rc;
    gl->GenFramebuffers(1, &w->fbo);
    gl->GenTextures(1, &w->color);
    gl->GenVertexArrays(1, &w->vao);
    gl->GenBuffers(1, &w->vbo);
    gl->GenQueries(1, &w->query);
    gl->GenRenderbuffers(1, &w->stencil);
    gl->GenTextures(1, &w->mask);
    gl->BindVertexArray(w->vao);
    gl->BindBuffer(GL_ARRAY_BUFFER, w->vbo);
    gl->VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), NULL);
    gl->EnableVertexAttribArray(0);
    return gl_check(s, "making a worker's framebuffer", e);
}

static void sl_destroy(void *ctx)
{
    struct slicer *s = ctx;
    if (!s)
        return;
    for (unsigned i = 0; s->w && i < s->su.threads; i++) {
        struct sl_worker *w = &s->w[i];
        if (w->ctx && s->cops->make_current(w->ctx) == 0) {
            s->gl.DeleteFramebuffers(1, &w->fbo);
            s->gl.DeleteTextures(1, &w->color);
            s->gl.DeleteVertexArrays(1, &w->vao);
            s->gl.DeleteBuffers(1, &w->vbo);
            s->gl.DeleteQueries(1, &w->query);
            s->gl.DeleteRenderbuffers(1, &w->stencil);
            s->gl.DeleteTextures(1, &w->mask);
            if (w->gtex)
                s->gl.DeleteTextures(1, &w->gtex);
            for (int k = 0; k < 4; k++) {
                if (w->prog[k >> 1][k & 1].id)
                    s->gl.DeleteProgram(w->prog[k >> 1][k & 1].id);
                if (w->face[k >> 1][k & 1].id)
                    s->gl.DeleteProgram(w->face[k >> 1][k & 1].id);
            }
            if (w->mask_prog)
                s->gl.DeleteProgram(w->mask_prog);
            unbind(s);
        }
        if (w->ctx)
            s->cops->destroy(w->ctx);
        free(w->verts);
        free(w->first);
        free(w->count);
        free(w->box);
        free(w->maskbuf);
        free(w->bk);
        free(w->used);
    }
    if (s->root && s->cops->make_current(s->root) == 0) {
        if (s->tftex)
            s->gl.DeleteTextures((GLsizei)s->su.ntables, s->tftex);
        if (s->facetex)
            s->gl.DeleteTextures(1, &s->facetex);
        if (s->pre && s->pretex)
            s->gl.DeleteTextures((GLsizei)s->su.ntables, s->pretex);
        for (unsigned t = 0; s->corr && t < s->su.ntables; t++)
            if (s->corr[t].tex)
                s->gl.DeleteTextures(1, &s->corr[t].tex);
        if (s->nretired)
            s->gl.DeleteTextures((GLsizei)s->nretired, s->retired);
        unbind(s);
    }
    if (s->root)
        s->cops->destroy(s->root);
    pthread_mutex_destroy(&s->root_mu);
    free(s->tftex);
    free(s->pretex);
    free(s->corr);
    free(s->retired);
    free(s->w);
    free(s->tf);
    free(s->pre);
    free(s);
}

static int sl_create(const struct trex_renderer_setup *su, void **ctx, struct trex_err *e)
{
    struct slicer *s = calloc(1, sizeof *s);
    if (!s)
        return trex_err_set(e, -ENOMEM, "out of memory");
    pthread_mutex_init(&s->root_mu, NULL);
    s->su = *su;
    s->tf = malloc(sizeof *s->tf * (su->ntables ? su->ntables : 1));
    s->w = calloc(su->threads ? su->threads : 1, sizeof *s->w);
    if (su->quality->preint && !(s->pre = malloc(sizeof *s->pre * (su->ntables ? su->ntables : 1)))) {
        sl_destroy(s);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    if (!s->tf || !s->w) {
        sl_destroy(s);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    for (unsigned t = 0; t < su->ntables; t++) {
        s->tf[t] = su->tf[t];
        if (s->pre)
            s->pre[t] = su->pre[t];
    }
    s->su.tf = s->tf;
    s->su.pre = s->pre;
    if (su->clip)
        s->clip = *su->clip;
    s->su.clip = NULL; /* s->clip is the copy */
    for (unsigned i = 0; i < s->clip.n; i++)
        for (int c = 0; c < 4; c++)
            s->clipv[4 * i + c] = (float)s->clip.plane[i][c];
    s->ncells = trex_cells_count(su->sdims, su->ghost, s->ncell);
    s->fine = TF_FINE;
    for (unsigned t = 0; t < su->ntables; t++)
        if (su->tf[t]->n > 256 || su->tf[t]->n < 2 || su->tf[t]->fine != TF_FINE)
            s->fine = 1;
    int rc = trex_gl_choose(&s->cops, &s->gl, e);
    char why[256] = "";
    if (rc == 0 && !(s->root = s->cops->create(NULL, why, sizeof why)))
        rc = trex_err_set(e, -ENOSYS, "slicer: %s", why);
    if (rc == 0 && (rc = bind(s, s->root, e)) == 0) {
        const char *r = (const char *)s->gl.GetString(GL_RENDERER);
        const char *v = (const char *)s->gl.GetString(GL_VERSION);
        snprintf(s->device, sizeof s->device, "%s: %s, OpenGL %s", s->cops->device(),
                 r ? r : "?", v ? v : "?");
        /* llvmpipe filters R16 textures faster than R8 ones (docs/SLICER.md) */
        s->r16 = r && strstr(r, "llvmpipe") != NULL && !getenv("TREX_SLICER_R8");
        rc = root_objects(s, e);
        unbind(s);
    }
    for (unsigned i = 0; rc == 0 && i < su->threads; i++) {
        struct sl_worker *w = &s->w[i];
        if (!(w->ctx = s->cops->create(s->root, why, sizeof why)))
            rc = trex_err_set(e, -ENOSYS, "slicer: %s", why);
        else if ((rc = bind(s, w->ctx, e)) == 0) {
            rc = worker_objects(s, w, e);
            unbind(s);
        }
    }
    if (rc < 0) {
        sl_destroy(s);
        return rc;
    }
    *ctx = s;
    return 0;
}

/* ---- bricks ----------------------------------------------------------------- */

static int sl_prepare(void *ctx, unsigned worker, const struct trex_brick_data *b, void **state,
                      struct trex_err *e)
{
    struct slicer *s = ctx;
    const struct trex_gl *gl = &s->gl;
    struct sl_brick *st = *state;
    if (!st) {
        if (!(st = calloc(1, sizeof *st)))
            return trex_err_set(e, -ENOMEM, "out of memory");
        *state = st;
    }
    int rc = bind(s, s->w[worker].ctx, e);
    if (rc < 0)
        return rc;
    GLenum fmt = b->vbytes == 2 || s->r16 ? GL_R16 : GL_R8, type = b->vbytes == 2 ? GL_UNSIGNED_SHORT : GL_UNSIGNED_BYTE;
    int fresh = !st->tex;
    if (fresh)
        gl->GenTextures(1, &st->tex);
    gl->BindTexture(GL_TEXTURE_3D, st->tex);
    gl->PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    if (fresh) {
        gl->TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        gl->TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        gl->TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        gl->TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
        gl->TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
        gl->TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, 0);
        gl->TexImage3D(GL_TEXTURE_3D, 0, (GLint)fmt, (GLsizei)b->sdims[0], (GLsizei)b->sdims[1],
                       (GLsizei)b->sdims[2], 0, GL_RED, type, b->data);
    } else {
        gl->TexSubImage3D(GL_TEXTURE_3D, 0, 0, 0, 0, (GLsizei)b->sdims[0], (GLsizei)b->sdims[1],
                          (GLsizei)b->sdims[2], GL_RED, type, b->data);
    }
    gl->BindTexture(GL_TEXTURE_3D, 0);
    gl->Finish(); /* another worker's context may draw it next */
    rc = gl_check(s, "uploading a brick", e);
    unbind(s);
    if (rc == 0 && s->su.quality->skip && !s->pre &&
        trex_cell_maps_update(&st->cells, b->data, s->su.sdims, s->su.ghost, b->vbytes,
                              s->su.ntables, s->tf, NULL) < 0)
        return trex_err_set(e, -ENOMEM, "out of memory");
    atomic_fetch_add(&s->uploads, 1);
    atomic_fetch_add(&s->upload_bytes,
                     (unsigned long long)b->sdims[0] * b->sdims[1] * b->sdims[2] * b->vbytes);
    return rc;
}

static void sl_release(void *ctx, void *state)
{
    struct slicer *s = ctx;
    struct sl_brick *st = state;
    if (!st)
        return;
    if (st->tex) {
        pthread_mutex_lock(&s->root_mu);
        if (s->cops->make_current(s->root) == 0) {
            s->gl.DeleteTextures(1, &st->tex);
            unbind(s);
        }
        pthread_mutex_unlock(&s->root_mu);
    }
    trex_cell_maps_free(&st->cells);
    free(st);
}

/* ---- slices -------------------------------------------------------------------- */

/* The polygon where the plane at depth z (depth(p) = n . p + d0 for voxel
 * coordinates p) cuts the box [lo, hi]: up to 6 points into out (3 each),
 * in order around the polygon as seen along the view (su, sv: the screen
 * axes in voxel coordinates).  Each point is computed from its edge's
 * lower corner, so two boxes sharing a face share the points on it. */
static int slice_polygon(const double lo[3], const double hi[3], const double n[3], double d0,
                         const double su[3], const double sv[3], double z, float *out)
{
    static const int edges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                     {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    double c[8][3], dep[8];
    for (int i = 0; i < 8; i++) {
        dep[i] = d0;
        for (int a = 0; a < 3; a++) {
            c[i][a] = (i >> a) & 1 ? hi[a] : lo[a];
            dep[i] += n[a] * c[i][a];
        }
    }
    double p[12][3], ang[12];
    int np = 0;
    for (int k = 0; k < 12; k++) {
        int i = edges[k][0], j = edges[k][1];
        double da = dep[i], db = dep[j];
        if (!((da <= z && z < db) || (db <= z && z < da)))
            continue;
        double t = (z - da) / (db - da);
        double q[3];
        for (int a = 0; a < 3; a++)
            q[a] = c[i][a] + t * (c[j][a] - c[i][a]);
        int dup = 0;
        for (int m = 0; m < np && !dup; m++)
            dup = q[0] == p[m][0] && q[1] == p[m][1] && q[2] == p[m][2];
        if (!dup) {
            memcpy(p[np], q, sizeof q);
            np++;
        }
    }
    if (np < 3)
        return 0;
    double cu = 0, cv = 0;
    for (int m = 0; m < np; m++)
        for (int a = 0; a < 3; a++)
            cu += su[a] * p[m][a] / np, cv += sv[a] * p[m][a] / np;
    for (int m = 0; m < np; m++) {
        double u = -cu, v = -cv;
        for (int a = 0; a < 3; a++)
            u += su[a] * p[m][a], v += sv[a] * p[m][a];
        ang[m] = atan2(v, u);
    }
    for (int m = 1; m < np; m++) /* insertion sort by angle */
        for (int k = m; k > 0 && ang[k] < ang[k - 1]; k--) {
            double t = ang[k];
            ang[k] = ang[k - 1], ang[k - 1] = t;
            for (int a = 0; a < 3; a++) {
                t = p[k][a];
                p[k][a] = p[k - 1][a], p[k - 1][a] = t;
            }
        }
    for (int m = 0; m < np; m++)
        for (int a = 0; a < 3; a++)
            out[3 * m + a] = (float)p[m][a];
    return np;
}

/* The boxes to slice, into w->box: the extent [blo, bhi] when empty is
 * NULL; else the non-empty macro-cells of the brick (cell c spans voxel
 * coordinates lo + c * TREX_CELL to the next cell's, or bhi), merged
 * greedily into boxes along x, then y, then z.  Slices through empty
 * cells have no opacity (trex_cells_classify), so leaving them out
 * changes nothing but the fragments.  The number of boxes, or -ENOMEM. */
static int64_t boxes(struct sl_worker *w, const struct slicer *s, const uint32_t lo[3],
                     const double blo[3], const double bhi[3], const uint8_t *empty)
{
    size_t need = empty ? s->ncells : 1;
    if (need > w->bcap) {
        double *bx = realloc(w->box, need * 6 * sizeof *bx);
        if (bx)
            w->box = bx;
        int64_t *bk = realloc(w->bk, need * 2 * sizeof *bk);
        if (bk)
            w->bk = bk;
        uint8_t *u = realloc(w->used, need);
        if (u)
            w->used = u;
        if (!bx || !bk || !u)
            return -ENOMEM;
        w->bcap = need;
    }
    if (!empty) {
        memcpy(w->box, blo, 3 * sizeof *blo);
        memcpy(w->box + 3, bhi, 3 * sizeof *bhi);
        return 1;
    }
    /* the cells that meet the extent (the last brick on an axis has fewer
     * interior voxels than the stored layout's cells cover: the cells past
     * its extent hold padding, which no sample reads) */
    const uint32_t *nn = s->ncell;
    uint32_t n[3];
    for (int a = 0; a < 3; a++) {
        double span = bhi[a] - (double)lo[a];
        n[a] = span > 0 ? (uint32_t)ceil(span / TREX_CELL) : 0;
        n[a] = n[a] > nn[a] ? nn[a] : n[a];
        n[a] = n[a] ? n[a] : 1; /* a flat extent: its one cell (no slices cut it) */
    }
#define CELL(x, y, z) (((size_t)(z) * nn[1] + (y)) * nn[0] + (x))
#define FREE(x, y, z) (!empty[CELL(x, y, z)] && !w->used[CELL(x, y, z)])
    memset(w->used, 0, s->ncells);
    int64_t nb = 0;
    for (uint32_t z = 0; z < n[2]; z++)
        for (uint32_t y = 0; y < n[1]; y++)
            for (uint32_t x = 0; x < n[0]; x++) {
                if (!FREE(x, y, z))
                    continue;
                uint32_t x1 = x + 1, y1 = y + 1, z1 = z + 1;
                while (x1 < n[0] && FREE(x1, y, z))
                    x1++;
                for (int ok = 1; ok && y1 < n[1]; y1 += ok)
                    for (uint32_t i = x; i < x1 && ok; i++)
                        ok = FREE(i, y1, z);
                for (int ok = 1; ok && z1 < n[2]; z1 += ok)
                    for (uint32_t j = y; j < y1 && ok; j++)
                        for (uint32_t i = x; i < x1 && ok; i++)
                            ok = FREE(i, j, z1);
                for (uint32_t k = z; k < z1; k++)
                    for (uint32_t j = y; j < y1; j++)
                        memset(w->used + CELL(x, j, k), 1, x1 - x);
                const uint32_t c0[3] = {x, y, z}, c1[3] = {x1, y1, z1};
                double *bx = w->box + 6 * nb++;
                for (int a = 0; a < 3; a++) {
                    double l = (double)lo[a] + (double)c0[a] * TREX_CELL;
                    double h = (double)lo[a] + (double)c1[a] * TREX_CELL;
                    bx[a] = l > blo[a] ? l : blo[a];
                    bx[3 + a] = h < bhi[a] ? h : bhi[a];
                }
            }
#undef FREE
#undef CELL
    return nb;
}

static int grow(struct sl_worker *w, size_t nslices)
{
    if (nslices <= w->pcap)
        return 0;
    size_t cap = nslices + nslices / 2 + 16;
    float *v = realloc(w->verts, cap * 6 * 3 * sizeof *v);
    if (v)
        w->verts = v;
    GLint *f = realloc(w->first, cap * sizeof *f);
    if (f)
        w->first = f;
    GLsizei *c = realloc(w->count, cap * sizeof *c);
    if (c)
        w->count = c;
    if (!v || !f || !c)
        return -ENOMEM;
    w->pcap = cap;
    return 0;
}

/* Column-major 4x4 from rows r[4][4] (double) into m. */
static void mat_gl(double r[4][4], float m[16])
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            m[4 * j + i] = (float)r[i][j];
}

/* Table t corrected for perspective up to step ratio cmax (> 1), in the
 * calling worker's context, under root_mu: block r of `rows` texture rows
 * holds the table for the ratio 1 + r (cmax - 1) / (nblocks - 1).  A
 * table another worker may be drawing with is retired, not deleted.
 * 0, or -ENOMEM / -EIO. */
static int corr_build(struct slicer *s, unsigned t, double cmax, struct trex_err *e)
{
    const struct trex_gl *gl = &s->gl;
    const struct trex_tf_table *tab = s->tf[t];
    struct sl_corr *k = &s->corr[t];
    uint32_t ent = s->fine > 1 ? (tab->n - 1) * s->fine + 1 : tab->n + 1;
    uint32_t rows = (ent + TF_W - 1) / TF_W;
    double want = ceil((cmax - 1) / CORR_DC) + 1;
    uint32_t nb = want < CORR_NMAX ? (uint32_t)want : CORR_NMAX;
    if (nb > (uint32_t)s->maxdim / rows)
        nb = (uint32_t)s->maxdim / rows;
    if (nb > CORR_BYTES / ((size_t)rows * TF_W * 16))
        nb = (uint32_t)(CORR_BYTES / ((size_t)rows * TF_W * 16));
    nb = nb < 2 ? 2 : nb;
    float *img = table_image(tab, s->fine, cmax, nb, &rows);
    GLuint *ret = k->tex ? realloc(s->retired, (s->nretired + 1) * sizeof *ret) : s->retired;
    if (!img || (k->tex && !ret)) {
        free(img);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    s->retired = ret;
    if (k->tex)
        s->retired[s->nretired++] = k->tex;
    gl->GenTextures(1, &k->tex);
    gl->BindTexture(GL_TEXTURE_2D, k->tex);
    gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    gl->TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, TF_W, (GLsizei)(rows * nb), 0, GL_RGBA,
                   GL_FLOAT, img);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->Finish(); /* whole before another context draws with it */
    free(img);
    k->cmax = cmax;
    k->rows = rows;
    k->nblocks = nb;
    return gl_check(s, "making a corrected table", e);
}

/* What the slices' and the faces' programs share: the transforms (column
 * major), the brick's stored layout, the codes' scale, the texture units
 * and the clip planes. */
static void brick_uniforms(const struct slicer *s, const struct sl_prog *pr,
                           const struct trex_brick_data *b, unsigned table, const float mclip[16],
                           const float mcam[16])
{
    const struct trex_gl *gl = &s->gl;
    gl->UniformMatrix4fv(pr->u_clip, 1, GL_FALSE, mclip);
    gl->UniformMatrix4fv(pr->u_cam, 1, GL_FALSE, mcam);
    /* stored coordinate of voxel coordinate p: p - lo + ghost */
    gl->Uniform3f(pr->u_st_off, (float)((double)b->ghost - b->lo[0]),
                  (float)((double)b->ghost - b->lo[1]), (float)((double)b->ghost - b->lo[2]));
    gl->Uniform3f(pr->u_inv_sdims, (float)(1.0 / b->sdims[0]), (float)(1.0 / b->sdims[1]),
                  (float)(1.0 / b->sdims[2]));
    gl->Uniform3i(pr->u_cmax, (GLint)b->sdims[0] - 2, (GLint)b->sdims[1] - 2,
                  (GLint)b->sdims[2] - 2);
    gl->Uniform1f(pr->u_qscale, b->vbytes == 2 ? 65535.0f : 255.0f);
    gl->Uniform1f(pr->u_qtop, s->tf[table]->n ? (float)(s->tf[table]->n - 1) : 0);
    gl->Uniform1i(pr->u_vol, 0);
    gl->Uniform1i(pr->u_tf, 1);
    gl->Uniform1i(pr->u_gdepth, 3);
    if (s->clip.n) {
        gl->Uniform4fv(pr->u_clipv, (GLsizei)s->clip.n, s->clipv);
        gl->Uniform1i(pr->u_nclip, (GLint)s->clip.n);
    }
}

static int sl_draw(void *ctx, unsigned worker, const struct trex_render_params *rp, unsigned table,
                   const struct trex_brick_data *b, void *state, const int32_t fp[4], float *out,
                   uint64_t *samples, struct trex_err *e)
{
    struct slicer *s = ctx;
    const struct trex_gl *gl = &s->gl;
    struct sl_worker *w = &s->w[worker];
    const struct sl_brick *st = state;
    const struct trex_camera *c = rp->cam;
    const struct trex_volume *v = rp->vol;
    int32_t W = fp[2] - fp[0], H = fp[3] - fp[1];
    *samples = 0;
    if (W <= 0 || H <= 0)
        return 0;
    if (c->width > (uint32_t)s->maxdim || c->height > (uint32_t)s->maxdim)
        return trex_err_set(e, -E2BIG, "slicer: a %ux%u image is larger than GL's %d pixels",
                            c->width, c->height, s->maxdim);
    int persp = !(c->ortho > 0);
    /* camera space (u, v, z) of voxel coordinates p: rows . p + offset */
    double rows[3][3], off[3];
    const double *axes[3] = {c->right, c->upv, c->fwd};
    for (int r = 0; r < 3; r++) {
        off[r] = 0;
        for (int a = 0; a < 3; a++) {
            rows[r][a] = axes[r][a] * v->spacing[a];
            off[r] += axes[r][a] * (v->origin[a] - c->eye[a]);
        }
    }
    /* clip coordinates of the whole image, x and y as in
     * trex_camera_project (window row y is image row y), w = z; the
     * viewport puts the footprint's corner at the framebuffer's.  Every
     * brick of a frame has the same transform, so the points of a face
     * two bricks share land on the same window coordinates and each pixel
     * centre on it is drawn by one of them (no seams). */
    double sx = 1 / c->half_w, sy = 1 / c->half_h;
    double clip[4][4] = {{0}}, cam[4][4] = {{0}};
    for (int a = 0; a < 3; a++) {
        clip[0][a] = sx * rows[0][a];
        clip[1][a] = -sy * rows[1][a];
        clip[3][a] = persp ? rows[2][a] : 0;
        for (int r = 0; r < 3; r++)
            cam[r][a] = rows[r][a];
    }
    clip[0][3] = sx * off[0];
    clip[1][3] = -sy * off[1];
    clip[3][3] = persp ? off[2] : 1;
    for (int r = 0; r < 3; r++)
        cam[r][3] = off[r];
    cam[3][3] = 1;
    /* early termination between bricks: the pixels of the footprint whose
     * opacity in front is already at q.ert are left empty, as the ray
     * caster leaves their rays uncast (within a brick, slices are drawn
     * back to front: nothing to stop) */
    size_t covered = 0;
    if (rp->alpha_in && rp->q.ert < 1) {
        if ((size_t)W * H > w->maskcap) {
            uint8_t *mb = realloc(w->maskbuf, (size_t)W * H);
            if (!mb)
                return trex_err_set(e, -ENOMEM, "out of memory");
            w->maskbuf = mb;
            w->maskcap = (size_t)W * H;
        }
        for (int32_t y = 0; y < H; y++) {
            const float *a = rp->alpha_in + (size_t)(fp[1] + y) * rp->alpha_stride + fp[0];
            uint8_t *m = w->maskbuf + (size_t)y * W;
            for (int32_t x = 0; x < W; x++) {
                m[x] = a[x] >= rp->q.ert ? 255 : 0;
                covered += m[x] != 0;
            }
        }
        if (covered == (size_t)W * H) {
            memset(out, 0, sizeof(float) * 4 * (size_t)W * H);
            return 0;
        }
    }
    /* the slices through the brick's extent (or its non-empty cells),
     * back to front: plane k at depth k * step cuts box b when
     * zmin_b <= k * step < zmax_b, so a plane through a face two boxes
     * share is drawn once */
    double blo[3], bhi[3];
    trex_brick_extent(v, b->lo, b->hi, blo, bhi);
    /* (a projection counts every sample: its cells are never empty) */
    const uint8_t *empty = rp->q.skip && st->cells.empty && rp->q.blend == TREX_BLEND_COMPOSITE
                               ? st->cells.empty[table]
                               : NULL;
    int64_t nb = boxes(w, s, b->lo, blo, bhi, empty);
    if (nb < 0)
        return trex_err_set(e, -ENOMEM, "out of memory");
    double step = rp->step;
    int64_t kfirst = persp ? 1 : 0, k0 = INT64_MAX, k1 = INT64_MIN;
    size_t ns = 0;
    for (int64_t i = 0; i < nb; i++) {
        const double *bx = w->box + 6 * i;
        double zmin = INFINITY, zmax = -INFINITY;
        for (int c8 = 0; c8 < 8; c8++) {
            double z = off[2];
            for (int a = 0; a < 3; a++)
                z += rows[2][a] * bx[(c8 >> a) & 1 ? 3 + a : a];
            zmin = z < zmin ? z : zmin;
            zmax = z > zmax ? z : zmax;
        }
        int64_t b0 = (int64_t)ceil(zmin / step), b1 = (int64_t)ceil(zmax / step) - 1;
        b0 = b0 < kfirst ? kfirst : b0;
        if (!(zmax > zmin) || b1 < b0)
            b1 = b0 - 1;
        w->bk[2 * i] = b0;
        w->bk[2 * i + 1] = b1;
        if (b1 >= b0) {
            ns += (size_t)(b1 - b0 + 1);
            k0 = b0 < k0 ? b0 : k0;
            k1 = b1 > k1 ? b1 : k1;
        }
    }
    if (grow(w, ns + s->clip.n) < 0)
        return trex_err_set(e, -ENOMEM, "out of memory");
    size_t nv = 0, np = 0;
    for (int64_t k = k1; ns && k >= k0; k--)
        for (int64_t i = 0; i < nb; i++) {
            if (k < w->bk[2 * i] || k > w->bk[2 * i + 1])
                continue;
            int n = slice_polygon(w->box + 6 * i, w->box + 6 * i + 3, rows[2], off[2], rows[0],
                                  rows[1], (double)k * step, w->verts + 3 * nv);
            if (n < 3)
                continue;
            w->first[np] = (GLint)nv;
            w->count[np] = n;
            np++;
            nv += (size_t)n;
        }
    /* the cut faces: each clip plane seen from its removed side, where it
     * crosses the brick's extent, drawn over the slices (on every ray
     * through it, it is in front of all the samples the planes keep);
     * polygons cut from the extent as slices are, so a face across bricks
     * has no seams */
    size_t nface = 0;
    int face_of[TREX_CLIP_MAX];
    for (unsigned i = 0; s->facetex && i < s->clip.n; i++) {
        const double *pl = s->clip.plane[i];
        double facing = 0;
        for (int a = 0; a < 3; a++)
            facing += persp ? pl[a] * (c->eye[a] - v->origin[a]) / v->spacing[a]
                            : -pl[a] * c->fwd[a] / v->spacing[a];
        if (!((persp ? facing - pl[3] : facing) > 0))
            continue;
        int n = slice_polygon(blo, bhi, pl, 0, rows[0], rows[1], pl[3], w->verts + 3 * nv);
        if (n < 3)
            continue;
        w->first[np + nface] = (GLint)nv;
        w->count[np + nface] = n;
        face_of[nface++] = (int)i;
        nv += (size_t)n;
    }
    int rc = bind(s, w->ctx, e);
    if (rc < 0)
        return rc;
    if (W > w->w || H > w->h) {
        w->w = W > w->w ? W : w->w;
        w->h = H > w->h ? H : w->h;
        gl->BindTexture(GL_TEXTURE_2D, w->color);
        gl->TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, w->w, w->h, 0, GL_RGBA, GL_FLOAT, NULL);
        gl->BindFramebuffer(GL_FRAMEBUFFER, w->fbo);
        gl->FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, w->color, 0);
        gl->BindRenderbuffer(GL_RENDERBUFFER, w->stencil);
        gl->RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, w->w, w->h);
        gl->FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                                    w->stencil);
        if (gl->CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            unbind(s);
            return trex_err_set(e, -EIO, "slicer: a %dx%d float framebuffer is incomplete", w->w,
                                w->h);
        }
    }
    gl->BindFramebuffer(GL_FRAMEBUFFER, w->fbo);
    gl->Viewport(-fp[0], -fp[1], (GLsizei)c->width, (GLsizei)c->height);
    gl->Disable(GL_DEPTH_TEST);
    enum trex_blend mode = s->su.quality->blend;
    /* a projection keeps its value with the blend equation: max (minip: of
     * the negated value, from far below), or sums */
    gl->ClearColor(mode == TREX_BLEND_MIP || mode == TREX_BLEND_MINIP ? -1e30f : 0, 0, 0, 0);
    gl->ClearStencil(0);
    gl->Clear(GL_COLOR_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
    if ((np || nface) && covered) {
        /* stencil 1 where the mask says opaque; slices drawn where it is 0 */
        gl->ActiveTexture(GL_TEXTURE0);
        gl->BindTexture(GL_TEXTURE_2D, w->mask);
        gl->PixelStorei(GL_UNPACK_ALIGNMENT, 1);
        if (W > w->mw || H > w->mh) {
            w->mw = W > w->mw ? W : w->mw;
            w->mh = H > w->mh ? H : w->mh;
            gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
            gl->TexImage2D(GL_TEXTURE_2D, 0, GL_R8, w->mw, w->mh, 0, GL_RED, GL_UNSIGNED_BYTE,
                           NULL);
        }
        gl->TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, W, H, GL_RED, GL_UNSIGNED_BYTE, w->maskbuf);
        gl->UseProgram(w->mask_prog);
        gl->Uniform1i(w->u_mask, 0);
        gl->Enable(GL_STENCIL_TEST);
        gl->StencilFunc(GL_ALWAYS, 1, 0xff);
        gl->StencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
        gl->ColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
        gl->BindVertexArray(w->vao);
        gl->DrawArrays(GL_TRIANGLES, 0, 3);
        gl->ColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
        gl->StencilFunc(GL_EQUAL, 0, 0xff);
        gl->StencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
        gl->BindTexture(GL_TEXTURE_2D, 0);
    }
    float mclip[16], mcam[16];
    mat_gl(clip, mclip);
    mat_gl(cam, mcam);
    if ((np || nface) && s->su.geometry && rp->geom_depth) {
        /* the footprint's part of the frame's surface depths, on unit 3 */
        if (!w->gtex) {
            gl->GenTextures(1, &w->gtex);
            gl->BindTexture(GL_TEXTURE_2D, w->gtex);
            gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        }
        gl->ActiveTexture(GL_TEXTURE3);
        gl->BindTexture(GL_TEXTURE_2D, w->gtex);
        gl->PixelStorei(GL_UNPACK_ALIGNMENT, 4);
        gl->PixelStorei(GL_UNPACK_ROW_LENGTH, (GLint)c->width);
        gl->TexImage2D(GL_TEXTURE_2D, 0, GL_R32F, W, H, 0, GL_RED, GL_FLOAT,
                       rp->geom_depth + (size_t)fp[1] * c->width + (size_t)fp[0]);
        gl->PixelStorei(GL_UNPACK_ROW_LENGTH, 0);
    }
    if (np || nface) {
        gl->BindVertexArray(w->vao);
        gl->BindBuffer(GL_ARRAY_BUFFER, w->vbo);
        gl->BufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(nv * 3 * sizeof(float)), w->verts,
                       GL_STREAM_DRAW);
        gl->Enable(GL_BLEND);
        gl->BlendEquation(mode == TREX_BLEND_MIP || mode == TREX_BLEND_MINIP ? GL_MAX
                                                                            : GL_FUNC_ADD);
        gl->BlendFunc(GL_ONE, mode == TREX_BLEND_AVERAGE ? GL_ONE : GL_ONE_MINUS_SRC_ALPHA);
        gl->BeginQuery(GL_SAMPLES_PASSED, w->query);
        gl->ActiveTexture(GL_TEXTURE0);
        gl->BindTexture(GL_TEXTURE_3D, st->tex);
    }
    if (np) {
        const struct sl_prog *pr = &w->prog[b->missing != 0][persp];
        gl->UseProgram(pr->id);
        brick_uniforms(s, pr, b, table, mclip, mcam);
        gl->Uniform1f(pr->u_step, (float)step);
        gl->Uniform2i(pr->u_fp0, fp[0], fp[1]);
        /* the sample before: perspective, towards the eye (in voxel
         * coordinates); orthographic, one step back along the view */
        double pv[3];
        for (int a = 0; a < 3; a++)
            pv[a] = persp ? (c->eye[a] - v->origin[a]) / v->spacing[a]
                          : step * c->fwd[a] / v->spacing[a];
        gl->Uniform3f(pr->u_prev_vox, (float)pv[0], (float)pv[1], (float)pv[2]);
        gl->Uniform3f(pr->u_wscale, (float)v->spacing[0], (float)v->spacing[1],
                      (float)v->spacing[2]);
        gl->Uniform3f(pr->u_woff, (float)(v->origin[0] - c->eye[0]),
                      (float)(v->origin[1] - c->eye[1]), (float)(v->origin[2] - c->eye[2]));
        gl->Uniform3f(pr->u_fwd, (float)c->fwd[0], (float)c->fwd[1], (float)c->fwd[2]);
        gl->Uniform3f(pr->u_gscale, (float)(1 / v->spacing[0]), (float)(1 / v->spacing[1]),
                      (float)(1 / v->spacing[2]));
        const struct trex_quality *q = &rp->q;
        double ll = sqrt(q->light[0] * q->light[0] + q->light[1] * q->light[1] +
                         q->light[2] * q->light[2]);
        gl->Uniform1i(pr->u_headlight, !(ll > 0));
        if (ll > 0)
            gl->Uniform3f(pr->u_light, (float)(q->light[0] / ll), (float)(q->light[1] / ll),
                          (float)(q->light[2] / ll));
        gl->Uniform1f(pr->u_gmin, q->gmin);
        gl->Uniform1f(pr->u_ginv, q->gmax > 0 ? (q->gmax > q->gmin ? 1 / (q->gmax - q->gmin) : 1e30f)
                                               : 0);
        gl->Uniform1f(pr->u_dvalue, (float)rp->dvalue);
        gl->Uniform1f(pr->u_ka, rp->q.ka);
        gl->Uniform1f(pr->u_kd, rp->q.kd);
        gl->Uniform1f(pr->u_ks, rp->q.ks);
        gl->Uniform1f(pr->u_shin, rp->q.shininess);
        /* perspective: the corrected table, made again when the view needs
         * more than it holds or much less (its rows would be coarse) */
        GLuint tftex = s->tftex[table];
        float corr_k = 0;
        GLint corr_rows = 0;
        double cneed = sqrt(1 + c->half_w * c->half_w + c->half_h * c->half_h);
        if (persp && !s->pre) {
            pthread_mutex_lock(&s->root_mu);
            struct sl_corr *k = &s->corr[table];
            if (!k->tex || cneed > k->cmax || cneed - 1 < (k->cmax - 1) / 2)
                rc = corr_build(s, table, cneed * 1.01, e);
            if (rc == 0) {
                tftex = k->tex;
                corr_k = (float)((k->nblocks - 1) / (k->cmax - 1));
                corr_rows = (GLint)k->rows;
            }
            pthread_mutex_unlock(&s->root_mu);
            if (rc < 0) {
                unbind(s);
                return rc;
            }
        }
        gl->Uniform1f(pr->u_corr_k, corr_k);
        gl->Uniform1i(pr->u_corr_rows, corr_rows);
        gl->Uniform1i(pr->u_pre, 2);
        if (s->pre) {
            gl->Uniform1f(pr->u_ratio, (float)s->pre[table]->ratio);
            gl->Uniform1i(pr->u_plast, (GLint)s->pre[table]->n - 1);
            gl->Uniform1f(pr->u_pfine, (float)s->pre[table]->fine);
            gl->Uniform1i(pr->u_pcells, (GLint)s->pre[table]->ncell);
            gl->Uniform1i(pr->u_pcbase, (GLint)(3 * (s->pre[table]->ncell + 1)));
            gl->Uniform3f(pr->u_vhi, (float)(v->dims[0] - 1.0 + b->ghost - b->lo[0]),
                          (float)(v->dims[1] - 1.0 + b->ghost - b->lo[1]),
                          (float)(v->dims[2] - 1.0 + b->ghost - b->lo[2]));
            gl->ActiveTexture(GL_TEXTURE2);
            gl->BindTexture(GL_TEXTURE_2D, s->pretex[table]);
        }
        gl->ActiveTexture(GL_TEXTURE1);
        gl->BindTexture(GL_TEXTURE_2D, tftex);
        gl->MultiDrawArrays(GL_TRIANGLE_FAN, w->first, w->count, (GLsizei)np);
    }
    if (nface) {
        const struct sl_prog *pr = &w->face[b->missing != 0][persp];
        gl->UseProgram(pr->id);
        brick_uniforms(s, pr, b, table, mclip, mcam);
        gl->ActiveTexture(GL_TEXTURE1);
        gl->BindTexture(GL_TEXTURE_2D, s->facetex);
        for (size_t j = 0; j < nface; j++) {
            gl->Uniform1i(pr->u_self, face_of[j]);
            gl->DrawArrays(GL_TRIANGLE_FAN, w->first[np + j], w->count[np + j]);
        }
    }
    if (np || nface) {
        gl->EndQuery(GL_SAMPLES_PASSED);
        gl->Disable(GL_BLEND);
        gl->Disable(GL_STENCIL_TEST);
    }
    gl->BlendEquation(GL_FUNC_ADD);
    gl->PixelStorei(GL_PACK_ALIGNMENT, 4);
    gl->ReadPixels(0, 0, W, H, GL_RGBA, GL_FLOAT, out);
    if (mode != TREX_BLEND_COMPOSITE) /* to what trex_render_brick's tiles hold */
        for (size_t i = 0; i < (size_t)W * H; i++) {
            float *px = out + 4 * i;
            if (!(px[3] > 0)) {
                px[0] = px[1] = px[2] = px[3] = 0;
                continue;
            }
            px[0] = mode == TREX_BLEND_MINIP ? -px[0] : px[0];
            px[1] = mode == TREX_BLEND_AVERAGE ? px[1] : 0;
            px[2] = 0;
            px[3] = 1;
        }
    if (np || nface) {
        GLuint64 frags = 0;
        gl->GetQueryObjectui64v(w->query, GL_QUERY_RESULT, &frags);
        *samples = frags;
        atomic_fetch_add(&s->slices, (unsigned long long)np);
    }
    gl->ActiveTexture(GL_TEXTURE0);
    gl->BindTexture(GL_TEXTURE_3D, 0);
    gl->ActiveTexture(GL_TEXTURE1);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->ActiveTexture(GL_TEXTURE2);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->ActiveTexture(GL_TEXTURE3);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->BindFramebuffer(GL_FRAMEBUFFER, 0);
    rc = gl_check(s, "drawing a brick", e);
    unbind(s);
    return rc;
}

static void sl_counters(void *ctx, struct trex_renderer_counters *k)
{
    struct slicer *s = ctx;
    k->uploads = atomic_load(&s->uploads);
    k->upload_bytes = atomic_load(&s->upload_bytes);
    k->slices = atomic_load(&s->slices);
    snprintf(k->device, sizeof k->device, "%s", s->device);
}

const struct trex_renderer_ops trex_renderer_slicer = {
    .name = "slicer",
    .rows = TREX_RENDERER_WHOLE,
    .create = sl_create,
    .destroy = sl_destroy,
    .prepare = sl_prepare,
    .release = sl_release,
    .draw = sl_draw,
    .counters = sl_counters,
};
