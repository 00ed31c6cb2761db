/* One frame of a scene through the pipeline, as `trex render` draws it,
 * for the in-process rendering tests (test_render, test_camera,
 * test_presets).  Header-only, after harness.h and scene.h. */
#ifndef TREX_TEST_SCENE_FRAME_H
#define TREX_TEST_SCENE_FRAME_H

/* Draw with the slicer too?  Not under TSan (tests/CMakeLists.txt sets
 * TREX_TEST_NO_SLICER there: llvmpipe's own locking is reported inside
 * Mesa); the slicer is checked in the other builds. */
static inline int t_slicer(void) { return !getenv("TREX_TEST_NO_SLICER"); }

/* What a test may want besides the pixels. */
struct t_frame_info {
    uint64_t samples;
    char empty_why[400];     /* why the frame is empty, or "" */
    struct trex_camera cam;  /* the scene's camera */
};

/* A malloc'd copy of step t's premultiplied RGBA frame of store s with the
 * options o; info (may be NULL) gets the rest. */
static inline float *t_scene_frame(struct trex_store *s, struct scene_opts *o, uint32_t t,
                                   struct t_frame_info *info)
{
    struct scene sc;
    struct trex_err e;
    REQUIRE(scene_init(&sc, s, o, &t, 1, &e) == 0, "%s", e.msg);
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(&sc, &po);
    struct trex_pipe_frame fr = scene_frame(&sc, t);
    struct trex_pipe_still st;
    REQUIRE(trex_pipe_still(s, &fr, 1, 0, &po, &st, &e) == 0, "%s", e.msg);
    if (info) {
        info->samples = st.samples;
        snprintf(info->empty_why, sizeof info->empty_why, "%s", st.empty_why);
        info->cam = sc.cam;
    }
    size_t n = (size_t)st.img.width * st.img.height * 4;
    float *img = malloc(n * sizeof(float));
    REQUIRE(img, "out of memory");
    memcpy(img, st.img.rgba, n * sizeof(float));
    trex_pipe_still_free(&st);
    scene_free(&sc);
    return img;
}

/* The same of step 0 of the store at `path` (opened and closed here). */
static inline float *t_store_frame(const char *path, struct scene_opts *o,
                                   struct t_frame_info *info)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(path, &s, &e) == 0, "%s", e.msg);
    float *img = t_scene_frame(s, o, 0, info);
    trex_store_close(s);
    return img;
}

/* The same, and what the run says: the still's counts and notes (its
 * image and timings not kept), the scene's camera, and, when ref is not
 * NULL, the float64 reference of the same view (*ref malloc'd). */
static inline float *t_store_still(const char *path, struct scene_opts *o,
                                   struct trex_pipe_still *out, struct trex_camera *cam,
                                   double **ref)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(path, &s, &e) == 0, "%s", e.msg);
    uint32_t t = 0;
    struct scene sc;
    REQUIRE(scene_init(&sc, s, o, &t, 1, &e) == 0, "%s", e.msg);
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(&sc, &po);
    struct trex_pipe_frame fr = scene_frame(&sc, 0);
    struct trex_pipe_still st;
    REQUIRE(trex_pipe_still(s, &fr, 1, 0, &po, &st, &e) == 0, "%s", e.msg);
    size_t n = (size_t)st.img.width * st.img.height * 4;
    float *img = malloc(n * sizeof(float));
    REQUIRE(img, "out of memory");
    memcpy(img, st.img.rgba, n * sizeof(float));
    if (ref) {
        REQUIRE((*ref = malloc(n * sizeof(double))), "out of memory");
        REQUIRE(scene_reference(&sc, 0, sc.step, 4, NULL, *ref, &e) == 0, "%s", e.msg);
    }
    if (cam)
        *cam = sc.cam;
    if (out) {
        *out = st;
        out->img = (struct trex_frame){0};
        out->wall_ms = out->render_ms = out->composite_ms = NULL;
    }
    trex_pipe_still_free(&st);
    scene_free(&sc);
    trex_store_close(s);
    return img;
}

#endif
