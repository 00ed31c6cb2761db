/* A scene: a store, a view, a transfer function and quality settings,
 * and the code that renders one step of it (render + composite).  Shared
 * by `trex render` and the commands that follow. */
#ifndef TREX_SCENE_H
#define TREX_SCENE_H

#include "cli.h"
#include "trex_composite.h"
#include "trex_render.h"

struct scene_opts {
    uint32_t width, height;
    int have_eye, have_at, have_up;
    double eye[3], at[3], up[3];
    double fov, ortho;
    const char *tf_path;
    double step, unit;      /* 0: defaults */
    double ert;             /* early termination opacity; 0: default 0.99 */
    unsigned threads, compositors;
    int shade, preint;
    int no_skip;            /* no empty-space skipping inside bricks */
    enum trex_simd simd;    /* --no-simd: TREX_SIMD_SCALAR */
};
void scene_opts_init(struct scene_opts *o);
/* Handles the view/quality options shared by render-like commands.
 * Returns 1 if handled, 0 if not ours, -1 after printing an error. */
enum { SO_SIZE = 2000, SO_EYE, SO_AT, SO_UP, SO_FOV, SO_ORTHO, SO_TF, SO_STEP, SO_UNIT, SO_ERT,
       SO_THREADS, SO_COMPOSITORS, SO_SHADE, SO_PREINT, SO_NOSKIP, SO_NOSIMD, SO_LAST };
int scene_opts_parse(struct scene_opts *o, int c, const char *arg);
#define SCENE_LONG_OPTS                                                       \
    {"size", required_argument, NULL, SO_SIZE},                               \
        {"eye", required_argument, NULL, SO_EYE},                             \
        {"at", required_argument, NULL, SO_AT},                               \
        {"up", required_argument, NULL, SO_UP},                               \
        {"fov", required_argument, NULL, SO_FOV},                             \
        {"ortho", required_argument, NULL, SO_ORTHO},                         \
        {"tf", required_argument, NULL, SO_TF},                               \
        {"step", required_argument, NULL, SO_STEP},                           \
        {"opacity-unit", required_argument, NULL, SO_UNIT},                   \
        {"ert", required_argument, NULL, SO_ERT},                             \
        {"threads", required_argument, NULL, SO_THREADS},                     \
        {"compositors", required_argument, NULL, SO_COMPOSITORS},             \
        {"shade", no_argument, NULL, SO_SHADE},                               \
        {"preintegrate", no_argument, NULL, SO_PREINT},                       \
        {"no-skip", no_argument, NULL, SO_NOSKIP},                            \
        {"no-simd", no_argument, NULL, SO_NOSIMD}
#define SCENE_USAGE                                                                       \
    "view:\n"                                                                             \
    "  --size WxH            image size (default 512x512)\n"                             \
    "  --eye X,Y,Z           eye position (default: on +z, framing the volume)\n"        \
    "  --at X,Y,Z            point looked at (default: the volume's centre)\n"          \
    "  --up X,Y,Z            up direction (default 0,1,0)\n"                              \
    "  --fov DEG             vertical field of view (default 30)\n"                       \
    "  --ortho WIDTH         orthographic, WIDTH world units across\n"                    \
    "classification and quality:\n"                                                       \
    "  --tf FILE             transfer function: trex text or ParaView JSON\n"             \
    "                        (default: grey ramp, opacity 0 .. 0.2 over the data range)\n" \
    "  --step DIST           sample distance, world units (default: half the smallest\n"  \
    "                        voxel spacing), like VTK's SampleDistance\n"                 \
    "  --opacity-unit DIST   opacity is per this path length (default: the smallest\n"    \
    "                        spacing), like VTK's ScalarOpacityUnitDistance\n"            \
    "  --ert A               stop a ray inside a brick at opacity A (default 0.99; 1: never)\n" \
    "  --shade               gradient shading, Blinn-Phong with a headlight\n"              \
    "  --preintegrate        pre-integrated classification (for sharp transfer functions)\n" \
    "  --no-skip             do not skip empty 8^3 cells inside bricks (same image, slower)\n" \
    "  --no-simd             the scalar ray loop, not AVX2 (same image, slower)\n"          \
    "  --threads N           render threads (default: online CPUs)\n"                     \
    "  --compositors M       compositing threads (default: as --threads)\n"

struct scene_stats {
    uint32_t bricks, rendered, transparent, offscreen;
    uint64_t samples, bytes_read;
    double read_ms, render_ms, composite_ms; /* read_ms: reading and preparing the bricks */
};

struct scene {
    struct trex_store *s;
    const struct trex_manifest *m;
    const struct trex_geom *g;
    struct trex_volume vol;
    struct trex_camera cam;
    struct trex_tf tf;
    double *values;          /* physical value of each code */
    uint32_t ncodes;
    double step, unit;
    struct trex_tf_table table;
    struct trex_preint preint;
    struct trex_render_params rp;
    unsigned threads, compositors;
    /* per brick: payload (loaded on demand, kept) and tile */
    void **payload;
    int64_t *pl_step;        /* step each payload holds, -1: none */
    struct trex_tile *tiles;
    float **tile_mem;
    size_t *tile_cap;
    uint32_t *order;
    double *planes[3];
    struct trex_frame frame;
    float *alpha;            /* occlusion: opacity in front, per pixel */
    uint16_t **cellmm;       /* per brick: macro-cell code min/max */
    uint8_t **empty;         /* per brick: macro-cell is transparent */
    uint32_t ncells, ncell[3];
    int64_t *empty_gen;      /* classification each empty[] was made for */
    int64_t class_gen;       /* bumped by every (re)classification */
    int no_skip;
    int reprepare;           /* benchmarks: redo cached bricks' preparation every frame */
    int requant8;            /* render 8-bit codes derived from the store's */
    struct trex_qmap map8;
};

/* Opens the scene on an open store; the message is printed by the caller. */
int scene_init(struct scene *sc, struct trex_store *s, const struct scene_opts *o, char *msg,
               size_t msglen);
void scene_free(struct scene *sc);
/* Renders step t into sc->frame (reading the payloads it needs, once). */
int scene_render(struct scene *sc, uint32_t t, struct scene_stats *st, char *msg, size_t msglen);
/* Re-classify for the current step/unit/ert/shade/preint settings (after
 * changing sc->step, sc->unit, sc->rp or requant8). */
int scene_reclassify(struct scene *sc, int preint, char *msg, size_t msglen);
/* Render 8-bit codes requantized from a 12/16-bit store (on), or the
 * store's own codes (off); forces a reload of the payloads. */
int scene_set_requant8(struct scene *sc, int on, int preint, char *msg, size_t msglen);
/* The float64 reference of step t into a double RGBA image. */
int scene_reference(struct scene *sc, uint32_t t, unsigned substeps, double *out, char *msg,
                    size_t msglen);
/* Writes sc->frame (or a double image, when img != NULL) as 8/16-bit PNG
 * over a black background. */
int scene_write_png(const struct scene *sc, const double *img, const char *path, int depth16,
                    char *msg, size_t msglen);

#endif
