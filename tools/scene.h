/* A scene: a store, a view, a transfer function and quality settings,
 * and the code that renders one step of it (render + composite).  Shared
 * by `trex render` and the commands that follow. */
#ifndef TREX_SCENE_H
#define TREX_SCENE_H

#include "annotate.h"
#include "cli.h"
#include "trex_composite.h"
#include "trex_pipeline.h"
#include "trex_render.h"

#define SCENE_MAX_MESHES 16
struct scene_opts {
    uint32_t width, height;
    int have_eye, have_at, have_up;
    double eye[3], at[3], up[3];
    const char *view;       /* --view: +x ... -z, iso (default iso) */
    double azimuth, elevation, roll, zoom, dolly; /* relative moves (degrees, factors) */
    double fov, ortho;
    const char *tf_path;    /* --tf: a file (FILE[:NAME]) or a colour map's name */
    const char *colormap;   /* --colormap: the same, for colour only */
    const char *opacity;    /* --opacity: ramp, flat, tent:C,W or a file */
    int range_mode;         /* --range: 0 the data's, 1 [range_lo, range_hi], 2 the file's */
    float bg[3];            /* --background R,G,B (default black) */
    int bg_none;            /* --background none: PNGs with alpha */
    int legend, label;      /* --legend, --label */
    const char *title;      /* --title TEXT */
    struct trex_clip clip;  /* --clip NX,NY,NZ,D (repeatable), world coordinates */
    const char *clip_tf;    /* --clip-tf: the cut face's (a file, a map or none) */
    const char *geometry[SCENE_MAX_MESHES]; /* --geometry FILE (repeatable) */
    unsigned ngeometry;
    double range_lo, range_hi;
    double step, unit;      /* 0: defaults */
    unsigned threads, compositors;
    struct trex_quality q;  /* --ert, --shade, --preintegrate, --no-skip, --simd */
    const struct trex_renderer_ops *renderer; /* --renderer */
};
void scene_opts_init(struct scene_opts *o);
/* Handles the view/quality options shared by render-like commands.
 * Returns 1 if handled, 0 if not ours, -1 after printing an error. */
enum { SO_SIZE = 2000, SO_EYE, SO_AT, SO_UP, SO_FOV, SO_ORTHO, SO_TF, SO_STEP, SO_UNIT, SO_ERT,
       SO_THREADS, SO_COMPOSITORS, SO_SHADE, SO_PREINT, SO_NOSKIP, SO_NOSIMD, SO_SIMD, SO_RENDERER,
       SO_VIEW, SO_AZIMUTH, SO_ELEVATION, SO_ROLL, SO_ZOOM, SO_DOLLY, SO_COLORMAP, SO_OPACITY,
       SO_RANGE, SO_BACKGROUND, SO_LEGEND, SO_LABEL, SO_TITLE, SO_CLIP, SO_CLIP_TF, SO_BLEND, SO_JITTER, SO_NOJITTER, SO_LIGHT, SO_AMBIENT, SO_DIFFUSE, SO_SPECULAR,
       SO_SHININESS, SO_GRADOP, SO_GEOMETRY, SO_LAST };
int scene_opts_parse(struct scene_opts *o, int c, const char *arg);
#define SCENE_LONG_OPTS                                                       \
    {"size", required_argument, NULL, SO_SIZE},                               \
        {"eye", required_argument, NULL, SO_EYE},                             \
        {"at", required_argument, NULL, SO_AT},                               \
        {"up", required_argument, NULL, SO_UP},                               \
        {"view", required_argument, NULL, SO_VIEW},                           \
        {"azimuth", required_argument, NULL, SO_AZIMUTH},                     \
        {"elevation", required_argument, NULL, SO_ELEVATION},                 \
        {"roll", required_argument, NULL, SO_ROLL},                           \
        {"zoom", required_argument, NULL, SO_ZOOM},                           \
        {"dolly", required_argument, NULL, SO_DOLLY},                         \
        {"fov", required_argument, NULL, SO_FOV},                             \
        {"ortho", required_argument, NULL, SO_ORTHO},                         \
        {"tf", required_argument, NULL, SO_TF},                               \
        {"colormap", required_argument, NULL, SO_COLORMAP},                   \
        {"opacity", required_argument, NULL, SO_OPACITY},                     \
        {"range", required_argument, NULL, SO_RANGE},                         \
        {"background", required_argument, NULL, SO_BACKGROUND},               \
        {"legend", no_argument, NULL, SO_LEGEND},                             \
        {"label", no_argument, NULL, SO_LABEL},                               \
        {"title", required_argument, NULL, SO_TITLE},                         \
        {"clip", required_argument, NULL, SO_CLIP},                           \
        {"clip-tf", required_argument, NULL, SO_CLIP_TF},                     \
        {"geometry", required_argument, NULL, SO_GEOMETRY},                   \
        {"blend", required_argument, NULL, SO_BLEND},                         \
        {"step", required_argument, NULL, SO_STEP},                           \
        {"opacity-unit", required_argument, NULL, SO_UNIT},                   \
        {"ert", required_argument, NULL, SO_ERT},                             \
        {"threads", required_argument, NULL, SO_THREADS},                     \
        {"compositors", required_argument, NULL, SO_COMPOSITORS},             \
        {"shade", no_argument, NULL, SO_SHADE},                               \
        {"preintegrate", no_argument, NULL, SO_PREINT},                       \
        {"no-skip", no_argument, NULL, SO_NOSKIP},                            \
        {"no-simd", no_argument, NULL, SO_NOSIMD},                            \
        {"simd", required_argument, NULL, SO_SIMD},                           \
        {"jitter", no_argument, NULL, SO_JITTER},                             \
        {"light", required_argument, NULL, SO_LIGHT},                         \
        {"ambient", required_argument, NULL, SO_AMBIENT},                     \
        {"diffuse", required_argument, NULL, SO_DIFFUSE},                     \
        {"specular", required_argument, NULL, SO_SPECULAR},                   \
        {"shininess", required_argument, NULL, SO_SHININESS},                 \
        {"gradient-opacity", required_argument, NULL, SO_GRADOP},             \
        {"no-jitter", no_argument, NULL, SO_NOJITTER},                        \
        {"renderer", required_argument, NULL, SO_RENDERER}
#define SCENE_USAGE_VIEW                                                                       \
    "view:\n"                                                                             \
    "  --size WxH            image size (default 512x512)\n"                             \
    "  --view V              +x|-x|+y|-y|+z|-z|iso: look along that axis (up +z; for\n"  \
    "                        +z and -z up +y) or along -1,-1,-1 (iso, the default),\n"   \
    "                        framing the part of the data the transfer function shows\n" \
    "  --azimuth DEG, --elevation DEG, --roll DEG\n"                                      \
    "                        turn the camera about the view-up, about its right axis,\n" \
    "                        and about the view direction (ParaView's, in that order)\n" \
    "  --dolly F             move the eye F times closer to the point looked at\n"       \
    "  --zoom F              magnify F times (a narrower field of view)\n"               \
    "  --eye X,Y,Z           eye position (default: framing, as --view says)\n"          \
    "  --at X,Y,Z            point looked at (default: the centre of what is shown)\n"   \
    "  --up X,Y,Z            up direction (default: the view's)\n"                       \
    "  --fov DEG             vertical field of view (default 30)\n"                       \
    "  --ortho WIDTH         orthographic, WIDTH world units across\n"                    \
    "  --background R,G,B|none  what the volume is composited over, in [0, 1] (default\n" \
    "                        0,0,0); none: PNGs with an alpha channel (y4m: black)\n"   \
    "  --legend              a colour bar of the transfer function, its opacity curve,\n" \
    "                        tick values and the variable's name and units\n"          \
    "  --label               the step (and its time, when the store has times)\n"      \
    "  --title TEXT          a title at the top\n"                                       \
    "  --clip NX,NY,NZ,D     remove the half-space NX x + NY y + NZ z > D (world\n"      \
    "                        coordinates; repeatable, up to 6); where rays enter what\n" \
    "                        is kept through a plane, its cut face shows the data;\n"   \
    "                        bricks wholly removed are not read\n"                      \
    "  --clip-tf FILE[:NAME]|MAP|none  the cut face's transfer function, opacity as\n"  \
    "                        given (default: grey, opacity 0 to 1 over the range); a\n" \
    "                        map by name gets that opacity ramp; none: no face\n"      \
    "  --geometry FILE       an opaque triangle mesh (PLY or OBJ, world coordinates;\n" \
    "                        repeatable, up to 16) drawn inside the volume: what is\n" \
    "                        in front of it blends over it, what is behind is hidden\n"
#define SCENE_USAGE_QUALITY                                                               \
    "classification and quality:\n"                                                       \
    "  --blend MODE          composite (default: emission and absorption), mip or\n"   \
    "                        minip (the largest or smallest value on each ray), or\n"  \
    "                        average (their mean), through the transfer function\n"   \
    "                        with its opacity as given (VTK's blend modes)\n"          \
    "  --tf FILE[:NAME]|MAP  transfer function: trex text (values as written) or\n"      \
    "                        ParaView JSON (rescaled to --range; NAME picks one map of\n" \
    "                        several), or a colour map by name with a ramp opacity:\n"   \
    "                        viridis, inferno, magma, plasma, cividis, coolwarm (Cool\n"  \
    "                        to Warm), turbo, grayscale, rdbu (default: viridis\n"       \
    "                        over the data's values, opacity from the store's\n"         \
    "                        histogram: docs/TRANSFER.md)\n"                             \
    "  --colormap FILE[:NAME]|MAP  the colour only, from a file or a map by name\n"       \
    "  --opacity auto|ramp|flat|tent:C,W|FILE  the opacity only: from the histogram\n"  \
    "                        (the default), 0 to 0.2 over the range, 0.2 everywhere, a\n" \
    "                        tent peaking at C and W wide (fractions of the range), or\n" \
    "                        a file's opacity points\n"                                 \
    "  --range LO:HI|data|file  the values maps, presets and JSON files span (default\n" \
    "                        data: the values the store holds); file: JSON as written\n" \
    "  --step DIST           sample distance, world units (default: half the smallest\n"  \
    "                        voxel spacing), like VTK's SampleDistance\n"                 \
    "  --opacity-unit DIST   opacity is per this path length (default: the smallest\n"    \
    "                        spacing), like VTK's ScalarOpacityUnitDistance\n"            \
    "  --ert A               stop a ray inside a brick at opacity A (default 0.99; 1: never)\n" \
    "  --shade               gradient shading, Blinn-Phong with a headlight\n"              \
    "  --light headlight|X,Y,Z  the light: at the eye (default) or a directional\n"     \
    "                        light from world direction X,Y,Z (implies --shade)\n"     \
    "  --ambient A, --diffuse D, --specular S, --shininess N\n"                           \
    "                        Blinn-Phong's coefficients (default 0.3, 0.7, 0.3, 24;\n" \
    "                        imply --shade)\n"                                         \
    "  --gradient-opacity LO:HI  each sample's opacity times a ramp from 0 where the\n" \
    "                        gradient's magnitude is LO to 1 where it is HI (data\n"   \
    "                        units per world unit): surfaces show, uniform regions\n"  \
    "                        fade (VTK's gradient opacity)\n"                          \
    "  --preintegrate        pre-integrated classification: each segment between\n"    \
    "                        samples integrated exactly (more accurate at any step,\n" \
    "                        catches features narrower than a code; slower)\n"        \
    "  --no-skip             do not skip empty 8^3 cells inside bricks (same image, slower)\n" \
    "  --simd auto|avx512|avx2|scalar  the ray caster's loop (default auto: the best\n" \
    "                        the CPU has; one it lacks: the best it has, said once);\n" \
    "                        every one gives the same image\n"                        \
    "  --no-simd             --simd scalar\n"                                          \
    "  --jitter, --no-jitter offset each pixel's samples by a fixed pattern of\n"      \
    "                        fractions of a step: wood-grain rings become fine noise\n" \
    "                        (default off: docs/RENDER.md, \"Sample jitter\")\n"       \
    "  --renderer NAME       how bricks are drawn: raycast (the CPU ray caster, default)\n" \
    "                        or slicer (3D-texture slices in GL, in builds with GL's\n" \
    "                        header: EGL on a GPU, else OSMesa; TREX_GL=egl|osmesa\n" \
    "                        picks one; without either at run time: the ray\n" \
    "                        caster, said)\n" \
    "  --threads N           render threads (default: the CPUs it may run on)\n"  \
    "  --compositors M       compositing threads (default: as --threads)\n"
/* Prints both. */
void scene_usage(FILE *f);


/* What the view options make of a store: the volume, the camera, the
 * transfer function, the sample distance, the quality and the threads --
 * everything the frame path (pipeline/) is given. */
struct scene {
    struct trex_store *s;
    const struct trex_geom *g;
    struct trex_volume vol;
    struct trex_camera cam;
    uint32_t nvisible;      /* bricks the transfer function shows in the steps */
    struct trex_tf tf;
    double step, unit;
    struct trex_quality q;
    const struct trex_renderer_ops *renderer;
    unsigned threads, compositors;
    float bg[3];
    int bg_none;
    struct annot annot;     /* what is drawn over the volume */
    struct trex_clip clip;  /* world coordinates */
    struct trex_tf clip_tf; /* the cut face's, when face */
    int face;
    struct trex_mesh meshes[SCENE_MAX_MESHES]; /* --geometry */
    unsigned nmeshes;
};
/* The cut face's transfer function, or NULL (no planes, or --clip-tf none). */
static inline const struct trex_tf *scene_clip_tf(const struct scene *sc)
{
    return sc->clip.n && sc->face ? &sc->clip_tf : NULL;
}

/* Opens the scene on an open store; the default camera frames what the
 * transfer function shows of `steps` (nsteps of them).  The message is
 * printed by the caller. */
int scene_init(struct scene *sc, struct trex_store *s, const struct scene_opts *o,
               const uint32_t *steps, size_t nsteps, struct trex_err *e);
void scene_free(struct scene *sc);
/* Sets the scene's part of the pipeline's options (threads, compositors,
 * tf, unit, quality, renderer); the rest of po is left as it is. */
void scene_pipe_opts(const struct scene *sc, struct trex_pipe_opts *po);
/* The float64 reference of step t through the scene's camera, transfer
 * function, blend mode and clip planes (trex_pipe_reference). */
int scene_reference(const struct scene *sc, uint32_t t, double sample, unsigned substeps,
                    const atomic_int *cancel, double *out, struct trex_err *e);
/* The frame of step t through the scene's camera at its sample distance. */
struct trex_pipe_frame scene_frame(const struct scene *sc, uint32_t t);
/* Writes a float frame (or a double image, when img != NULL) as 8/16-bit
 * PNG over the scene's background (RGBA with straight alpha for
 * --background none). */
int scene_write_png(const struct scene *sc, const struct trex_frame *frame, const double *img,
                    uint32_t step, const char *path, int depth16, struct trex_err *e);

#endif
