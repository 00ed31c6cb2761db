/* trex render: camera, transfer functions, brick ray casting and the
 * float64 reference renderer.
 *
 * render/ reads voxels only through `struct trex_brick_data`, a plain
 * view of one stored brick (pointer, dims, strides, ghost width); it knows
 * nothing of files or of how bricks are read.  World coordinates follow
 * VTK's image data: voxel (i, j, k) sits at origin + (i, j, k) * spacing,
 * and the volume spans the voxel centres, [origin, origin + (dims-1) *
 * spacing].  Functions return 0 or a count, or a negative errno; those
 * that can fail for a reason worth naming fill a `struct trex_err` with
 * one line, as every trex library does. */
#ifndef TREX_RENDER_H
#define TREX_RENDER_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "trex_common.h" /* the error type */

#ifdef __cplusplus
extern "C" {
#endif

/* ---- opacity correction ---------------------------------------------- */
/* The opacity of a step of length `ratio` (step / unit) given the opacity
 * `alpha` of one unit: 1 - (1 - alpha)^ratio, computed as
 * -expm1(ratio * log1p(-alpha)) so it is accurate for alpha near 0 and
 * near 1 and for huge and tiny ratios.  Result in [0, 1]; alpha <= 0 -> 0,
 * alpha >= 1 -> 1 (for ratio > 0), NaN -> 0. */
double trex_opacity_correct(double alpha, double ratio);

/* ---- transfer functions ----------------------------------------------- */
/* Piecewise-linear colour (RGB in [0, 1]) and opacity (per opacity unit
 * of path length, in [0, 1]) over physical data values.  Outside the
 * points the end values hold. */
struct trex_tf_color {
    double x, r, g, b;
};
struct trex_tf_alpha {
    double x, a;
};
struct trex_tf {
    size_t ncolor, nalpha;
    struct trex_tf_color *color;
    struct trex_tf_alpha *alpha;
    unsigned gave;         /* TREX_TF_GAVE_*: what the parsed file held (the
                              other part is a constant: white, opacity 1) */
};
#define TREX_TF_GAVE_COLOR 1u
#define TREX_TF_GAVE_ALPHA 2u
/* Parses the text format (docs/TRANSFER.md) or a ParaView JSON
 * colormap/transfer function ("RGBPoints", and "Points" for opacity) held
 * in buf; `name` (the file) starts every message.  Reading the file is the
 * caller's (render/ opens no files). */
int trex_tf_parse(const char *buf, size_t len, const char *name, struct trex_tf *tf, struct trex_err *e);
/* The same, picking the map whose "Name" is `pick` (case-insensitive) from
 * a JSON array of several (ParaView's preset files); pick NULL and several
 * maps: an error listing their names. */
int trex_tf_parse_pick(const char *buf, size_t len, const char *name, const char *pick,
                       struct trex_tf *tf, struct trex_err *e);
/* The built-in colour maps (render/colormaps.inc): viridis, inferno,
 * magma, plasma, cividis, coolwarm (ParaView's Cool to Warm), turbo,
 * grayscale, rdbu, and ParaView's names for them; case-insensitive.
 * trex_colormap_known: 1 if `name` is one.  trex_colormap_names: them all,
 * comma-separated, for a message. */
int trex_colormap_known(const char *name);
const char *trex_colormap_names(char *buf, size_t cap);
/* Replaces tf's colour with the map `name` spread over [lo, hi] (256
 * points); -EINVAL if there is no such map, -ENOMEM. */
int trex_tf_colormap(struct trex_tf *tf, const char *name, double lo, double hi);
/* Replaces tf's opacity with a preset over [lo, hi] peaking at amax:
 * "ramp" (0 at lo to amax at hi), "flat" (amax everywhere), "tent:C,W"
 * (amax at lo + C (hi - lo), falling to 0 at W (hi - lo) / 2 either side;
 * C in [0, 1], W in (0, 2]).  -EINVAL with a message for another spec. */
int trex_tf_opacity(struct trex_tf *tf, const char *spec, double lo, double hi, double amax,
                    struct trex_err *e);
/* The default opacity: from a histogram of the data (h[i] voxels at value
 * x[i], x ascending, n bins), weight w = 1 - h / max h (smoothed over
 * three bins), so that the commonest values -- background, air, the pure
 * fluids -- are transparent and rarer ones show; when no value the data
 * has gets half the peak weight (a flat histogram), a ramp over x, and
 * when that does not either (the data at its foot: a constant field),
 * flat.  The
 * peak opacity per unit makes a ray of `length` opacity units through
 * voxels of the histogram's mix reach opacity 1/2: amax = ln 2 / (length *
 * mean w), at most 1.  *amax_out gets it. */
int trex_tf_opacity_auto(struct trex_tf *tf, const double *x, const uint64_t *h, size_t n,
                         double length, double *amax_out);
/* Moves colour points and opacity points, each list by its own first and
 * last value, onto [lo, hi] (ParaView's "rescale to data range"); a list
 * of one value goes to the middle. */
void trex_tf_rescale(struct trex_tf *tf, double lo, double hi);
/* A default: grey ramp colour, linear opacity from 0 at lo to `amax` at hi. */
int trex_tf_default(struct trex_tf *tf, double lo, double hi, double amax);
void trex_tf_free(struct trex_tf *tf);
void trex_tf_eval(const struct trex_tf *tf, double x, double rgba[4]);

/* The ray caster's classification entry: the opacity as it is (float),
 * the colour not premultiplied, as 11-, 11- and 10-bit fractions
 * (rgb: red in bits 0-10, green 11-21, blue 22-31).  Premultiplied,
 * channel c is (code_c * (1 / max_c)) * a, in that order, in every loop:
 * within a / 4094 (red, green) and a / 2046 (blue) of the float table's,
 * exact for 0 and 1.  docs/ACCURACY.md measures what it costs. */
struct trex_tf_entry {
    float a;
    uint32_t rgb;
};
#define TREX_TF_RBITS 11
#define TREX_TF_GBITS 11
#define TREX_TF_BBITS 10

/* A classification table: entry q holds premultiplied RGBA for the code
 * q, opacity corrected for a step of `ratio` opacity units.  value[q] is
 * the physical value of code q (n entries: 256 for 8-bit data, 4096 for
 * 12-bit, 65536 for 16-bit). */
struct trex_tf_table {
    uint32_t n;
    float *rgba;        /* 4 * (n + 1): entry n repeats entry n - 1 */
    /* The table at every 1 / fine of a code, (n - 1) fine + 1 entries of
     * 4, each rgba interpolated as the code table is (linearly between
     * codes), read nearest: one entry per sample (interpolating between
     * two entries took twice the gathers).  fine: 16 up to 257 codes, 2 up
     * to 4097, else 1 (4096 entries or more: within 1/32 of an 8-bit
     * code).  The slicer's texture holds frgba; the ray caster reads the
     * same entries packed in 64 bits (fent: AVX-512, one 64-bit gather per
     * 8 lanes; AVX2, two 32-bit ones). */
    uint32_t fine;
    float *frgba;
    struct trex_tf_entry *fent;
    double ratio;
    /* For skipping: the least and greatest code with non-zero opacity
     * (first > last when the whole table is transparent). */
    uint32_t first, last;
    uint32_t *nonzero;  /* n + 1 prefix counts of entries with opacity > 0 */
};
int trex_tf_table_build(struct trex_tf_table *t, const struct trex_tf *tf, const double *value,
                        uint32_t n, double ratio);
void trex_tf_table_free(struct trex_tf_table *t);
/* Does any code in [qmin, qmax] have non-zero opacity?  (A brick whose
 * range answers no is skipped and need not be read.) */
int trex_tf_table_visible(const struct trex_tf_table *t, uint32_t qmin, uint32_t qmax);

/* ---- camera ------------------------------------------------------------ */
struct trex_camera {
    double eye[3], at[3], up[3];
    double fov;            /* vertical field of view, degrees (perspective) */
    double ortho;          /* > 0: orthographic, width of the view in world units */
    uint32_t width, height;
    /* derived by trex_camera_init */
    double fwd[3], right[3], upv[3];
    double half_w, half_h; /* image plane half extents at distance 1 (persp)
                              or in world units (ortho) */
    double du, dv;         /* 2 / width, 2 / height */
};
/* Validates (eye != at, up not parallel to the view, fov in (0, 180),
 * sizes >= 1) and derives the frame.  -EINVAL with a message. */
int trex_camera_init(struct trex_camera *c, struct trex_err *e);
/* The ray through the centre of pixel (px, py), row 0 at the top:
 * origin o, unit direction d; samples sit at o + k * step * d, k >= 0. */
void trex_camera_ray(const struct trex_camera *c, double px, double py, double o[3], double d[3]);
/* The same camera in the volume's grid frame, where its index axes are the
 * coordinate axes: for an orthonormal direction matrix D (column a: world
 * direction of index axis a) every point p goes to o + D^T (p - o) and
 * every vector v to D^T v, so each ray meets the same voxels at the same
 * distances.  The derived frame is mapped, not re-derived, so a flip
 * (det D = -1) keeps the image unmirrored.  The renderers work in the grid
 * frame; the pipeline maps each frame's camera once. */
void trex_camera_to_grid(struct trex_camera *c, const double dir[9], const double origin[3]);
/* Standard view directions (from the eye towards the point looked at) and
 * their up vectors, by name: "+x", "-x", "+y", "-y" (up +z), "+z", "-z"
 * (up +y), "iso" (along -1,-1,-1, up +z).  -EINVAL for another name. */
int trex_view_parse(const char *name, double dir[3], double up[3]);
/* Looks along dir at the centre of the box [lo, hi] from the distance at
 * which its bounding sphere fills the narrower field of view (plus 5 %);
 * fov, ortho, width and height must be set; sets eye, at, up. */
void trex_camera_frame(struct trex_camera *c, const double lo[3], const double hi[3],
                       const double dir[3], const double up[3]);
/* VTK's and ParaView's relative controls, in this order: azimuth (degrees
 * about the view-up through the point looked at, counterclockwise seen
 * from above), elevation (about VTK's axis, the back direction cross
 * view-up: positive raises the eye; up turns with it), roll (up about the
 * direction of projection, as VTK's Roll), dolly F (the eye F times
 * closer), zoom F (F times larger: the field of view's tangent, or the
 * ortho width, over F).  All zero and one: the camera is left bit for bit. */
int trex_camera_move(struct trex_camera *c, double azimuth, double elevation, double roll,
                     double dolly, double zoom, struct trex_err *e);
/* Pixel coordinates of world point p; returns 0 if p is behind the eye
 * (perspective) or on its plane. */
int trex_camera_project(const struct trex_camera *c, const double p[3], double *px, double *py);

/* ---- volume and bricks ---------------------------------------------------- */
struct trex_volume {
    uint32_t dims[3];
    double spacing[3], origin[3];
};

/* ---- clip planes ----------------------------------------------------------- */
/* Up to TREX_CLIP_MAX half-spaces removed from the volume, as the
 * original TRex's clip widget and VTK's clipping planes: plane i removes
 * the points p with n_i . p > d_i (the side its normal points to); what is
 * kept is the intersection of the other sides, a convex region.  Where a
 * ray enters the kept region through a plane, inside the volume, the
 * renderers draw the cut face: the data's value there through the face's
 * own classification (opacity as given, not corrected for a step: a
 * surface), in front of the samples behind it (docs/RENDER.md, "Clip
 * planes").  The planes are in world coordinates where the commands and
 * the pipeline hold them, in voxel coordinates where the renderers get
 * them (trex_clip_to_voxel). */
#define TREX_CLIP_MAX 6
struct trex_clip {
    unsigned n;
    double plane[TREX_CLIP_MAX][4]; /* nx, ny, nz, d */
};
/* World planes to the voxel coordinates of a volume whose index axes
 * point along the columns of the orthonormal direction matrix dir (row
 * major, as the manifest's): p = origin + dir (u * spacing).  Each plane
 * comes out with a unit normal. */
void trex_clip_to_voxel(const struct trex_clip *world, const double dir[9],
                        const struct trex_volume *v, struct trex_clip *vox);
/* The part of the ray o + k * s (k real; voxel coordinates) the planes
 * keep: [*klo, *khi] (either may be infinite); 0 when nothing is kept.
 * *entry gets the plane through which the ray enters at *klo, or -1 when
 * no plane bounds it from the front. */
int trex_clip_ray(const struct trex_clip *c, const double o[3], const double s[3], double *klo,
                  double *khi, int *entry);
/* Is the point (voxel coordinates) removed? */
int trex_clip_removed(const struct trex_clip *c, const double p[3]);
/* Is the box [lo, hi] (voxel coordinates) wholly removed by one plane? */
int trex_clip_box_removed(const struct trex_clip *c, const double lo[3], const double hi[3]);
/* May a cut face show in the box [lo, hi]: does a plane the camera sees
 * from its removed side (the camera in voxel coordinates: eye, or for an
 * orthographic view the direction fwd) cross it? */
int trex_clip_face_in_box(const struct trex_clip *c, const double lo[3], const double hi[3],
                          const double eye[3], const double fwd[3], int ortho);

/* ---- embedded geometry ---------------------------------------------------- */
/* An opaque triangle mesh in world coordinates (the original TRex's
 * embedded geometry): vertices, optional per-vertex colours in [0, 1],
 * triangles as vertex indices, and its bounds. */
struct trex_mesh {
    size_t nv, nt;
    float *v;              /* 3 nv */
    float *c;              /* 3 nv, or NULL: one colour for the mesh */
    uint32_t *t;           /* 3 nt */
    double lo[3], hi[3];
};
/* Parses PLY (ASCII, binary little- or big-endian: vertex x, y, z and
 * optional red, green, blue; face vertex_indices, polygons as fans; other
 * elements and properties skipped) or Wavefront OBJ (v x y z [r g b], f
 * with i, i/t, i//n, i/t/n and negative indices; other lines skipped)
 * from buf; `name` starts every message.  -EINVAL for a bad file, -E2BIG,
 * -ENOMEM. */
int trex_mesh_parse(const char *buf, size_t len, const char *name, struct trex_mesh *m,
                    struct trex_err *e);
void trex_mesh_free(struct trex_mesh *m);
/* Draws the mesh through the camera into depth (per pixel, row after
 * row: the distance along the pixel's ray, trex_camera_ray, to the
 * nearest triangle; start from INFINITY) and rgba (premultiplied, opacity
 * 1 where a triangle is nearest), keeping the nearer of what is there:
 * several meshes share the buffers.  Each pixel's depth is its own ray
 * against the triangle's plane, so the renderers stop where that ray
 * meets it.  Two-sided Lambert shading with the light at the eye (0.3 +
 * 0.7 |n.d|); colour the vertices' (interpolated) or rgb. */
void trex_mesh_draw(const struct trex_mesh *m, const float rgb[3], const struct trex_camera *cam,
                    float *depth, float *rgba);
/* A frame's surfaces: depth and rgba cleared (INFINITY, 0), then the n
 * meshes drawn (grey 0.8 where a mesh has no colours). */
void trex_meshes_draw(const struct trex_mesh *m, unsigned n, const struct trex_camera *cam,
                      float *depth, float *rgba);

/* A plain view of one stored brick. */
struct trex_brick_data {
    const void *data;      /* stored voxel (0, 0, 0) */
    uint32_t sdims[3];
    size_t stride[3];      /* bytes */
    uint32_t ghost, vbytes;
    uint32_t lo[3], hi[3]; /* interior box in volume voxels, [lo, hi) */
    /* optional empty-space skipping: macro-cells of TREX_CELL interior
     * voxels per axis; empty[c] != 0 when no sample in cell c can have
     * opacity (see trex_cells_*).  NULL: no skipping. */
    const uint8_t *empty;
    uint32_t ncell[3];
    /* code 0 is missing (no data) and the brick holds some: samples
     * renormalise over valid corners (docs/RENDER.md, "Missing values") */
    int missing;
    uint32_t qmin, qmax;   /* its codes' range, ghosts included (the index's) */
};

/* ---- macro-cells ---------------------------------------------------------- */
struct trex_preint;
#define TREX_CELL 8
/* The number of cells of a brick whose stored dims are sdims (ghost g). */
uint32_t trex_cells_count(const uint32_t sdims[3], uint32_t ghost, uint32_t ncell[3]);
/* Code min/max of each cell (over the voxels its samples interpolate
 * from: TREX_CELL + 1 per axis), 2 entries per cell. */
void trex_cells_minmax(const void *data, const uint32_t sdims[3], uint32_t ghost, uint32_t vbytes,
                       uint16_t *minmax);
/* empty[c] = 0 when the cell's range is visible under the table (or the
 * pre-integration tables when pre != NULL); else the Chebyshev distance,
 * in cells, to the nearest visible cell of the brick (1 for a neighbour;
 * 255 when there is none or it is farther). */
void trex_cells_classify(const uint16_t *minmax, const uint32_t ncell[3],
                         const struct trex_tf_table *t, const struct trex_preint *pre,
                         uint8_t *empty);

/* A brick's macro-cells under a run's tables, as a renderer keeps them
 * per prepared brick: the min/max and, per table, trex_cells_classify's
 * map.  Start from all zeros. */
struct trex_cell_maps {
    uint16_t *minmax;
    uint8_t **empty;       /* ntables maps */
    unsigned ntables;
};
/* Computes them for a brick's payload (stored dims sdims, ghost, vbytes)
 * under tf[t] (and pre[t] when pre is not NULL), t < ntables; the memory
 * is made on first use and reused.  0, or -ENOMEM. */
int trex_cell_maps_update(struct trex_cell_maps *c, const void *data, const uint32_t sdims[3],
                          uint32_t ghost, uint32_t vbytes, unsigned ntables,
                          const struct trex_tf_table *const *tf,
                          const struct trex_preint *const *pre);
void trex_cell_maps_free(struct trex_cell_maps *c);

/* The part of the volume a brick integrates, in voxel coordinates:
 * [lo, hi), except that the last brick on an axis ends at dims - 1 (the
 * last voxel centre).  Every extent is half-open, so the volume as a
 * whole integrates [0, dims - 1) on each axis: a ray crossing it face-on
 * takes (dims - 1) / step samples, whose lengths add up to the path
 * length (a volume one voxel thick on some axis has no extent). */
void trex_brick_extent(const struct trex_volume *v, const uint32_t lo[3], const uint32_t hi[3],
                       double blo[3], double bhi[3]);

/* Pre-integration (Engel, Kraus, Ertl 2001), exact for the piecewise
 * constant extinction it tabulates.  The code range is cut into cells
 * (`fine` per code, 512 or more in all); each cell has its mean extinction
 * tau = -ln(1 - alpha) per unit and its tau-weighted mean colour,
 * integrated at sub-cell resolution with the transfer function's own
 * points as break points, so features narrower than a cell are not
 * missed.  A segment from code sf to sb (the scalar linear along it, path
 * length `ratio` units) is the exact integral over the cells it crosses,
 * front to back, each attenuated by those before it (the self-attenuation
 * that integral functions alone neglect): cell j's share w of the segment
 * has opacity 1 - exp(-ratio tau_j w) and its colour.  A segment crossing
 * TREX_PREINT_PIECES cells or more is cut into pieces of equal optical
 * depth, each at most TREX_PREINT_DEPTH deep and at most
 * TREX_PREINT_PIECES of them, each by the integral functions T
 * (extinction) and K (tau * colour) over its cells, attenuated in turn;
 * a piece within one cell has that cell's colour, so an opaque segment
 * shows its front. */
#define TREX_PREINT_PIECES 32
#define TREX_PREINT_DEPTH 0.02
struct trex_preint {
    uint32_t n;            /* codes */
    uint32_t fine;         /* cells per code */
    uint32_t ncell;        /* (n - 1) fine */
    double ratio;          /* step / unit */
    double *T, *K;         /* at the ncell + 1 nodes: T, and K (3 each) */
    double *cell;          /* per cell: tau, then the colour (3) */
};
int trex_preint_build(struct trex_preint *p, const struct trex_tf *tf, const double *value,
                      uint32_t n, double ratio);
void trex_preint_free(struct trex_preint *p);
/* Can a segment with both ends in [qmin, qmax] have any opacity? */
int trex_preint_visible(const struct trex_preint *p, uint32_t qmin, uint32_t qmax);
/* Premultiplied RGBA of the segment between codes sf (front) and sb
 * (back), of length p->ratio, or of `ratio`. */
void trex_preint_segment(const struct trex_preint *p, double sf, double sb, float rgba[4]);
void trex_preint_segment_r(const struct trex_preint *p, double sf, double sb, double ratio,
                           float rgba[4]);

/* How the samples along a ray make its pixel, as VTK's blend modes.  In
 * the projections the pixel is the transfer function (opacity as given,
 * not corrected for a step) of one value of the ray's samples: the
 * largest (maximum-intensity projection), the smallest, or their mean. */
enum trex_blend {
    TREX_BLEND_COMPOSITE = 0, /* emission and absorption, front to back (OVER) */
    TREX_BLEND_MIP,
    TREX_BLEND_MINIP,
    TREX_BLEND_AVERAGE,
};
/* "composite", "mip", "minip", "average"; trex_blend_parse: -1 for another. */
const char *trex_blend_name(enum trex_blend b);
int trex_blend_parse(const char *s);

/* Which ray loop the caster uses; every one gives the same image (the
 * vector loops for the plain path: post-classified, unshaded, no missing
 * voxels; the rest is scalar). */
enum trex_simd {
    TREX_SIMD_AUTO = 0,   /* the best the CPU has: AVX-512, AVX2, else scalar */
    TREX_SIMD_SCALAR = 1, /* one ray at a time (--no-simd, --simd scalar) */
    TREX_SIMD_AVX2 = 2,   /* AVX2 even where AVX-512 is available (--simd avx2) */
};
/* The plain path's loop a choice gives on this CPU and build: "avx512",
 * "avx2" or "scalar". */
const char *trex_simd_loop(enum trex_simd want);

/* How a frame is drawn: everything that trades time for image quality.
 * Defined once; the renderers, the pipeline and the commands embed it.
 * Start from trex_quality_default. */
struct trex_quality {
    float ert;             /* early ray termination opacity (>= 1: off) */
    int shade;             /* Blinn-Phong, headlight, gradient of the trilinear field */
    float ka, kd, ks, shininess;
    int preint;            /* pre-integrated classification */
    int skip;              /* skip empty macro-cells inside bricks (same image, faster) */
    enum trex_simd simd;   /* which ray loop (the image is the same with each) */
    enum trex_blend blend; /* composite, or a projection */
    int jitter;            /* each pixel's samples offset by trex_jitter of a step */
    /* with shade: the direction towards a directional light (world; the
     * pipeline hands the renderers it in the grid frame); all zero: a
     * headlight, the light at the eye */
    double light[3];
    /* gradient-magnitude opacity (VTK's gradient opacity): each sample's
     * opacity times a ramp from 0 where the data's gradient is at most
     * gmin to 1 where it is at least gmax (data units per world unit);
     * gmax <= 0: off */
    float gmin, gmax;
};
/* The sample offset of pixel (x, y), in [0, 1) of a step: interleaved
 * gradient noise (Jimenez 2014), a deterministic pattern with little
 * low-frequency energy, so frames stay reproducible and wood-grain rings
 * become fine noise.  In float, as the slicer's shader computes it. */
static inline float trex_jitter(uint32_t x, uint32_t y)
{
    float f = 0.06711056f * (float)x + 0.00583715f * (float)y;
    f = 52.9829189f * (f - (float)(int32_t)f);
    return f - (float)(int32_t)f;
}
/* ert 0.99, ka 0.3, kd 0.7, ks 0.3, shininess 24, skipping on, no shading,
 * no pre-integration, the best SIMD loop, a headlight, no gradient
 * opacity. */
void trex_quality_default(struct trex_quality *q);

struct trex_render_params {
    const struct trex_camera *cam;
    const struct trex_volume *vol;
    const struct trex_tf_table *tf;  /* corrected for `step` */
    double step;           /* world distance between samples */
    struct trex_quality q; /* q.preint and q.skip are read through the two below */
    /* pre-integrated segments (the tables for `step`), when q.preint */
    const struct trex_preint *preint;
    /* optional occlusion: the opacity already accumulated in front of this
     * brick, per frame pixel (row stride alpha_stride floats).  A ray whose
     * pixel is already at q.ert is not cast, and a ray stops once its
     * opacity over what is in front reaches q.ert.  NULL: none. */
    const float *alpha_in;
    uint32_t alpha_stride;
    /* optional: non-zero stops the brick within a packet of rays (the
     * rest of out is left unwritten; the caller discards the frame) */
    const atomic_int *cancel;
    /* optional clip planes (voxel coordinates; NULL or none: no clipping)
     * and the cut face's classification (NULL: no face drawn) */
    const struct trex_clip *clip;
    const struct trex_tf_table *clip_face;
    /* the data's value per code (a linear map's slope): gradients in data
     * units, for q.gmin and q.gmax */
    double dvalue;
    /* optional embedded geometry: per frame pixel (cam->width a row), the
     * distance along its ray to an opaque surface (INFINITY: none); a ray
     * takes only the samples in front of it */
    const float *geom_depth;
    /* optional, with q.blend mip or minip: per frame pixel (alpha_stride
     * floats a row), the largest (smallest) code the bricks drawn before
     * found on its ray (-1, or 1e30 for minip: none); a ray that cannot
     * pass it in this brick is not cast */
    const float *extreme_in;
};

/* The most samples a ray through the whole volume may take: a --step below
 * diagonal / TREX_MAX_RAY_SAMPLES is refused (it would run for hours, or,
 * far below, take no samples at all). */
#define TREX_MAX_RAY_SAMPLES (1u << 20)
/* 0 if `step` (world units) is a usable sample distance for vol; else
 * -EINVAL and a message naming `what` (the option) and the limit. */
int trex_step_check(const struct trex_volume *vol, double step, const char *what, struct trex_err *e);

/* Screen rectangle [x0, x1) x [y0, y1) that brick box may cover, clipped
 * to the image; returns 0 if empty. */
int trex_brick_footprint(const struct trex_render_params *p, const uint32_t lo[3],
                         const uint32_t hi[3], int32_t fp[4]);
/* What a frame needs of a brick whose codes span [qmin, qmax]: nothing
 * when a clip plane removes all of it, when the transfer function (p->tf,
 * or p->preint when set) makes that range transparent and no cut face it
 * shows crosses it, or when it is off-screen; else its footprint fp. */
enum { TREX_BRICK_VISIBLE, TREX_BRICK_TRANSPARENT, TREX_BRICK_OFFSCREEN, TREX_BRICK_CLIPPED };
int trex_brick_classify(const struct trex_render_params *p, uint32_t qmin, uint32_t qmax,
                        const uint32_t lo[3], const uint32_t hi[3], int32_t fp[4]);

/* Ray cast one brick into `out`, premultiplied float RGBA, one row after
 * another for the footprint fp (w = x1 - x0 pixels per row).  Returns the
 * number of samples evaluated (samples in skipped empty cells and after
 * early termination are not counted).  With a projection (q.blend) a
 * pixel holds what the brick found on its ray, to be combined across
 * bricks by trex_composite_rows_op and classified by
 * trex_frame_rows_classify: mip and minip (v, 0, 0, 1) for the largest
 * (smallest) code v of the samples, average (sum, count, 0, 1); (0, 0, 0,
 * 0) where the ray took no sample with data. */
uint64_t trex_render_brick(const struct trex_render_params *p, const struct trex_brick_data *b,
                           const int32_t fp[4], float *out);

/* ---- the float64 reference ------------------------------------------------ */
/* An unbricked, slow, obviously-correct ray caster: codes[] is the whole
 * step (x fastest, as doubles), the transfer function is evaluated in
 * double at the physical value value_of(code) (linear interpolation
 * between codes' values), opacity corrected for its own step =
 * step / substeps; no early termination, no skipping.  Writes
 * premultiplied RGBA doubles, width * height * 4. */
struct trex_reference_params {
    const struct trex_camera *cam;
    const struct trex_volume *vol;
    const struct trex_tf *tf;
    const double *value;   /* physical value of each code */
    uint32_t ncodes;
    double step, unit;     /* sample distance and opacity unit (world) */
    unsigned substeps;     /* reference step = step / substeps (>= 1) */
    uint32_t y0, y1;       /* rows to render (y1 == 0: all) */
    const atomic_int *cancel; /* optional: non-zero stops it (-EINTR) */
    uint32_t first;        /* 1: code 0 is missing (the renderers' rule) */
    enum trex_blend blend;
    const float *geom_depth;      /* optional, as trex_render_params' (the reference
                                     stops there; the caller composites over the
                                     surface) */
    const struct trex_clip *clip; /* optional, voxel coordinates */
    const struct trex_tf *clip_tf; /* the cut face's (NULL: none drawn) */
};
int trex_render_reference(const struct trex_reference_params *p, const double *codes,
                          double *out);

#ifdef __cplusplus
}
#endif
#endif
