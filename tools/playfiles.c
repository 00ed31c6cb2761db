/* The input files of `trex play` besides the store (playfiles.h). */
#include "playfiles.h"

#include "cli.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- camera paths ---------------------------------------------------------- */

int cli_camera_path_parse(const char *buf, size_t len, const char *name,
                          const struct trex_camera *base, struct trex_camera_key **out, size_t *n,
                          struct trex_err *e)
{
    struct trex_camera_key *k = NULL;
    size_t nk = 0, cap = 0;
    unsigned ln = 0;
    int rc = 0;
    const char *p = buf, *end = buf + len;
    char line[1024];
    if (memchr(buf, 0, len))
        return trex_err_set(e, -EINVAL, "%s: contains a NUL byte (not a camera path)", name);
    while (p < end && rc == 0) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        size_t ll = nl ? (size_t)(nl - p) : (size_t)(end - p);
        ln++;
        if (ll >= sizeof line) {
            rc = trex_err_set(e, -EINVAL, "%s:%u: line is too long", name, ln);
            break;
        }
        memcpy(line, p, ll);
        line[ll] = 0;
        p += ll + (nl != NULL);
        char *h = strchr(line, '#');
        if (h)
            *h = 0;
        struct trex_camera_key kk;
        memcpy(kk.at, nk ? k[nk - 1].at : base->at, sizeof kk.at);
        memcpy(kk.up, nk ? k[nk - 1].up : base->up, sizeof kk.up);
        int have_eye = 0, words = 0;
        char *save = NULL;
        for (char *w = strtok_r(line, " \t\r", &save); w && rc == 0;
             w = strtok_r(NULL, " \t\r", &save)) {
            char *v = strtok_r(NULL, " \t\r", &save);
            double *dst = !strcmp(w, "eye") ? kk.eye : !strcmp(w, "at") ? kk.at
                                                   : !strcmp(w, "up") ? kk.up : NULL;
            words++;
            if (!dst || !v || parse_vec3(v, dst) < 0)
                rc = trex_err_set(e, -EINVAL,
                                  "%s:%u: expected 'eye X,Y,Z [at X,Y,Z] [up X,Y,Z]' (finite numbers)",
                                  name, ln);
            have_eye |= dst == kk.eye;
        }
        if (rc < 0 || !words)
            continue;
        if (!have_eye) {
            rc = trex_err_set(e, -EINVAL, "%s:%u: a keyframe needs 'eye X,Y,Z'", name, ln);
            break;
        }
        if (nk == cap) {
            cap = cap ? 2 * cap : 16;
            struct trex_camera_key *nkp = realloc(k, cap * sizeof *k);
            if (!nkp) {
                rc = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
                break;
            }
            k = nkp;
        }
        k[nk++] = kk;
    }
    if (rc == 0 && !nk)
        rc = trex_err_set(e, -EINVAL, "%s: no keyframes", name);
    if (rc < 0) {
        free(k);
        return rc;
    }
    *out = k;
    *n = nk;
    return 0;
}

/* A whole input file (at most 64 MiB), as every input is read; prints. */
static char *slurp(const char *path, size_t *len)
{
    char *buf = NULL;
    struct trex_err e;
    if (trex_read_file(path, 64u << 20, &buf, len, &e) < 0) {
        cli_error("%s", e.msg);
        return NULL;
    }
    return buf;
}

int cli_camera_path_load(const char *path, const struct trex_camera *base,
                         struct trex_camera_key **out, size_t *n)
{
    size_t len;
    char *buf = slurp(path, &len);
    struct trex_err msg;
    if (!buf)
        return -1;
    int r = cli_camera_path_parse(buf, len, path, base, out, n, &msg);
    free(buf);
    if (r < 0)
        cli_error("%s", msg.msg);
    return r < 0 ? -1 : 0;
}

/* ---- the accuracy sweep ---------------------------------------------------- */

static int acc_row_parse(const cJSON *o, struct cli_acc_row *a)
{
    static const char *const keys[] = {"step_voxels", "ert", "preintegrate", "bits", "rmse"};
    unsigned seen = 0;
    if (!cJSON_IsObject(o))
        return -1;
    for (const cJSON *it = o->child; it; it = it->next) {
        if (it->string && !strcmp(it->string, "renderer")) { /* optional */
            if (!cJSON_IsString(it) || a->renderer[0] || !it->valuestring[0] ||
                strlen(it->valuestring) >= sizeof a->renderer)
                return -1;
            snprintf(a->renderer, sizeof a->renderer, "%s", it->valuestring);
            continue;
        }
        for (unsigned k = 0; k < 5; k++) {
            if (!it->string || strcmp(it->string, keys[k]))
                continue;
            if (seen & (1u << k))
                return -1;
            seen |= 1u << k;
            if (k == 2 ? !cJSON_IsBool(it) : !cJSON_IsNumber(it) || !isfinite(it->valuedouble))
                return -1;
            double v = it->valuedouble;
            if (k == 0)
                a->vox = v;
            else if (k == 1)
                a->ert = v;
            else if (k == 2)
                a->pre = cJSON_IsTrue(it);
            else if (k == 3)
                a->bits = v >= 1 && v <= 16 ? (int)v : -1;
            else
                a->rmse = v;
        }
    }
    return seen == 31 && a->vox > 0 && a->bits > 0 && a->rmse >= 0 ? 0 : -1;
}

int cli_accuracy_parse(const char *buf, size_t len, const char *name,
                       struct cli_acc_row **rows, size_t *n, struct trex_err *e)
{
    cJSON *root = cJSON_ParseWithLength(buf, len);
    const cJSON *res = NULL;
    int twice = 0;
    for (const cJSON *it = root && cJSON_IsObject(root) ? root->child : NULL; it; it = it->next)
        if (it->string && !strcmp(it->string, "results")) {
            twice |= res != NULL;
            res = it;
        }
    int rc = 0;
    if (!root)
        rc = trex_err_set(e, -EINVAL, "%s: not JSON (write it with `trex accuracy --json`)",
                          name);
    else if (twice)
        rc = trex_err_set(e, -EINVAL, "%s: \"results\" is given twice", name);
    else if (!cJSON_IsArray(res) || !res->child)
        rc = trex_err_set(e, -EINVAL, "%s: no \"results\" rows of `trex accuracy --json` in it",
                          name);
    size_t nr = rc ? 0 : (size_t)cJSON_GetArraySize(res), i = 0;
    struct cli_acc_row *r = rc ? NULL : calloc(nr, sizeof *r);
    if (rc == 0 && !r)
        rc = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
    for (const cJSON *it = r ? res->child : NULL; it && rc == 0; it = it->next, i++)
        if (acc_row_parse(it, &r[i]) < 0)
            rc = trex_err_set(e, -EINVAL,
                              "%s: results row %zu: needs step_voxels > 0, ert, preintegrate (true or "
                              "false), bits 1..16 and rmse >= 0, each once (and renderer, a name, "
                              "at most once)",
                              name, i);
    cJSON_Delete(root);
    if (rc < 0) {
        free(r);
        return rc;
    }
    *rows = r;
    *n = nr;
    return 0;
}

int cli_accuracy_load(const char *path, struct cli_acc_row **rows, size_t *n)
{
    size_t len;
    char *buf = slurp(path, &len);
    struct trex_err msg;
    if (!buf)
        return -1;
    int r = cli_accuracy_parse(buf, len, path, rows, n, &msg);
    free(buf);
    if (r < 0)
        cli_error("%s", msg.msg);
    return r < 0 ? -1 : 0;
}

/* ---- input lists ------------------------------------------------------------- */

int cli_input_list_parse(const char *buf, size_t len, const char *name, char ***out, size_t *n,
                         struct trex_err *e)
{
    const char *slash = strrchr(name, '/');
    size_t dlen = slash ? (size_t)(slash - name) + 1 : 0, k = 0, cap = 16, lineno = 0;
    char **v = malloc(cap * sizeof *v);
    if (!v)
        return trex_err_set(e, -ENOMEM, "%s: out of memory", name);
    int rc = 0;
    for (size_t at = 0; at < len && rc == 0;) {
        const char *line = buf + at, *nl = memchr(line, '\n', len - at);
        size_t ll = nl ? (size_t)(nl - line) : len - at;
        at += ll + (nl != NULL);
        lineno++;
        while (ll > 0 && (line[ll - 1] == '\r' || line[ll - 1] == ' ' || line[ll - 1] == '\t'))
            ll--;
        while (ll > 0 && (*line == ' ' || *line == '\t'))
            line++, ll--;
        if (!ll || *line == '#')
            continue;
        if (*line == '@')
            rc = trex_err_set(e, -EINVAL, "%s:%zu: a list cannot name another list", name, lineno);
        else if (memchr(line, 0, ll))
            rc = trex_err_set(e, -EINVAL, "%s:%zu: a NUL byte in the line", name, lineno);
        if (rc)
            break;
        if (k == cap) {
            char **t = realloc(v, 2 * cap * sizeof *v);
            if (!t) {
                rc = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
                break;
            }
            v = t, cap *= 2;
        }
        size_t pre = *line == '/' ? 0 : dlen;
        if (!(v[k] = malloc(pre + ll + 1))) {
            rc = trex_err_set(e, -ENOMEM, "%s: out of memory", name);
            break;
        }
        memcpy(v[k], name, pre);
        memcpy(v[k] + pre, line, ll);
        v[k][pre + ll] = 0;
        k++;
    }
    if (rc == 0 && k == 0)
        rc = trex_err_set(e, -EINVAL, "%s: the input list names no files", name);
    if (rc < 0) {
        for (size_t i = 0; i < k; i++)
            free(v[i]);
        free(v);
        return rc;
    }
    *out = v;
    *n = k;
    return 0;
}

int cli_input_list_load(const char *path, char ***out, size_t *n)
{
    size_t len;
    char *buf = NULL;
    struct trex_err e;
    if (trex_read_file(path, 64u << 20, &buf, &len, &e) < 0) {
        cli_error("%s (an input list)", e.msg);
        return -1;
    }
    int r = cli_input_list_parse(buf, len, path, out, n, &e);
    free(buf);
    if (r < 0)
        cli_error("%s", e.msg);
    return r < 0 ? -1 : 0;
}
