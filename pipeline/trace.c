/* The Perfetto (Chrome JSON) trace of a run: a track per thread, and, for
 * a run across ranks, a process per rank. */
#include "pipeline_priv.h"

static const char *const ev_names[] = {"read",    "prepare", "render", "composite",
                                       "network", "sink",    "late"};

void trex_pipe_trace_open(FILE *f) { fprintf(f, "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[\n"); }

int trex_pipe_trace_close(FILE *f)
{
    fprintf(f, "\n]}\n");
    return ferror(f) ? -EIO : 0;
}

int trex_pipe_trace_process(const struct trex_pipe_report *rep, FILE *f, int pid,
                            const char *name, double origin)
{
    const struct trex_pipe_trace *tr = rep->trace;
    if (!tr)
        return -EINVAL;
    double t0 = origin < 0 ? tr->t0 : origin;
    fprintf(f, "{\"ph\":\"M\",\"pid\":%d,\"name\":\"process_name\",\"args\":{\"name\":\"%s\"}}",
            pid, name);
    fprintf(f, ",\n{\"ph\":\"M\",\"pid\":%d,\"name\":\"process_sort_index\",\"args\":{\"sort_index\":%d}}",
            pid, pid);
    for (size_t i = 0; i < tr->n; i++) {
        const struct tacc *t = &tr->threads[i];
        fprintf(f, ",\n{\"ph\":\"M\",\"pid\":%d,\"tid\":%zu,\"name\":\"thread_name\",\"args\":{\"name\":\"%s\"}}",
                pid, i + 1, t->name);
        fprintf(f, ",\n{\"ph\":\"M\",\"pid\":%d,\"tid\":%zu,\"name\":\"thread_sort_index\",\"args\":{\"sort_index\":%zu}}",
                pid, i + 1, i);
    }
    for (size_t i = 0; i < tr->n; i++) {
        const struct tacc *t = &tr->threads[i];
        for (size_t k = 0; k < t->nev; k++) {
            const struct tev *e = &t->ev[k];
            const char *what = ev_names[e->kind];
            double ts = (e->t0 - t0) * 1e6, dur = (e->t1 - e->t0) * 1e6;
            if (e->kind == EV_LATE)
                fprintf(f, ",\n{\"ph\":\"i\",\"s\":\"t\",\"pid\":%d,\"tid\":%zu,\"name\":\"late\",\"ts\":%.3f,"
                           "\"args\":{\"frame\":%u,\"step\":%u}}",
                        pid, i + 1, ts, e->frame, e->step);
            else if (e->kind == EV_READ || e->kind == EV_PREP || e->kind == EV_RENDER)
                fprintf(f, ",\n{\"ph\":\"X\",\"pid\":%d,\"tid\":%zu,\"name\":\"%s b%u\",\"ts\":%.3f,"
                           "\"dur\":%.3f,\"args\":{\"%s\":%u,\"step\":%u,\"brick\":%u}}",
                        pid, i + 1, what, e->brick, ts, dur, e->kind == EV_READ ? "position" : "frame",
                        e->frame, e->step, e->brick);
            else
                fprintf(f, ",\n{\"ph\":\"X\",\"pid\":%d,\"tid\":%zu,\"name\":\"%s f%u\",\"ts\":%.3f,"
                           "\"dur\":%.3f,\"args\":{\"frame\":%u,\"step\":%u}}",
                        pid, i + 1, what, e->frame, ts, dur, e->frame, e->step);
        }
    }
    return ferror(f) ? -EIO : 0;
}

int trex_pipe_write_trace(const struct trex_pipe_report *rep, FILE *f)
{
    if (!rep->trace)
        return -EINVAL;
    trex_pipe_trace_open(f);
    int r = trex_pipe_trace_process(rep, f, 1, "trex play", -1);
    int c = trex_pipe_trace_close(f);
    return r < 0 ? r : c;
}
