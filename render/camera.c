/* Pinhole and orthographic cameras; PNG row 0 is the top, `up` points up. */
#include "trex_render.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <stdio.h>

static double dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* v / |v|, scaled first by its largest component so that |v| cannot
 * overflow or underflow; -1 for a zero (or non-finite) vector. */
static int normalize(double v[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    if (!(m > 0) || !isfinite(m))
        return -1;
    for (int i = 0; i < 3; i++)
        v[i] /= m;
    double n = sqrt(dot(v, v));
    for (int i = 0; i < 3; i++)
        v[i] /= n;
    return 0;
}

/* Coordinates beyond this lose sub-unit precision in double and make a
 * ray's sample index overflow: such a camera is refused, not drawn black. */
#define COORD_MAX 1e15

static int far_out(const double p[3])
{
    return !(fabs(p[0]) <= COORD_MAX && fabs(p[1]) <= COORD_MAX && fabs(p[2]) <= COORD_MAX);
}

int trex_camera_init(struct trex_camera *c, struct trex_err *e)
{
    const double *bad = far_out(c->eye) ? c->eye : far_out(c->at) ? c->at : NULL;
    if (bad) {
        return trex_err_set(
            e, -EINVAL, "camera: the %s at %g,%g,%g is too far out (coordinates up to %g are "
                        "supported)",
            bad == c->eye ? "eye" : "point looked at", bad[0], bad[1], bad[2], COORD_MAX);
    }
    for (int i = 0; i < 3; i++)
        c->fwd[i] = c->at[i] - c->eye[i];
    if (normalize(c->fwd) < 0) {
        trex_err_set(e, 0, "camera: the eye and the point looked at coincide");
        return -EINVAL;
    }
    double up[3] = {c->up[0], c->up[1], c->up[2]};
    if (normalize(up) < 0) {
        trex_err_set(e, 0, "camera: 'up' %g,%g,%g is not a direction", c->up[0], c->up[1],
                     c->up[2]);
        return -EINVAL;
    }
    cross(c->fwd, up, c->right);
    /* both are unit vectors: |right| = sin of the angle between them */
    if (sqrt(dot(c->right, c->right)) < 1e-9 || normalize(c->right) < 0) {
        trex_err_set(e, 0, "camera: 'up' is parallel to the view direction");
        return -EINVAL;
    }
    cross(c->right, c->fwd, c->upv);
    if (c->width < 1 || c->height < 1 || c->width > 32768 || c->height > 32768) {
        trex_err_set(e, 0, "camera: image size %ux%u is out of range (1..32768)", c->width,
                     c->height);
        return -EINVAL;
    }
    double aspect = (double)c->width / c->height;
    c->du = 2.0 / c->width;
    c->dv = 2.0 / c->height;
    if (c->ortho > 0) {
        if (!isfinite(c->ortho)) {
            trex_err_set(e, 0, "camera: orthographic width must be finite");
            return -EINVAL;
        }
        c->half_w = c->ortho / 2;
        c->half_h = c->half_w / aspect;
    } else {
        if (!(c->fov >= 1e-4 && c->fov < 180)) {
            trex_err_set(e, 0, "camera: field of view %g is not in [0.0001, 180) degrees",
                         c->fov);
            return -EINVAL;
        }
        c->half_h = tan(c->fov * M_PI / 360);
        c->half_w = c->half_h * aspect;
    }
    return 0;
}

void trex_camera_ray(const struct trex_camera *c, double px, double py, double o[3], double d[3])
{
    double u = ((px + 0.5) * c->du - 1) * c->half_w;
    double v = (1 - (py + 0.5) * c->dv) * c->half_h;
    if (c->ortho > 0) {
        for (int i = 0; i < 3; i++) {
            o[i] = c->eye[i] + u * c->right[i] + v * c->upv[i];
            d[i] = c->fwd[i];
        }
        return;
    }
    for (int i = 0; i < 3; i++) {
        o[i] = c->eye[i];
        d[i] = c->fwd[i] + u * c->right[i] + v * c->upv[i];
    }
    /* |d| >= 1 (fwd is a unit vector orthogonal to right and upv) */
    double inv = 1 / sqrt(dot(d, d));
    for (int i = 0; i < 3; i++)
        d[i] *= inv;
}

static void dt_mul(const double d[9], const double v[3], double out[3])
{
    double t[3];
    for (int a = 0; a < 3; a++)
        t[a] = d[a] * v[0] + d[3 + a] * v[1] + d[6 + a] * v[2];
    memcpy(out, t, sizeof t);
}

void trex_camera_to_grid(struct trex_camera *c, const double dir[9], const double origin[3])
{
    double *pts[] = {c->eye, c->at}, *vecs[] = {c->up, c->fwd, c->right, c->upv};
    for (int i = 0; i < 2; i++) {
        double q[3] = {pts[i][0] - origin[0], pts[i][1] - origin[1], pts[i][2] - origin[2]};
        dt_mul(dir, q, q);
        for (int a = 0; a < 3; a++)
            pts[i][a] = origin[a] + q[a];
    }
    for (int i = 0; i < 4; i++)
        dt_mul(dir, vecs[i], vecs[i]);
}

int trex_camera_project(const struct trex_camera *c, const double p[3], double *px, double *py)
{
    double q[3] = {p[0] - c->eye[0], p[1] - c->eye[1], p[2] - c->eye[2]};
    double z = dot(q, c->fwd), u = dot(q, c->right), v = dot(q, c->upv);
    if (c->ortho <= 0) {
        if (!(z > 0))
            return 0;
        u /= z;
        v /= z;
    }
    *px = (u / c->half_w + 1) / 2 * c->width - 0.5;
    *py = (1 - v / c->half_h) / 2 * c->height - 0.5;
    return 1;
}

int trex_step_check(const struct trex_volume *vol, double step, const char *what,
                    struct trex_err *e)
{
    double d2 = 0;
    for (int a = 0; a < 3; a++) {
        double ext = (vol->dims[a] ? vol->dims[a] - 1.0 : 0) * vol->spacing[a];
        d2 += ext * ext;
    }
    double diag = sqrt(d2), least = diag / TREX_MAX_RAY_SAMPLES;
    if (!(step > 0) || !isfinite(step)) {
        trex_err_set(e, 0, "%s %g: the sample distance must be a positive number", what, step);
        return -EINVAL;
    }
    if (step < least) {
        trex_err_set(e, 0,
                     "%s %g: a ray through the volume (diagonal %g) would take %.3g samples, more "
                     "than the %u allowed; use %s %.3g or more",
                     what, step, diag, diag / step, TREX_MAX_RAY_SAMPLES, what, least);
        return -EINVAL;
    }
    return 0;
}

/* ---- placing a camera: standard views, framing, relative moves -------- */

int trex_view_parse(const char *name, double dir[3], double up[3])
{
    static const struct {
        const char *name;
        double dir[3], up[3];
    } views[] = {
        {"+x", {1, 0, 0}, {0, 0, 1}},  {"-x", {-1, 0, 0}, {0, 0, 1}},
        {"+y", {0, 1, 0}, {0, 0, 1}},  {"-y", {0, -1, 0}, {0, 0, 1}},
        {"+z", {0, 0, 1}, {0, 1, 0}},  {"-z", {0, 0, -1}, {0, 1, 0}},
        {"iso", {-1, -1, -1}, {0, 0, 1}},
    };
    for (size_t i = 0; i < sizeof views / sizeof views[0]; i++)
        if (!strcmp(name, views[i].name)) {
            memcpy(dir, views[i].dir, sizeof views[i].dir);
            memcpy(up, views[i].up, sizeof views[i].up);
            normalize(dir);
            return 0;
        }
    return -EINVAL;
}

void trex_camera_frame(struct trex_camera *c, const double lo[3], const double hi[3],
                       const double dir[3], const double up[3])
{
    double r2 = 0, d[3] = {dir[0], dir[1], dir[2]};
    if (normalize(d) < 0)
        d[0] = d[1] = 0, d[2] = -1;
    for (int a = 0; a < 3; a++) {
        c->at[a] = 0.5 * (lo[a] + hi[a]);
        double h = 0.5 * (hi[a] - lo[a]);
        r2 += h * h;
    }
    /* the bounding sphere inside the narrower of the two fields of view */
    double R = sqrt(r2) > 0 ? sqrt(r2) : 1;
    double aspect = c->height ? (double)c->width / c->height : 1;
    double t = tan(c->fov * M_PI / 360);
    double half = atan(t * fmin(1, aspect));
    double dist = c->ortho > 0 ? 2 * R : R / sin(half) * 1.05;
    for (int a = 0; a < 3; a++)
        c->eye[a] = c->at[a] - d[a] * dist;
    memcpy(c->up, up, sizeof c->up);
}

/* v rotated by deg degrees about the unit axis k (Rodrigues). */
static void rotate(double v[3], const double k[3], double deg)
{
    double th = deg * M_PI / 180, cs = cos(th), sn = sin(th), kv[3], kd = dot(k, v);
    cross(k, v, kv);
    for (int i = 0; i < 3; i++)
        v[i] = v[i] * cs + kv[i] * sn + k[i] * kd * (1 - cs);
}

int trex_camera_move(struct trex_camera *c, double azimuth, double elevation, double roll,
                     double dolly, double zoom, struct trex_err *e)
{
    if (!(dolly > 0) || !(zoom > 0) || !isfinite(dolly) || !isfinite(zoom))
        return trex_err_set(e, -EINVAL, "camera: --dolly and --zoom take factors > 0");
    if (azimuth == 0 && elevation == 0 && roll == 0 && dolly == 1 && zoom == 1)
        return 0; /* the camera exactly as it was */
    double off[3], fwd[3], k[3] = {c->up[0], c->up[1], c->up[2]}, right[3]; /* fwd: back */
    for (int i = 0; i < 3; i++)
        off[i] = c->eye[i] - c->at[i];
    memcpy(fwd, off, sizeof fwd);
    if (normalize(fwd) < 0)
        return trex_err_set(e, -EINVAL, "camera: the eye and the point looked at coincide");
    if (normalize(k) < 0)
        return trex_err_set(e, -EINVAL, "camera: 'up' %g,%g,%g is not a direction", c->up[0],
                            c->up[1], c->up[2]);
    cross(fwd, k, right); /* VTK's: the back direction cross view-up (points left) */
    if (normalize(right) < 0)
        return trex_err_set(e, -EINVAL, "camera: 'up' is parallel to the view direction");
    /* azimuth: the eye about the view-up through the focal point (up stays) */
    rotate(off, k, azimuth);
    rotate(right, k, azimuth);
    /* elevation: about that axis (positive: the eye goes up); up turns with
     * the view, so that it never becomes parallel to it */
    rotate(off, right, elevation);
    rotate(c->up, right, elevation);
    /* roll: up about the direction of projection, as VTK's Roll */
    memcpy(fwd, off, sizeof fwd);
    normalize(fwd);
    rotate(c->up, fwd, -roll);
    if (azimuth != 0 || elevation != 0 || dolly != 1)
        for (int i = 0; i < 3; i++)
            c->eye[i] = c->at[i] + off[i] / dolly; /* dolly F: F times closer */
    /* zoom F: F times larger, the eye unmoved */
    if (zoom != 1 && c->ortho > 0)
        c->ortho /= zoom;
    else if (zoom != 1)
        c->fov = 360 / M_PI * atan(tan(c->fov * M_PI / 360) / zoom);
    return 0;
}
