/* The Perfetto (Chrome JSON) trace of a run: a track per thread. */
#include "pipeline_priv.h"

static const char *const ev_names[] = {"read", "prepare", "render", "composite", "sink", "late"};

int trex_pipe_write_trace(const struct trex_pipe_report *rep, FILE *f)
{
    const struct trex_pipe_trace *tr = rep->trace;
    if (!tr)
        return -EINVAL;
    fprintf(f, "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[\n");
    fprintf(f, "{\"ph\":\"M\",\"pid\":1,\"name\":\"process_name\",\"args\":{\"name\":\"trex play\"}}");
    for (size_t i = 0; i < tr->n; i++) {
        const struct tacc *t = &tr->threads[i];
        fprintf(f, ",\n{\"ph\":\"M\",\"pid\":1,\"tid\":%zu,\"name\":\"thread_name\",\"args\":{\"name\":\"%s\"}}",
                i + 1, t->name);
        fprintf(f, ",\n{\"ph\":\"M\",\"pid\":1,\"tid\":%zu,\"name\":\"thread_sort_index\",\"args\":{\"sort_index\":%zu}}",
                i + 1, i);
    }
    for (size_t i = 0; i < tr->n; i++) {
        const struct tacc *t = &tr->threads[i];
        for (size_t k = 0; k < t->nev; k++) {
            const struct tev *e = &t->ev[k];
            const char *what = ev_names[e->kind];
            double ts = (e->t0 - tr->t0) * 1e6, dur = (e->t1 - e->t0) * 1e6;
            if (e->kind == EV_LATE)
                fprintf(f, ",\n{\"ph\":\"i\",\"s\":\"t\",\"pid\":1,\"tid\":%zu,\"name\":\"late\",\"ts\":%.3f,"
                           "\"args\":{\"frame\":%u,\"step\":%u}}",
                        i + 1, ts, e->frame, e->step);
            else if (e->kind == EV_READ || e->kind == EV_PREP || e->kind == EV_RENDER)
                fprintf(f, ",\n{\"ph\":\"X\",\"pid\":1,\"tid\":%zu,\"name\":\"%s b%u\",\"ts\":%.3f,"
                           "\"dur\":%.3f,\"args\":{\"%s\":%u,\"step\":%u,\"brick\":%u}}",
                        i + 1, what, e->brick, ts, dur, e->kind == EV_READ ? "position" : "frame",
                        e->frame, e->step, e->brick);
            else
                fprintf(f, ",\n{\"ph\":\"X\",\"pid\":1,\"tid\":%zu,\"name\":\"%s f%u\",\"ts\":%.3f,"
                           "\"dur\":%.3f,\"args\":{\"frame\":%u,\"step\":%u}}",
                        i + 1, what, e->frame, ts, dur, e->frame, e->step);
        }
    }
    fprintf(f, "\n]}\n");
    return ferror(f) ? -EIO : 0;
}
