/* A program outside trex that links the installed libraries: it plays
 * three frames of a store through the public pipeline API and says how
 * many pixels each frame covered.  Built by tests/consumer/run.sh against
 * an installed prefix, with no include path into the source tree. */
#include <trex_pipeline.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int sink(void *ctx, const struct trex_pipe_out *o, struct trex_err *e)
{
    unsigned *frames = ctx;
    size_t covered = 0, n = (size_t)o->img->width * o->img->height;
    for (size_t i = 0; i < n; i++)
        covered += o->img->rgba[4 * i + 3] > 0;
    printf("frame %llu: step %u, %zu of %zu pixels covered, %u bricks drawn\n",
           (unsigned long long)o->index, o->frame->step, covered, n, o->rendered);
    if (!covered) {
        trex_err_set(e, 0, "frame %llu is empty", (unsigned long long)o->index);
        return -1;
    }
    ++*frames;
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: consumer STORE\n");
        return 2;
    }
    struct trex_store *s;
    struct trex_err e;
    if (trex_store_open(argv[1], &s, &e) < 0) {
        fprintf(stderr, "consumer: %s\n", e.msg);
        return 1;
    }
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    /* the volume from +z, turning 20 degrees a frame */
    struct trex_camera cam = {.up = {0, 1, 0}, .fov = 30, .width = 64, .height = 48};
    for (int a = 0; a < 3; a++)
        cam.at[a] = m->origin[a] + (g->dims[a] - 1) * m->spacing[a] / 2;
    memcpy(cam.eye, cam.at, sizeof cam.eye);
    cam.eye[2] += 4.0 * g->dims[2] * m->spacing[2];
    struct trex_err msg;
    if (trex_camera_init(&cam, &msg) < 0) {
        fprintf(stderr, "consumer: %s\n", msg.msg);
        return 1;
    }
    uint32_t steps[3] = {0, 1 % m->steps, 2 % m->steps};
    struct trex_frames_spec spec = {.steps = steps, .nsteps = 3, .cam = cam,
                                    .sample = m->spacing[0] / 2, .orbit = 20};
    struct trex_pipe_frame *frames;
    uint64_t n;
    if (trex_frames_build(&spec, &frames, &n, &msg) < 0) {
        fprintf(stderr, "consumer: %s\n", msg.msg);
        return 1;
    }
    struct trex_tf tf;
    if (trex_tf_default(&tf, m->map.lo, m->map.hi, 0.5) < 0)
        return 1;
    unsigned done = 0;
    struct trex_pipe_opts o = {.threads = 2, .compositors = 1, .tf = &tf,
                               .unit = m->spacing[0], .sink = sink, .sink_ctx = &done};
    trex_quality_default(&o.q);
    struct trex_pipe_report rep;
    int rc = trex_pipe_run(s, frames, n, &o, &rep, &msg);
    if (rc < 0)
        fprintf(stderr, "consumer: %s\n", msg.msg);
    else
        printf("%u frames; bottleneck: %s\n", done, trex_stage_name(rep.bottleneck));
    trex_pipe_report_free(&rep);
    trex_tf_free(&tf);
    free(frames);
    trex_store_close(s);
    return rc < 0 || done != 3;
}
