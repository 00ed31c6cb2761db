/* One frame of a scene through the pipeline, as `trex render` draws it,
 * for the in-process rendering tests (test_render, test_camera,
 * test_presets).  Header-only, after harness.h and scene.h. */
#ifndef TREX_TEST_SCENE_FRAME_H
#define TREX_TEST_SCENE_FRAME_H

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

#endif
